//! Each mode's flattening starts from the aliases of the equations active in every mode, found
//! once per model, and rewrites only the equations its own aliases touch (docs/architecture.md).
//! A model one of whose every-mode equations reads a mode through a select is flattened from
//! scratch in every mode instead. Adding such a part, unconnected, to a model therefore runs
//! the rest of it through the other path: how the rest moves must not change.

use clutchwork::modeling::{Component, Expr, HybridSystem, Model, ModelError, Scope};
use clutchwork::models::msl::coupled_clutches::coupled_clutches;
use clutchwork::models::paper::params::Vehicle;
use clutchwork::models::paper::run::{options, Start};
use clutchwork::models::paper::study::vehicle_bases;
use clutchwork::models::paper::vehicle::{self, Form};
use clutchwork::solvers::{simulate, SimOptions, SimResult};

/// A signal `y = k·t` whose gain a mode of its own picks (the mode never changes), stated as
/// one equation that reads the mode through a select. It has no state, so the integrator
/// steps the rest of the model exactly as without it.
struct SelectRamp;

impl Component for SelectRamp {
    fn type_name(&self) -> &'static str {
        "SelectRamp"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let y = s.var("y", "1")?;
        let m = s.modes("mode", &["slow", "fast"], 0)?;
        s.eq(&y, m.select(vec![Expr::time(), 2.0 * Expr::time()]))?;
        Ok(())
    }
}

/// The run of `model`, which takes the path of flattening `shared` says.
fn run(model: Model, opts: &SimOptions, shared: bool) -> SimResult {
    let sys = HybridSystem::new(model).unwrap();
    assert_eq!(
        sys.shares_invariant_aliases(),
        shared,
        "the other flattening path"
    );
    simulate(&sys, opts).unwrap()
}

/// Runs `build`'s model as it is and with a select part beside it, and checks that both give
/// the same events and, at every output time, the same value of every variable of the model,
/// within `tol` of each signal's largest value. The two paths may pick other representatives
/// for a class of aliases: the equations are the same, their rounding is not, and so the
/// integrator's steps may differ within its tolerance.
fn same_motion(build: impl Fn() -> Model, opts: &SimOptions, tol: f64) {
    let plain = run(build(), opts, true);
    let mut probed_model = build();
    probed_model.add("select_probe", SelectRamp).unwrap();
    let probed = run(probed_model, opts, false);

    let changes = |r: &SimResult| -> Vec<(String, String, String)> {
        r.events
            .iter()
            .flat_map(|e| e.transitions.iter())
            .map(|t| (t.component.clone(), t.from.clone(), t.to.clone()))
            .collect()
    };
    assert_eq!(changes(&plain), changes(&probed));
    assert_eq!(plain.events.len(), probed.events.len());
    for (a, b) in plain.events.iter().zip(&probed.events) {
        assert!((a.time - b.time).abs() <= tol, "{} vs {}", a.time, b.time);
    }

    assert!(!plain.variables.is_empty());
    for name in &plain.variables {
        let a = plain.column(name).unwrap();
        let b = probed.column(name).unwrap();
        assert_eq!(a.len(), b.len(), "{name}");
        let range = a.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-12);
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= tol * range,
                "{name} at t = {}: {x} vs {y}",
                plain.time[k]
            );
        }
    }
}

#[test]
fn coupled_clutches_move_alike_on_both_flattening_paths() {
    let (_, opts) = coupled_clutches().unwrap();
    same_motion(|| coupled_clutches().unwrap().0, &opts, 1e-9);
}

#[test]
fn the_vehicle_moves_alike_on_both_flattening_paths() {
    let p = Vehicle::table1();
    let form = Form::Composed;
    // At the paper's rtol 1e-6 the two runs differ by up to 4e-7 of the armature current's
    // range, at 1e-8 by 9e-9, at 1e-10 by 2.4e-10: the integrator's error, not the model's.
    let mut opts = options(&vehicle::paths(form), &vehicle_bases(&p));
    opts.rtol = 1e-10;
    opts.atol = 1e-12;
    for start in [Start::Direct, Start::Clutch { idle_rpm: 30.0 }] {
        same_motion(|| vehicle::build(&p, start, form).unwrap(), &opts, 1e-8);
    }
}
