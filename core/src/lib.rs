//! clutchwork-core: the modelling language of clutchwork.
//!
//! Components state symbolic equations ([`expr`]) on connectors ([`connector`]) inside a
//! [`model::Model`] graph. For each discrete mode the model is flattened ([`flatten`]),
//! checked structurally ([`structure`]), solved block by block into an explicit ODE over its
//! states ([`causal`]) and compiled to allocation-free tapes ([`tape`], [`mode`]). Entering a
//! mode with new kinematic constraints applies the impulse equations ([`impulse`]). A
//! [`system::HybridSystem`] bundles all of this for an integrator; no time integration
//! happens here.

pub mod blocks;
pub mod causal;
pub mod connector;
#[cfg(feature = "dae")]
pub mod dae;
pub mod diff;
pub mod dump;
pub mod error;
pub mod eval;
pub mod expr;
pub mod flatten;
pub mod hybrid;
pub mod ids;
pub mod impulse;
pub mod ledger;
pub mod linalg;
pub mod mode;
pub mod model;
pub mod params;
pub mod structure;
pub mod system;
pub mod table;
pub mod tape;
mod walk;

pub use connector::{Causality, Domain, Flange, Port};
pub use error::ModelError;
pub use expr::{der, Expr};
pub use hybrid::{Condition, Direction, Relation};
pub use ids::{DiscreteId, ParamId, VarId};
pub use model::{Check, Component, ModeVar, Model, Order, Scope};
pub use params::Params;
pub use system::HybridSystem;
