#![doc = include_str!("../README.md")]

pub mod cli;
pub mod file;
pub mod fmu;
pub mod metric;
pub mod prelude;

pub use clutchwork_components as components;
pub use clutchwork_core as modeling;
pub use clutchwork_models as models;
pub use clutchwork_solvers as solvers;
