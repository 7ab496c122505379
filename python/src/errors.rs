//! Errors as Python exceptions of `clutchwork._errors`, with the command line's messages.

use std::any::Any;
use std::path::Path;

use clutchwork::file::node::Origin;
use clutchwork::file::Built;
use clutchwork::file::Diagnostic;
use clutchwork::solvers::SimError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The exception classes, as `clutchwork._errors` names them.
#[derive(Clone, Copy)]
pub enum Kind {
    /// The model (a file, or one built in Python) is wrong.
    Model,
    /// An argument is wrong: a name the model does not have, a value out of range.
    Argument,
    /// A run failed.
    Simulation,
}

/// An exception of `kind` carrying `message` and, for a place in a file, its `file`,
/// `line` and `column` attributes.
pub fn raise(py: Python<'_>, kind: Kind, message: &str, place: Option<&Diagnostic>) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let name = match kind {
            Kind::Model => "ModelError",
            Kind::Argument => "ArgumentError",
            Kind::Simulation => "SimulationError",
        };
        let class = py.import("clutchwork._errors")?.getattr(name)?;
        let kwargs = PyDict::new(py);
        if let Some(d) = place {
            if let Some(Origin::File(path)) = &d.origin {
                kwargs.set_item("file", path.display().to_string())?;
            }
            if let Some((line, column)) = d.position {
                kwargs.set_item("line", line)?;
                kwargs.set_item("column", column)?;
            }
        }
        Ok(PyErr::from_value(class.call((message,), Some(&kwargs))?))
    };
    build().unwrap_or_else(|e| e)
}

/// A diagnostic of reading or building a model, as the command line reports it: an
/// `ArgumentError` if an argument is at fault, else a `ModelError`.
pub fn diagnostic(py: Python<'_>, d: &Diagnostic) -> PyErr {
    let kind = if d.is_argument() {
        Kind::Argument
    } else {
        Kind::Model
    };
    raise(py, kind, &d.report(), Some(d))
}

/// An argument error with `message`.
pub fn argument(py: Python<'_>, message: impl AsRef<str>) -> PyErr {
    raise(py, Kind::Argument, message.as_ref(), None)
}

/// Why a run gave no result.
pub enum Failure {
    /// The engine's error.
    Sim(SimError),
    /// A panic (a bug), with its message.
    Panic(String),
}

impl Failure {
    /// The run's error as the command line words it (`Built::run_failed`), at the place in the
    /// model file it names, if any.
    pub fn diagnostic(&self, built: &Built, file: &Path) -> Diagnostic {
        match self {
            Failure::Sim(e) => built.run_failed(e, file),
            Failure::Panic(m) => Diagnostic::file(file, m.clone()),
        }
    }

    /// As an exception: invalid options are the caller's arguments, the rest a failed run.
    pub fn to_py(&self, py: Python<'_>, built: &Built, file: &Path) -> PyErr {
        match self {
            Failure::Sim(e @ SimError::Options(_)) => argument(py, e.to_string()),
            _ => {
                let d = self.diagnostic(built, file);
                raise(py, Kind::Simulation, &d.report(), Some(&d))
            }
        }
    }
}

/// Runs `f`, turning a panic into a message instead of unwinding into Python.
pub fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).map_err(|payload| {
        format!(
            "internal error (please report it): {}",
            panic_message(payload.as_ref())
        )
    })
}

fn panic_message(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("a panic")
}
