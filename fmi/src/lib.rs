//! The shared library inside every FMU that `clutchwork fmu` exports: the FMI 2.0 and 3.0
//! Co-Simulation C API over clutchwork's own engine. An instance reads its model file from
//! the FMU's resources, builds it and runs it in a [`clutchwork::solvers::Session`], which
//! takes every event, impulse and mode change inside `doStep` as a whole run does.
//!
//! Every exported function checks its instance and pointers, answers a call it cannot take
//! with `fmiError` and a message to the importer's logger, and catches any panic: nothing
//! reaches the importer but a status.

mod call;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod log;
