//! The hybrid integration loop: continuous phases on diffsol between events, zero-crossing
//! detection and location on the dense output, time events hit exactly, and event handling.

use std::cell::RefCell;

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::{EvalError, Instant};
use clutchwork_core::{HybridSystem, VarId};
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
use crate::events::{evaluate_all, gather, EventIteration, Trigger, ZenoGuard};
use crate::ledger::{LedgerRun, PowerProbe};
use crate::options::{Grid, LinearSolver, Method, OutputGrid, SimOptions};
use crate::probe::Probe;
use crate::results::{EventKind, Samples, SimResult, Stats};
use crate::watch::{Crossing, StateAt, WatchError, Watcher};

/// Simulates `sys` with its parameters' default values.
pub fn simulate(sys: &HybridSystem, opts: &SimOptions) -> Result<SimResult, SimError> {
    simulate_with(sys, &sys.model().param_values(), opts)
}

/// Simulates `sys` with parameter values `p` (indexed by parameter id; see
/// [`clutchwork_core::Model::param_values`]). A run that BDF fails (its integrator, not a
/// limit) is repeated once with ESDIRK34, which needs no history of steps; if that completes
/// it, its result says so in [`SimResult::warnings`], otherwise the error is BDF's.
pub fn simulate_with(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
) -> Result<SimResult, SimError> {
    run(sys, p, opts, None)
}

/// [`simulate_with`], handing each sample to `samples` as it is taken: the result has no
/// samples (`time` and `columns` are empty), and the run holds one at a time.
pub fn simulate_streaming(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
    samples: &mut dyn Samples,
) -> Result<SimResult, SimError> {
    run(sys, p, opts, Some(samples))
}

fn run(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
    mut samples: Option<&mut dyn Samples>,
) -> Result<SimResult, SimError> {
    check_options(sys, p, opts)?;
    match Run::new(sys, p, opts, reborrow(&mut samples))?.run() {
        Err(e) if opts.method == Method::Bdf && e.diagnosis().is_some() && e.limit().is_none() => {
            let one_step = SimOptions {
                method: Method::Esdirk34,
                ..opts.clone()
            };
            if let Some(s) = reborrow(&mut samples) {
                s.restart().map_err(|e| output_error(opts.start, e))?;
            }
            match Run::new(sys, p, &one_step, reborrow(&mut samples))?.run() {
                Ok(mut r) => {
                    r.warnings.push(e.completed_by_esdirk34());
                    Ok(r)
                }
                Err(_) => Err(e.also_failed(Method::Esdirk34)),
            }
        }
        result => result,
    }
}

/// The sink for one run of several.
fn reborrow<'b>(samples: &'b mut Option<&mut dyn Samples>) -> Option<&'b mut dyn Samples> {
    match samples {
        Some(s) => Some(&mut **s),
        None => None,
    }
}

fn check_options(sys: &HybridSystem, p: &[f64], opts: &SimOptions) -> Result<(), SimError> {
    let bad = |m: String| Err(SimError::Options(m));
    if !(opts.start.is_finite() && opts.stop.is_finite() && opts.stop > opts.start) {
        return bad(format!(
            "the stop time {} must be after the start time {}",
            opts.stop, opts.start
        ));
    }
    if !(opts.rtol > 0.0 && opts.rtol < 1.0 && opts.atol > 0.0) {
        return bad(format!(
            "tolerances must be positive (rtol {}, atol {})",
            opts.rtol, opts.atol
        ));
    }
    if let Some(h) = opts.max_step {
        if h.is_nan() || h <= 0.0 {
            return bad(format!("max_step must be positive, not {h}"));
        }
    }
    if let Some(h) = opts.first_step {
        if h.is_nan() || h <= 0.0 {
            return bad(format!("first_step must be positive, not {h}"));
        }
    }
    if let OutputGrid::Times(times) = &opts.output {
        if let Some(t) = times.iter().find(|t| !t.is_finite()) {
            return bad(format!("output times must be finite, not {t}"));
        }
        if let Some(w) = times.windows(2).find(|w| w[1] <= w[0]) {
            return bad(format!(
                "output times must be ascending and distinct: {} is followed by {}",
                w[0], w[1]
            ));
        }
    }
    if let OutputGrid::Interval(dt) = opts.output {
        if dt.is_nan() || dt <= 0.0 {
            return bad(format!("the output interval must be positive, not {dt}"));
        }
        let points = (opts.stop - opts.start) / dt;
        if points > 1e8 {
            return bad(format!(
                "an output interval of {dt} s over {} s gives {points:.0} samples; the limit is 1e8",
                opts.stop - opts.start
            ));
        }
    }
    (sys.model().check_params(p)).map_err(|e| SimError::Options(e.to_string()))
}

/// Samples variables into the result, or hands them to a sink as they are taken.
struct Recorder<'k> {
    grid: Grid,
    next: usize,
    selected: Vec<VarId>,
    result: SimResult,
    sink: Option<&'k mut dyn Samples>,
    /// The time of the last sample.
    last: Option<f64>,
}

fn output_error(time: f64, e: std::io::Error) -> SimError {
    SimError::Output {
        time,
        message: e.to_string(),
    }
}

impl Recorder<'_> {
    /// A row from every variable's value.
    fn push(&mut self, t: f64, values: &[f64]) -> Result<(), SimError> {
        let row: Vec<f64> = self.selected.iter().map(|v| values[v.index()]).collect();
        self.push_recorded(t, &row)
    }

    /// A row from the recorded variables' values.
    fn push_recorded(&mut self, t: f64, recorded: &[f64]) -> Result<(), SimError> {
        self.last = Some(t);
        if let Some(sink) = self.sink.as_deref_mut() {
            return sink.sample(t, recorded).map_err(|e| output_error(t, e));
        }
        self.result.time.push(t);
        for (col, &v) in self.result.columns.iter_mut().zip(recorded) {
            col.push(v);
        }
        Ok(())
    }

    /// The next grid time not yet written, if it is `≤ t` (or `< t` when `strict`).
    fn due(&self, t: f64, strict: bool) -> Option<f64> {
        let g = self.grid.get(self.next)?;
        (if strict { g < t } else { g <= t }).then_some(g)
    }

    /// Skips grid times `≤ t` (covered by an event's rows).
    fn skip_through(&mut self, t: f64) {
        while self.grid.get(self.next).is_some_and(|g| g <= t) {
            self.next += 1;
        }
    }
}

/// How a continuous phase ended.
enum PhaseEnd {
    /// At the phase's stop time.
    Reached { t: f64, x: Vec<f64> },
    /// At a zero crossing that fires a transition: the state just after it, and the guard
    /// leaves that crossed.
    Crossing {
        t: f64,
        x: Vec<f64>,
        crossed: Vec<usize>,
    },
}

struct Run<'s> {
    sys: &'s HybridSystem,
    p: &'s [f64],
    opts: &'s SimOptions,
    rec: Recorder<'s>,
    stats: Stats,
    zeno: ZenoGuard,
    n_vars: usize,
    ledger: LedgerRun<'s>,
}

impl<'s> Run<'s> {
    fn new(
        sys: &'s HybridSystem,
        p: &'s [f64],
        opts: &'s SimOptions,
        sink: Option<&'s mut dyn Samples>,
    ) -> Result<Run<'s>, SimError> {
        let model = sys.model();
        let selected: Vec<VarId> = if opts.record.is_empty() {
            (0..model.vars().len() as u32).map(VarId).collect()
        } else {
            opts.record
                .iter()
                .map(|name| {
                    model
                        .var_id(name)
                        .map_err(|e| SimError::Options(e.to_string()))
                })
                .collect::<Result<_, _>>()?
        };
        let variables = selected
            .iter()
            .map(|v| model.vars()[v.index()].path.clone())
            .collect();
        let columns = vec![Vec::new(); selected.len()];
        Ok(Run {
            sys,
            p,
            opts,
            rec: Recorder {
                grid: opts.grid(),
                next: 0,
                selected,
                result: SimResult {
                    variables,
                    columns,
                    ..SimResult::default()
                },
                sink,
                last: None,
            },
            stats: Stats::default(),
            zeno: ZenoGuard::new(opts.zeno_events, opts.zeno_window),
            n_vars: model.vars().len(),
            ledger: LedgerRun::new(sys.ledger(), opts.energy_ledger),
        })
    }

    /// The event iteration of this run.
    fn events(&mut self) -> EventIteration<'_, 's> {
        EventIteration {
            sys: self.sys,
            p: self.p,
            max_iterations: self.opts.max_event_iterations,
            ledger: &mut self.ledger,
        }
    }

    fn run(mut self) -> Result<SimResult, SimError> {
        let sys = self.sys;
        let (p, opts) = (self.p, self.opts);
        let mut t = opts.start;
        let mut d = sys.initial_discretes(t);
        let mut values = sys
            .start_values(p)
            .map_err(|e| SimError::Model { time: t, source: e })?;
        let initial = self
            .events()
            .run(t, &mut d, &mut values, Trigger::initial())?;
        self.rec.result.events.push(initial);
        let mut mode = sys
            .mode(&d)
            .map_err(|e| SimError::Model { time: t, source: e })?;
        self.rec.push(t, &values)?;
        self.rec.skip_through(t);
        let mut first_step = opts.first_step;
        loop {
            let next_time_event = sys
                .next_time_event(t)
                .map_err(|e| SimError::Model { time: t, source: e })?
                .filter(|&te| te < opts.stop);
            let phase_stop = next_time_event.unwrap_or(opts.stop);
            let x0 = gather(&mode, &values);
            // A stop a few ulps ahead (an event that fell just before a time event) is reached
            // without integrating: no step can be that short.
            let end = if phase_stop - t <= 64.0 * f64::EPSILON * t.abs().max(1.0) {
                PhaseEnd::Reached {
                    t: phase_stop,
                    x: x0,
                }
            } else {
                self.phase(&mode, &d, t, &x0, phase_stop, first_step.take())?
            };
            let (t_e, x_e, crossed) = match end {
                PhaseEnd::Reached { t, x } => (t, x, None),
                PhaseEnd::Crossing { t, x, crossed } => (t, x, Some(crossed)),
            };
            t = t_e;
            // The values just before the event, in the mode that was integrated.
            evaluate_all(sys, &mode, t, p, &d, &x_e, &mut values)?;
            if crossed.is_none() && t >= opts.stop {
                // The end, unless the grid already sampled it.
                if self.rec.last != Some(t) {
                    self.rec.push(t, &values)?;
                }
                break;
            }
            self.rec.push(t, &values)?;
            let (kind, causes, crossed) = match crossed {
                Some(c) => {
                    self.stats.state_events += 1;
                    let causes = c
                        .iter()
                        .map(|&k| {
                            let g = mode.guards.iter().find(|g| g.leaf == k);
                            g.map_or_else(String::new, |g| sys.describe_transition(g.transition))
                        })
                        .collect();
                    (EventKind::State, causes, c)
                }
                None => {
                    self.stats.time_events += 1;
                    (EventKind::Time, Vec::new(), Vec::new())
                }
            };
            let segments_changed = !sys.advance_segments(t, &mut d).is_empty();
            let trigger = Trigger {
                kind,
                causes,
                crossed: &|k| crossed.contains(&k),
                segments_changed,
            };
            let record = self.events().run(t, &mut d, &mut values, trigger)?;
            self.zeno.record(&record)?;
            self.rec.result.events.push(record);
            if self.rec.result.events.len() > opts.max_events {
                return Err(SimError::TooManyEvents {
                    time: t,
                    limit: opts.max_events,
                });
            }
            // The event iteration left the values consistent with the mode it ended in.
            mode = sys
                .mode(&d)
                .map_err(|e| SimError::Model { time: t, source: e })?;
            self.rec.push(t, &values)?;
            self.rec.skip_through(t);
            if t >= opts.stop {
                break;
            }
        }
        self.rec.result.stats = self.stats;
        self.rec.result.energy = self
            .ledger
            .finish(Instant { t, p, d: &d }, &values)
            .map_err(|e| SimError::unevaluable(sys, &mode, t, e))?;
        Ok(self.rec.result)
    }

    /// Integrates one continuous phase of `mode` from `(t0, x0)` to `stop` or the first zero
    /// crossing, recording the grid samples on the way.
    fn phase(
        &mut self,
        mode: &CompiledMode,
        d: &[u32],
        t0: f64,
        x0: &[f64],
        stop: f64,
        first_step: Option<f64>,
    ) -> Result<PhaseEnd, SimError> {
        self.stats.restarts += 1;
        if mode.n_states() == 0 {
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
        stop: f64,
        first_step: Option<f64>,
    ) -> Result<PhaseEnd, SimError>
    where
        M: EngineMatrix,
        LS: DiffsolLinearSolver<M>,
        M::V: DefaultDenseMatrix<T = f64, C = M::C>,
        for<'b> &'b M: MatrixRef<M>,
        for<'b> &'b M::V: VectorRef<M::V>,
    {
        let counters = Counters::default();
        let failure = RefCell::new(None);
        let n = mode.n_states();
        let eqn = ModeEquations::<M>::new(mode, self.p, d, x0, &counters, &failure);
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
        let y = M::V::from_slice(x0, ctx.clone());
        let mut dy = M::V::zeros(n, ctx.clone());
        problem.eqn.rhs().call_inplace(&y, t0, &mut dy);
        let e = || M::V::zeros(0, ctx.clone());
        let common = StateCommon {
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
        };
        let result = match self.opts.method {
            Method::Bdf => {
                let mut state = BdfState::new_from_common(common);
                if first_step.is_none() {
                    let mut s = state.as_mut();
                    s.set_step_size(1.0, &problem.atol, problem.rtol, &problem.eqn, 1);
                    resolvable(s.h, t0);
                }
                let mut solver = problem
                    .bdf_solver::<LS>(state)
                    .map_err(|e| fail(e, &failure, t0))?;
                let r = self.step_loop(&mut solver, mode, d, t0, stop);
                self.add_stats(solver.get_statistics(), &counters);
                r
            }
            Method::Esdirk34 | Method::TrBdf2 => {
                let mut state: RkState<M::V> = RkState::new_from_common(common);
                if first_step.is_none() {
                    let mut s = state.as_mut();
                    s.set_step_size(1.0, &problem.atol, problem.rtol, &problem.eqn, 3);
                    resolvable(s.h, t0);
                }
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
                r
            }
        };
        result.map_err(|(e, t)| {
            let detail = self.describe_failure(mode, &failure);
            let diagnosis = match &e {
                StepFailure::Solver(_, x) => {
                    diagnose(self.sys, mode, self.opts.method, (self.p, d), t, x)
                }
                _ => None,
            };
            self.step_failure(mode, e, t, detail).diagnosed(diagnosis)
        })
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
        stop: f64,
    ) -> Result<PhaseEnd, (StepFailure, f64)>
    where
        Eqn: OdeEquations<T = f64> + 'a,
        S: OdeSolverMethod<'a, Eqn>,
    {
        let n = mode.n_states();
        let mut probe = Probe::new(mode, self.p, d, self.n_vars, &self.rec.selected)
            .map_err(|e| (StepFailure::Eval(e), t0))?;
        let mut powers = self.power_probe(mode).map_err(|e| (e, t0))?;
        let mut at_node = vec![0.0; n];
        let mut buf = Eqn::V::zeros(n, solver.state().y.context().clone());
        let mut x = vec![0.0; n];
        copy_out(solver.state().y, &mut x);
        let (mut watcher, immediate) =
            Watcher::start(&mut probe, t0, &x).map_err(|e| (e.into(), t0))?;
        if self.fires(&probe, d, &immediate) {
            return Ok(PhaseEnd::Crossing {
                t: t0,
                x,
                crossed: immediate,
            });
        }
        let chunk = self.opts.max_step.unwrap_or(f64::INFINITY);
        solver
            .set_stop_time(self.chunk_end(t0, chunk, stop))
            .map_err(|e| (StepFailure::Solver(e, x.clone()), t0))?;
        let mut t_prev = t0;
        loop {
            let reason = solver
                .step()
                .map_err(|e| (StepFailure::Solver(e, x.clone()), solver.state().t))?;
            let t = solver.state().t;
            copy_out(solver.state().y, &mut x);
            let states = mode.states.iter().copied().zip(x.iter().copied());
            SimError::first_non_finite(self.sys, self.p, t, states)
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
                    let at = Instant { t: s, p: self.p, d };
                    powers.eval(at, &at_node, out).map_err(StepFailure::Eval)
                })
                .map_err(|e| (e, t))?;
            if let Some(c) = firing {
                return Ok(PhaseEnd::Crossing {
                    t: c.t,
                    x: c.x,
                    crossed: c.crossed,
                });
            }
            let at_stop = matches!(reason, OdeSolverStopReason::TstopReached) && t >= stop;
            self.emit(&mut probe, &mut state_at, t, at_stop && t < self.opts.stop)
                .map_err(|e| (e, t))?;
            t_prev = t;
            if let OdeSolverStopReason::TstopReached = reason {
                if t >= stop {
                    return Ok(PhaseEnd::Reached { t: stop, x });
                }
                solver
                    .set_stop_time(self.chunk_end(t, chunk, stop))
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
            SimError::first_non_finite(self.sys, self.p, g, recorded)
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
        stop: f64,
    ) -> Result<PhaseEnd, SimError> {
        let mut probe = Probe::new(mode, self.p, d, self.n_vars, &self.rec.selected)
            .map_err(|e| SimError::unevaluable(self.sys, mode, t0, e))?;
        let fail = |e: StepFailure, t: f64| self.step_failure(mode, e, t, None);
        let (mut watcher, immediate) =
            Watcher::start(&mut probe, t0, &[]).map_err(|e| fail(e.into(), t0))?;
        if self.fires(&probe, d, &immediate) {
            return Ok(PhaseEnd::Crossing {
                t: t0,
                x: Vec::new(),
                crossed: immediate,
            });
        }
        let mut powers = self.power_probe(mode).map_err(|e| fail(e, t0))?;
        let h = self.opts.max_step.unwrap_or((stop - t0) / 100.0);
        let mut state_at = |_: f64, _: &mut [f64]| -> Result<(), String> { Ok(()) };
        let mut t_prev = t0;
        while t_prev < stop {
            let t = self.chunk_end(t_prev, h, stop);
            let firing = self
                .first_firing(&mut watcher, &mut probe, d, t_prev, t, &[], &mut state_at)
                .map_err(|e| self.step_failure(mode, e, t, None))?;
            let upto = firing.as_ref().map_or(t, |c| c.t);
            let p = self.p;
            self.ledger
                .integrate(t_prev, upto, |s, out| match powers.as_mut() {
                    Some(powers) => powers.eval(Instant { t: s, p, d }, &[], out),
                    None => Ok(()),
                })
                .map_err(|e| SimError::unevaluable(self.sys, mode, t, e))?;
            if let Some(c) = firing {
                return Ok(PhaseEnd::Crossing {
                    t: c.t,
                    x: Vec::new(),
                    crossed: c.crossed,
                });
            }
            self.emit(
                &mut probe,
                &mut state_at,
                t,
                t >= stop && t < self.opts.stop,
            )
            .map_err(|e| self.step_failure(mode, e, t, None))?;
            t_prev = t;
        }
        Ok(PhaseEnd::Reached {
            t: stop,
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
