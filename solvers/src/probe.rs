//! Evaluation of one mode at given states, with reusable buffers (nothing is allocated per
//! step): every variable's value, and the condition leaves with their time derivatives.

use std::sync::Arc;

use clutchwork_core::mode::CompiledMode;
use clutchwork_core::tape::{EvalError, Instant, Tape, TapeWorkspace};
use clutchwork_core::VarId;

/// Evaluates a mode at `(t, x)` for fixed parameters and discrete values.
pub(crate) struct Probe<'m> {
    /// The mode.
    pub mode: &'m CompiledMode,
    p: &'m [f64],
    d: &'m [u32],
    values_ws: TapeWorkspace,
    leaves_ws: TapeWorkspace,
    rates_ws: TapeWorkspace,
    /// Every model variable, then the derivative of each state (after [`Probe::values`]).
    pub values: Vec<f64>,
    /// The condition leaves (after [`Probe::leaves`]).
    pub leaves: Vec<f64>,
    /// Their time derivatives (after [`Probe::rates`]).
    pub rates: Vec<f64>,
    recorder: Arc<Tape>,
    recorder_ws: TapeWorkspace,
    /// The recorded variables (after [`Probe::record_state`]).
    pub recorded: Vec<f64>,
    /// A state buffer for [`Probe::record_state`].
    pub state: Vec<f64>,
}

impl<'m> Probe<'m> {
    /// Buffers for `mode` with `n_vars` model variables, recording `record`.
    pub fn new(
        mode: &'m CompiledMode,
        p: &'m [f64],
        d: &'m [u32],
        n_vars: usize,
        record: &[VarId],
    ) -> Result<Probe<'m>, EvalError> {
        let recorder = mode.recorder(record).map_err(|e| EvalError::Singular {
            label: e.to_string(),
        })?;
        Ok(Probe {
            mode,
            p,
            d,
            values_ws: mode.values.workspace(),
            leaves_ws: mode.leaves.workspace(),
            rates_ws: mode.leaf_rates.workspace(),
            values: vec![0.0; n_vars + mode.n_states()],
            leaves: vec![0.0; mode.leaves.n_outputs()],
            rates: vec![0.0; mode.leaves.n_outputs()],
            recorder_ws: recorder.workspace(),
            recorded: vec![0.0; recorder.n_outputs()],
            state: vec![0.0; mode.n_states()],
            recorder,
        })
    }

    /// The recorded variables at `t` and the state in `self.state`, into `self.recorded`.
    pub fn record_state(&mut self, t: f64) -> Result<(), EvalError> {
        let args = self.at(t).args(&self.state);
        self.recorder
            .eval_into(&args, &mut self.recorder_ws, &mut self.recorded)
    }

    fn at(&self, t: f64) -> Instant<'m> {
        Instant {
            t,
            p: self.p,
            d: self.d,
        }
    }

    /// Every variable's value at `(t, x)`, into `self.values`.
    pub fn values(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        let args = self.at(t).args(x);
        self.mode
            .values
            .eval_into(&args, &mut self.values_ws, &mut self.values)
    }

    /// The condition leaves at `(t, x)`, into `self.leaves`.
    pub fn leaves(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        let args = self.at(t).args(x);
        self.mode
            .leaves
            .eval_into(&args, &mut self.leaves_ws, &mut self.leaves)
    }

    /// The leaves' time derivatives at `(t, x)`, into `self.rates`.
    pub fn rates(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        let args = self.at(t).args(x);
        self.mode
            .leaf_rates
            .eval_into(&args, &mut self.rates_ws, &mut self.rates)
    }
}
