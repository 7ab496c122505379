//! What a run's failure or warning points at in its model file: the diagnostics the command
//! line prints and the Python package raises, worded and placed alike.

use std::path::Path;

use clutchwork_solvers::SimError;

use super::node::Origin;
use super::{Built, Diagnostic};

impl Built {
    /// A failed run as a diagnostic: at the part of the file it names, or at the limit of its
    /// `[simulation]` that stopped it, if any.
    pub fn run_failed(&self, e: &SimError, file: &Path) -> Diagnostic {
        let span = match e {
            SimError::Model { source, .. } => self.places.locate(source),
            // A limit given on the command line is named by the message: the fault is the run's.
            _ => e
                .limit()
                .and_then(|key| self.simulation.as_ref()?.key(key))
                .map(|k| &k.span)
                .filter(|s| matches!(s.source.origin, Origin::File(_)))
                // Else the parameter the integrator's failure points at.
                .or_else(|| {
                    let (path, ..) = e.suspects().first()?;
                    let (component, parameter) = clutchwork_core::model::split_path(path);
                    self.places.key(component, parameter)
                }),
        };
        Diagnostic::at_or_file(span, file, format!("the simulation failed: {e}"))
    }

    /// A warning of a completed run (a failed method retried) as a diagnostic: at the file's
    /// `solver` key, if it gives one.
    pub fn run_warning(&self, warning: &str, file: &Path) -> Diagnostic {
        let solver = self
            .simulation
            .as_ref()
            .and_then(|s| s.key("solver"))
            .map(|k| &k.span)
            .filter(|s| matches!(s.source.origin, Origin::File(_)));
        Diagnostic::at_or_file(solver, file, warning)
    }
}
