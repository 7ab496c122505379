//! Sampling a run: the grid's rows and two rows at each event instant, kept in the result or
//! handed to a sink as they are taken.

use clutchwork_core::VarId;

use crate::error::SimError;
use crate::options::Grid;
use crate::results::{Samples, SimResult};

/// Samples variables into the result, or hands them to a sink as they are taken.
pub(crate) struct Recorder<'k> {
    pub grid: Grid,
    /// The next grid time not yet written.
    pub next: usize,
    /// The recorded variables.
    pub selected: Vec<VarId>,
    pub result: SimResult,
    pub sink: Option<&'k mut dyn Samples>,
    /// The time of the last sample.
    pub last: Option<f64>,
}

pub(crate) fn output_error(time: f64, e: std::io::Error) -> SimError {
    SimError::Output {
        time,
        message: e.to_string(),
    }
}

impl Recorder<'_> {
    /// A row from every variable's value.
    pub fn push(&mut self, t: f64, values: &[f64]) -> Result<(), SimError> {
        let row: Vec<f64> = self.selected.iter().map(|v| values[v.index()]).collect();
        self.push_recorded(t, &row)
    }

    /// A row from the recorded variables' values.
    pub fn push_recorded(&mut self, t: f64, recorded: &[f64]) -> Result<(), SimError> {
        self.last = Some(t);
        if let Some(sink) = self.sink.as_deref_mut() {
            return sink.sample(t, recorded).map_err(|e| output_error(t, e));
        }
        self.result.time.push(t);
        for (col, &v) in self.result.columns.iter_mut().zip(recorded) {
            col.push(v);
        }
        Ok(())
    }

    /// The next grid time not yet written, if it is `≤ t` (or `< t` when `strict`).
    pub fn due(&self, t: f64, strict: bool) -> Option<f64> {
        let g = self.grid.get(self.next)?;
        (if strict { g < t } else { g <= t }).then_some(g)
    }

    /// Skips grid times `≤ t` (covered by an event's rows).
    pub fn skip_through(&mut self, t: f64) {
        while self.grid.get(self.next).is_some_and(|g| g <= t) {
            self.next += 1;
        }
    }
}
