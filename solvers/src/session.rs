//! A run that its caller advances: started, taken to one time after another (a
//! co-simulation's communication points), its inputs changed between, and finished. A whole
//! run ([`crate::simulate_with`]) is a session advanced to its stop time at once.

use std::any::Any;
use std::sync::Arc;

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::Instant;
use clutchwork_core::{HybridSystem, ParamId, VarId};

use crate::error::SimError;
use crate::events::{evaluate_all, gather, EventIteration, Trigger, ZenoGuard};
use crate::ledger::LedgerRun;
use crate::options::{OutputGrid, SimOptions};
use crate::phase::{PhaseEnd, PhaseStop};
use crate::probe::SidesAt;
use crate::recorder::Recorder;
use crate::results::{EventKind, EventRecord, Samples, SimResult, Stats};

/// A run in progress, at [`Session::time`], with every variable's value there after the
/// events of that instant.
///
/// Events, impulses and mode changes happen inside [`Session::advance_to`] exactly as in a
/// whole run; the counters (`max_events`, `max_steps`, the Zeno guard) count over the whole
/// session. A value set with [`Session::set_input`] takes effect at the current time, as an
/// event of its own ([`EventKind::Input`]).
pub struct Session<'s> {
    pub(crate) sys: &'s HybridSystem,
    /// The parameter values in force, shared with the phase that is integrated.
    pub(crate) p: Arc<[f64]>,
    pub(crate) opts: SimOptions,
    pub(crate) rec: Recorder<'s>,
    pub(crate) stats: Stats,
    pub(crate) n_vars: usize,
    pub(crate) ledger: LedgerRun<'s>,
    zeno: ZenoGuard,
    /// The current time.
    t: f64,
    /// The discrete state (modes and time-table segments).
    d: Vec<u32>,
    /// Every variable's value at `t`.
    values: Vec<f64>,
    /// The mode in force, compiled.
    mode: Arc<CompiledMode>,
    /// The first step of the first phase, if the options give one.
    first_step: Option<f64>,
    /// The parameter values from the next input event on.
    inputs: Vec<f64>,
    /// The integrator's state where the last phase stopped without an event (a
    /// communication point), which the next phase resumes; any event discards it.
    pub(crate) resume: Option<Box<dyn Any>>,
    /// The leaves of the mode in force and their sides where the last event left the run,
    /// for the next phase to start from if it starts there.
    pub(crate) settled: Option<SidesAt>,
}

impl<'s> Session<'s> {
    /// Starts a run of `sys` with parameter values `p` (indexed by parameter id): the start
    /// values, made consistent with the initial mode at `opts.start` (the initial event).
    /// The grid of `opts.output` is sampled as the session passes it.
    pub fn start(
        sys: &'s HybridSystem,
        p: Vec<f64>,
        opts: SimOptions,
    ) -> Result<Session<'s>, SimError> {
        Session::with_sink(sys, p, opts, None)
    }

    /// [`Session::start`], handing the samples to `sink` as they are taken.
    pub(crate) fn with_sink(
        sys: &'s HybridSystem,
        p: Vec<f64>,
        opts: SimOptions,
        sink: Option<&'s mut dyn Samples>,
    ) -> Result<Session<'s>, SimError> {
        check_options(sys, &p, &opts)?;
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
        let t = opts.start;
        let model_error = |source| SimError::Model { time: t, source };
        let d = sys.initial_discretes(t);
        let values = sys.start_values(&p).map_err(model_error)?;
        let mode = sys.mode(&d).map_err(model_error)?;
        let mut session = Session {
            sys,
            inputs: p.clone(),
            p: p.into(),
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
            t,
            d,
            values,
            mode,
            first_step: opts.first_step,
            opts,
            resume: None,
            settled: None,
        };
        let initial = session.event_iteration(Trigger::initial())?;
        session.rec.result.events.push(initial);
        session.rec.push(t, &session.values)?;
        session.rec.skip_through(t);
        Ok(session)
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Every variable's value at [`Session::time`], indexed by [`VarId`], after the events
    /// of that instant.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The discrete state: each mode's and time table's value, indexed by
    /// [`clutchwork_core::DiscreteId`].
    pub fn discretes(&self) -> &[u32] {
        &self.d
    }

    /// The parameter values in force (an input set but not yet applied is not among them).
    pub fn params(&self) -> &[f64] {
        &self.p
    }

    /// The events so far, the initial one first.
    pub fn events(&self) -> &[EventRecord] {
        &self.rec.result.events
    }

    /// The integrator's statistics so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Sets parameter `id` to `value` from the current time on: the change is an event
    /// ([`EventKind::Input`]), taken when the session next advances or at
    /// [`Session::apply_inputs`]. The parameter keeps its meaning for the rest of the run
    /// (an input's value, typically); a value outside its range, or one that breaks a
    /// relation among the parameters, is refused and changes nothing.
    pub fn set_input(&mut self, id: ParamId, value: f64) -> Result<(), SimError> {
        let model = self.sys.model();
        let refused = |source| SimError::Model {
            time: self.t,
            source,
        };
        model.check_param(id, value).map_err(refused)?;
        let mut inputs = self.inputs.clone();
        inputs[id.index()] = value;
        model.check_params(&inputs).map_err(refused)?;
        self.inputs = inputs;
        Ok(())
    }

    /// Takes the inputs set since the last advance: if any differs from the value in force,
    /// an event at the current time in which the new values take effect (a constraint they
    /// feed is restored by an impulse, as when a prescribed signal jumps). Returns its
    /// record, or `None` if nothing changed.
    pub fn apply_inputs(&mut self) -> Result<Option<&EventRecord>, SimError> {
        let model = self.sys.model();
        let causes: Vec<String> = (self.p.iter().zip(&self.inputs).enumerate())
            .filter(|(_, (now, next))| now.to_bits() != next.to_bits())
            .map(|(k, (now, next))| format!("{}: {now} → {next}", model.params()[k].path))
            .collect();
        if causes.is_empty() {
            return Ok(None);
        }
        if self.rec.last != Some(self.t) {
            self.rec.push(self.t, &self.values)?;
        }
        self.p = self.inputs.as_slice().into();
        self.take_event(Trigger {
            kind: EventKind::Input,
            causes,
            crossed: &|_| false,
            segments_changed: true,
            sides: None,
        })?;
        Ok(self.rec.result.events.last())
    }

    /// Integrates to `target` (at most the stop time), taking every event on the way and
    /// one at `target` itself; first applies the inputs set since the last advance. Returns
    /// the events taken.
    pub fn advance_to(&mut self, target: f64) -> Result<&[EventRecord], SimError> {
        if !(target >= self.t && target <= self.opts.stop) {
            return Err(SimError::Session {
                time: self.t,
                message: format!(
                    "cannot advance to t = {target}: the run is at t = {} and stops at t = {}",
                    self.t, self.opts.stop
                ),
            });
        }
        let first = self.rec.result.events.len();
        self.apply_inputs()?;
        while self.t < target {
            self.next_phase(target)?;
        }
        Ok(&self.rec.result.events[first..])
    }

    /// Integrates one continuous phase towards `target`, and takes the event it ends at (a
    /// time event or a zero crossing) if it does not end at `target` without one.
    fn next_phase(&mut self, target: f64) -> Result<(), SimError> {
        let sys = self.sys;
        let t = self.t;
        let model_error = |source| SimError::Model { time: t, source };
        let next_time_event = sys
            .next_time_event(t)
            .map_err(model_error)?
            .filter(|&te| te < self.opts.stop);
        let stop = match next_time_event {
            Some(te) if te <= target => PhaseStop { t: te, event: true },
            _ => PhaseStop {
                t: target,
                event: false,
            },
        };
        let mode = Arc::clone(&self.mode);
        let d = self.d.clone();
        let x0 = gather(&mode, &self.values);
        // A stop a few ulps ahead (an event that fell just before a time event) is reached
        // without integrating: no step can be that short.
        let end = if stop.t - t <= 64.0 * f64::EPSILON * t.abs().max(1.0) {
            PhaseEnd::Reached { t: stop.t, x: x0 }
        } else {
            let first_step = self.first_step.take();
            self.phase(&mode, &d, t, &x0, stop, first_step)?
        };
        let (t, x, crossed, sides) = match end {
            PhaseEnd::Reached { t, x } => (t, x, None, None),
            PhaseEnd::Crossing {
                t,
                x,
                crossed,
                sides,
            } => (t, x, Some(crossed), Some(sides)),
        };
        self.t = t;
        // The values just before the event, in the mode that was integrated.
        evaluate_all(sys, &mode, t, &self.p, &d, &x, &mut self.values)?;
        if crossed.is_none() && !stop.event {
            return Ok(());
        }
        self.rec.push(t, &self.values)?;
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
        let segments_changed = !sys.advance_segments(t, &mut self.d).is_empty();
        self.take_event(Trigger {
            kind,
            causes,
            crossed: &|k| crossed.contains(&k),
            segments_changed,
            sides,
        })
    }

    /// Takes an event at the current time: the event iteration, the Zeno guard and the
    /// event budget, and the rows after it.
    fn take_event(&mut self, trigger: Trigger) -> Result<(), SimError> {
        self.resume = None;
        let record = self.event_iteration(trigger)?;
        self.zeno.record(&record)?;
        self.rec.result.events.push(record);
        if self.rec.result.events.len() > self.opts.max_events {
            return Err(SimError::TooManyEvents {
                time: self.t,
                limit: self.opts.max_events,
            });
        }
        self.rec.push(self.t, &self.values)?;
        self.rec.skip_through(self.t);
        Ok(())
    }

    /// Runs the event iteration at the current time and enters the mode it ends in, with
    /// the values consistent with it.
    fn event_iteration(&mut self, trigger: Trigger) -> Result<EventRecord, SimError> {
        let (record, settled) = EventIteration {
            sys: self.sys,
            p: &self.p,
            max_iterations: self.opts.max_event_iterations,
            ledger: &mut self.ledger,
        }
        .run(self.t, &mut self.d, &mut self.values, trigger)?;
        self.mode = (self.sys.mode(&self.d)).map_err(|source| SimError::Model {
            time: self.t,
            source,
        })?;
        self.settled = Some(settled);
        Ok(record)
    }

    /// Ends the run at the current time: its samples (the last row, if the grid did not
    /// take it), events, statistics and energy ledger.
    pub fn finish(mut self) -> Result<SimResult, SimError> {
        let t = self.t;
        if self.rec.last != Some(t) {
            self.rec.push(t, &self.values)?;
        }
        self.rec.result.stats = self.stats;
        let at = Instant {
            t,
            p: &self.p,
            d: &self.d,
        };
        self.rec.result.energy = (self.ledger.finish(at, &self.values))
            .map_err(|e| SimError::unevaluable(self.sys, &self.mode, t, e))?;
        Ok(self.rec.result)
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
