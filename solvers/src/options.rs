//! Simulation options.

use serde::{Deserialize, Serialize};

/// The implicit integration method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Method {
    /// Variable-order BDF (1–5): the default, cheapest on smooth stiff phases.
    #[default]
    Bdf,
    /// ESDIRK3(4): one-step, so restarts after events are cheap.
    Esdirk34,
    /// TR-BDF2: one-step, second order.
    TrBdf2,
}

/// The linear solver for the Newton iterations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum LinearSolver {
    /// Dense LU up to [`SimOptions::sparse_threshold`] states, sparse LU above.
    #[default]
    Auto,
    /// Dense LU (nalgebra).
    Dense,
    /// Sparse LU (faer).
    Sparse,
}

/// Where results are sampled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum OutputGrid {
    /// Every `interval` seconds from the start (the paper samples at 100 Hz: 0.01 s).
    Interval(f64),
    /// At these times (ascending).
    Times(Vec<f64>),
    /// Only the start, the end and the event instants.
    EventsOnly,
}

/// Options of a simulation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimOptions {
    /// Start time.
    pub start: f64,
    /// Stop time.
    pub stop: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step, if limited.
    pub max_step: Option<f64>,
    /// First step at the start (otherwise estimated), in seconds.
    pub first_step: Option<f64>,
    /// Output sampling.
    pub output: OutputGrid,
    /// Integration method.
    pub method: Method,
    /// Linear solver.
    pub linear_solver: LinearSolver,
    /// State count above which [`LinearSolver::Auto`] uses the sparse LU.
    pub sparse_threshold: usize,
    /// Variables to record (hierarchical names); empty records every variable.
    pub record: Vec<String>,
    /// Largest number of events in a run.
    pub max_events: usize,
    /// Largest number of event-iteration passes at one instant.
    pub max_event_iterations: usize,
    /// Zeno detection: more than `zeno_events` events within `zeno_window` seconds stops
    /// the run with an error naming the components.
    pub zeno_events: usize,
    /// See `zeno_events`.
    pub zeno_window: f64,
    /// Largest number of integration steps in a run.
    pub max_steps: usize,
    /// Whether to keep the energy ledger ([`SimResult::energy`](crate::SimResult::energy)):
    /// its quadrature costs a few evaluations per step.
    #[serde(default = "keep_ledger")]
    pub energy_ledger: bool,
}

fn keep_ledger() -> bool {
    true
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            start: 0.0,
            stop: 1.0,
            rtol: 1e-6,
            atol: 1e-8,
            max_step: None,
            first_step: None,
            output: OutputGrid::Interval(0.01),
            method: Method::Bdf,
            linear_solver: LinearSolver::Auto,
            sparse_threshold: 200,
            record: Vec::new(),
            max_events: 100_000,
            max_event_iterations: 50,
            zeno_events: 20,
            zeno_window: 1e-6,
            max_steps: 5_000_000,
            energy_ledger: true,
        }
    }
}

impl SimOptions {
    /// Options for a run from 0 to `stop`.
    pub fn until(stop: f64) -> SimOptions {
        SimOptions {
            stop,
            ..SimOptions::default()
        }
    }

    /// With output every `interval` seconds.
    pub fn every(mut self, interval: f64) -> SimOptions {
        self.output = OutputGrid::Interval(interval);
        self
    }

    /// With relative and absolute tolerances.
    pub fn tolerances(mut self, rtol: f64, atol: f64) -> SimOptions {
        self.rtol = rtol;
        self.atol = atol;
        self
    }

    /// With an integration method.
    pub fn method(mut self, method: Method) -> SimOptions {
        self.method = method;
        self
    }

    /// Recording only these variables.
    pub fn record(mut self, names: &[&str]) -> SimOptions {
        self.record = names.iter().map(|s| s.to_string()).collect();
        self
    }

    /// The output times within `[start, stop]`.
    pub(crate) fn grid(&self) -> Grid {
        match &self.output {
            OutputGrid::Interval(dt) => {
                let n = ((self.stop - self.start) / dt + 1e-9).floor() as usize;
                let last = self.start + n as f64 * dt;
                Grid::Interval {
                    start: self.start,
                    dt: *dt,
                    n,
                    stop: (last < self.stop - 1e-12 * self.stop.abs().max(1.0))
                        .then_some(self.stop),
                }
            }
            OutputGrid::Times(ts) => Grid::Times(
                ts.iter()
                    .copied()
                    .filter(|t| *t >= self.start && *t <= self.stop)
                    .collect(),
            ),
            OutputGrid::EventsOnly => Grid::Times(vec![self.start, self.stop]),
        }
    }
}

/// The output times of a run, computed as they are reached: a long run's grid takes no
/// memory.
#[derive(Clone, Debug)]
pub(crate) enum Grid {
    /// `start + k·dt` for `k ≤ n`, then `stop` if the last of those falls short of it.
    Interval {
        start: f64,
        dt: f64,
        n: usize,
        stop: Option<f64>,
    },
    /// The times given.
    Times(Vec<f64>),
}

impl Grid {
    /// Output time `k`, if there is one.
    pub(crate) fn get(&self, k: usize) -> Option<f64> {
        match self {
            Grid::Interval { start, dt, n, stop } => match k.cmp(n) {
                std::cmp::Ordering::Greater if k == n + 1 => *stop,
                std::cmp::Ordering::Greater => None,
                _ => Some(start + k as f64 * dt),
            },
            Grid::Times(ts) => ts.get(k).copied(),
        }
    }
}
