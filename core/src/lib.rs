//! clutchwork-core: the modelling language of clutchwork and its compiler.
//!
//! Two halves. [`model`] is what components and users write: symbolic equations
//! ([`model::expr`]) on connectors ([`model::connector`]) inside a [`Model`] graph, built by
//! adding [`Component`]s through a [`Scope`]. [`compile`] turns a model into what an
//! integrator runs: for each discrete mode it flattens the model, checks it structurally,
//! solves it block by block into an explicit ODE over its states and compiles it to
//! allocation-free tapes; entering a mode with new kinematic constraints applies the impulse
//! equations. A [`HybridSystem`] ([`system`]) bundles all of this for an integrator; no time
//! integration happens here.

pub mod compile;
#[cfg(feature = "inspect")]
pub mod inspect;
pub mod model;
pub mod system;

pub use model::connector::{Causality, Domain, Flange, Port};
pub use model::error::ModelError;
pub use model::expr::{der, Expr};
pub use model::hybrid::{Condition, Direction, Relation};
pub use model::ids::{DiscreteId, ParamId, VarId};
pub use model::params::Params;
pub use model::{Check, Component, ModeVar, Model, Order, Scope};
pub use system::HybridSystem;
