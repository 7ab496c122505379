//! clutchwork-models: the paper's vehicle and test rig, their scenarios, strategies and
//! figures, and the reference examples of other tools.

pub mod benchmarks;
pub mod metrics;
pub mod msl;
pub mod paper;
pub mod plot;
pub mod reference;
