//! clutchwork-solvers: the hybrid simulation engine.
//!
//! A [`clutchwork_core::HybridSystem`] is integrated mode by mode with diffsol (BDF by
//! default, ESDIRK34 or TR-BDF2 on request) using each mode's exact Jacobian. Guards are
//! watched after every step and their crossings located on the dense output; time events
//! are hit exactly. At each event the transitions fire, the event iteration runs to a fixed
//! point, impulses restore new kinematic constraints, and the integrator restarts.

pub mod diagnosis;
pub mod engine;
pub mod equations;
pub mod error;
pub mod events;
pub mod ledger;
pub mod options;
mod phase;
mod probe;
mod recorder;
pub mod results;
pub mod session;
mod watch;

pub use engine::{simulate, simulate_streaming, simulate_with};
pub use error::SimError;
pub use ledger::{ComponentEnergy, EnergyLedger};
pub use options::{LinearSolver, Method, OutputGrid, SimOptions};
pub use results::{
    interpolate, write_csv_header, write_csv_row, EventKind, EventRecord, Samples, SimResult,
    Stats, TransitionRecord,
};
pub use session::Session;
