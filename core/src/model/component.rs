//! What a component is and what it declares about its parameters: the [`Component`] trait,
//! the range a parameter must lie in ([`Check`]) and the order two parameters keep
//! ([`ParamRelation`]).

use crate::model::error::ModelError;
use crate::model::ids::ParamId;
use crate::model::Scope;

/// A reusable model element: a function of its parameters that states equations on its
/// connectors (the library's components, and subsystems made of components).
pub trait Component {
    /// The library type name, e.g. `"Inertia"`.
    fn type_name(&self) -> &'static str;
    /// States the component's parameters, connectors, variables, equations, modes and
    /// sub-components.
    fn build(&self, s: &mut Scope) -> Result<(), ModelError>;
    /// The units of its settings that declare no parameter of their own name (a machine's
    /// ratings, a schedule's times), as `(field, unit)`: what a model file checks a quantity
    /// written for that field against. A setting that declares a parameter of its name has
    /// that parameter's unit, and needs no entry.
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[]
    }
}

/// A boxed component is one, so that components of different types can be listed together
/// (`Vec<(&str, Box<dyn Component>)>`) and added in a loop.
impl<C: Component + ?Sized> Component for Box<C> {
    fn type_name(&self) -> &'static str {
        (**self).type_name()
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        (**self).build(s)
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        (**self).key_units()
    }
}

/// The range a parameter value must lie in. Every check also requires a finite value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Check {
    /// Any finite value.
    Finite,
    /// `> 0`.
    Positive,
    /// `≥ 0`.
    NonNegative,
    /// `< 0`.
    Negative,
    /// `≠ 0` (a ratio whose sign means a direction).
    NonZero,
    /// `≥ bound`.
    AtLeast(f64),
    /// `≤ bound`.
    AtMost(f64),
    /// Within `[lo, hi]`.
    Within(f64, f64),
}

impl Check {
    /// `None` if `v` passes, else what it must satisfy.
    pub fn violation(self, v: f64) -> Option<String> {
        if !v.is_finite() {
            return Some("it must be a finite number".into());
        }
        match self {
            Check::Finite => None,
            Check::Positive => (v <= 0.0).then(|| "it must be positive".into()),
            Check::NonNegative => (v < 0.0).then(|| "it must not be negative".into()),
            Check::Negative => (v >= 0.0).then(|| "it must be negative".into()),
            Check::NonZero => (v == 0.0).then(|| "it must not be zero".into()),
            Check::AtLeast(b) => (v < b).then(|| format!("it must be at least {b}")),
            Check::AtMost(b) => (v > b).then(|| format!("it must be at most {b}")),
            Check::Within(lo, hi) => {
                (v < lo || v > hi).then(|| format!("it must lie within [{lo}, {hi}]"))
            }
        }
    }
}

/// How a parameter must compare with another parameter of its component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// `≥` the other.
    AtLeast,
    /// `≤` the other.
    AtMost,
    /// `<` the other.
    Below,
}

impl Order {
    pub(super) fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Order::AtLeast => a >= b,
            Order::AtMost => a <= b,
            Order::Below => a < b,
        }
    }

    pub(super) fn words(self) -> &'static str {
        match self {
            Order::AtLeast => "at least",
            Order::AtMost => "at most",
            Order::Below => "below",
        }
    }
}

/// A relation two parameters keep whatever values they are given (a static friction
/// coefficient at least the kinetic one, a limiter's `min` at most its `max`): checked when it
/// is stated and on every later change of either (`Model::set_param`, a run's or a sweep's
/// values), so that a `--set` or `--vary` cannot break what the component's build checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamRelation {
    /// The parameter constrained.
    pub param: ParamId,
    /// How it compares with `other`.
    pub order: Order,
    /// The parameter it is compared with.
    pub other: ParamId,
}
