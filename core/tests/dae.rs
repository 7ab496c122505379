//! The DAE form `M(t, y) y' = f(t, y)` of a mode agrees with its causalised ODE, and its
//! Jacobian with finite differences.

mod common;

use clutchwork_core::compile::tape::TapeArgs;
use clutchwork_core::inspect::Dae;
use clutchwork_core::HybridSystem;
use common::*;

#[test]
fn dae_form_is_consistent_with_the_explicit_ode() {
    let m = drive(true);
    let sys = HybridSystem::new(m).unwrap();
    let d = sys.initial_discretes(0.0);
    let mode = sys.mode(&d).unwrap();
    let p = sys.model().param_values();
    // A consistent point from the causalised mode: states, every variable, derivatives.
    let x = [5.0, 2.0]; // la.i, motor.w (the wheel shares the motor's speed)
    let n_vars = sys.model().vars().len();
    let mut full = vec![0.0; n_vars + mode.n_states()];
    let args = TapeArgs {
        t: 0.0,
        x: &x,
        dx: &[],
        p: &p,
        d: &d,
    };
    mode.values
        .eval_into(&args, &mut mode.values.workspace(), &mut full)
        .unwrap();

    let dae = Dae::new(sys.model(), &sys.flat_mode(&d).unwrap()).unwrap();
    let compiled = dae.compile("test").unwrap();
    let y: Vec<f64> = dae.unknowns.iter().map(|v| full[v.index()]).collect();
    let mut dy = vec![0.0; y.len()];
    for (k, s) in mode.states.iter().enumerate() {
        let i = dae.unknowns.iter().position(|u| u == s).unwrap();
        dy[i] = full[n_vars + k];
    }
    let yargs = TapeArgs {
        t: 0.0,
        x: &y,
        dx: &[],
        p: &p,
        d: &d,
    };
    let mut mass = vec![0.0; compiled.mass_pattern.len()];
    compiled
        .mass
        .eval_into(&yargs, &mut compiled.mass.workspace(), &mut mass)
        .unwrap();
    let mut f = vec![0.0; y.len()];
    compiled
        .rhs
        .eval_into(&yargs, &mut compiled.rhs.workspace(), &mut f)
        .unwrap();
    let mut my = vec![0.0; y.len()];
    for (k, &(r, c)) in compiled.mass_pattern.iter().enumerate() {
        my[r] += mass[k] * dy[c];
    }
    for (i, (a, b)) in my.iter().zip(&f).enumerate() {
        assert!(
            (a - b).abs() < 1e-9 * (1.0 + b.abs()),
            "row {i}: M y' = {a}, f = {b}"
        );
    }
    // The Jacobian ∂f/∂y against central differences.
    let mut jac = vec![0.0; compiled.jacobian_pattern.len()];
    compiled
        .jacobian
        .eval_into(&yargs, &mut compiled.jacobian.workspace(), &mut jac)
        .unwrap();
    for (k, &(r, c)) in compiled.jacobian_pattern.iter().enumerate() {
        let h = 1e-6 * (1.0 + y[c].abs());
        let eval = |delta: f64| {
            let mut yy = y.clone();
            yy[c] += delta;
            let mut out = vec![0.0; y.len()];
            let a = TapeArgs {
                t: 0.0,
                x: &yy,
                dx: &[],
                p: &p,
                d: &d,
            };
            compiled
                .rhs
                .eval_into(&a, &mut compiled.rhs.workspace(), &mut out)
                .unwrap();
            out[r]
        };
        let fd = (eval(h) - eval(-h)) / (2.0 * h);
        assert!(
            (jac[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
            "∂f{r}/∂y{c}: {} vs {fd}",
            jac[k]
        );
    }
}
