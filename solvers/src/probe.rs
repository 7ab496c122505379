//! Evaluation of one mode at given states, with reusable buffers (nothing is allocated per
//! step): every variable's value, and the condition leaves with the side of zero each takes
//! just after an instant.

use std::sync::Arc;

use clutchwork_core::mode::{CompiledMode, SeriesBuffers};
use clutchwork_core::tape::{side, EvalError, Instant, Tape, TapeWorkspace, SERIES_LEN};
use clutchwork_core::VarId;

/// Evaluates a mode at `(t, x)` for fixed parameters and discrete values.
pub(crate) struct Probe<'m> {
    /// The mode.
    pub mode: &'m CompiledMode,
    p: &'m [f64],
    d: &'m [u32],
    values_ws: TapeWorkspace,
    leaves_ws: TapeWorkspace,
    series: SeriesBuffers,
    /// Every model variable, then the derivative of each state (after [`Probe::values`]).
    pub values: Vec<f64>,
    /// The condition leaves (after [`Probe::leaves`]).
    pub leaves: Vec<f64>,
    /// The side of zero (−1, 0 or 1) each leaf takes just after the instant (after
    /// [`Probe::sides`]).
    pub sides: Vec<f64>,
    /// Whether each leaf sits on zero at the instant (after [`Probe::sides`]).
    pub on_zero: Vec<bool>,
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
            series: mode.series_buffers(),
            values: vec![0.0; n_vars + mode.n_states()],
            leaves: vec![0.0; mode.leaves.n_outputs()],
            sides: vec![0.0; mode.leaves.n_outputs()],
            on_zero: vec![false; mode.leaves.n_outputs()],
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

    /// The leaves at `(t, x)` into `self.leaves`, and the side of zero each takes just after
    /// `t` into `self.sides`. A leaf within what its rate covers in `1e-12·max(|t|, 1)` of
    /// zero sits on zero; its side is then the sign of its first non-zero Taylor coefficient
    /// along the mode's trajectory (its rate, or where that is zero too, a higher one), so
    /// that a normal force a ramp starts raising from zero counts as positive, and one that
    /// stays at zero as zero.
    pub fn sides(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        self.leaves(t, x)?;
        let at = self.at(t);
        self.mode.leaf_series(at, x, 2, &mut self.series)?;
        let near = 1e-12 * t.abs().max(1.0);
        let mut flat = false;
        for (j, &v) in self.leaves.iter().enumerate() {
            let rate = self.series.out[j][1];
            self.on_zero[j] = v == 0.0 || v.abs() <= rate.abs() * near;
            flat |= self.on_zero[j] && rate == 0.0;
        }
        if flat {
            self.mode.leaf_series(at, x, SERIES_LEN, &mut self.series)?;
        }
        for (j, &v) in self.leaves.iter().enumerate() {
            self.sides[j] = if self.on_zero[j] {
                let mut ahead = self.series.out[j];
                ahead[0] = 0.0;
                side(&ahead)
            } else {
                v.signum()
            };
        }
        Ok(())
    }
}
