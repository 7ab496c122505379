//! The Taylor series of a few condition leaves, expanded over only what they read, are those
//! of the whole expansion, bit for bit: through a linear algebraic loop, a nonlinear one,
//! states coupled to each other, and a leaf of time alone.

use clutchwork_core::compile::tape::{Instant, SERIES_LEN};
use clutchwork_core::{der, Component, Condition, Expr, HybridSystem, Model, ModelError, Scope};

/// `2·w' = z + a` and `3·w' = 1 − z` (a linear loop in `w'` and `z`), `x' + x'³ = 2 + w`
/// (a nonlinear one), `a' = b`, `b' = −a` (coupled states), `q' = 1` (alone), with a
/// transition watching each.
struct Loops;

impl Component for Loops {
    fn type_name(&self) -> &'static str {
        "Loops"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "1", 0.3)?;
        let z = s.var("z", "1")?;
        let x = s.var_start("x", "1", 0.1)?;
        let a = s.var_start("a", "1", 0.7)?;
        let b = s.var_start("b", "1", -0.2)?;
        let q = s.var_start("q", "1", 0.0)?;
        s.eq(2.0 * der(&w), &z + &a)?;
        s.eq(3.0 * der(&w), 1.0 - &z)?;
        let dx = der(&x);
        s.eq(&dx + &dx * &dx * &dx, 2.0 + &w)?;
        s.eq(der(&a), &b)?;
        s.eq(der(&b), -&a)?;
        s.eq(der(&q), 1.0)?;
        let watched: [(&str, Expr); 6] = [
            ("z", &z - 0.1),
            ("x", &x * &w - 1.0),
            ("a", a.sin() - 0.5),
            ("b", &b * &b - 0.25),
            ("q", &q - 2.0),
            ("t", Expr::time() - 3.0),
        ];
        for (name, leaf) in watched {
            let mode = s.modes(&format!("{name}_mode"), &["below", "above"], 0)?;
            s.transition(mode, &[0], 1, Condition::gt(leaf), "rises")?;
        }
        Ok(())
    }
}

#[test]
fn a_few_leaves_series_are_the_whole_expansion_s() {
    let mut m = Model::new("loops");
    m.add("m", Loops).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let p = sys.model().param_values();
    let d = sys.initial_discretes(0.0);
    let mode = sys.mode(&d).unwrap();
    let n_leaves = mode.leaves.n_outputs();
    assert!(n_leaves >= 6, "{n_leaves} leaves");
    let x: Vec<f64> = (0..mode.n_states())
        .map(|i| 0.3 + 0.17 * i as f64)
        .collect();
    let at = Instant {
        t: 0.25,
        p: &p,
        d: &d,
    };
    let mut buffers = mode.series_buffers();
    let short = mode.leaf_series(at, &x, 3, Some(&[true]), &mut buffers);
    assert!(
        short.is_err_and(|e| {
            let text = e.to_string();
            text.contains("conditions") && text.contains("1 were given")
        }),
        "a mark for each leaf, naming the leaves' tape"
    );
    for n in [2, 3, SERIES_LEN] {
        let mut whole = mode.series_buffers();
        mode.leaf_series(at, &x, n, None, &mut whole).unwrap();
        let bits = |s: &[f64]| s.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
        let mut asked: Vec<Vec<bool>> = (0..n_leaves)
            .map(|j| (0..n_leaves).map(|k| k == j).collect())
            .collect();
        asked.push((0..n_leaves).map(|k| k % 2 == 1).collect());
        asked.push(vec![true; n_leaves]);
        for only in &asked {
            // The same buffers serve every selection, as in an event's passes.
            let mut some = mode.series_buffers();
            mode.leaf_series(at, &x, n, Some(only), &mut some).unwrap();
            mode.leaf_series(at, &x, n, Some(only), &mut some).unwrap();
            for j in (0..n_leaves).filter(|&j| only[j]) {
                assert_eq!(
                    bits(&some.out[j][..n]),
                    bits(&whole.out[j][..n]),
                    "leaf {j} of {n} coefficients"
                );
            }
        }
    }
}
