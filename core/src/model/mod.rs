//! The modelling language, what components and users write: symbolic expressions
//! ([`expr`]), connectors ([`connector`]), hybrid conditions and transitions ([`hybrid`]),
//! parameters set by name ([`params`]), tables ([`table`]), identifiers ([`ids`]) and errors
//! ([`error`]); a [`Model`] is built by adding [`Component`]s through a [`Scope`].

mod component;
pub mod connector;
pub mod error;
pub mod expr;
mod graph;
pub mod hybrid;
pub mod ids;
pub mod params;
mod scope;
pub mod table;
pub(crate) mod walk;

pub use component::{Check, Component, Order, ParamRelation};
pub use graph::{
    split_path, ConnectorId, ConnectorInfo, DiscreteInfo, DiscreteKind, EnergyTerm, Equation,
    InstanceId, InstanceInfo, ModeSet, Model, ParamInfo, PowerKind, PowerTerm, Release, VarInfo,
    VarKind,
};
pub use scope::{ModeVar, Scope};
