//! Connector domains and the handles components use to state equations on their connectors.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::model::expr::Expr;

/// The physical domain of a connector, which fixes its across and through variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Domain {
    /// Rotational flange: angular velocity `w` (across), torque `tau` (through).
    Rotational,
    /// Translational flange: velocity `v` (across), force `f` (through).
    Translational,
    /// Electrical pin: potential `v` (across), current `i` (through).
    Electrical,
    /// Heat port: temperature `T` (across), heat flow `Q_flow` (through). Unlike the others
    /// its through variable is itself a power: a port takes in `Q_flow`, not `T·Q_flow`.
    Thermal,
    /// A causal real signal (input or output).
    Real,
    /// A causal boolean signal, carried as 0 or 1.
    Boolean,
}

impl Domain {
    /// The names of the across and through variables, or the signal's name.
    pub fn variable_names(self) -> (&'static str, Option<&'static str>) {
        match self {
            Domain::Rotational => ("w", Some("tau")),
            Domain::Translational => ("v", Some("f")),
            Domain::Electrical => ("v", Some("i")),
            Domain::Thermal => ("T", Some("Q_flow")),
            Domain::Real | Domain::Boolean => ("u", None),
        }
    }

    /// The units of the across and through variables.
    pub fn units(self) -> (&'static str, &'static str) {
        match self {
            Domain::Rotational => ("rad/s", "N.m"),
            Domain::Translational => ("m/s", "N"),
            Domain::Electrical => ("V", "A"),
            Domain::Thermal => ("K", "W"),
            Domain::Real | Domain::Boolean => ("1", ""),
        }
    }

    /// Whether this is a causal signal domain.
    pub fn is_signal(self) -> bool {
        matches!(self, Domain::Real | Domain::Boolean)
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Domain::Rotational => "rotational flange",
            Domain::Translational => "translational flange",
            Domain::Electrical => "electrical pin",
            Domain::Thermal => "heat port",
            Domain::Real => "real signal",
            Domain::Boolean => "boolean signal",
        };
        f.write_str(s)
    }
}

/// The direction of a causal signal connector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Causality {
    /// An acausal (physical) connector.
    Acausal,
    /// A signal read by the component.
    Input,
    /// A signal computed by the component.
    Output,
}

/// A physical connector as seen by the component declaring it.
#[derive(Clone, Debug)]
pub struct Port {
    /// The across variable (`w`, `v`).
    pub across: Expr,
    /// The through variable (`tau`, `f`, `i`), positive into the component.
    pub through: Expr,
}

/// A rotational flange: angular velocity and torque (positive into the component).
pub type Flange = Port;

impl Port {
    /// The angular velocity (or velocity, or potential).
    pub fn w(&self) -> &Expr {
        &self.across
    }
    /// The velocity of a translational flange.
    pub fn v(&self) -> &Expr {
        &self.across
    }
    /// The torque into the component.
    pub fn tau(&self) -> &Expr {
        &self.through
    }
    /// The force into the component.
    pub fn f(&self) -> &Expr {
        &self.through
    }
    /// The current into the component.
    pub fn i(&self) -> &Expr {
        &self.through
    }
    /// The temperature of a heat port.
    pub fn temperature(&self) -> &Expr {
        &self.across
    }
    /// The heat flow into the component.
    pub fn heat_flow(&self) -> &Expr {
        &self.through
    }
}
