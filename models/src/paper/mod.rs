//! The paper's models: the simulated in-wheel EV (Table 1) and the laboratory test rig
//! (Table 2), built from the component library, with their direct and clutch starts, the
//! variable-idle-speed strategy, and the paper's metrics.

pub mod claims;
pub mod figures;
pub mod params;
pub mod rig;
pub mod run;
mod starting;
pub mod strategy;
pub mod study;
pub mod vehicle;
