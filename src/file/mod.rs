//! Model files: drivetrains composed from the component library without writing Rust.
//!
//! A model file is TOML (or the same schema in JSON, by the extension `.json`):
//!
//! ```toml
//! name = "lockup"                       # the model's name (default: the file's stem)
//!
//! [components]                          # instances by library type (`clutchwork list`)
//! motor = { type = "Inertia", J = 0.5, w0 = "30 rpm" }   # SI, or a quantity with a unit
//! clutch = { type = "IdealClutch" }
//! command = { type = "BooleanSchedule", times = ["1 s"] }
//! wheel = { type = "Inertia", J = "90 kg.m2" }
//!
//! [connections]                         # or a list of pairs: [["a.x", "b.y"], …]
//! "motor.flange_b" = "clutch.flange_a"
//! "clutch.flange_b" = "wheel.flange_a"  # a list connects one connector to several
//! "command.y" = "clutch.engaged"
//!
//! [include.front]                       # another file as a subsystem named `front`
//! file = "axle.toml"                    # relative to this file
//! set = { "brake.fn_max" = "2 kN" }     # its components' keys, changed (the outermost
//!                                       # setting wins: --set, then the including file)
//!
//! [expose]                              # connectors offered to a file including this one
//! shaft = "wheel.flange_b"
//!
//! [initial]                             # a variable whose start value is a parameter
//! "wheel.w" = "0 rad/s"
//!
//! [simulation]
//! stop = "2 s"                          # also: start, rtol, atol, solver, interval, times,
//! interval = "10 ms"                    # events_only, max_step, and the run's limits:
//! record = ["motor.w", "wheel.w"]       # every variable if not given
//! max_values = 1e7                      # the output budget (samples x variables); also
//!                                       # max_steps, max_events, max_event_iterations,
//!                                       # zeno_events, zeno_window, threads (of a sweep)
//! ```
//!
//! A component's keys are its type's fields (a friction law is a nested table,
//! `law = { stribeck = { static = 18, kinetic = 6, w_s = 0.5 } }`); every key has a
//! default, so a table states only what differs. Numbers are SI; a string such as
//! `"30 rpm"` is a quantity, converted to SI and checked against the unit of what it sets
//! ([`units`] lists the units). Every error names the file, line and column at fault.
//!
//! The reader is bounded ([`source`], [`read`]): only regular files, at most
//! [`source::MAX_TEXT_BYTES`] of text for a file and its includes, at most
//! [`read::MAX_PARTS`] components and includes and [`read::MAX_INCLUDE_DEPTH`] levels of
//! includes. Before a run, [`preflight`] checks its output budget and its signals.

pub mod build;
pub mod de;
pub mod docs;
pub mod error;
pub mod library;
pub mod node;
pub mod params;
pub mod preflight;
pub mod read;
pub mod run_report;
pub mod source;
pub mod units;

pub use build::{build, Built};
pub use error::Diagnostic;
pub use read::{load, Loaded, Override};

use std::path::Path;

/// Reads, resolves and builds the model file `path` with `overrides` applied.
pub fn open(path: &Path, overrides: Vec<Override>) -> Result<Built, Diagnostic> {
    build(&load(path, overrides)?)
}

/// Reads and builds a model given as text (as if from `path`, which picks the format and
/// anchors includes), compiles its initial mode and checks its run before it starts
/// ([`Built::preflight`], whose warnings join the built model's): every check short of a
/// run.
pub fn check_text(path: &Path, text: String) -> Result<Built, Diagnostic> {
    let mut built = build(&read::load_str(path, text, Vec::new())?)?;
    compile_initial(&built, path)?;
    let params = built.system.model().param_values();
    let warnings = built.preflight(path, &built.options, &params)?;
    built.warnings.extend(warnings);
    Ok(built)
}

/// Compiles the initial mode of a model built from `path`: that it is structurally sound
/// where a run starts.
pub fn compile_initial(built: &Built, path: &Path) -> Result<(), Diagnostic> {
    let sys = &built.system;
    sys.mode(&sys.initial_discretes(built.options.start))
        .map(|_| ())
        .map_err(|e| built.places.diagnose(&e, path, None))
}
