//! Errors of a simulation run. Each names the time and the components involved.

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::EvalError;
use clutchwork_core::model::error::number;
use clutchwork_core::{HybridSystem, ModelError};

use crate::diagnosis::Diagnosis;

/// What stopped a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The options are inconsistent.
    #[error("invalid simulation options: {0}")]
    Options(String),
    /// The model is ill-posed in a mode the run reached.
    #[error("at t = {}: {source}", number(*.time))]
    Model {
        /// When the mode was entered.
        time: f64,
        /// The structural or impulse error.
        source: ModelError,
    },
    /// The integrator failed.
    #[error("at t = {}, in mode [{mode}]: the integrator failed: {}{}{}{}", number(*.time), solver_message(.message), hint(.detail), step_limit(.message), advice(.diagnosis))]
    Integrator {
        /// When.
        time: f64,
        /// The mode being integrated.
        mode: String,
        /// diffsol's message.
        message: String,
        /// What we found about the cause (non-finite derivatives, a singular block).
        detail: Option<String>,
        /// What the Jacobian says where the integrator gave up, and what to try.
        diagnosis: Option<Box<Diagnosis>>,
    },
    /// Too many events in too short a time: chattering or an accumulation (Zeno) point.
    #[error("at t = {}: {count} events within {} s (chattering or a Zeno point); components switching: {} (if the switching is genuine, raise zeno_events or lower zeno_window: [simulation] keys, or --zeno-events and --zeno-window)", number(*.time), number(*.window), .components.join(", "))]
    Zeno {
        /// When it was detected.
        time: f64,
        /// Events counted in the window.
        count: usize,
        /// The window.
        window: f64,
        /// The components whose transitions fired.
        components: Vec<String>,
    },
    /// A guard left zero after an event and came back within one step, too briefly to be
    /// resolved: events accumulating (a Zeno point).
    #[error("at t = {}: the guard of '{transition}' crossed back within one step of an event, faster than it can be resolved (the events accumulate: a Zeno point)", number(*.time))]
    Unresolved {
        /// When.
        time: f64,
        /// The transition whose guard it is (component: label).
        transition: String,
    },
    /// The event iteration at one instant did not settle.
    #[error("at t = {}: the event iteration did not settle after {passes} passes; components still switching: {} (if they settle after more, raise max_event_iterations: the [simulation] key, or --max-event-iterations)", number(*.time), .components.join(", "))]
    EventIteration {
        /// When.
        time: f64,
        /// Passes made.
        passes: usize,
        /// The components that kept switching.
        components: Vec<String>,
    },
    /// A variable took a value that is not a finite number: the run stops rather than
    /// write it.
    #[error("at t = {}: '{variable}' of {component} became {value}, which is not a finite number (a singular algebraic loop, a division by zero, or a solution that escapes: look at the equations of {component} and what drives them{})", number(*.time), out_of_scale(.suspects))]
    NonFinite {
        /// When.
        time: f64,
        /// The variable.
        variable: String,
        /// The component that declares it.
        component: String,
        /// The value (inf, −inf or NaN).
        value: f64,
        /// Its component's parameters out of scale: (path, value, unit).
        suspects: Vec<(String, f64, &'static str)>,
    },
    /// A sample could not be written where the run streams them.
    #[error("at t = {}: a sample could not be written: {message}", number(*.time))]
    Output {
        /// When.
        time: f64,
        /// Why.
        message: String,
    },
    /// A session was asked for what it cannot do (to go back in time, or past its stop).
    #[error("at t = {}: {message}", number(*.time))]
    Session {
        /// The session's time.
        time: f64,
        /// What was asked, and why not.
        message: String,
    },
    /// The run exceeded its event budget.
    #[error("at t = {}: more than {limit} events (if this is expected, raise max_events: the [simulation] key, or --max-events)", number(*.time))]
    TooManyEvents {
        /// When.
        time: f64,
        /// The limit.
        limit: usize,
    },
}

/// diffsol's message without the time it ends with, which the error gives first (and
/// short): "at time = 0.000000000000000004472135954999579".
fn solver_message(message: &str) -> &str {
    message.split(" at time = ").next().unwrap_or(message)
}

fn out_of_scale(suspects: &[(String, f64, &'static str)]) -> String {
    if suspects.is_empty() {
        String::new()
    } else {
        format!(
            "; parameters out of scale: {}",
            crate::diagnosis::list(suspects)
        )
    }
}

fn advice(d: &Option<Box<Diagnosis>>) -> String {
    d.as_ref().map(|d| format!("; {d}")).unwrap_or_default()
}

fn hint(detail: &Option<String>) -> String {
    detail
        .as_ref()
        .map(|d| format!(" ({d})"))
        .unwrap_or_default()
}

/// Whether diffsol's message says that its step budget (`SimOptions::max_steps`, less the
/// steps already taken) ran out.
fn out_of_steps(message: &str) -> bool {
    message.contains("Reached maximum number of timesteps")
}

/// What to do when the step budget ran out: diffsol's message says only that it did.
fn step_limit(message: &str) -> &'static str {
    if out_of_steps(message) {
        " (the run used up its integration steps: if it needs more, raise max_steps: the \
         [simulation] key, or --max-steps)"
    } else {
        ""
    }
}

impl SimError {
    /// The limit of [`crate::SimOptions`] that stopped the run, by its field's name (also
    /// the key of a model file's `[simulation]`), if a limit did.
    pub fn limit(&self) -> Option<&'static str> {
        match self {
            SimError::TooManyEvents { .. } => Some("max_events"),
            SimError::EventIteration { .. } => Some("max_event_iterations"),
            SimError::Zeno { .. } => Some("zeno_events"),
            SimError::Integrator { message, .. } if out_of_steps(message) => Some("max_steps"),
            _ => None,
        }
    }

    /// What the integrator's failure says about the model, if it is one.
    pub fn diagnosis(&self) -> Option<&Diagnosis> {
        match self {
            SimError::Integrator { diagnosis, .. } => diagnosis.as_deref(),
            _ => None,
        }
    }

    /// The error with `d` as its diagnosis, if it is an integrator's failure (not a limit
    /// reached, whose message says what to do).
    pub(crate) fn diagnosed(mut self, d: Option<Diagnosis>) -> SimError {
        if self.limit().is_some() {
            return self;
        }
        if let SimError::Integrator { diagnosis, .. } = &mut self {
            *diagnosis = d.map(Box::new);
        }
        self
    }

    /// The warning of a run that this error stopped and ESDIRK34, tried after it,
    /// completed.
    pub(crate) fn completed_by_esdirk34(&self) -> String {
        let (time, message, findings) = match self {
            SimError::Integrator {
                time,
                message,
                diagnosis,
                ..
            } => (
                *time,
                solver_message(message),
                diagnosis.as_ref().map(|d| d.findings()).unwrap_or_default(),
            ),
            _ => return self.to_string(),
        };
        let findings = if findings.is_empty() {
            String::new()
        } else {
            format!("; {findings}")
        };
        format!(
            "BDF failed at t = {} ({message}{findings}); the run was repeated once with \
             ESDIRK34, which completed it: give solver = \"esdirk34\" in [simulation] to use \
             it from the start",
            number(time)
        )
    }

    /// The error of a run that `method` failed too, tried after it.
    pub(crate) fn also_failed(mut self, method: crate::Method) -> SimError {
        if let SimError::Integrator {
            diagnosis: Some(d), ..
        } = &mut self
        {
            d.tried.push(method);
        }
        self
    }

    /// An error for the first of `values` (variable, value) that is not finite, if any,
    /// at the parameter values `p`.
    pub(crate) fn first_non_finite(
        sys: &HybridSystem,
        p: &[f64],
        time: f64,
        values: impl IntoIterator<Item = (clutchwork_core::VarId, f64)>,
    ) -> Result<(), SimError> {
        match values.into_iter().find(|(_, v)| !v.is_finite()) {
            None => Ok(()),
            Some((var, value)) => {
                let info = &sys.model().vars()[var.index()];
                Err(SimError::NonFinite {
                    time,
                    variable: info.path.clone(),
                    component: sys.model().instance_path(info.owner),
                    value,
                    suspects: crate::diagnosis::out_of_scale(sys.model(), p, &[info.owner]),
                })
            }
        }
    }

    /// The parameters an error finds out of scale, furthest first.
    pub fn suspects(&self) -> &[(String, f64, &'static str)] {
        match self {
            SimError::NonFinite { suspects, .. } => suspects,
            SimError::Integrator {
                diagnosis: Some(d), ..
            } => &d.suspects,
            _ => &[],
        }
    }

    /// A mode that cannot be evaluated at `time` (a block singular there).
    pub(crate) fn unevaluable(
        sys: &HybridSystem,
        mode: &CompiledMode,
        time: f64,
        e: EvalError,
    ) -> SimError {
        SimError::Integrator {
            time,
            mode: sys.model().describe_mode(mode.discretes()),
            message: "cannot evaluate the mode".into(),
            detail: Some(e.to_string()),
            diagnosis: None,
        }
    }
}
