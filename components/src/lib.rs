//! clutchwork-components: the acausal component library.
//!
//! Every component is a plain struct of its parameters implementing
//! [`clutchwork_core::Component`]; its doc comment states its equations, sign conventions,
//! modes and guards. Parameters are checked when the component is added to a model, and a
//! bad value is reported with the component's path and the parameter's name.

pub mod controllers;
pub mod electrical;
pub mod friction;
pub mod rotational;
pub mod signals;
pub mod translational;

use clutchwork_core::model::Check;
use clutchwork_core::{ModelError, Scope};

/// Checks a value that a subsystem hands on to its parts, so that a bad value is reported
/// under the subsystem's own parameter name rather than a part's.
pub(crate) fn checked(s: &Scope, name: &str, value: f64, check: Check) -> Result<f64, ModelError> {
    match check.violation(value) {
        None => Ok(value),
        Some(reason) => Err(signals::invalid(s, name, value, &reason)),
    }
}
