//! Symbolic differentiation against central finite differences, and tapes against the
//! tree walk, for every operator.

mod common;

use std::sync::Arc;

use clutchwork_core::compile::tape::{InputLayout, Tape, TapeArgs};
use clutchwork_core::inspect::eval;
use clutchwork_core::inspect::{diff, time_derivative, Wrt};
use clutchwork_core::model::expr::{Expr, LinearSystem, SparseMatrix};
use clutchwork_core::model::table::Table1d;
use clutchwork_core::{DiscreteId, ParamId, VarId};
use common::{assert_tape_matches_tree, Rng};

fn x(i: u32) -> Expr {
    Expr::var(VarId(i))
}

/// One expression per operator, plus compositions, over x0..x2 (kept in their domains).
fn cases() -> Vec<(&'static str, Expr)> {
    let (a, b, c) = (x(0), x(1), x(2));
    let p = Expr::param(ParamId(0));
    let table = Arc::new(Table1d::new("t", vec![-1.0, 0.5, 2.0], vec![0.0, 2.0, -1.0]).unwrap());
    let m = Arc::new(SparseMatrix {
        label: "test".into(),
        n: 2,
        entries: vec![
            (0, 0, 2.0 + &a * &a),
            (0, 1, b.clone()),
            (1, 0, Expr::c(1.0)),
            (1, 1, 3.0 + c.cos()),
        ],
    });
    let sys = Arc::new(LinearSystem {
        matrix: m,
        rhs: vec![a.sin(), &b * &c],
    });
    // An arrow system larger than the dense solver takes (a locked chain's shape), so that
    // the tape solves it with the sparse LU and the tree walk densely.
    let n = clutchwork_core::inspect::SPARSE_ABOVE + 6;
    let mut entries = Vec::new();
    for k in 0..n {
        entries.push((k, k, 3.0 + &a * &a + 0.1 * k as f64));
        if k > 0 {
            entries.push((0, k, &b * (1.0 / (1.0 + k as f64))));
            entries.push((k, 0, &c * (0.01 * k as f64) - 0.5));
        }
    }
    let large = Arc::new(LinearSystem {
        matrix: Arc::new(SparseMatrix {
            label: "large".into(),
            n,
            entries,
        }),
        rhs: (0..n).map(|k| (&a * (0.1 * k as f64)).sin() + &b).collect(),
    });
    vec![
        ("add", &a + &b),
        ("sub", &a - &b),
        ("mul", &a * &b),
        ("div", &a / (2.0 + &b * &b)),
        ("pow_const", (&a * &a + 1.0).pow(1.7)),
        ("pow_var", (&a * &a + 1.0).pow(&b)),
        ("neg", -(&a * &c)),
        ("sin", a.sin()),
        ("cos", (&a * &b).cos()),
        ("exp", (&a * 0.5).exp()),
        ("ln", (&a * &a + 0.5).ln()),
        ("sqrt", (&b * &b + 0.3).sqrt()),
        ("abs", (&a - 0.25).abs()),
        ("sign", (&a - 0.25).sign() * &b),
        ("tanh", (&a * &c).tanh()),
        ("atan", (&a * &c - 0.3).atan()),
        ("min", a.min(&b * 0.5)),
        ("max", a.max(&b * 0.5)),
        ("param", &p * &a * &a),
        (
            "select",
            Expr::select(DiscreteId(0), vec![a.clone(), &b * &c]),
        ),
        ("table", Expr::interp(table, &a * 1.3, None)),
        ("solve0", Expr::solve(sys.clone(), 0)),
        ("solve1", Expr::solve(sys, 1) * &a),
        ("solve_sparse_first", Expr::solve(large.clone(), 0)),
        ("solve_sparse_last", Expr::solve(large, n - 1) * &c),
        (
            "composite",
            (&a * b.sin() + c.exp() / (1.0 + &a * &a)).tanh() * p,
        ),
    ]
}

fn eval_at(e: &Expr, xs: &[f64], d: &[u32]) -> f64 {
    let layout = InputLayout::from_vars(&[VarId(0), VarId(1), VarId(2)]);
    let args = TapeArgs {
        t: 0.3,
        x: xs,
        dx: &[],
        p: &[1.7],
        d,
    };
    eval(e, &layout, &args).unwrap()
}

#[test]
fn derivatives_match_central_differences() {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for (name, e) in cases() {
        for d in [[0u32], [1u32]] {
            for _ in 0..20 {
                let xs = [
                    rng.range(-1.5, 1.5),
                    rng.range(0.2, 1.5),
                    rng.range(-1.0, 1.0),
                ];
                for k in 0..3 {
                    let de = diff(&e, Wrt::Var(VarId(k as u32)));
                    let exact = eval_at(&de, &xs, &d);
                    // Richardson-extrapolated central differences: O(h⁴) error.
                    let fd = |h: f64| {
                        let mut up = xs;
                        let mut dn = xs;
                        up[k] += h;
                        dn[k] -= h;
                        (eval_at(&e, &up, &d) - eval_at(&e, &dn, &d)) / (2.0 * h)
                    };
                    let h = 1e-3;
                    let numeric = (4.0 * fd(h / 2.0) - fd(h)) / 3.0;
                    // Kinks (abs, sign, min, max, table breakpoints) are skipped near the kink.
                    let near_kink = match name {
                        "abs" | "sign" => (xs[0] - 0.25).abs() < 2e-3,
                        "min" | "max" => (xs[0] - 0.5 * xs[1]).abs() < 2e-3,
                        "table" => [-1.0, 0.5, 2.0]
                            .iter()
                            .any(|b| (1.3 * xs[0] - b).abs() < 3e-3),
                        _ => false,
                    };
                    if near_kink {
                        continue;
                    }
                    let scale = exact.abs().max(1.0);
                    assert!(
                        (exact - numeric).abs() <= 1e-7 * scale,
                        "{name}: d/dx{k} at {xs:?} (d = {d:?}): symbolic {exact}, numeric {numeric}"
                    );
                }
            }
        }
    }
}

#[test]
fn tape_equals_tree_bit_for_bit() {
    let mut rng = Rng(12345);
    let all = cases();
    let exprs: Vec<Expr> = all.iter().map(|(_, e)| e.clone()).collect();
    // Include every first derivative too, so Solve-of-Solve and table slopes are covered.
    let mut outputs = exprs.clone();
    for k in 0..3 {
        for e in &exprs {
            outputs.push(diff(e, Wrt::Var(VarId(k))));
        }
    }
    let layout = InputLayout::from_vars(&[VarId(0), VarId(1), VarId(2)]);
    let tape = Tape::compile(&outputs, &layout, "test").unwrap();
    let mut ws = tape.workspace();
    for _ in 0..50 {
        let xs = [
            rng.range(-1.5, 1.5),
            rng.range(0.2, 1.5),
            rng.range(-1.0, 1.0),
        ];
        for d in [[0u32], [1u32]] {
            let args = TapeArgs {
                t: 0.3,
                x: &xs,
                dx: &[],
                p: &[1.7],
                d: &d,
            };
            let at = format!("x = {xs:?}, d = {d:?}");
            assert_tape_matches_tree(&tape, &mut ws, &outputs, &layout, &args, &at);
        }
    }
}

#[test]
fn simplification_folds_constants_and_neutral_elements() {
    let a = x(0);
    assert!((Expr::c(2.0) * 3.0 + 1.0).is_const(7.0));
    assert!((&a * 0.0).is_const(0.0));
    assert!((&a * 1.0 + 0.0).ptr_eq(&a));
    assert!((&a - &a).is_const(0.0));
    assert!((&a / &a).is_const(1.0));
    assert!((-(-a.clone())).ptr_eq(&a));
    assert!(a.pow(1.0).ptr_eq(&a));
    assert!(a.pow(0.0).is_const(1.0));
    // Constants gather on the left and fold: 2·(3·x) = 6·x.
    let six_x = Expr::c(2.0) * (Expr::c(3.0) * &a);
    assert_eq!(format!("{six_x:?}"), "6*v0");
    // A shared sub-expression compiles to one instruction.
    let s = a.sin();
    let e = &s * &s + &s;
    let tape = Tape::compile(&[e], &InputLayout::from_vars(&[VarId(0)]), "t").unwrap();
    assert_eq!(tape.len(), 4, "x, sin x, sin x · sin x, + ");
}

#[test]
fn time_derivative_uses_the_chain_rule() {
    let a = x(0);
    let e = &a * &a + Expr::time() * 3.0;
    let de = time_derivative(&e);
    // d/dt (x² + 3t) = 2·x·der(x) + 3
    let layout = InputLayout {
        vars: [(VarId(0), 0)].into_iter().collect(),
        ders: [(VarId(0), 0)].into_iter().collect(),
        unknowns: None,
    };
    let args = TapeArgs {
        t: 1.0,
        x: &[2.0],
        dx: &[5.0],
        p: &[],
        d: &[],
    };
    assert_eq!(eval(&de, &layout, &args).unwrap(), 23.0);
    // A second derivative cannot be formed; the expression says why.
    assert!(time_derivative(&Expr::der_of(VarId(0)))
        .invalid_reason()
        .is_some());
}
