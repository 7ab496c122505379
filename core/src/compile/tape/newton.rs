//! Nonlinear algebraic loops inside a tape: a [`NonlinearSystem`] compiled to a program of
//! its own (residuals, Jacobian entries and start values over the enclosing program's inputs
//! and the loop's unknowns), solved by damped Newton iterations each time the enclosing tape
//! is evaluated, warm-started from the last solution in the workspace.

use std::sync::Arc;

use super::series::{Series, SeriesArgs, SeriesWorkspace, SERIES_LEN};
use super::{Compiler, EvalError, InputLayout, Op, Tape, TapeArgs, TapeWorkspace, UnboundInput};
use crate::compile::linalg::Lu;
use crate::model::expr::{Expr, Node, NonlinearSystem};

/// Newton iterations before a loop counts as not converging.
const MAX_ITERATIONS: usize = 60;

/// A step this small relative to the unknowns (`|Δz| ≤ STEP_TOLERANCE·(1 + |z|)`) ends the
/// iteration: Newton's quadratic convergence makes the next one round-off.
const STEP_TOLERANCE: f64 = 1e-13;

/// A compiled nonlinear loop.
#[derive(Debug, Clone)]
pub(super) struct NewtonPlan {
    label: String,
    /// Outputs: the `n` residuals, then the Jacobian entries, then the `n` start values.
    program: Tape,
    n: usize,
    /// `(row, column)` of each Jacobian output.
    jacobian: Vec<(usize, usize)>,
    /// The input slot of unknown 0 in `program` (the enclosing program's inputs come first).
    base: usize,
    /// The registers of the enclosing program holding the loops `program` reads, given to it
    /// in the slots after the unknowns.
    hoisted: Vec<u32>,
}

/// The buffers of one loop's solution.
#[derive(Debug, Clone)]
pub(super) struct NewtonWorkspace {
    program: TapeWorkspace,
    /// The enclosing inputs, then the unknowns, then the loops read.
    inputs: Vec<f64>,
    /// The current solution (the next evaluation's first guess).
    pub z: Vec<f64>,
    started: bool,
    lu: Lu,
    step: Vec<f64>,
    trial: Vec<f64>,
    /// Series evaluation: the program's series buffers and the inputs' series.
    series: Option<(SeriesWorkspace, Vec<Series>)>,
    /// The solution's series (after a series evaluation).
    pub z_series: Vec<Series>,
}

impl NewtonPlan {
    /// The heap bytes it holds (its program's included).
    pub(super) fn heap_bytes(&self) -> usize {
        std::mem::size_of::<NewtonPlan>()
            + self.label.len()
            + self.program.heap_bytes()
            + std::mem::size_of_val(self.jacobian.as_slice())
            + std::mem::size_of_val(self.hoisted.as_slice())
    }

    pub(super) fn workspace(&self) -> NewtonWorkspace {
        NewtonWorkspace {
            program: self.program.workspace(),
            inputs: vec![0.0; self.base + self.n + self.hoisted.len()],
            z: vec![0.0; self.n],
            started: false,
            lu: Lu::new(self.n, &self.jacobian),
            step: vec![0.0; self.n],
            trial: vec![0.0; self.n],
            series: None,
            z_series: vec![[0.0; SERIES_LEN]; self.n],
        }
    }

    /// The registers of the enclosing program it reads (the loops its program reads).
    pub(super) fn hoisted(&self) -> &[u32] {
        &self.hoisted
    }

    /// What the program reads of the enclosing program's inputs: parameters, inputs (below
    /// the unknowns' slots), derivative inputs and discrete values.
    pub(super) fn needs(&self) -> [usize; 4] {
        let mut needs = self.program.needs;
        needs[1] = needs[1].min(self.base);
        needs
    }

    fn evaluate(&self, a: &TapeArgs, ws: &mut NewtonWorkspace) -> Result<(), EvalError> {
        let program_args = TapeArgs {
            t: a.t,
            x: &ws.inputs,
            dx: a.dx,
            p: a.p,
            d: a.d,
        };
        self.program.eval(&program_args, &mut ws.program)
    }

    fn residual_norm(&self, ws: &NewtonWorkspace) -> f64 {
        (0..self.n)
            .map(|k| self.program.output(&ws.program, k).abs())
            .fold(0.0, f64::max)
    }

    fn set_unknowns(&self, ws: &mut NewtonWorkspace, z: &[f64]) {
        ws.inputs[self.base..self.base + self.n].copy_from_slice(z);
    }

    /// Solves the loop at the enclosing arguments `a` and registers `regs`, into `ws.z`.
    pub(super) fn solve(
        &self,
        a: &TapeArgs,
        regs: &[f64],
        ws: &mut NewtonWorkspace,
    ) -> Result<(), EvalError> {
        let after = self.base + self.n;
        for (slot, &reg) in ws.inputs[after..].iter_mut().zip(&self.hoisted) {
            *slot = regs[reg as usize];
        }
        self.solve_inputs(a, ws)
    }

    /// [`NewtonPlan::solve`] with the loops read already in `ws.inputs`.
    fn solve_inputs(&self, a: &TapeArgs, ws: &mut NewtonWorkspace) -> Result<(), EvalError> {
        let shared = self.base.min(a.x.len());
        ws.inputs[..shared].copy_from_slice(&a.x[..shared]);
        if !ws.started {
            // The first guess: the start values (they read parameters only).
            self.evaluate(a, ws)?;
            for k in 0..self.n {
                ws.z[k] = self
                    .program
                    .output(&ws.program, self.n + self.jacobian.len() + k);
            }
            ws.started = true;
        }
        let z = ws.z.clone();
        self.set_unknowns(ws, &z);
        self.evaluate(a, ws)?;
        let mut norm = self.residual_norm(ws);
        for _ in 0..MAX_ITERATIONS {
            if norm == 0.0 {
                return Ok(());
            }
            self.factor(ws)?;
            for k in 0..self.n {
                ws.step[k] = -self.program.output(&ws.program, k);
            }
            if !ws.lu.solve_in_place(&mut ws.step) {
                return Err(self.singular());
            }
            let small = ws
                .step
                .iter()
                .zip(&ws.z)
                .all(|(s, z)| s.abs() <= STEP_TOLERANCE * (1.0 + z.abs()));
            // Damped: halve the step until the residual falls (or the step is tiny).
            let mut lambda = 1.0;
            loop {
                for k in 0..self.n {
                    ws.trial[k] = ws.z[k] + lambda * ws.step[k];
                }
                let trial = ws.trial.clone();
                self.set_unknowns(ws, &trial);
                self.evaluate(a, ws)?;
                let trial_norm = self.residual_norm(ws);
                if trial_norm < norm || lambda < 1e-6 || small {
                    ws.z.copy_from_slice(&trial);
                    norm = trial_norm;
                    break;
                }
                lambda *= 0.5;
            }
            if small && norm.is_finite() {
                return Ok(());
            }
        }
        Err(EvalError::NotConverged {
            label: self.label.clone(),
            residual: norm,
        })
    }

    /// Factorises the Jacobian at the program's last evaluation.
    fn factor(&self, ws: &mut NewtonWorkspace) -> Result<(), EvalError> {
        ws.lu.clear();
        for (k, &(r, c)) in self.jacobian.iter().enumerate() {
            ws.lu
                .set(r, c, self.program.output(&ws.program, self.n + k));
        }
        if ws.lu.factor() {
            Ok(())
        } else {
            Err(self.singular())
        }
    }

    fn singular(&self) -> EvalError {
        EvalError::Singular {
            label: format!("{}: its Jacobian", self.label),
        }
    }

    /// The series of the solution along the enclosing inputs' series, into `ws.z_series`:
    /// coefficient 0 by Newton's method, then each next from the linearised loop,
    /// `J₀·z_k = −(F's coefficient k with z_k = 0)`.
    pub(super) fn solve_series(
        &self,
        a: &SeriesArgs,
        regs: &[Series],
        n: usize,
        ws: &mut NewtonWorkspace,
    ) -> Result<(), EvalError> {
        let inputs_now: Vec<f64> = a.x.iter().map(|s| s[0]).collect();
        let now = TapeArgs {
            t: a.t,
            x: &inputs_now,
            dx: &[],
            p: a.p,
            d: a.d,
        };
        let after = self.base + self.n;
        for (slot, &reg) in ws.inputs[after..].iter_mut().zip(&self.hoisted) {
            *slot = regs[reg as usize][0];
        }
        self.solve_inputs(&now, ws)?;
        self.factor(ws)?;
        let (mut program_ws, mut inputs) = ws.series.take().unwrap_or_else(|| {
            (
                self.program.series_workspace(),
                vec![[0.0; SERIES_LEN]; after + self.hoisted.len()],
            )
        });
        let shared = self.base.min(a.x.len());
        inputs[..shared].copy_from_slice(&a.x[..shared]);
        for (slot, &reg) in inputs[after..].iter_mut().zip(&self.hoisted) {
            *slot = regs[reg as usize];
        }
        for (k, s) in ws.z_series.iter_mut().enumerate() {
            *s = [0.0; SERIES_LEN];
            s[0] = ws.z[k];
        }
        for order in 1..n {
            inputs[self.base..after].copy_from_slice(&ws.z_series);
            let args = SeriesArgs {
                t: a.t,
                x: &inputs,
                p: a.p,
                d: a.d,
            };
            self.program
                .eval_series(&args, order + 1, &mut program_ws)?;
            for k in 0..self.n {
                ws.step[k] = -self.program.output_series(&program_ws, k)[order];
            }
            if !ws.lu.solve_in_place(&mut ws.step) {
                return Err(self.singular());
            }
            for k in 0..self.n {
                ws.z_series[k][order] = ws.step[k];
            }
        }
        ws.series = Some((program_ws, inputs));
        Ok(())
    }
}

impl Compiler<'_> {
    /// The plan of `sys` (compiled once per tape), and its instruction; `kids` are the
    /// registers of the loops its expressions read ([`loops_read`]).
    pub(super) fn newton_plan(
        &mut self,
        sys: &Arc<NonlinearSystem>,
        kids: &[u32],
    ) -> Result<u32, UnboundInput> {
        let ptr = Arc::as_ptr(sys) as usize;
        if let Some(&p) = self.newton_ptrs.get(&ptr) {
            return Ok(p);
        }
        let base = self
            .layout
            .vars
            .values()
            .map(|&s| s as usize + 1)
            .max()
            .unwrap_or(0);
        let layout = InputLayout {
            vars: self.layout.vars.clone(),
            ders: self.layout.ders.clone(),
            unknowns: Some(base as u32),
        };
        // The loops it reads are solved by this program, before it: its own reads them as
        // inputs after its unknowns, so that no program holds another's.
        let hoisted = loops_read(sys)
            .into_iter()
            .enumerate()
            .map(|(j, e)| (loop_key(e), (base + sys.n() + j) as u32))
            .collect();
        let mut outputs: Vec<Expr> = sys.residuals.clone();
        outputs.extend(sys.jacobian.iter().map(|(_, _, e)| e.clone()));
        outputs.extend(sys.start.iter().cloned());
        let label = format!("{}: the nonlinear loop in {}", self.tape.label, sys.label);
        let program = Tape::compile_with(&outputs, &layout, hoisted, label.clone())?;
        let plan = self.tape.newtons.len() as u32;
        self.tape.newtons.push(NewtonPlan {
            label,
            program,
            n: sys.n(),
            jacobian: sys.jacobian.iter().map(|&(r, c, _)| (r, c)).collect(),
            base,
            hoisted: kids.to_vec(),
        });
        self.tape.ops.push(Op::Newton(plan));
        self.newton_ptrs.insert(ptr, plan);
        Ok(plan)
    }
}

/// `(system, index)` of a [`Node::Newton`] (of nothing else).
fn loop_key(e: &Expr) -> (usize, usize) {
    match e.node() {
        Node::Newton(sys, index) => (Arc::as_ptr(sys) as usize, *index),
        _ => (0, usize::MAX),
    }
}

/// The solutions of other loops that the expressions of `sys` read, each once, in the order
/// first met: the outermost [`Node::Newton`] nodes (a loop's solution does not depend on the
/// unknowns of the loop reading it, so it is an input of that loop's program).
pub(super) fn loops_read(sys: &NonlinearSystem) -> Vec<&Expr> {
    let mut seen = rustc_hash::FxHashSet::default();
    let mut keys = rustc_hash::FxHashSet::default();
    let mut out = Vec::new();
    let mut pending: Vec<&Expr> = sys
        .residuals
        .iter()
        .chain(sys.jacobian.iter().map(|(_, _, e)| e))
        .chain(&sys.start)
        .rev()
        .collect();
    while let Some(e) = pending.pop() {
        if !seen.insert(e.id()) {
            continue;
        }
        if matches!(e.node(), Node::Newton(..)) {
            if keys.insert(loop_key(e)) {
                out.push(e);
            }
            continue;
        }
        let start = pending.len();
        e.for_each_child(|c| pending.push(c));
        pending[start..].reverse();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::diff::{diff, Wrt};
    use crate::model::ids::VarId;

    /// `z² − x = 0` from `z = 1`: `z = √x`.
    fn root_of_input() -> Expr {
        let z = Expr::unknown(0);
        Expr::newton(
            Arc::new(NonlinearSystem {
                label: "z".into(),
                residuals: vec![&z * &z - Expr::var(VarId(0))],
                jacobian: vec![(0, 0, 2.0 * &z)],
                start: vec![Expr::one()],
            }),
            0,
        )
    }

    fn at(outputs: &[Expr], x: f64) -> Vec<f64> {
        let layout = InputLayout::from_vars(&[VarId(0)]);
        let tape = Tape::compile(outputs, &layout, "test").unwrap();
        let mut ws = tape.workspace();
        let args = TapeArgs {
            t: 0.0,
            x: &[x],
            dx: &[],
            p: &[],
            d: &[],
        };
        let mut out = vec![0.0; outputs.len()];
        tape.eval_into(&args, &mut ws, &mut out).unwrap();
        out
    }

    #[test]
    fn a_loop_is_solved_and_differentiated_through() {
        let z = root_of_input();
        let dz = diff(&z, Wrt::Var(VarId(0)));
        let [value, slope] = at(&[z, dz], 9.0)[..] else {
            panic!()
        };
        assert!((value - 3.0).abs() < 1e-14, "{value}");
        assert!((slope - 1.0 / 6.0).abs() < 1e-14, "{slope}");
    }

    #[test]
    fn a_loop_follows_its_inputs_series() {
        // x = 4 + h: √(4 + h) = 2 + h/4 − h²/64 + h³/512 − 5h⁴/16384.
        let layout = InputLayout::from_vars(&[VarId(0)]);
        let tape = Tape::compile(&[root_of_input()], &layout, "test").unwrap();
        let mut ws = tape.series_workspace();
        let args = SeriesArgs {
            t: 0.0,
            x: &[[4.0, 1.0, 0.0, 0.0, 0.0]],
            p: &[],
            d: &[],
        };
        tape.eval_series(&args, SERIES_LEN, &mut ws).unwrap();
        let s = tape.output_series(&ws, 0);
        let exact = [2.0, 0.25, -1.0 / 64.0, 1.0 / 512.0, -5.0 / 16384.0];
        for k in 0..SERIES_LEN {
            assert!((s[k] - exact[k]).abs() < 1e-14, "{s:?}");
        }
    }

    #[test]
    fn a_loop_without_a_solution_is_reported() {
        let layout = InputLayout::from_vars(&[VarId(0)]);
        let tape = Tape::compile(&[root_of_input()], &layout, "test").unwrap();
        let args = TapeArgs {
            t: 0.0,
            x: &[-1.0],
            dx: &[],
            p: &[],
            d: &[],
        };
        // Newton's iterates wander (or hit z = 0, where the Jacobian is singular): either
        // way the error names the loop.
        let e = tape.eval(&args, &mut tape.workspace()).unwrap_err();
        assert!(e.to_string().contains("the nonlinear loop in z"), "{e}");
    }
}
