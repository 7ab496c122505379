//! Continuous blocks on real signals (MSL `Blocks.Continuous`): an integrator, a first-order
//! lag and a filtered derivative. Each has one state, started at the value its keys give.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, ModelError, Scope};
use serde::{Deserialize, Serialize};

use crate::signals::SIGNAL;

/// `der(y) = k·u`, `y(0) = y_start` (MSL `Integrator`, without reset or limits).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Integrator {
    /// The gain (per second).
    pub k: f64,
    /// The output at the start.
    pub y_start: f64,
}

impl Default for Integrator {
    /// `k = 1`, starting at 0.
    fn default() -> Self {
        Integrator {
            k: 1.0,
            y_start: 0.0,
        }
    }
}

impl Component for Integrator {
    fn type_name(&self) -> &'static str {
        "Integrator"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let y0 = s.param("y_start", self.y_start, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.set_start(&y, y0)?;
        s.eq(der(&y), k * u)
    }
}

/// A first-order lag (MSL `FirstOrder`): `T·der(y) + y = k·u`, `y(0) = y_start`; the time
/// constant `T` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FirstOrder {
    /// The gain.
    pub k: f64,
    /// The time constant (s).
    pub t: f64,
    /// The output at the start.
    pub y_start: f64,
}

impl Default for FirstOrder {
    /// `k = 1`, `T = 1 s`, starting at 0.
    fn default() -> Self {
        FirstOrder {
            k: 1.0,
            t: 1.0,
            y_start: 0.0,
        }
    }
}

impl Component for FirstOrder {
    fn type_name(&self) -> &'static str {
        "FirstOrder"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let t = s.param("t", self.t, "s", Check::Positive)?;
        let y0 = s.param("y_start", self.y_start, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.set_start(&y, y0)?;
        s.eq(der(&y), (k * u - &y) / t)
    }
}

/// A filtered derivative (MSL `Derivative`): `y = k·(u − x)/T` with `T·der(x) = u − x`,
/// `x(0) = x_start`: the derivative of `u` seen through a first-order lag of time constant
/// `T` (positive), `y → k·der(u)` as `T → 0`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Derivative {
    /// The gain.
    pub k: f64,
    /// The filter's time constant (s).
    pub t: f64,
    /// The filter's state at the start (the input's value there gives `y(0) = 0`).
    pub x_start: f64,
}

impl Default for Derivative {
    /// `k = 1`, `T = 0.01 s`, starting at 0.
    fn default() -> Self {
        Derivative {
            k: 1.0,
            t: 0.01,
            x_start: 0.0,
        }
    }
}

impl Component for Derivative {
    fn type_name(&self) -> &'static str {
        "Derivative"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let t = s.param("t", self.t, "s", Check::Positive)?;
        let x0 = s.param("x_start", self.x_start, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        let x = s.var_start("x", SIGNAL, x0)?;
        s.eq(der(&x), (&u - &x) / &t)?;
        s.eq(y, k * (u - x) / t)
    }
}
