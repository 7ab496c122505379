//! Running a start (direct or clutch) of the vehicle or the rig, and the paper's metrics of it.

use clutchwork_core::{HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimError, SimOptions, SimResult};

use crate::metrics::{heating, jerk, peak, resample, SAMPLE_INTERVAL};

/// How a start is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// The motor rigidly coupled to the load, started by the armature voltage.
    Direct,
    /// The motor idling at `idle_rpm` with the clutch open, then the clutch engaging.
    Clutch {
        /// The idle speed (r/min).
        idle_rpm: f64,
    },
}

impl Start {
    /// The motor's speed before the start (rad/s): 0, or the idle speed.
    pub fn initial_speed(self) -> f64 {
        match self {
            Start::Direct => 0.0,
            Start::Clutch { idle_rpm } => super::params::rpm(idle_rpm),
        }
    }

    /// `direct_start` or `clutch_start`, for model names.
    pub fn label(self) -> &'static str {
        match self {
            Start::Direct => "direct_start",
            Start::Clutch { .. } => "clutch_start",
        }
    }
}

/// The variables and components a run's metrics read (hierarchical names).
#[derive(Clone, Debug, PartialEq)]
pub struct Paths {
    /// The armature current.
    pub current: String,
    /// The motor's speed (rad/s).
    pub motor_speed: String,
    /// The load's speed (rad/s): the wheel, or the rig's loading motor.
    pub load_speed: String,
    /// The friction element holding the load at rest (the road, the rig's brake): the load
    /// moves when it leaves `stuck`.
    pub load_friction: String,
    /// The clutch (absent from a direct start).
    pub clutch: String,
}

/// What turns a run into the paper's per-unit metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct Bases {
    /// The per-unit base of current (the rated current).
    pub rated_current: f64,
    /// The load speed's lever to a linear speed (the wheel radius, m); 1 keeps it angular.
    pub radius: f64,
    /// When the start begins (s).
    pub start: f64,
    /// The end of the starting period (s).
    pub stop: f64,
}

/// A run that could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The simulation failed.
    #[error(transparent)]
    Simulation(#[from] SimError),
    /// A variable the metrics read is not in the result.
    #[error("the result has no column '{0}' to measure the start on")]
    NotRecorded(String),
}

/// The paper's indices of one start.
#[derive(Clone, Debug, PartialEq)]
pub struct StartMetrics {
    /// The largest armature current after the start, per unit of rated.
    pub peak_current_pu: f64,
    /// When it occurs (s).
    pub peak_current_time: f64,
    /// The equivalent armature heating `Q* = ∫(i/I_N)² dt` over the starting period (s).
    pub heating_pu: f64,
    /// The largest jerk of the load's (linear) speed sampled at 100 Hz, in its units
    /// (m/s³ for the vehicle, rad/s³ for the rig).
    pub max_jerk: f64,
    /// When it occurs (s).
    pub max_jerk_time: f64,
    /// When the load first moves (s).
    pub load_moves_at: Option<f64>,
    /// When the clutch engages (s).
    pub engaged_at: Option<f64>,
    /// When it locks (s).
    pub locked_at: Option<f64>,
    /// The armature current just after lock-up, per unit.
    pub lockup_current_pu: Option<f64>,
    /// The load's speed at the end (rad/s).
    pub final_load_speed: f64,
    /// Whether the load, having moved, came back to rest.
    pub fell_back: bool,
}

/// One start: the simulation result and its metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct StartRun {
    /// How it was started.
    pub start: Start,
    /// The recorded variables (`Paths`), at 100 Hz and at every event.
    pub result: SimResult,
    /// The paper's indices.
    pub metrics: StartMetrics,
}

/// The run options: the starting period at 100 Hz, rtol 1e-6, recording `paths`.
pub fn options(paths: &Paths, bases: &Bases) -> SimOptions {
    SimOptions::until(bases.stop)
        .every(SAMPLE_INTERVAL)
        .tolerances(1e-6, 1e-8)
        .record(&[&paths.current, &paths.motor_speed, &paths.load_speed])
}

/// Simulates `model` and computes the metrics.
pub fn run(model: Model, paths: &Paths, bases: &Bases, start: Start) -> Result<StartRun, RunError> {
    let sys = HybridSystem::new(model)?;
    let result = simulate(&sys, &options(paths, bases))?;
    let metrics = measure(&result, paths, bases)?;
    Ok(StartRun {
        start,
        result,
        metrics,
    })
}

/// The first event at or after `after` at which `component` enters one of `to` (from one of
/// `from`, if given).
fn transition_time(
    result: &SimResult,
    component: &str,
    from: &[&str],
    to: &[&str],
    after: f64,
) -> Option<f64> {
    result
        .events
        .iter()
        .filter(|e| e.time >= after)
        .find(|e| {
            e.transitions.iter().any(|t| {
                t.component == component
                    && to.contains(&t.to.as_str())
                    && (from.is_empty() || from.contains(&t.from.as_str()))
            })
        })
        .map(|e| e.time)
}

/// The paper's indices from a run's recorded variables.
pub fn measure(result: &SimResult, paths: &Paths, bases: &Bases) -> Result<StartMetrics, RunError> {
    let t = &result.time;
    let col = |name: &str| {
        result
            .column(name)
            .ok_or_else(|| RunError::NotRecorded(name.to_string()))
    };
    let current = col(&paths.current)?;
    let load = col(&paths.load_speed)?;
    let after: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= bases.start).collect();
    let ts: Vec<f64> = after.iter().map(|&k| t[k]).collect();
    let is: Vec<f64> = after.iter().map(|&k| current[k]).collect();
    let (peak_i, peak_t) = peak(&ts, &is);
    let q = heating(&ts, &is, bases.rated_current);
    // Jerk of the linear speed at 100 Hz, from 0.1 s before the start so that a jump at the
    // start itself is seen.
    let linear: Vec<f64> = load.iter().map(|w| w * bases.radius).collect();
    let (js, vs) = resample(
        t,
        &linear,
        (bases.start - 0.1).max(0.0),
        bases.stop,
        SAMPLE_INTERVAL,
    );
    let j = jerk(&vs, SAMPLE_INTERVAL);
    let (max_jerk, max_jerk_time) = peak(&js, &j);
    let moving = |k: usize| load[k].abs() > 1e-9;
    // The event of breakaway, exact; without one (a load that is not held), the first
    // sample that moves.
    let load_moves_at = transition_time(
        result,
        &paths.load_friction,
        &["stuck"],
        &["forward", "backward"],
        bases.start,
    )
    .or_else(|| {
        (0..t.len())
            .find(|&k| t[k] >= bases.start && moving(k))
            .map(|k| t[k])
    });
    let fell_back = load_moves_at
        .is_some_and(|t0| t.last().is_some_and(|&end| end > t0) && !moving(t.len() - 1));
    let engaged_at = transition_time(
        result,
        &paths.clutch,
        &["open"],
        &["locked", "slipping_forward", "slipping_backward"],
        bases.start,
    );
    let locked_at =
        engaged_at.and_then(|te| transition_time(result, &paths.clutch, &[], &["locked"], te));
    let lockup_current_pu = locked_at
        .and_then(|tl| result.value_at(&paths.current, tl))
        .map(|i| i / bases.rated_current);
    Ok(StartMetrics {
        peak_current_pu: peak_i / bases.rated_current,
        peak_current_time: peak_t,
        heating_pu: q.last().copied().unwrap_or(0.0),
        max_jerk,
        max_jerk_time,
        load_moves_at,
        engaged_at,
        locked_at,
        lockup_current_pu,
        final_load_speed: load.last().copied().unwrap_or(0.0),
        fell_back,
    })
}
