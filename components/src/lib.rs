//! clutchwork-components: the acausal component library.
//!
//! Every component is a plain struct of its parameters implementing
//! [`clutchwork_core::Component`]; its doc comment states its equations, sign conventions,
//! modes and guards. Parameters are checked when the component is added to a model, and a
//! bad value is reported with the component's path and the parameter's name.

pub mod continuous;
pub mod controllers;
pub mod electrical;
pub mod friction;
mod interfaces;
pub mod logical;
pub mod math;
pub mod periodic;
pub mod rotational;
pub mod signals;
pub mod thermal;
pub mod translational;
pub mod tyre;
pub mod vehicle;

/// Standard gravity (m/s², Modelica's `g_n`): the library's one value of `g`, the default of
/// every component that weighs something.
pub const G_N: f64 = 9.80665;
