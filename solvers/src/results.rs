//! Simulation results: sampled variables (event instants as two rows, as in Modelica result
//! files), the event log and solver statistics; serialisable, with a CSV writer.

use std::io::{self, Write};

use serde::{Deserialize, Serialize};

use crate::ledger::EnergyLedger;

/// What caused an event.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    /// Consistent initialisation at the start.
    Initial,
    /// A scheduled time (an input breakpoint).
    Time,
    /// A zero crossing.
    State,
    /// Inputs set by the caller of a [`Session`](crate::Session) took effect.
    Input,
}

impl EventKind {
    /// The kind in a word, as logs and event tables print it: `initial`, `time`, `state`
    /// or `input`.
    pub fn as_str(&self) -> &'static str {
        match self {
            EventKind::Initial => "initial",
            EventKind::Time => "time",
            EventKind::State => "state",
            EventKind::Input => "input",
        }
    }
}

/// One mode change at an event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransitionRecord {
    /// The component.
    pub component: String,
    /// The transition's label.
    pub transition: String,
    /// The mode left.
    pub from: String,
    /// The mode entered.
    pub to: String,
}

/// One event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// When.
    pub time: f64,
    /// Why.
    pub kind: EventKind,
    /// The guards that crossed (component: transition), for state events.
    pub causes: Vec<String>,
    /// The mode changes, in order (over all event-iteration passes).
    pub transitions: Vec<TransitionRecord>,
    /// Impulses carried by through variables: (variable, impulse).
    pub impulses: Vec<(String, f64)>,
    /// Stored energy just before the event minus just after (J): what its impulses and
    /// re-initialisations dissipated, less what sources delivered in the instant. Making
    /// the start values consistent at the initial event is not counted.
    pub energy_lost: f64,
}

/// Integrator statistics of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error-test failures).
    pub rejected_steps: usize,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: usize,
    /// Jacobian evaluations.
    pub jacobian_evaluations: usize,
    /// LU factorisations.
    pub factorisations: usize,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// Time events.
    pub time_events: usize,
    /// State events.
    pub state_events: usize,
    /// Integrator (re)starts.
    pub restarts: usize,
}

/// The result of a simulation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    /// Recorded variable names.
    pub variables: Vec<String>,
    /// Sample times; an event instant appears twice (before, after).
    pub time: Vec<f64>,
    /// One column per variable, aligned with `time`.
    pub columns: Vec<Vec<f64>>,
    /// Every event, in order.
    pub events: Vec<EventRecord>,
    /// Integrator statistics.
    pub stats: Stats,
    /// The energy ledger: each component's stored, supplied, dissipated and lost energy.
    #[serde(default)]
    pub energy: EnergyLedger,
    /// What the run did that its options did not ask for (a failed method retried).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

impl SimResult {
    /// The samples of a variable.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.variables
            .iter()
            .position(|v| v == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The value of a variable at `t`, linearly interpolated between samples (the value after
    /// the event at an event instant).
    pub fn value_at(&self, name: &str, t: f64) -> Option<f64> {
        interpolate(&self.time, self.column(name)?, t)
    }

    /// The events whose transitions include `component`.
    pub fn events_of<'a>(&'a self, component: &'a str) -> impl Iterator<Item = &'a EventRecord> {
        self.events
            .iter()
            .filter(move |e| e.transitions.iter().any(|t| t.component == component))
    }

    /// Writes the samples as CSV: a header of quoted names, `time` first.
    pub fn write_csv(&self, out: &mut impl Write) -> io::Result<()> {
        write_csv_header(out, &self.variables)?;
        let mut row = vec![0.0; self.columns.len()];
        for (k, &t) in self.time.iter().enumerate() {
            for (r, c) in row.iter_mut().zip(&self.columns) {
                *r = c[k];
            }
            write_csv_row(out, t, &row)?;
        }
        Ok(())
    }
}

/// The header of [`SimResult::write_csv`]: quoted names, `time` first.
pub fn write_csv_header(out: &mut impl Write, variables: &[String]) -> io::Result<()> {
    write!(out, "\"time\"")?;
    for v in variables {
        write!(out, ",\"{v}\"")?;
    }
    writeln!(out)
}

/// One row of [`SimResult::write_csv`]. A zero is written `0` whatever its sign (a boolean's
/// false computed as `−0` is not a negative number to a reader).
pub fn write_csv_row(out: &mut impl Write, t: f64, values: &[f64]) -> io::Result<()> {
    write!(out, "{t}")?;
    for v in values {
        write!(out, ",{}", v + 0.0)?;
    }
    writeln!(out)
}

/// Where a run's samples go as they are taken, instead of into its [`SimResult`]
/// ([`crate::simulate_streaming`]): a long run then holds one sample, not all of them.
pub trait Samples {
    /// One sample: the time, and the recorded variables' values in the order of
    /// [`SimResult::variables`].
    fn sample(&mut self, t: f64, values: &[f64]) -> io::Result<()>;

    /// Forgets the samples so far: the run starts again (with another method).
    fn restart(&mut self) -> io::Result<()>;
}

/// Linear interpolation of the curve `(ts, ys)` (ascending times) at `t`, held constant
/// beyond its ends; at a repeated time (an event) the later value. `None` for an empty curve
/// or one whose columns differ in length.
pub fn interpolate(ts: &[f64], ys: &[f64], t: f64) -> Option<f64> {
    if ts.is_empty() || ts.len() != ys.len() {
        return None;
    }
    // The first sample after `t`: ts[k − 1] ≤ t < ts[k], so the interval is never empty.
    let k = ts.partition_point(|&s| s <= t);
    if k == 0 {
        return Some(ys[0]);
    }
    if k == ts.len() {
        return Some(ys[k - 1]);
    }
    let (t0, t1) = (ts[k - 1], ts[k]);
    Some(ys[k - 1] + (ys[k] - ys[k - 1]) * (t - t0) / (t1 - t0))
}
