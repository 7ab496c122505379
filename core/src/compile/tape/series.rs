//! Evaluation of a tape on truncated Taylor series: where every input is a polynomial in the
//! time offset `h` after the instant `t`, each instruction yields its output's coefficients.
//!
//! The engine uses it to tell which side of zero a condition is on just after an event when
//! it sits exactly on zero at the event (a normal force that a ramp starts raising from zero,
//! a slip that a stuck clutch's torque is about to open): the sign of the first non-zero
//! coefficient is the sign the value takes on `(t, t + ε)`. Non-smooth instructions are
//! evaluated for that right-hand side: `|x|`, `sign x`, `min` and `max` compare series
//! lexicographically, and a table searched by its argument takes the segment its argument
//! moves into. A coefficient that cannot be formed (a square root of a series starting at
//! zero, a division by one) is NaN, and every coefficient after it too.

use super::newton::NewtonWorkspace;
use super::{factor_unless_same, Cone, EvalError, Op, Tape, NONE};
use crate::compile::linalg::Lu;
use crate::model::expr::pow;

/// The number of coefficients carried: orders `0 ..= 4` in `h`.
pub const SERIES_LEN: usize = 5;

/// A truncated Taylor series `Σ c[k]·hᵏ`.
pub type Series = [f64; SERIES_LEN];

/// The series of a constant.
pub fn constant(c: f64) -> Series {
    let mut s = [0.0; SERIES_LEN];
    s[0] = c;
    s
}

/// The sign on `(t, t + ε)` of the function whose series is `s`: that of its first non-zero
/// coefficient; 0 if every coefficient is zero, or if one that cannot be formed (NaN) comes
/// before any non-zero one.
pub fn side(s: &Series) -> f64 {
    for &c in s {
        if c.is_nan() {
            return 0.0;
        }
        if c != 0.0 {
            return c.signum();
        }
    }
    0.0
}

/// Reusable buffers for [`Tape::eval_series`].
#[derive(Debug, Clone)]
pub(crate) struct SeriesWorkspace {
    regs: Vec<Series>,
    lus: Vec<Lu>,
    /// By matrix, the leading coefficients its factors were computed from (as in
    /// [`TapeWorkspace`](super::TapeWorkspace)).
    factored: Vec<Vec<f64>>,
    solutions: Vec<Vec<Series>>,
    column: Vec<f64>,
    newtons: Vec<NewtonWorkspace>,
}

/// What a series evaluation reads: the instant, the series of each input, parameters and
/// discrete values.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SeriesArgs<'a> {
    /// The instant `t` (time is the series `t + h`).
    pub t: f64,
    /// The series of each input, indexed by the layout.
    pub x: &'a [Series],
    /// Parameter values.
    pub p: &'a [f64],
    /// Discrete values.
    pub d: &'a [u32],
}

fn nan_from(s: &mut Series, k: usize) {
    for c in s.iter_mut().skip(k) {
        *c = f64::NAN;
    }
}

fn neg(a: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    for k in 0..n {
        s[k] = -a[k];
    }
    s
}

fn scaled(a: &Series, by: f64, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    for k in 0..n {
        s[k] = by * a[k];
    }
    s
}

fn mul(a: &Series, b: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    for k in 0..n {
        s[k] = (0..=k).map(|j| a[j] * b[k - j]).sum();
    }
    s
}

fn div(a: &Series, b: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    if b[0] == 0.0 {
        nan_from(&mut s, 0);
        return s;
    }
    for k in 0..n {
        let known: f64 = (1..=k).map(|j| b[j] * s[k - j]).sum();
        s[k] = (a[k] - known) / b[0];
    }
    s
}

fn exp(a: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    s[0] = a[0].exp();
    for k in 1..n {
        s[k] = (1..=k).map(|j| j as f64 * a[j] * s[k - j]).sum::<f64>() / k as f64;
    }
    s
}

fn ln(a: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    s[0] = a[0].ln();
    if a[0] == 0.0 {
        nan_from(&mut s, 1);
        return s;
    }
    for k in 1..n {
        let known: f64 = (1..k).map(|j| j as f64 * s[j] * a[k - j]).sum::<f64>() / k as f64;
        s[k] = (a[k] - known) / a[0];
    }
    s
}

fn sqrt(a: &Series, n: usize) -> Series {
    let mut s = [0.0; SERIES_LEN];
    s[0] = a[0].sqrt();
    if s[0] == 0.0 {
        // √(c·h) is no power series; only its value at the instant is known.
        nan_from(&mut s, 1);
        return s;
    }
    for k in 1..n {
        let known: f64 = (1..k).map(|j| s[j] * s[k - j]).sum();
        s[k] = (a[k] - known) / (2.0 * s[0]);
    }
    s
}

/// `sin a` and `cos a` together (each one's recurrence reads the other).
fn sin_cos(a: &Series, n: usize) -> (Series, Series) {
    let (mut s, mut c) = ([0.0; SERIES_LEN], [0.0; SERIES_LEN]);
    s[0] = a[0].sin();
    c[0] = a[0].cos();
    for k in 1..n {
        let kf = k as f64;
        s[k] = (1..=k).map(|j| j as f64 * a[j] * c[k - j]).sum::<f64>() / kf;
        c[k] = -(1..=k).map(|j| j as f64 * a[j] * s[k - j]).sum::<f64>() / kf;
    }
    (s, c)
}

fn tanh(a: &Series, n: usize) -> Series {
    // tanh' = (1 − tanh²)·a'
    let mut s = [0.0; SERIES_LEN];
    let mut one_minus_sq = [0.0; SERIES_LEN];
    s[0] = a[0].tanh();
    one_minus_sq[0] = 1.0 - s[0] * s[0];
    for k in 1..n {
        s[k] = (1..=k)
            .map(|j| j as f64 * a[j] * one_minus_sq[k - j])
            .sum::<f64>()
            / k as f64;
        one_minus_sq[k] = -(0..=k).map(|j| s[j] * s[k - j]).sum::<f64>();
    }
    s
}

fn atan(a: &Series, n: usize) -> Series {
    // atan' = a'/d with d = 1 + a²: k·s_k·d_0 = k·a_k − Σ_{j=1..k−1} j·s_j·d_{k−j}.
    let mut s = [0.0; SERIES_LEN];
    let mut d = mul(a, a, n);
    d[0] += 1.0;
    s[0] = a[0].atan();
    for k in 1..n {
        let known: f64 = (1..k).map(|j| j as f64 * s[j] * d[k - j]).sum();
        s[k] = (k as f64 * a[k] - known) / (k as f64 * d[0]);
    }
    s
}

fn power(a: &Series, b: &Series, n: usize) -> Series {
    if b[1..n].iter().any(|&c| c != 0.0) {
        return exp(&mul(b, &ln(a, n), n), n);
    }
    let e = b[0];
    if e.fract() == 0.0 && (0.0..=4.0).contains(&e) {
        // A small whole power: repeated products, valid at a zero base too.
        let mut p = constant(1.0);
        for _ in 0..e as usize {
            p = mul(&p, a, n);
        }
        return p;
    }
    let mut s = constant(pow(a[0], e));
    if a[0] == 0.0 {
        nan_from(&mut s, 1);
        return s;
    }
    // p' = e·p·a'/a, as a recurrence: a₀·k·p_k = Σ_{j=1..k} (e·j − (k − j))·a_j·p_{k−j}.
    for k in 1..n {
        let sum: f64 = (1..=k)
            .map(|j| (e * j as f64 - (k - j) as f64) * a[j] * s[k - j])
            .sum();
        s[k] = sum / (k as f64 * a[0]);
    }
    s
}

/// `a − b` compared lexicographically: which is larger just after the instant.
fn larger_is_a(a: &Series, b: &Series, n: usize) -> bool {
    let mut diff = [0.0; SERIES_LEN];
    for k in 0..n {
        diff[k] = a[k] - b[k];
    }
    side(&diff) >= 0.0
}

impl Tape {
    /// Fresh buffers for [`Tape::eval_series`].
    pub(crate) fn series_workspace(&self) -> SeriesWorkspace {
        SeriesWorkspace {
            regs: vec![[0.0; SERIES_LEN]; self.ops.len()],
            lus: self.lus.clone(),
            factored: vec![Vec::new(); self.lus.len()],
            solutions: self
                .solves
                .iter()
                .map(|s| vec![[0.0; SERIES_LEN]; s.rhs.len()])
                .collect(),
            column: Vec::new(),
            newtons: self
                .newtons
                .iter()
                .map(super::newton::NewtonPlan::workspace)
                .collect(),
        }
    }

    /// Evaluates every instruction on series, computing the first `n` coefficients
    /// (`1 ≤ n ≤ SERIES_LEN`; coefficient `k` of an output reads coefficients `≤ k` of the
    /// inputs). Derivative inputs are not supported: a tape reading them is an error.
    pub(crate) fn eval_series(
        &self,
        a: &SeriesArgs,
        n: usize,
        ws: &mut SeriesWorkspace,
    ) -> Result<(), EvalError> {
        self.eval_series_of(a, n, None, ws)
    }

    /// [`Tape::eval_series`] of the instructions in `cone` only (all if `None`): the outputs
    /// the cone was made for get the same series; the other registers keep what they held.
    pub(crate) fn eval_series_of(
        &self,
        a: &SeriesArgs,
        n: usize,
        cone: Option<&Cone>,
        ws: &mut SeriesWorkspace,
    ) -> Result<(), EvalError> {
        let n = n.clamp(1, SERIES_LEN);
        let given = [a.p.len(), a.x.len(), 0, a.d.len()];
        const WHAT: [&str; 4] = [
            "parameters",
            "inputs",
            "derivative inputs",
            "discrete values",
        ];
        for k in 0..4 {
            if given[k] < self.needs[k] {
                return Err(EvalError::ShortInput {
                    label: self.label.clone(),
                    what: WHAT[k],
                    needed: self.needs[k],
                    given: given[k],
                });
            }
        }
        if ws.regs.len() != self.ops.len() || ws.solutions.len() != self.solves.len() {
            return Err(EvalError::ForeignWorkspace {
                label: self.label.clone(),
            });
        }
        if cone.is_some_and(|c| c.needed.len() != self.ops.len()) {
            return Err(EvalError::ForeignWorkspace {
                label: self.label.clone(),
            });
        }
        for i in 0..self.ops.len() {
            if cone.is_some_and(|c| !c.needed[i]) {
                continue;
            }
            let v = match self.ops[i] {
                Op::Solve(plan) => {
                    self.solve_series(plan as usize, n, ws)?;
                    [0.0; SERIES_LEN]
                }
                Op::SolveOut { plan, index } => ws.solutions[plan as usize][index as usize],
                Op::Newton(plan) => {
                    let plan = plan as usize;
                    self.newtons[plan].solve_series(a, &ws.regs, n, &mut ws.newtons[plan])?;
                    [0.0; SERIES_LEN]
                }
                Op::NewtonOut { plan, index } => ws.newtons[plan as usize].z_series[index as usize],
                op => self.series_op(op, &ws.regs, a, n),
            };
            ws.regs[i] = v;
        }
        Ok(())
    }

    /// One instruction other than a solve on the series in `r`.
    fn series_op(&self, op: Op, r: &[Series], a: &SeriesArgs, n: usize) -> Series {
        let at = |x: u32| &r[x as usize];
        let sum = |x: u32, y: u32, sign: f64| {
            let mut s = *at(x);
            for (sk, yk) in s.iter_mut().zip(at(y)).take(n) {
                *sk += sign * yk;
            }
            s
        };
        match op {
            Op::Const(c) => constant(c),
            Op::Time => {
                let mut s = constant(a.t);
                s[1] = 1.0;
                s
            }
            Op::Param(k) => constant(a.p[k as usize]),
            Op::Input(k) => a.x[k as usize],
            Op::DerInput(_)
            | Op::Solve(_)
            | Op::SolveOut { .. }
            | Op::Newton(_)
            | Op::NewtonOut { .. } => {
                let mut s = [0.0; SERIES_LEN];
                nan_from(&mut s, 0);
                s
            }
            Op::Neg(x) => neg(at(x), n),
            Op::Sin(x) => sin_cos(at(x), n).0,
            Op::Cos(x) => sin_cos(at(x), n).1,
            Op::Exp(x) => exp(at(x), n),
            Op::Ln(x) => ln(at(x), n),
            Op::Sqrt(x) => sqrt(at(x), n),
            Op::Abs(x) => scaled(at(x), if side(at(x)) < 0.0 { -1.0 } else { 1.0 }, n),
            Op::Sign(x) => constant(side(at(x))),
            Op::Tanh(x) => tanh(at(x), n),
            Op::Atan(x) => atan(at(x), n),
            Op::Add(x, y) => sum(x, y, 1.0),
            Op::Sub(x, y) => sum(x, y, -1.0),
            Op::Mul(x, y) => mul(at(x), at(y), n),
            Op::Div(x, y) => div(at(x), at(y), n),
            Op::Pow(x, y) => power(at(x), at(y), n),
            Op::Min(x, y) if larger_is_a(at(x), at(y), n) => *at(y),
            Op::Max(x, y) if larger_is_a(at(x), at(y), n) => *at(x),
            Op::Min(x, _) => *at(x),
            Op::Max(_, y) => *at(y),
            Op::Select { disc, start, count } => {
                let d = (a.d[disc as usize]).min(count - 1);
                *at(self.cases[(start + d) as usize])
            }
            Op::Interp {
                table,
                arg,
                seg,
                slope,
            } => {
                let t = &self.tables[table as usize];
                let x = at(arg);
                let s = if seg != NONE {
                    a.d[seg as usize] as usize
                } else {
                    // The segment the argument moves into: at a breakpoint, the one below
                    // it if the argument is falling.
                    let mut rest = *x;
                    rest[0] = 0.0;
                    if side(&rest) < 0.0 {
                        t.segment_below(x[0])
                    } else {
                        t.segment_of(x[0])
                    }
                };
                if slope {
                    constant(t.slope_on(s))
                } else {
                    let mut out = scaled(x, t.slope_on(s), n);
                    out[0] = t.value_on(s, x[0]);
                    out
                }
            }
        }
    }

    /// Solves `A(h)·z(h) = b(h)` coefficient by coefficient:
    /// `A₀ z_k = b_k − Σ_{j=1..k} A_j z_{k−j}`, with one factorisation of `A₀`.
    fn solve_series(
        &self,
        plan: usize,
        n: usize,
        ws: &mut SeriesWorkspace,
    ) -> Result<(), EvalError> {
        let sp = &self.solves[plan];
        let m = sp.matrix as usize;
        let mp = &self.matrices[m];
        let singular = || EvalError::Singular {
            label: format!("{}: the linear system for {}", self.label, mp.label),
        };
        // Each plan factorises `A₀` unless its factors are at hand (the plans of one matrix
        // may be reached in any order here).
        let regs = &ws.regs;
        let lu = &mut ws.lus[m];
        if !factor_unless_same(lu, &mut ws.factored[m], &mp.entries, |reg| regs[reg][0]) {
            return Err(singular());
        }
        let rows = sp.rhs.len();
        let mut z = vec![[0.0; SERIES_LEN]; rows];
        ws.column.resize(rows, 0.0);
        for k in 0..n {
            for (row, &reg) in sp.rhs.iter().enumerate() {
                ws.column[row] = ws.regs[reg as usize][k];
            }
            for j in 1..=k {
                for &(row, col, reg) in &mp.entries {
                    ws.column[row as usize] -= ws.regs[reg as usize][j] * z[col as usize][k - j];
                }
            }
            if !lu.solve_in_place(&mut ws.column) {
                return Err(singular());
            }
            for (zi, &c) in z.iter_mut().zip(ws.column.iter()) {
                zi[k] = c;
            }
        }
        ws.solutions[plan] = z;
        Ok(())
    }

    /// Output `k`'s series after [`Tape::eval_series`].
    pub(crate) fn output_series(&self, ws: &SeriesWorkspace, k: usize) -> Series {
        ws.regs[self.outputs[k] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::tape::InputLayout;
    use crate::model::expr::Expr;
    use crate::model::ids::VarId;

    /// The series of `e(x(t + h))` for `x = [x0, x1, …]`'s series of one input.
    fn series_of(e: &Expr, x: Series) -> Series {
        let layout = InputLayout::from_vars(&[VarId(0)]);
        let tape = Tape::compile(std::slice::from_ref(e), &layout, "test").unwrap();
        let mut ws = tape.series_workspace();
        let args = SeriesArgs {
            t: 0.0,
            x: &[x],
            p: &[],
            d: &[],
        };
        tape.eval_series(&args, SERIES_LEN, &mut ws).unwrap();
        tape.output_series(&ws, 0)
    }

    fn close(a: Series, b: Series) {
        for k in 0..SERIES_LEN {
            assert!((a[k] - b[k]).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn smooth_functions_match_their_taylor_coefficients() {
        let x = Expr::var(VarId(0));
        // x = h: exp, sin, cos, ln(1 + h), √(1 + h), tanh, atan, 1/(1 − h), (1 + h)^1.5.
        let h = [0.0, 1.0, 0.0, 0.0, 0.0];
        close(
            series_of(&x.exp(), h),
            [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0],
        );
        close(series_of(&x.sin(), h), [0.0, 1.0, 0.0, -1.0 / 6.0, 0.0]);
        close(series_of(&x.cos(), h), [1.0, 0.0, -0.5, 0.0, 1.0 / 24.0]);
        close(
            series_of(&(1.0 + &x).ln(), h),
            [0.0, 1.0, -0.5, 1.0 / 3.0, -0.25],
        );
        close(
            series_of(&(1.0 + &x).sqrt(), h),
            [1.0, 0.5, -0.125, 1.0 / 16.0, -5.0 / 128.0],
        );
        close(series_of(&x.tanh(), h), [0.0, 1.0, 0.0, -1.0 / 3.0, 0.0]);
        close(series_of(&x.atan(), h), [0.0, 1.0, 0.0, -1.0 / 3.0, 0.0]);
        // atan(1 + h) = π/4 + h/2 − h²/4 + h³/12.
        close(
            series_of(&(1.0 + &x).atan(), h),
            [std::f64::consts::FRAC_PI_4, 0.5, -0.25, 1.0 / 12.0, 0.0],
        );
        close(series_of(&(1.0 / (1.0 - &x)), h), [1.0; 5]);
        close(
            series_of(&(1.0 + &x).pow(1.5), h),
            [1.0, 1.5, 0.375, -0.0625, 0.0234375],
        );
        close(series_of(&x.pow(2.0), h), [0.0, 0.0, 1.0, 0.0, 0.0]);
    }

    /// `[[2 + x, 1], [1, 3]]·z = [1, x]` has `z0 = (3 − x)/(5 + 3x)`: its series at two
    /// points in one workspace (the second must not reuse the first's factors) match the
    /// closed form's.
    #[test]
    fn a_linear_system_s_series_follows_its_matrix() {
        use crate::model::expr::{LinearSystem, SparseMatrix};
        use std::sync::Arc;
        let x = Expr::var(VarId(0));
        let system = Arc::new(LinearSystem {
            matrix: Arc::new(SparseMatrix {
                label: "test".into(),
                n: 2,
                entries: vec![
                    (0, 0, 2.0 + &x),
                    (0, 1, Expr::c(1.0)),
                    (1, 0, Expr::c(1.0)),
                    (1, 1, Expr::c(3.0)),
                ],
            }),
            rhs: vec![Expr::c(1.0), x.clone()],
        });
        let z0 = Expr::solve(system, 0);
        let closed = (3.0 - &x) / (5.0 + 3.0 * &x);
        let layout = InputLayout::from_vars(&[VarId(0)]);
        let tape = Tape::compile(&[z0], &layout, "test").unwrap();
        let mut ws = tape.series_workspace();
        for x0 in [0.5, 2.0, 2.0, -0.5] {
            let at = [x0, 1.0, 0.0, 0.0, 0.0];
            let args = SeriesArgs {
                t: 0.0,
                x: &[at],
                p: &[],
                d: &[],
            };
            tape.eval_series(&args, SERIES_LEN, &mut ws).unwrap();
            close(tape.output_series(&ws, 0), series_of(&closed, at));
        }
    }

    #[test]
    fn non_smooth_functions_take_the_side_they_move_to() {
        let x = Expr::var(VarId(0));
        // At zero and rising: |x| = x, sign x = 1, max(x, 0) = x, min(x, 0) = 0.
        let rising = [0.0, 2.0, 0.0, 0.0, 0.0];
        close(series_of(&x.abs(), rising), rising);
        close(series_of(&x.sign(), rising), constant(1.0));
        close(series_of(&x.max(0.0), rising), rising);
        close(series_of(&x.min(0.0), rising), constant(0.0));
        // At zero, flat, then falling (−h²): the second coefficient decides.
        let falling = [0.0, 0.0, -1.0, 0.0, 0.0];
        close(series_of(&x.abs(), falling), [0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(side(&series_of(&x.sign(), falling)), -1.0);
        close(series_of(&x.max(0.0), falling), constant(0.0));
        assert_eq!(side(&[0.0; SERIES_LEN]), 0.0);
        assert_eq!(side(&[0.0, f64::NAN, 1.0, 0.0, 0.0]), 0.0);
    }
}
