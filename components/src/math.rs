//! Mathematical blocks on real signals (MSL `Blocks.Math` and `Blocks.Nonlinear`): products,
//! quotients, absolute values, signs, the smaller and larger of two signals, a dead zone, a
//! table lookup (MSL `Blocks.Tables`). Each is an algebraic equation of its inputs, without
//! a state.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Domain, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::signals::SIGNAL;

/// The inputs `u1`, `u2` and output `y` of a block of two real signals, and `y = f(u1, u2)`.
fn two_inputs(s: &mut Scope, f: impl FnOnce(Expr, Expr) -> Expr) -> Result<(), ModelError> {
    let u1 = s.input("u1", Domain::Real)?;
    let u2 = s.input("u2", Domain::Real)?;
    let y = s.output("y", Domain::Real)?;
    s.eq(y, f(u1, u2))
}

/// The input `u` and output `y` of a block of one real signal, and `y = f(u)`.
fn one_input(s: &mut Scope, f: impl FnOnce(Expr) -> Expr) -> Result<(), ModelError> {
    let u = s.input("u", Domain::Real)?;
    let y = s.output("y", Domain::Real)?;
    s.eq(y, f(u))
}

/// `y = u1·u2` (MSL `Product`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Product;

impl Component for Product {
    fn type_name(&self) -> &'static str {
        "Product"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        two_inputs(s, |u1, u2| u1 * u2)
    }
}

/// `y = u1/u2` (MSL `Division`). A divisor that reaches zero makes `y` infinite, and the run
/// stops there with the block named.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Division;

impl Component for Division {
    fn type_name(&self) -> &'static str {
        "Division"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        two_inputs(s, |u1, u2| u1 / u2)
    }
}

/// `y = |u|` (MSL `Abs`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Abs;

impl Component for Abs {
    fn type_name(&self) -> &'static str {
        "Abs"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        one_input(s, |u| u.abs())
    }
}

/// `y = sign(u)`: 1 for `u > 0`, −1 for `u < 0`, 0 at 0 (MSL `Sign`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Sign;

impl Component for Sign {
    fn type_name(&self) -> &'static str {
        "Sign"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        one_input(s, |u| u.sign())
    }
}

/// `y = min(u1, u2)` (MSL `Min`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Min;

impl Component for Min {
    fn type_name(&self) -> &'static str {
        "Min"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        two_inputs(s, |u1, u2| u1.min(u2))
    }
}

/// `y = max(u1, u2)` (MSL `Max`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Max;

impl Component for Max {
    fn type_name(&self) -> &'static str {
        "Max"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        two_inputs(s, |u1, u2| u1.max(u2))
    }
}

/// A dead zone (MSL `DeadZone`): `y = 0` inside `[u_min, u_max]`, else the input's distance
/// beyond the band, `y = u − u_max` above it and `y = u − u_min` below; `u_min ≤ u_max`,
/// checked on every change of either.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeadZone {
    /// The band's upper end.
    pub u_max: f64,
    /// The band's lower end.
    pub u_min: f64,
}

impl Default for DeadZone {
    /// The band `[−1, 1]`.
    fn default() -> Self {
        DeadZone {
            u_max: 1.0,
            u_min: -1.0,
        }
    }
}

impl Component for DeadZone {
    fn type_name(&self) -> &'static str {
        "DeadZone"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let hi = s.param("u_max", self.u_max, SIGNAL, Check::Finite)?;
        let lo = s.param("u_min", self.u_min, SIGNAL, Check::Finite)?;
        s.require("u_min", Order::AtMost, "u_max")?;
        one_input(s, |u| &u - u.clamp(lo, hi))
    }
}

/// A table lookup `y = f(u)` (MSL `CombiTable1Ds` with one column): linear between the
/// points `(inputs[i], values[i])`, held at the end values outside them (clamping).
/// `inputs` must increase strictly (a jump in `y` at a value of `u` would be a
/// discontinuity without an event). The breakpoints are not events: `y` has kinks there.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LookupTable {
    /// The input values of the points, increasing.
    pub inputs: Vec<f64>,
    /// The output at each point.
    pub values: Vec<f64>,
}

impl Default for LookupTable {
    /// `y = u` on `[0, 1]`, held outside.
    fn default() -> Self {
        LookupTable {
            inputs: vec![0.0, 1.0],
            values: vec![0.0, 1.0],
        }
    }
}

impl Component for LookupTable {
    fn type_name(&self) -> &'static str {
        "LookupTable"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("inputs", SIGNAL), ("values", SIGNAL)]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        if let Some(i) = (1..self.inputs.len()).find(|&i| self.inputs[i] <= self.inputs[i - 1]) {
            return Err(ModelError::InvalidParameter {
                component: s.path(),
                parameter: format!("inputs[{i}]"),
                value: self.inputs[i],
                reason: format!(
                    "the inputs must increase, and inputs[{}] = {}",
                    i - 1,
                    self.inputs[i - 1]
                ),
            });
        }
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        let f = s.table("table", u, self.inputs.clone(), self.values.clone())?;
        s.eq(y, f)
    }
}
