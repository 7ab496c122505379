//! Boolean blocks (MSL `Blocks.Logical`): comparisons of real signals with a threshold or
//! with each other, `And`, `Or`, `Not`, and a `Switch` between two real signals.
//!
//! Booleans are carried as 0 and 1. A comparison is a mode, `false` or `true`, changed by
//! an event where its input crosses the threshold (located as any zero crossing, so that a
//! clutch it engages engages at the crossing, not a step later); on the threshold the
//! comparison is judged by where the input is heading, as every level condition is. The
//! others are the exact arithmetic of 0 and 1, so they change where their inputs do.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Condition, Domain, Expr, ModelError, Relation, Scope};
use serde::{Deserialize, Serialize};

use crate::signals::SIGNAL;

/// The relation that holds exactly when `r` does not.
fn negation(r: Relation) -> Relation {
    match r {
        Relation::Gt => Relation::Le,
        Relation::Ge => Relation::Lt,
        Relation::Lt => Relation::Ge,
        Relation::Le => Relation::Gt,
    }
}

/// The boolean output `y` of `e r 0`: a mode `state` that turns `true` when the relation
/// comes to hold and back when it stops.
fn comparison(s: &mut Scope, e: Expr, r: Relation) -> Result<(), ModelError> {
    let y = s.output("y", Domain::Boolean)?;
    let state = s.modes("state", &["false", "true"], 0)?;
    let sym = r.symbol();
    s.transition(
        state,
        &[0],
        1,
        Condition::Holds(e.clone(), r),
        &format!("false -> true (u {sym} threshold)"),
    )?;
    s.transition(
        state,
        &[1],
        0,
        Condition::Holds(e, negation(r)),
        &format!("true -> false (not u {sym} threshold)"),
    )?;
    s.eq(y, state.select(vec![Expr::zero(), Expr::one()]))
}

/// A comparison of the input `u` with a threshold.
macro_rules! threshold_block {
    ($(#[$doc:meta])* $name:ident, $relation:expr) => {
        $(#[$doc])*
        #[derive(Clone, Debug, Default, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            /// The threshold.
            pub threshold: f64,
        }

        impl Component for $name {
            fn type_name(&self) -> &'static str {
                stringify!($name)
            }
            fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
                let threshold = s.param("threshold", self.threshold, SIGNAL, Check::Finite)?;
                let u = s.input("u", Domain::Real)?;
                comparison(s, u - threshold, $relation)
            }
        }
    };
}

threshold_block!(
    /// `y = u > threshold` (MSL `GreaterThreshold`).
    GreaterThreshold,
    Relation::Gt
);
threshold_block!(
    /// `y = u ≥ threshold` (MSL `GreaterEqualThreshold`).
    GreaterEqualThreshold,
    Relation::Ge
);
threshold_block!(
    /// `y = u < threshold` (MSL `LessThreshold`).
    LessThreshold,
    Relation::Lt
);
threshold_block!(
    /// `y = u ≤ threshold` (MSL `LessEqualThreshold`).
    LessEqualThreshold,
    Relation::Le
);

/// A comparison of the inputs `u1` and `u2`.
macro_rules! two_signal_block {
    ($(#[$doc:meta])* $name:ident, $relation:expr) => {
        $(#[$doc])*
        #[derive(Clone, Debug, Default, Serialize, Deserialize)]
        pub struct $name;

        impl Component for $name {
            fn type_name(&self) -> &'static str {
                stringify!($name)
            }
            fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
                let u1 = s.input("u1", Domain::Real)?;
                let u2 = s.input("u2", Domain::Real)?;
                comparison(s, u1 - u2, $relation)
            }
        }
    };
}

two_signal_block!(
    /// `y = u1 > u2` (MSL `Greater`).
    Greater,
    Relation::Gt
);
two_signal_block!(
    /// `y = u1 < u2` (MSL `Less`).
    Less,
    Relation::Lt
);

/// `y = u1 and u2` (MSL `And`): `u1·u2` of 0 and 1.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct And;

impl Component for And {
    fn type_name(&self) -> &'static str {
        "And"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let u1 = s.input("u1", Domain::Boolean)?;
        let u2 = s.input("u2", Domain::Boolean)?;
        let y = s.output("y", Domain::Boolean)?;
        s.eq(y, u1 * u2)
    }
}

/// `y = u1 or u2` (MSL `Or`): `max(u1, u2)` of 0 and 1.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Or;

impl Component for Or {
    fn type_name(&self) -> &'static str {
        "Or"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let u1 = s.input("u1", Domain::Boolean)?;
        let u2 = s.input("u2", Domain::Boolean)?;
        let y = s.output("y", Domain::Boolean)?;
        s.eq(y, u1.max(u2))
    }
}

/// `y = not u` (MSL `Not`): `1 − u` of 0 and 1.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Not;

impl Component for Not {
    fn type_name(&self) -> &'static str {
        "Not"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let u = s.input("u", Domain::Boolean)?;
        let y = s.output("y", Domain::Boolean)?;
        s.eq(y, Expr::one() - u)
    }
}

/// `y = if u2 then u1 else u3` (MSL `Switch`), as `u2·u1 + (1 − u2)·u3`: exactly the chosen
/// input for a boolean of 0 or 1. Both inputs are evaluated, so the one not chosen must be
/// finite too (a division by a signal at zero stops the run even while not chosen).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Switch;

impl Component for Switch {
    fn type_name(&self) -> &'static str {
        "Switch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let u1 = s.input("u1", Domain::Real)?;
        let u2 = s.input("u2", Domain::Boolean)?;
        let u3 = s.input("u3", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, &u2 * u1 + (Expr::one() - u2) * u3)
    }
}
