//! Errors of a simulation run. Each names the time and the components involved.

use clutchwork_core::mode::CompiledMode;
use clutchwork_core::tape::EvalError;
use clutchwork_core::{HybridSystem, ModelError};

/// What stopped a simulation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The options are inconsistent.
    #[error("invalid simulation options: {0}")]
    Options(String),
    /// The model is ill-posed in a mode the run reached.
    #[error("at t = {time}: {source}")]
    Model {
        /// When the mode was entered.
        time: f64,
        /// The structural or impulse error.
        source: ModelError,
    },
    /// The integrator failed.
    #[error("at t = {time}, in mode [{mode}]: the integrator failed: {message}{}", hint(.detail))]
    Integrator {
        /// When.
        time: f64,
        /// The mode being integrated.
        mode: String,
        /// diffsol's message.
        message: String,
        /// What we found about the cause (non-finite derivatives, a singular block).
        detail: Option<String>,
    },
    /// Too many events in too short a time: chattering or an accumulation (Zeno) point.
    #[error("at t = {time}: {count} events within {window} s (chattering or a Zeno point); components switching: {}", .components.join(", "))]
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
    #[error("at t = {time}: the guard of '{transition}' crossed back within one step of an event, faster than it can be resolved (the events accumulate: a Zeno point)")]
    Unresolved {
        /// When.
        time: f64,
        /// The transition whose guard it is (component: label).
        transition: String,
    },
    /// The event iteration at one instant did not settle.
    #[error("at t = {time}: the event iteration did not settle after {passes} passes; components still switching: {}", .components.join(", "))]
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
    #[error("at t = {time}: '{variable}' of {component} became {value}, which is not a finite number (a singular algebraic loop, a division by zero, or a solution that escapes: look at the equations of {component} and what drives them)")]
    NonFinite {
        /// When.
        time: f64,
        /// The variable.
        variable: String,
        /// The component that declares it.
        component: String,
        /// The value (inf, −inf or NaN).
        value: f64,
    },
    /// The run exceeded its event budget.
    #[error("at t = {time}: more than {limit} events (raise max_events if this is expected)")]
    TooManyEvents {
        /// When.
        time: f64,
        /// The limit.
        limit: usize,
    },
}

fn hint(detail: &Option<String>) -> String {
    detail
        .as_ref()
        .map(|d| format!(" ({d})"))
        .unwrap_or_default()
}

impl SimError {
    /// An error for the first of `values` (variable, value) that is not finite, if any.
    pub(crate) fn first_non_finite(
        sys: &HybridSystem,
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
                })
            }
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
            mode: sys.model().describe_mode(&mode.flat.discretes),
            message: "cannot evaluate the mode".into(),
            detail: Some(e.to_string()),
        }
    }
}
