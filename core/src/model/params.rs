//! A run's parameter values, set by name: what `simulate_with` takes, without indexing a
//! raw slice by `ParamId`.

use std::ops::Deref;

use crate::model::error::ModelError;
use crate::model::Model;

/// Parameter values for one run of a model, starting from its defaults. Passed where a
/// slice of values is expected (`simulate_with(&sys, &params, &opts)`), it derefs to one,
/// indexed by [`ParamId`](crate::ParamId).
///
/// Each [`set`](Params::set) checks the value against its parameter's range at once; the
/// relations between parameters are checked when the values are used (a run, or
/// [`check`](Params::check)), so that two related values can be changed one after the other.
#[derive(Clone, Debug)]
pub struct Params<'m> {
    model: &'m Model,
    values: Vec<f64>,
}

impl<'m> Params<'m> {
    /// The model's default values.
    pub fn of(model: &'m Model) -> Params<'m> {
        Params {
            model,
            values: model.param_values(),
        }
    }

    /// Sets the parameter at `path` (`"motor.J"`, SI units), checked against its range; an
    /// unknown path names the nearest one.
    pub fn set(&mut self, path: &str, value: f64) -> Result<&mut Params<'m>, ModelError> {
        let id = self.model.param_id(path)?;
        self.model.check_param(id, value)?;
        self.values[id.index()] = value;
        Ok(self)
    }

    /// The value of the parameter at `path`.
    pub fn get(&self, path: &str) -> Result<f64, ModelError> {
        Ok(self.values[self.model.param_id(path)?.index()])
    }

    /// Checks every value against its range and the relations between them.
    pub fn check(&self) -> Result<(), ModelError> {
        self.model.check_params(&self.values)
    }
}

impl Deref for Params<'_> {
    type Target = [f64];

    fn deref(&self) -> &[f64] {
        &self.values
    }
}
