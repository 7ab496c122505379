//! What happens at an event instant: transitions, event iteration to a fixed point,
//! re-initialisation, impulses and consistent algebraic values; and Zeno detection.

use std::collections::VecDeque;
use std::sync::Arc;

use clutchwork_core::compile::impulse::ImpulseReport;
use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::Instant;
use clutchwork_core::{HybridSystem, VarId};

use crate::error::SimError;
use crate::ledger::LedgerRun;
use crate::probe::{Probe, SidesAt};
use crate::results::{EventKind, EventRecord, TransitionRecord};

fn model_error(time: f64, source: clutchwork_core::ModelError) -> SimError {
    SimError::Model { time, source }
}

/// What brings a run to an event instant, as the event log reports it.
pub(crate) struct Trigger<'a> {
    /// Initial, time or state event.
    pub kind: EventKind,
    /// The transitions whose guards were crossed, described (empty for other events).
    pub causes: Vec<String>,
    /// Whether leaf `k` of the mode in force before the event crossed its guard.
    pub crossed: &'a dyn Fn(usize) -> bool,
    /// Whether the discrete state was moved to new time-table segments before the event, so
    /// that the mode is entered (its constraints may have jumped) even if no transition fires.
    pub segments_changed: bool,
    /// The leaves of the mode in force and their sides, as event location found them (the
    /// first pass takes them if the run is still where they were found).
    pub sides: Option<SidesAt>,
}

impl Trigger<'_> {
    /// The start of a run: the start values are made consistent with the initial mode.
    pub(crate) fn initial() -> Self {
        Trigger {
            kind: EventKind::Initial,
            causes: Vec::new(),
            crossed: &|_| false,
            segments_changed: false,
            sides: None,
        }
    }
}

/// The event iteration of a run: what stays the same from one event to the next.
pub(crate) struct EventIteration<'a, 'l> {
    /// The system run.
    pub sys: &'a HybridSystem,
    /// The parameter values.
    pub p: &'a [f64],
    /// At most this many passes of firing transitions at one instant.
    pub max_iterations: usize,
    /// Accounts the events' impulses and stored-energy jumps.
    pub ledger: &'a mut LedgerRun<'l>,
}

impl EventIteration<'_, '_> {
    /// Runs the event iteration at `t`: fires transitions until none fires, applying
    /// re-initialisations and impulses after each pass. `values` (every variable) and `d`
    /// are updated in place. Returns the event's record, and the leaves of the mode it ends
    /// in with their sides where it ends.
    pub(crate) fn run(
        &mut self,
        t: f64,
        d: &mut [u32],
        values: &mut [f64],
        trigger: Trigger,
    ) -> Result<(EventRecord, SidesAt), SimError> {
        let (sys, p) = (self.sys, self.p);
        let ledger = &mut *self.ledger;
        let Trigger {
            kind,
            causes,
            crossed,
            segments_changed,
            mut sides,
        } = trigger;
        let n_vars = sys.model().vars().len();
        let mut record = EventRecord {
            time: t,
            kind,
            causes,
            transitions: Vec::new(),
            impulses: Vec::new(),
            energy_lost: 0.0,
        };
        let mut mode = sys.mode(d).map_err(|e| model_error(t, e))?;
        // At the start the values are raw start values: make them consistent with the mode
        // first. Start values that violate a constraint are projected onto it; that is making
        // them consistent, not a collision, so no impulse or energy is reported for it.
        if record.kind == EventKind::Initial {
            let mut projection = record.clone();
            mode = enter(sys, t, p, d, values, &mut projection, None)?;
            record.transitions = projection.transitions;
        }
        let energy_before = sys.stored_energy(t, p, d, values);
        let stored = |e| SimError::unevaluable(sys, &mode, t, e);
        ledger
            .event_begins(Instant { t, p, d }, values)
            .map_err(stored)?;
        if segments_changed {
            // A prescribed signal jumped: a constraint it feeds may now be violated, which
            // the impulse of entering the mode resolves.
            mode = enter(sys, t, p, d, values, &mut record, Some(ledger))?;
        }
        let mut pass = 0;
        let settled = loop {
            let x = gather(&mode, values);
            let at = match sides.take().and_then(|s| s.at(t, &x, d, p)) {
                Some(known) => known,
                None => {
                    let fail = |e| SimError::unevaluable(sys, &mode, t, e);
                    let mut probe = Probe::new(&mode, p, d, n_vars, &[]).map_err(fail)?;
                    probe.sides(t, &x).map_err(fail)?;
                    probe.leaf_sides()
                }
            };
            let first = pass == 0;
            let firings = sys.firings(
                &mode,
                d,
                &at.leaves,
                &at.sides,
                &|k| first && crossed(k),
                first,
            );
            if firings.is_empty() {
                break SidesAt::new(t, &x, d, p, at);
            }
            pass += 1;
            if pass > self.max_iterations {
                let mut components: Vec<String> = firings
                    .iter()
                    .map(|f| sys.transition_owner(f.transition))
                    .collect();
                components.sort();
                components.dedup();
                return Err(SimError::EventIteration {
                    time: t,
                    passes: pass - 1,
                    components,
                });
            }
            for f in &firings {
                let info = &sys.model().discretes()[f.discrete.index()];
                record.transitions.push(TransitionRecord {
                    component: sys.transition_owner(f.transition),
                    transition: sys.model().transitions()[f.transition].1.label.clone(),
                    from: info.value_name(f.from),
                    to: info.value_name(f.to),
                });
                d[f.discrete.index()] = f.to;
            }
            // Simultaneous re-initialisations all read the values from before any of them.
            let pre = values.to_vec();
            for f in &firings {
                sys.reinit(f.transition, t, p, d, &pre, values)
                    .map_err(|e| model_error(t, e))?;
            }
            mode = enter(sys, t, p, d, values, &mut record, Some(ledger))?;
        };
        let stored = |e| SimError::unevaluable(sys, &mode, t, e);
        ledger
            .event_ends(Instant { t, p, d }, values)
            .map_err(stored)?;
        let lost = energy_before - sys.stored_energy(t, p, d, values);
        // Round-off of an event that changed no energy is not a loss worth reporting.
        if lost.abs() > 1e-12 * energy_before.abs() {
            record.energy_lost = lost;
        }
        Ok((record, settled))
    }
}

/// Enters the mode `d`: applies its impulse, lets holding constraints the impulse left
/// violated give way (their elements break away under the impact, recorded as transitions),
/// and makes every variable consistent. The `ledger`, if given, accounts the impulses' work.
/// Returns the mode entered.
fn enter(
    sys: &HybridSystem,
    t: f64,
    p: &[f64],
    d: &mut [u32],
    values: &mut [f64],
    record: &mut EventRecord,
    mut ledger: Option<&mut LedgerRun>,
) -> Result<Arc<CompiledMode>, SimError> {
    // Each release leaves a holding mode for good, so there are at most as many rounds as
    // discrete variables.
    let mut rounds = 0;
    loop {
        let before = ledger.as_ref().map(|_| values.to_vec());
        let report = sys
            .impulse(t, p, d, values)
            .map_err(|e| model_error(t, e))?;
        if let (Some(ledger), Some(before)) = (ledger.as_deref_mut(), before) {
            ledger.impulse(&before, values, &report.impulses);
        }
        add_impulse(sys, record, &report);
        if report.releases.is_empty() {
            break;
        }
        rounds += 1;
        if rounds > d.len() {
            let mut components: Vec<String> = report
                .releases
                .iter()
                .map(|(discrete, _)| {
                    let owner = sys.model().discretes()[discrete.index()].owner;
                    sys.model().instance_path(owner)
                })
                .collect();
            components.sort();
            components.dedup();
            return Err(SimError::EventIteration {
                time: t,
                passes: rounds,
                components,
            });
        }
        for (discrete, to) in report.releases {
            let info = &sys.model().discretes()[discrete.index()];
            record.transitions.push(TransitionRecord {
                component: sys.model().instance_path(info.owner),
                transition: "breaks away under the impact".into(),
                from: info.value_name(d[discrete.index()]),
                to: info.value_name(to),
            });
            d[discrete.index()] = to;
        }
    }
    let mode = sys.mode(d).map_err(|e| model_error(t, e))?;
    let x = gather(&mode, values);
    evaluate_all(sys, &mode, t, p, d, &x, values)?;
    Ok(mode)
}

/// Picks the mode's states out of every variable's value.
pub(crate) fn gather(mode: &CompiledMode, values: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; mode.n_states()];
    mode.gather(values, &mut x);
    x
}

/// Every variable's value in `mode` at `(t, x)`, written into `values`; an error naming the
/// first that is not finite.
pub(crate) fn evaluate_all(
    sys: &HybridSystem,
    mode: &CompiledMode,
    t: f64,
    p: &[f64],
    d: &[u32],
    x: &[f64],
    values: &mut [f64],
) -> Result<(), SimError> {
    let fail = |e| SimError::unevaluable(sys, mode, t, e);
    let mut probe = Probe::new(mode, p, d, values.len(), &[]).map_err(fail)?;
    probe.values(t, x).map_err(fail)?;
    values.copy_from_slice(&probe.values[..values.len()]);
    SimError::first_non_finite(
        sys,
        p,
        t,
        values
            .iter()
            .enumerate()
            .map(|(k, &v)| (VarId(k as u32), v)),
    )
}

/// Adds the impulses of `report` to the event's, by variable.
fn add_impulse(sys: &HybridSystem, record: &mut EventRecord, report: &ImpulseReport) {
    for (v, value) in &report.impulses {
        let name = &sys.model().vars()[v.index()].path;
        match record.impulses.iter_mut().find(|(n, _)| n == name) {
            Some((_, acc)) => *acc += value,
            None => record.impulses.push((name.clone(), *value)),
        }
    }
}

/// Counts recent events to detect chattering and accumulation points.
pub(crate) struct ZenoGuard {
    window: f64,
    limit: usize,
    recent: VecDeque<(f64, Vec<String>)>,
}

impl ZenoGuard {
    pub fn new(limit: usize, window: f64) -> ZenoGuard {
        ZenoGuard {
            window,
            limit,
            recent: VecDeque::new(),
        }
    }

    /// Records an event; an error if too many fell within the window.
    pub fn record(&mut self, event: &EventRecord) -> Result<(), SimError> {
        if event.transitions.is_empty() && event.kind != EventKind::State {
            return Ok(());
        }
        let components: Vec<String> = event
            .transitions
            .iter()
            .map(|t| t.component.clone())
            .collect();
        self.recent.push_back((event.time, components));
        while let Some((t0, _)) = self.recent.front() {
            if event.time - t0 > self.window {
                self.recent.pop_front();
            } else {
                break;
            }
        }
        if self.recent.len() > self.limit {
            let mut components: Vec<String> = self
                .recent
                .iter()
                .flat_map(|(_, c)| c.iter().cloned())
                .collect();
            components.sort();
            components.dedup();
            return Err(SimError::Zeno {
                time: event.time,
                count: self.recent.len(),
                window: self.window,
                components,
            });
        }
        Ok(())
    }
}
