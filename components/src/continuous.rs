//! Continuous blocks on real signals (MSL `Blocks.Continuous` and `Blocks.Nonlinear`): an
//! integrator with an optional reset, one held within limits, a first-order lag, a filtered
//! derivative and a slew-rate limiter. Each has one state, started at the value its keys give.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Condition, Domain, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::signals::SIGNAL;

/// The optional reset of an integrator (MSL `use_reset`, `use_set`): with `use_reset` a
/// boolean input `reset` whose rise sets `y` back to `y_start`, or with `use_set` too to
/// the real input `set`. A mode `reset_edge` (`low`, `high`) follows the input so that its
/// rise is an event wherever it comes from (a schedule's time event, a comparison's state
/// event); an input already true at the start sets `y` there.
fn reset(
    s: &mut Scope,
    y: &Expr,
    y_start: Expr,
    use_reset: bool,
    use_set: bool,
) -> Result<(), ModelError> {
    if !use_reset {
        if use_set {
            return Err(ModelError::InvalidParameter {
                component: s.path(),
                parameter: "use_set".into(),
                value: 1.0,
                reason: "a set value needs use_reset = true".into(),
            });
        }
        return Ok(());
    }
    let reset = s.input("reset", Domain::Boolean)?;
    let value = if use_set {
        s.input("set", Domain::Real)?
    } else {
        y_start
    };
    let edge = s.modes("reset_edge", &["low", "high"], 0)?;
    s.transition_with_reinit(
        edge,
        &[0],
        1,
        Condition::gt(&reset - 0.5),
        vec![(y.clone(), value)],
        "low -> high (reset)",
    )?;
    s.transition(edge, &[1], 0, Condition::le(reset - 0.5), "high -> low")
}

/// `der(y) = k·u`, `y(0) = y_start` (MSL `Integrator`), with an optional reset (keys
/// `use_reset`, `use_set`: see the inputs `reset` and `set` below).
///
/// With `use_reset`, a boolean input `reset` sets `y` to `y_start` where it rises; with
/// `use_set` too, to the real input `set`'s value just before. An input already true at the
/// start sets `y` there.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Integrator {
    /// The gain (per second).
    pub k: f64,
    /// The output at the start.
    pub y_start: f64,
    /// Whether the block has the boolean input `reset`.
    pub use_reset: bool,
    /// Whether a reset sets `y` to the input `set` (else to `y_start`).
    pub use_set: bool,
}

impl Default for Integrator {
    /// `k = 1`, starting at 0, without reset.
    fn default() -> Self {
        Integrator {
            k: 1.0,
            y_start: 0.0,
            use_reset: false,
            use_set: false,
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
        s.set_start(&y, y0.clone())?;
        reset(s, &y, y0, self.use_reset, self.use_set)?;
        s.eq(der(&y), k * u)
    }
}

/// An integrator held within `[y_min, y_max]` (MSL `LimIntegrator`): `der(y) = k·u` inside,
/// `der(y) = 0` at a limit while `k·u` pushes against it; `y_min < y_max`. A mode `limit`
/// (`free`, `upper`, `lower`) says which: `y` reaching a limit (a state event) holds it
/// there exactly, and `k·u` turning back, or a reset moving `y` off it, frees it. A start
/// value outside the limits is held at the nearer one from the start. Reset as
/// [`Integrator`]'s (a set value beyond a limit is held at the limit).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimIntegrator {
    /// The gain (per second).
    pub k: f64,
    /// The upper limit.
    pub y_max: f64,
    /// The lower limit.
    pub y_min: f64,
    /// The output at the start.
    pub y_start: f64,
    /// Whether the block has the boolean input `reset`.
    pub use_reset: bool,
    /// Whether a reset sets `y` to the input `set` (else to `y_start`).
    pub use_set: bool,
}

impl Default for LimIntegrator {
    /// `k = 1`, within `[−1, 1]`, starting at 0, without reset.
    fn default() -> Self {
        LimIntegrator {
            k: 1.0,
            y_max: 1.0,
            y_min: -1.0,
            y_start: 0.0,
            use_reset: false,
            use_set: false,
        }
    }
}

impl Component for LimIntegrator {
    fn type_name(&self) -> &'static str {
        "LimIntegrator"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let hi = s.param("y_max", self.y_max, SIGNAL, Check::Finite)?;
        let lo = s.param("y_min", self.y_min, SIGNAL, Check::Finite)?;
        s.require("y_min", Order::Below, "y_max")?;
        let y0 = s.param("y_start", self.y_start, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.set_start(&y, y0.clone())?;
        reset(s, &y, y0, self.use_reset, self.use_set)?;
        let push = k * u;
        let limit = s.modes("limit", &["free", "upper", "lower"], 0)?;
        let (free, upper, lower) = (0, 1, 2);
        s.transition_with_reinit(
            limit,
            &[free],
            upper,
            Condition::ge(&y - &hi),
            vec![(y.clone(), hi.clone())],
            "free -> upper (y reaches y_max)",
        )?;
        s.transition_with_reinit(
            limit,
            &[free],
            lower,
            Condition::le(&y - &lo),
            vec![(y.clone(), lo.clone())],
            "free -> lower (y reaches y_min)",
        )?;
        s.transition(
            limit,
            &[upper],
            free,
            Condition::Any(vec![Condition::lt(&push), Condition::lt(&y - hi)]),
            "upper -> free (k·u turns down)",
        )?;
        s.transition(
            limit,
            &[lower],
            free,
            Condition::Any(vec![Condition::gt(&push), Condition::gt(&y - lo)]),
            "lower -> free (k·u turns up)",
        )?;
        s.eq(
            der(&y),
            limit.select(vec![push, Expr::zero(), Expr::zero()]),
        )
    }
}

/// A slew-rate limiter (MSL `SlewRateLimiter`): `y` follows `u` with
/// `der(y) = clamp((u − y)/td, falling, rising)`, `y(0) = y_start`: as fast as a first-order
/// lag of time constant `td` (positive, small) where `u` moves slower than the limits,
/// at the limiting rate where it moves faster; `falling < 0 < rising`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlewRateLimiter {
    /// The largest rate of rise (the signal's unit per second), positive.
    pub rising: f64,
    /// The largest rate of fall (the signal's unit per second), negative.
    pub falling: f64,
    /// The time constant of following `u` within the limits (s).
    pub td: f64,
    /// The output at the start.
    pub y_start: f64,
}

impl Default for SlewRateLimiter {
    /// Rates of ±1 per second, `td = 1 ms`, starting at 0 (the Modelica library's default).
    fn default() -> Self {
        SlewRateLimiter {
            rising: 1.0,
            falling: -1.0,
            td: 1e-3,
            y_start: 0.0,
        }
    }
}

impl Component for SlewRateLimiter {
    fn type_name(&self) -> &'static str {
        "SlewRateLimiter"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let rising = s.param("rising", self.rising, SIGNAL, Check::Positive)?;
        let falling = s.param("falling", self.falling, SIGNAL, Check::Negative)?;
        let td = s.param("td", self.td, "s", Check::Positive)?;
        let y0 = s.param("y_start", self.y_start, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.set_start(&y, y0)?;
        s.eq(der(&y), ((u - &y) / td).clamp(falling, rising))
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
