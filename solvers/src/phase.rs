//! One continuous phase of a run: its mode integrated on diffsol from one event (or
//! communication point) to the next, the guards watched after every step and their crossings
//! located on the dense output, the grid sampled on the way.

use std::any::Any;
use std::cell::RefCell;
use std::sync::Arc;

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::{EvalError, Instant};
use diffsol::error::DiffsolError;
use diffsol::matrix::MatrixRef;
use diffsol::ode_solver::state::StateCommon;
use diffsol::ode_solver::OdeSolverStatistics;
use diffsol::{
    BdfState, DefaultDenseMatrix, FaerSparseLU, FaerSparseMat, LinearSolver as DiffsolLinearSolver,
    NalgebraLU, NalgebraMat, NonLinearOp, OdeBuilder, OdeEquations, OdeSolverMethod,
    OdeSolverState, OdeSolverStopReason, Op, RkState, Tableau, Vector, VectorRef,
};

use crate::diagnosis::diagnose;
use crate::equations::{Counters, EngineMatrix, Failure, ModeEquations};
use crate::error::SimError;
use crate::ledger::PowerProbe;
use crate::options::{LinearSolver, Method};
use crate::probe::{Probe, SidesAt};
use crate::session::Session;
use crate::watch::{Crossing, StateAt, WatchError, Watcher};

/// How a continuous phase ended.
pub(crate) enum PhaseEnd {
    /// At the phase's stop time.
    Reached { t: f64, x: Vec<f64> },
    /// At a zero crossing that fires a transition: the state just after it, the guard
    /// leaves that crossed, and every leaf with its side there.
    Crossing {
        t: f64,
        x: Vec<f64>,
        crossed: Vec<usize>,
        sides: SidesAt,
    },
}

/// Where a phase ends if no guard fires first.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PhaseStop {
    /// The time.
    pub t: f64,
    /// Whether an event is taken there (a time event), whose rows sample the grid at `t`.
    pub event: bool,
}

impl Session<'_> {
    /// Integrates one continuous phase of `mode` from `(t0, x0)` to `stop` or the first zero
    /// crossing, recording the grid samples on the way.
    pub(crate) fn phase(
        &mut self,
        mode: &CompiledMode,
        d: &[u32],
        t0: f64,
        x0: &[f64],
        stop: PhaseStop,
        first_step: Option<f64>,
    ) -> Result<PhaseEnd, SimError> {
        if mode.n_states() == 0 {
            self.stats.restarts += 1;
            return self.algebraic_phase(mode, d, t0, stop);
        }
        let sparse = match self.opts.linear_solver {
            LinearSolver::Dense => false,
            LinearSolver::Sparse => true,
            LinearSolver::Auto => mode.n_states() > self.opts.sparse_threshold,
        };
        if sparse {
            self.phase_with::<FaerSparseMat<f64>, FaerSparseLU<f64>>(
                mode, d, t0, x0, stop, first_step,
            )
        } else {
            self.phase_with::<NalgebraMat<f64>, NalgebraLU<f64>>(mode, d, t0, x0, stop, first_step)
        }
    }

    fn phase_with<M, LS>(
        &mut self,
        mode: &CompiledMode,
        d: &[u32],
        t0: f64,
        x0: &[f64],
        stop: PhaseStop,
        first_step: Option<f64>,
    ) -> Result<PhaseEnd, SimError>
    where
        M: EngineMatrix,
        LS: DiffsolLinearSolver<M>,
        M::V: DefaultDenseMatrix<T = f64, C = M::C>,
        for<'b> &'b M: MatrixRef<M>,
        for<'b> &'b M::V: VectorRef<M::V>,
    {
        let resume = self.resume.take();
        let counters = Counters::default();
        let failure = RefCell::new(None);
        let n = mode.n_states();
        let p = Arc::clone(&self.p);
        let eqn = ModeEquations::<M>::new(mode, &p, d, x0, &counters, &failure);
        let fail = |e: DiffsolError, failure: &RefCell<Option<Failure>>, t: f64| -> SimError {
            SimError::Integrator {
                time: t,
                mode: self.sys.model().describe_mode(d),
                message: e.to_string(),
                detail: self.describe_failure(mode, failure),
                diagnosis: None,
            }
        };
        let mut problem = OdeBuilder::<M>::new()
            .rtol(self.opts.rtol)
            .atol(vec![self.opts.atol; n])
            .t0(t0)
            .h0(first_step.unwrap_or(1e-6))
            .build_from_eqn(eqn)
            .map_err(|e| fail(e, &failure, t0))?;
        problem.ode_options.max_number_timesteps =
            self.opts.max_steps.saturating_sub(self.stats.steps).max(1);
        let ctx = problem.eqn.context().clone();
        // A fresh state: the start values, their rates, and (unless given) the first step.
        let mut restarted = false;
        let mut common = || {
            restarted = true;
            let y = M::V::from_slice(x0, ctx.clone());
            let mut dy = M::V::zeros(n, ctx.clone());
            problem.eqn.rhs().call_inplace(&y, t0, &mut dy);
            let e = || M::V::zeros(0, ctx.clone());
            StateCommon {
                y,
                dy,
                g: e(),
                dg: e(),
                s: e(),
                ds: e(),
                sg: e(),
                dsg: e(),
                t: t0,
                h: first_step.unwrap_or(1.0),
            }
        };
        let result = match self.opts.method {
            Method::Bdf => {
                let state = match resumed::<M::V, BdfState<M::V>>(resume, t0) {
                    Some(state) => state,
                    None => {
                        let mut state = BdfState::new_from_common(common());
                        if first_step.is_none() {
                            let mut s = state.as_mut();
                            s.set_step_size(1.0, &problem.atol, problem.rtol, &problem.eqn, 1);
                            resolvable(s.h, t0);
                        }
                        state
                    }
                };
                let mut solver = problem
                    .bdf_solver::<LS>(state)
                    .map_err(|e| fail(e, &failure, t0))?;
                let r = self.step_loop(&mut solver, mode, d, t0, stop);
                self.add_stats(solver.get_statistics(), &counters);
                self.keep_for_resuming(&r, stop, || solver.state_clone());
                r
            }
            Method::Esdirk34 | Method::TrBdf2 => {
                let state = match resumed::<M::V, RkState<M::V>>(resume, t0) {
                    Some(state) => state,
                    None => {
                        let mut state: RkState<M::V> = RkState::new_from_common(common());
                        if first_step.is_none() {
                            let mut s = state.as_mut();
                            s.set_step_size(1.0, &problem.atol, problem.rtol, &problem.eqn, 3);
                            resolvable(s.h, t0);
                        }
                        state
                    }
                };
                let tableau = if self.opts.method == Method::Esdirk34 {
                    Tableau::esdirk34()
                } else {
                    Tableau::tr_bdf2()
                };
                let mut solver = problem
                    .sdirk_solver::<LS, _>(state, tableau)
                    .map_err(|e| fail(e, &failure, t0))?;
                let r = self.step_loop(&mut solver, mode, d, t0, stop);
                self.add_stats(solver.get_statistics(), &counters);
                self.keep_for_resuming(&r, stop, || solver.state_clone());
                r
            }
        };
        if restarted {
            self.stats.restarts += 1;
        }
        result.map_err(|(e, t)| {
            let detail = self.describe_failure(mode, &failure);
            let diagnosis = match &e {
                StepFailure::Solver(_, x) => {
                    diagnose(self.sys, mode, self.opts.method, (&p, d), t, x)
                }
                _ => None,
            };
            self.step_failure(mode, e, t, detail).diagnosed(diagnosis)
        })
    }

    /// Keeps the integrator's state `state()` if the phase reached a stop without an event
    /// (a communication point), for the next phase to resume from.
    fn keep_for_resuming<S: 'static>(
        &mut self,
        result: &Result<PhaseEnd, (StepFailure, f64)>,
        stop: PhaseStop,
        state: impl FnOnce() -> S,
    ) {
        if matches!(result, Ok(PhaseEnd::Reached { .. })) && !stop.event {
            self.resume = Some(Box::new(state()));
        }
    }

    /// What the evaluations noted before the integrator failed, in words.
    fn describe_failure(
        &self,
        mode: &CompiledMode,
        failure: &RefCell<Option<Failure>>,
    ) -> Option<String> {
        failure.borrow().as_ref().map(|f| match f {
            Failure::Eval(e) => e.to_string(),
            Failure::NonFinite { state, time } => {
                let var = &self.sys.model().vars()[mode.states[*state].index()];
                format!(
                    "der({}) of {} was not a finite number at t = {time}",
                    var.path,
                    self.sys.model().instance_path(var.owner)
                )
            }
        })
    }

    fn add_stats(&mut self, s: &OdeSolverStatistics, c: &Counters) {
        self.stats.steps += s.number_of_steps;
        self.stats.rejected_steps += s.number_of_error_test_failures;
        self.stats.factorisations += s.number_of_linear_solver_setups;
        self.stats.newton_iterations += s.number_of_nonlinear_solver_iterations;
        self.stats.rhs_evaluations += c.rhs.get();
        self.stats.jacobian_evaluations += c.jacobian.get();
    }

    /// Steps the solver to `stop`, watching the guards after every step.
    fn step_loop<'a, Eqn, S>(
        &mut self,
        solver: &mut S,
        mode: &CompiledMode,
        d: &[u32],
        t0: f64,
        stop: PhaseStop,
    ) -> Result<PhaseEnd, (StepFailure, f64)>
    where
        Eqn: OdeEquations<T = f64> + 'a,
        S: OdeSolverMethod<'a, Eqn>,
    {
        let n = mode.n_states();
        let p = Arc::clone(&self.p);
        let mut probe = Probe::new(mode, &p, d, self.n_vars, &self.rec.selected)
            .map_err(|e| (StepFailure::Eval(e), t0))?;
        let mut powers = self.power_probe(mode).map_err(|e| (e, t0))?;
        let mut at_node = vec![0.0; n];
        let mut buf = Eqn::V::zeros(n, solver.state().y.context().clone());
        let mut x = vec![0.0; n];
        copy_out(solver.state().y, &mut x);
        let known = self.settled.take().and_then(|s| s.at(t0, &x, d, &p));
        let (mut watcher, immediate) =
            Watcher::start(&mut probe, t0, &x, known.as_ref()).map_err(|e| (e.into(), t0))?;
        if self.fires(&probe, d, &immediate) {
            return Ok(PhaseEnd::Crossing {
                sides: probe.sides_at(t0, &x),
                t: t0,
                x,
                crossed: immediate,
            });
        }
        let chunk = self.opts.max_step.unwrap_or(f64::INFINITY);
        solver
            .set_stop_time(self.chunk_end(t0, chunk, stop.t))
            .map_err(|e| (StepFailure::Solver(e, x.clone()), t0))?;
        let mut t_prev = t0;
        loop {
            let reason = solver
                .step()
                .map_err(|e| (StepFailure::Solver(e, x.clone()), solver.state().t))?;
            let t = solver.state().t;
            copy_out(solver.state().y, &mut x);
            let states = mode.states.iter().copied().zip(x.iter().copied());
            SimError::first_non_finite(self.sys, &p, t, states)
                .map_err(|e| (StepFailure::Run(Box::new(e)), t))?;
            let mut state_at = |s: f64, xs: &mut [f64]| -> Result<(), String> {
                solver
                    .interpolate_inplace(s, &mut buf)
                    .map_err(|e| e.to_string())?;
                copy_out(&buf, xs);
                Ok(())
            };
            let firing = self
                .first_firing(&mut watcher, &mut probe, d, t_prev, t, &x, &mut state_at)
                .map_err(|e| (e, t))?;
            let upto = firing.as_ref().map_or(t, |c| c.t);
            self.ledger
                .integrate(t_prev, upto, |s, out| {
                    let Some(powers) = powers.as_mut() else {
                        return Ok(());
                    };
                    state_at(s, &mut at_node).map_err(StepFailure::Trajectory)?;
                    let at = Instant { t: s, p: &p, d };
                    powers.eval(at, &at_node, out).map_err(StepFailure::Eval)
                })
                .map_err(|e| (e, t))?;
            if let Some(c) = firing {
                return Ok(PhaseEnd::Crossing {
                    sides: probe.sides_at(c.t, &c.x),
                    t: c.t,
                    x: c.x,
                    crossed: c.crossed,
                });
            }
            let at_stop = matches!(reason, OdeSolverStopReason::TstopReached) && t >= stop.t;
            self.emit(&mut probe, &mut state_at, t, at_stop && stop.event)
                .map_err(|e| (e, t))?;
            t_prev = t;
            if let OdeSolverStopReason::TstopReached = reason {
                if t >= stop.t {
                    return Ok(PhaseEnd::Reached { t: stop.t, x });
                }
                solver
                    .set_stop_time(self.chunk_end(t, chunk, stop.t))
                    .map_err(|e| (StepFailure::Solver(e, x.clone()), t))?;
            }
        }
    }

    /// The end of the next chunk of at most `h` from `t` towards `stop`. A remainder of less
    /// than a millionth of a chunk is taken with the last one, so that round-off in `t` never
    /// leaves a sliver of a step before `stop`.
    fn chunk_end(&self, t: f64, h: f64, stop: f64) -> f64 {
        if stop - (t + h) <= 1e-6 * h {
            stop
        } else {
            t + h
        }
    }

    /// Watches the guards over the step `(from, t]` that ended at `x`: returns the first
    /// crossing that fires a transition, after writing the grid samples before it. Crossings
    /// that fire nothing (one leaf of a condition that does not hold as a whole) are passed
    /// over and the rest of the step is checked again; each lies strictly after the last.
    #[allow(clippy::too_many_arguments)]
    fn first_firing(
        &mut self,
        watcher: &mut Watcher,
        probe: &mut Probe,
        d: &[u32],
        mut from: f64,
        t: f64,
        x: &[f64],
        state_at: &mut StateAt<'_>,
    ) -> Result<Option<Crossing>, StepFailure> {
        while let Some(c) = watcher.step(probe, from, t, x, state_at)? {
            probe.sides(c.t, &c.x).map_err(StepFailure::Eval)?;
            if self.fires(probe, d, &c.crossed) {
                self.emit(probe, state_at, c.t, true)?;
                return Ok(Some(c));
            }
            watcher.pass(probe);
            from = c.t;
        }
        Ok(None)
    }

    /// Writes the grid samples up to `t` (before `t` if `strict`) from the trajectory.
    fn emit(
        &mut self,
        probe: &mut Probe,
        state_at: &mut StateAt<'_>,
        t: f64,
        strict: bool,
    ) -> Result<(), StepFailure> {
        while let Some(g) = self.rec.due(t, strict) {
            state_at(g, &mut probe.state).map_err(StepFailure::Trajectory)?;
            probe.record_state(g).map_err(StepFailure::Eval)?;
            let recorded = self
                .rec
                .selected
                .iter()
                .copied()
                .zip(probe.recorded.iter().copied());
            SimError::first_non_finite(self.sys, &self.p, g, recorded)
                .map_err(|e| StepFailure::Run(Box::new(e)))?;
            self.rec
                .push_recorded(g, &probe.recorded)
                .map_err(|e| StepFailure::Run(Box::new(e)))?;
            self.rec.next += 1;
        }
        Ok(())
    }

    /// A phase of a mode without states: every variable is a function of time. Samples the
    /// grid and watches the guards between samples.
    fn algebraic_phase(
        &mut self,
        mode: &CompiledMode,
        d: &[u32],
        t0: f64,
        stop: PhaseStop,
    ) -> Result<PhaseEnd, SimError> {
        let p = Arc::clone(&self.p);
        let mut probe = Probe::new(mode, &p, d, self.n_vars, &self.rec.selected)
            .map_err(|e| SimError::unevaluable(self.sys, mode, t0, e))?;
        let known = self.settled.take().and_then(|s| s.at(t0, &[], d, &p));
        let fail = |e: StepFailure, t: f64| self.step_failure(mode, e, t, None);
        let (mut watcher, immediate) =
            Watcher::start(&mut probe, t0, &[], known.as_ref()).map_err(|e| fail(e.into(), t0))?;
        if self.fires(&probe, d, &immediate) {
            return Ok(PhaseEnd::Crossing {
                t: t0,
                x: Vec::new(),
                crossed: immediate,
                sides: probe.sides_at(t0, &[]),
            });
        }
        let mut powers = self.power_probe(mode).map_err(|e| fail(e, t0))?;
        let h = self.opts.max_step.unwrap_or((stop.t - t0) / 100.0);
        let mut state_at = |_: f64, _: &mut [f64]| -> Result<(), String> { Ok(()) };
        let mut t_prev = t0;
        while t_prev < stop.t {
            let t = self.chunk_end(t_prev, h, stop.t);
            let firing = self
                .first_firing(&mut watcher, &mut probe, d, t_prev, t, &[], &mut state_at)
                .map_err(|e| self.step_failure(mode, e, t, None))?;
            let upto = firing.as_ref().map_or(t, |c| c.t);
            self.ledger
                .integrate(t_prev, upto, |s, out| match powers.as_mut() {
                    Some(powers) => powers.eval(Instant { t: s, p: &p, d }, &[], out),
                    None => Ok(()),
                })
                .map_err(|e| SimError::unevaluable(self.sys, mode, t, e))?;
            if let Some(c) = firing {
                return Ok(PhaseEnd::Crossing {
                    t: c.t,
                    x: Vec::new(),
                    crossed: c.crossed,
                    sides: probe.sides_at(c.t, &[]),
                });
            }
            self.emit(&mut probe, &mut state_at, t, t >= stop.t && stop.event)
                .map_err(|e| self.step_failure(mode, e, t, None))?;
            t_prev = t;
        }
        Ok(PhaseEnd::Reached {
            t: stop.t,
            x: Vec::new(),
        })
    }

    /// Evaluates the energy ledger's powers in `mode`, if the run keeps the ledger.
    fn power_probe(&self, mode: &CompiledMode) -> Result<Option<PowerProbe>, StepFailure> {
        if !self.opts.energy_ledger {
            return Ok(None);
        }
        let tape = mode
            .power_tape(self.sys.model(), &self.sys.ledger().powers)
            .map_err(|e| {
                StepFailure::Eval(EvalError::Singular {
                    label: format!("the energy ledger's powers: {e}"),
                })
            })?;
        Ok(Some(PowerProbe::new(tape)))
    }

    /// Whether crossing the leaves `crossed` (with the probe's sides evaluated there) fires
    /// any transition.
    fn fires(&self, probe: &Probe, d: &[u32], crossed: &[usize]) -> bool {
        !crossed.is_empty()
            && !self
                .sys
                .firings(
                    probe.mode,
                    d,
                    &probe.leaves,
                    &probe.sides,
                    &|k| crossed.contains(&k),
                    true,
                )
                .is_empty()
    }

    /// The error of a failed phase at `t`.
    fn step_failure(
        &self,
        mode: &CompiledMode,
        e: StepFailure,
        t: f64,
        detail: Option<String>,
    ) -> SimError {
        let mode_name = self.sys.model().describe_mode(mode.discretes());
        match e {
            StepFailure::Solver(e, _) => SimError::Integrator {
                time: t,
                mode: mode_name,
                message: e.to_string(),
                detail,
                diagnosis: None,
            },
            StepFailure::Trajectory(message) => SimError::Integrator {
                time: t,
                mode: mode_name,
                message,
                detail,
                diagnosis: None,
            },
            StepFailure::Eval(e) => SimError::unevaluable(self.sys, mode, t, e),
            StepFailure::Unresolved(transition) => SimError::Unresolved {
                time: t,
                transition: self.sys.describe_transition(transition),
            },
            StepFailure::Run(e) => *e,
        }
    }
}

/// Why a step loop stopped early.
enum StepFailure {
    /// The integrator failed, with the state of its last step.
    Solver(DiffsolError, Vec<f64>),
    Trajectory(String),
    Eval(EvalError),
    /// A guard of this transition returned to zero too fast to be resolved.
    Unresolved(usize),
    /// The run itself failed (a value that is not finite).
    Run(Box<SimError>),
}

impl From<WatchError> for StepFailure {
    fn from(e: WatchError) -> StepFailure {
        match e {
            WatchError::Eval(e) => StepFailure::Eval(e),
            WatchError::Trajectory(m) => StepFailure::Trajectory(m),
            WatchError::Unresolved(t) => StepFailure::Unresolved(t),
        }
    }
}

/// The integrator's state `resume` kept at the end of the last phase, if it ended at `t0`
/// (a communication point, with no event since) and is of this method: the next phase goes
/// on from it, with the history of its steps, as if it had not stopped.
fn resumed<V: Vector<T = f64>, S: OdeSolverState<V> + 'static>(
    resume: Option<Box<dyn Any>>,
    t0: f64,
) -> Option<S> {
    let state = *resume?.downcast::<S>().ok()?;
    (state.as_ref().t == t0).then_some(state)
}

/// Raises an initial step that `t0` could not resolve to 64 ulps of it. diffsol's estimate
/// (Hairer's) scales with the state's size over its rate, so a phase that starts with a
/// state a rounding away from zero (a guard just crossed, at tolerances near the state's
/// size) gets a step below the resolution of time, which no step can shrink from: "step
/// size is too small" before the first step. The error control shrinks a step that is too
/// large; nothing grows one that cannot be taken.
fn resolvable(h: &mut f64, t0: f64) {
    // Near t0 = 0 time resolves any step (a circuit's 1e-31 s time constant is stepped).
    let least = 64.0 * f64::EPSILON * t0.abs();
    if *h < least {
        *h = least;
    }
}

fn copy_out<V: Vector<T = f64>>(v: &V, out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = v.get_index(i);
    }
}
