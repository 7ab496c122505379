//! Symbolic differentiation with respect to time, to derivatives `der(v)` and through table
//! interpolation (with and without a segment discrete, as `Scope::time_table` and
//! `Scope::table` build them), against central finite differences of the evaluated
//! expression; and the tape against the tree walk on every derivative.
//!
//! Every case is differentiated in all five directions (time, `x0`, `x1`, `der(x0)`,
//! `der(x1)`), so each check also proves that the other leaves are held constant: `Wrt::Time`
//! treats variables and derivatives as constants, `Wrt::Der(v)` treats `v` itself as
//! independent of `der(v)`.
//!
//! Tolerance. The numeric derivative is the Richardson extrapolation
//! `R = (4·D(h/2) − D(h))/3` of the central difference `D(h) = (f(x+h) − f(x−h))/(2h)`
//! with `h = 1e-3`. Its truncation error is `h⁴/480·f⁽⁵⁾ ≈ 2e-15·f⁽⁵⁾`; the rounding error is
//! about `3·ε·|f|/h ≈ 7e-13·|f|`. On the sampled domain `|f⁽⁵⁾| ≲ 10⁵·max(1, |f|)`: the
//! steepest case is `exp(T² + der(x0)·T)·T'` on a segment of `T` of slope −5, whose exponent
//! changes at up to ~10 per second, so `f⁽⁵⁾/f ≈ 10⁵`. The error is therefore below about
//! `2e-10·max(1, |f|)` (the largest seen is 2e-10, on that case; most are below 1e-11). The
//! checks allow `1e-8·max(1, |f|, |f'|)`, a margin of 50, while a wrong rule (a lost factor,
//! sign or chain term) errs by the order of the derivative itself.
//!
//! Near a kink (abs, sign, min/max, a table breakpoint without a segment discrete) the
//! stencil `x ± h` must not straddle it: such points are skipped when the kinked argument is
//! within `1e-2` of the kink (over the stencil every such argument moves by at most
//! `1.3·h = 1.3e-3`). A segment discrete fixes the line the table is evaluated
//! on, so those expressions are smooth even across breakpoints and nothing is skipped.

mod common;

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;

use clutchwork_core::compile::tape::{InputLayout, Tape, TapeArgs};
use clutchwork_core::inspect::eval;
use clutchwork_core::inspect::{diff, time_derivative, Wrt};
use clutchwork_core::model::expr::Expr;
use clutchwork_core::model::table::Table1d;
use clutchwork_core::model::DiscreteKind;
use clutchwork_core::{der, Component, DiscreteId, Model, ModelError, ParamId, Scope, VarId};
use common::{assert_tape_matches_tree, Rng};

const H: f64 = 1e-3;
const TOL: f64 = 1e-8;
/// How close to a kink a point may lie before it is skipped (see the module comment).
const KINK_MARGIN: f64 = 1e-2;
const P: [f64; 1] = [1.7];

fn x(i: u32) -> Expr {
    Expr::var(VarId(i))
}

fn dx(i: u32) -> Expr {
    Expr::der_of(VarId(i))
}

/// Where an expression is evaluated: time, two variables, their derivatives, and three
/// discrete values (a select's case, the segment of `T2` of time, a segment of `T1`).
#[derive(Clone, Copy, Debug)]
struct Point {
    t: f64,
    x: [f64; 2],
    dx: [f64; 2],
    d: [u32; 3],
}

fn layout() -> InputLayout {
    InputLayout {
        vars: [(VarId(0), 0), (VarId(1), 1)].into_iter().collect(),
        ders: [(VarId(0), 0), (VarId(1), 1)].into_iter().collect(),
        unknowns: None,
    }
}

/// The evaluation arguments of a point.
fn args(pt: &Point) -> TapeArgs<'_> {
    TapeArgs {
        t: pt.t,
        x: &pt.x,
        dx: &pt.dx,
        p: &P,
        d: &pt.d,
    }
}

fn value(e: &Expr, pt: &Point) -> f64 {
    eval(e, &layout(), &args(pt)).expect("evaluates")
}

/// The directions of differentiation, with the point moved by `h` along each.
const DIRECTIONS: [Wrt; 5] = [
    Wrt::Time,
    Wrt::Var(VarId(0)),
    Wrt::Var(VarId(1)),
    Wrt::Der(VarId(0)),
    Wrt::Der(VarId(1)),
];

fn moved(pt: &Point, wrt: Wrt, h: f64) -> Point {
    let mut q = *pt;
    match wrt {
        Wrt::Time => q.t += h,
        Wrt::Var(v) => q.x[v.index()] += h,
        Wrt::Der(v) => q.dx[v.index()] += h,
    }
    q
}

/// The Richardson-extrapolated central difference at 0 of `f`, a function of the step (see
/// the module comment).
fn numeric(f: &dyn Fn(f64) -> f64) -> f64 {
    let central = |h: f64| (f(h) - f(-h)) / (2.0 * h);
    (4.0 * central(H / 2.0) - central(H)) / 3.0
}

fn assert_close(what: &str, symbolic: f64, numeric: f64, f: f64) {
    let scale = 1f64.max(f.abs()).max(symbolic.abs());
    assert!(
        (symbolic - numeric).abs() <= TOL * scale,
        "{what}: symbolic {symbolic}, numeric {numeric} (difference {:e})",
        symbolic - numeric
    );
}

/// The tables: `T1` with kinks only; `T2` with a jump at 0.6 (a repeated abscissa).
fn t1() -> Arc<Table1d> {
    Arc::new(Table1d::new("T1", vec![-1.0, 0.5, 2.0], vec![0.0, 2.0, -1.0]).unwrap())
}

fn t2() -> Arc<Table1d> {
    Arc::new(Table1d::new("T2", vec![0.2, 0.6, 0.6, 1.1], vec![1.0, -1.0, 0.5, 2.0]).unwrap())
}

/// The distance of `v` to the nearest of `kinks`.
fn distance(v: f64, kinks: &[f64]) -> f64 {
    kinks
        .iter()
        .map(|k| (v - k).abs())
        .fold(f64::INFINITY, f64::min)
}

type Kinked = fn(&Point) -> f64;

/// A case: a name, the expression, and the distance of the point to its nearest kink
/// (infinite for smooth expressions).
struct Case {
    name: &'static str,
    e: Expr,
    kink: Kinked,
}

fn smooth(_: &Point) -> f64 {
    f64::INFINITY
}

fn case(name: &'static str, e: Expr, kink: Kinked) -> Case {
    Case { name, e, kink }
}

fn cases() -> Vec<Case> {
    let (t, a, b) = (Expr::time(), x(0), x(1));
    let (da, db) = (dx(0), dx(1));
    let p = Expr::param(ParamId(0));
    // Time tables with their segment discrete (the segment of T2 at t is d[1]), and a table
    // of an expression with a segment fixed independently of its argument (d[2]).
    let time_table = Expr::interp(t2(), t.clone(), Some(DiscreteId(1)));
    let time_slope = Expr::interp_slope(t2(), t.clone(), Some(DiscreteId(1)));
    let fixed_segment = Expr::interp(t1(), &a * &b + 0.5 * &t, Some(DiscreteId(2)));
    vec![
        // Time, with the variables and derivatives as constants.
        case("time_poly", t.pow(3.0) * &a - 2.0 * &t, smooth),
        case("time_trig", (3.0 * &t).sin() * (&b * &t).cos(), smooth),
        case(
            "time_exp_ln",
            (0.5 * &t).exp() * (1.0 + &t * &t + &a * &a).ln(),
            smooth,
        ),
        case("time_base", (1.0 + &t * &t).pow(&b), smooth),
        case("time_exponent", b.pow(&t), smooth),
        case("time_div", &a / (2.0 + t.sin()), smooth),
        case(
            "time_sqrt_tanh",
            (1.0 + &t * &t).sqrt() * (&a * &t).tanh(),
            smooth,
        ),
        case("time_atan", (&a * &t - 0.2).atan() * &t, smooth),
        case("time_param", &p * &t * &t, smooth),
        case("time_and_der", &da * &t * &t + &db * &a, smooth),
        case(
            "time_select",
            Expr::select(DiscreteId(0), vec![&t * &t * &b, (&t * 2.0).sin()]),
            smooth,
        ),
        case("time_abs", (&t - 0.5).abs() * &a, |q| (q.t - 0.5).abs()),
        case("time_min", t.min(&b), |q| (q.t - q.x[1]).abs()),
        case("time_sign", (&t - 0.7).sign() * &t * &a, |q| {
            (q.t - 0.7).abs()
        }),
        case("no_time", &a * &b + &da, smooth),
        // Derivatives, with the variables (the same ids) independent of them.
        case("der_linear", &p * &da - &b * &a, smooth),
        case("der_square", &da * &da * a.sin(), smooth),
        case("der_var_product", &a * &da, smooth),
        case("der_mixed", &da * &db + (0.3 * &da).exp(), smooth),
        case(
            "der_functions",
            (&da * &b).tanh() + (1.0 + &da * &da).ln() + (&db * &t).cos(),
            smooth,
        ),
        case("der_div", &da / (1.0 + &db * &db), smooth),
        case("der_pow", (&da * &da + 0.5).pow(1.5) * &t, smooth),
        case("der_abs", da.abs() * &b, |q| q.dx[0].abs()),
        case("der_max", da.max(&a), |q| (q.dx[0] - q.x[0]).abs()),
        case(
            "der_select",
            Expr::select(DiscreteId(0), vec![&da * &a, (&db * &da).sin()]),
            smooth,
        ),
        // Tables without a segment discrete: kinks at the breakpoints of the argument.
        case(
            "table_of_var_and_time",
            Expr::interp(t1(), 1.3 * &a + 0.5 * &t, None),
            |q| distance(1.3 * q.x[0] + 0.5 * q.t, &[-1.0, 0.5, 2.0]),
        ),
        case(
            "table_of_der",
            Expr::interp(t1(), &da * 1.1, None) * &b,
            |q| distance(1.1 * q.dx[0], &[-1.0, 0.5, 2.0]),
        ),
        case(
            "table_of_time_unsegmented",
            Expr::interp(t2(), t.clone(), None) * a.sin(),
            |q| distance(q.t, &[0.2, 0.6, 1.1]),
        ),
        case(
            "table_slope",
            Expr::interp_slope(t1(), &a * 1.2, None) * &t,
            |q| distance(1.2 * q.x[0], &[-1.0, 0.5, 2.0]),
        ),
        // Tables with a segment discrete: smooth for a fixed segment.
        case("time_table", time_table.clone(), smooth),
        case("time_table_product", &time_table * a.sin() + &t, smooth),
        case(
            "time_table_composite",
            (&time_table * &time_table + &da * &time_table).exp() * &time_slope,
            smooth,
        ),
        case("fixed_segment", fixed_segment.clone(), smooth),
        case(
            "fixed_segment_composite",
            fixed_segment.sin() * &db + time_table * &fixed_segment,
            smooth,
        ),
    ]
}

/// Deterministic sample points: d[1] is T2's segment at t (as the engine keeps it), d[2] a
/// segment of T1 that need not contain its argument (the segment's line is extrapolated).
fn points(rng: &mut Rng, n: usize) -> Vec<Point> {
    (0..n)
        .map(|k| {
            let t = rng.range(0.0, 1.5);
            Point {
                t,
                x: [rng.range(-1.5, 1.5), rng.range(0.2, 1.5)],
                dx: [rng.range(-1.5, 1.5), rng.range(-1.0, 1.0)],
                d: [
                    (k % 2) as u32,
                    t2().segment_of(t) as u32,
                    (rng.next_f64() * 4.0) as u32,
                ],
            }
        })
        .collect()
}

#[test]
fn derivatives_wrt_time_der_and_vars_match_central_differences() {
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let pts = points(&mut rng, 24);
    for c in cases() {
        let mut checked = 0;
        for pt in pts.iter().filter(|q| (c.kink)(q) > KINK_MARGIN) {
            let f = value(&c.e, pt);
            for wrt in DIRECTIONS {
                let symbolic = value(&diff(&c.e, wrt), pt);
                let num = numeric(&|h| value(&c.e, &moved(pt, wrt, h)));
                assert_close(
                    &format!("{} d/d{wrt:?} at {pt:?}", c.name),
                    symbolic,
                    num,
                    f,
                );
            }
            checked += 1;
        }
        // Kinks skip some points, never most of them.
        assert!(
            checked >= pts.len() / 2,
            "{}: only {checked} points",
            c.name
        );
    }
}

#[test]
fn leaves_held_constant_differentiate_to_exact_zero() {
    let (a, b) = (x(0), x(1));
    // Variables and derivatives are constants for Wrt::Time.
    assert!(diff(&(&a * &b + dx(0).sin()), Wrt::Time).is_const(0.0));
    // A variable is independent of its own derivative, and vice versa.
    assert!(diff(&(&a * &a).exp(), Wrt::Der(VarId(0))).is_const(0.0));
    assert!(diff(&(dx(0) * dx(1)), Wrt::Var(VarId(0))).is_const(0.0));
    // Time is a constant for Wrt::Der and Wrt::Var.
    assert!(diff(&Expr::time().sin(), Wrt::Der(VarId(0))).is_const(0.0));
    // A table's slope is piecewise constant: zero in every direction.
    let slope = Expr::interp_slope(t2(), Expr::time(), Some(DiscreteId(1)));
    for wrt in DIRECTIONS {
        assert!(diff(&slope, wrt).is_const(0.0), "{wrt:?}");
    }
    // A time table's value depends on time only.
    let table = Expr::interp(t2(), Expr::time(), Some(DiscreteId(1)));
    for wrt in &DIRECTIONS[1..] {
        assert!(diff(&table, *wrt).is_const(0.0), "{wrt:?}");
    }
}

/// With a segment discrete the derivative is the fixed segment's slope, also where the
/// argument lies outside that segment (the engine holds the segment until the time event);
/// without one it is the slope where the argument is.
#[test]
fn table_derivatives_follow_the_segment() {
    let table = t2();
    let seg = Expr::interp(table.clone(), Expr::time(), Some(DiscreteId(1)));
    let free = Expr::interp(table.clone(), Expr::time(), None);
    let d_seg = diff(&seg, Wrt::Time);
    let d_free = diff(&free, Wrt::Time);
    // The slopes of T2's segments 0..=4, by hand: flat, (−1 − 1)/0.4, the jump, (2 − 0.5)/0.5,
    // flat.
    let slopes = [0.0, -5.0, 0.0, 3.0, 0.0];
    for (s, &slope) in slopes.iter().enumerate() {
        for t in [0.05, 0.4, 0.9, 1.4] {
            let pt = Point {
                t,
                x: [0.0, 0.0],
                dx: [0.0, 0.0],
                d: [0, s as u32, 0],
            };
            let got = value(&d_seg, &pt);
            assert!((got - slope).abs() < 1e-12, "segment {s} at t = {t}: {got}");
            let num = numeric(&|h| value(&seg, &moved(&pt, Wrt::Time, h)));
            assert_close(
                &format!("segment {s} at t = {t}"),
                got,
                num,
                value(&seg, &pt),
            );
            let own = slopes[table.segment_of(t)];
            assert!((value(&d_free, &pt) - own).abs() < 1e-12, "free at t = {t}");
        }
    }
}

/// Captures the expression `Scope::time_table` builds.
struct TimeTableProbe(Rc<RefCell<Option<Expr>>>);

impl Component for TimeTableProbe {
    fn type_name(&self) -> &'static str {
        "TimeTableProbe"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let e = s.time_table(
            "profile",
            vec![0.2, 0.6, 0.6, 1.1],
            vec![1.0, -1.0, 0.5, 2.0],
        )?;
        let w = s.var_start("w", "rad/s", 0.0)?;
        s.eq(der(&w), &e)?;
        *self.0.borrow_mut() = Some(e);
        Ok(())
    }
}

/// The table of time as components declare it: its derivative with respect to time, and the
/// total time derivative of an expression of it and of a variable (`d/dt e(t, x(t))` along
/// `x(t) = x + der(x)·t`), against central differences.
#[test]
fn a_scope_time_table_differentiates_through_its_segment() {
    let slot = Rc::new(RefCell::new(None));
    let mut m = Model::new("probe");
    m.add("probe", TimeTableProbe(slot.clone())).unwrap();
    let e = slot.borrow().clone().expect("built");
    // The table is registered as a segment discrete of the model; here it is the only one.
    let ds = m.discretes();
    assert_eq!(ds.len(), 1);
    let DiscreteKind::Segment(table) = &ds[0].kind else {
        panic!("not a segment: {:?}", ds[0].kind)
    };
    assert_eq!(table.xs, vec![0.2, 0.6, 0.6, 1.1]);
    // A composite of the table and x0: sin(x0)·T(t) + T(t)².
    let expr = x(0).sin() * &e + &e * &e;
    let de = diff(&expr, Wrt::Time);
    let total = time_derivative(&expr);
    let mut rng = Rng(77);
    for _ in 0..20 {
        let t = rng.range(0.0, 1.5);
        let seg = table.segment_of(t) as u32;
        let (x0, v0) = (rng.range(-1.5, 1.5), rng.range(-2.0, 2.0));
        let layout = InputLayout {
            vars: [(VarId(0), 0)].into_iter().collect(),
            ders: [(VarId(0), 0)].into_iter().collect(),
            unknowns: None,
        };
        let at = |e: &Expr, t: f64, x0: f64| {
            let args = TapeArgs {
                t,
                x: &[x0],
                dx: &[v0],
                p: &[],
                d: &[seg],
            };
            eval(e, &layout, &args).unwrap()
        };
        let f = at(&expr, t, x0);
        let partial = at(&de, t, x0);
        assert_close(
            &format!("∂/∂t at t = {t}"),
            partial,
            numeric(&|h| at(&expr, t + h, x0)),
            f,
        );
        let along = at(&total, t, x0);
        assert_close(
            &format!("d/dt at t = {t}"),
            along,
            numeric(&|h| at(&expr, t + h, x0 + v0 * h)),
            f,
        );
        // By hand: (sin x0 + 2T)·T'(t) + cos x0·T·der(x0).
        let (tv, ts) = (
            table.value_on(seg as usize, t),
            table.slope_on(seg as usize),
        );
        let hand = (x0.sin() + 2.0 * tv) * ts + x0.cos() * tv * v0;
        assert!(
            (along - hand).abs() < 1e-12 * hand.abs().max(1.0),
            "{along} vs {hand}"
        );
    }
}

/// The total time derivative of every case without `der()` against a central difference
/// along `x(t) = x + der(x)·t`.
#[test]
fn total_time_derivatives_match_central_differences() {
    let mut rng = Rng(0x5851_f42d_4c95_7f2d);
    let pts = points(&mut rng, 16);
    let mut tested = 0;
    for c in cases().into_iter().filter(|c| c.e.ders().is_empty()) {
        let total = time_derivative(&c.e);
        for pt in pts.iter().filter(|q| (c.kink)(q) > KINK_MARGIN) {
            let along = |h: f64| {
                let mut q = *pt;
                q.t += h;
                q.x[0] += pt.dx[0] * h;
                q.x[1] += pt.dx[1] * h;
                value(&c.e, &q)
            };
            let symbolic = value(&total, pt);
            assert_close(
                &format!("{} d/dt at {pt:?}", c.name),
                symbolic,
                numeric(&along),
                value(&c.e, pt),
            );
        }
        tested += 1;
    }
    assert!(tested >= 15, "only {tested} cases without der()");
}

/// The tape computes the same derivatives as the tree walk, bit for bit, including the
/// derivative inputs and the segment discretes.
#[test]
fn tapes_of_the_derivatives_equal_the_tree_walk() {
    let all = cases();
    let mut outputs = Vec::new();
    for c in &all {
        for wrt in DIRECTIONS {
            outputs.push(diff(&c.e, wrt));
        }
        if c.e.ders().is_empty() {
            outputs.push(time_derivative(&c.e));
        }
    }
    let layout = layout();
    let tape = Tape::compile(&outputs, &layout, "derivatives").unwrap();
    let mut ws = tape.workspace();
    let mut rng = Rng(4242);
    for pt in points(&mut rng, 30) {
        let at = format!("{pt:?}");
        assert_tape_matches_tree(&tape, &mut ws, &outputs, &layout, &args(&pt), &at);
    }
}
