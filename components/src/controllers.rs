//! Simple controllers: a limited PI with anti-windup, an idle-speed controller built on it,
//! and a drive's torque and power limits.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::signals::SIGNAL;

/// A PI controller with output limits and back-calculation anti-windup.
///
/// Inputs `u_s` (set-point) and `u_m` (measurement), output `y`; internal `e` (error),
/// `x` (integral part, a state), `v` (unlimited output):
///
/// - `e = u_s − u_m`, `v = kp·e + x`, `y = clamp(v, y_min, y_max)`,
/// - `der(x) = (kp/ti)·e + (y − v)/ti`, `x(0) = y0`.
///
/// Unlimited (`y = v`) this is `kp·(e + ∫e/ti)`. Saturated, the back-calculation term with
/// tracking time equal to `ti` cancels the error term: `der(x) = (y_lim − x)/ti`, so the
/// integral relaxes towards the active limit instead of integrating the error (it cannot wind
/// up past the limit), and the output leaves the limit at the latest when the error changes
/// sign. The limit is a continuous clamp: no events.
///
/// `kp` and `ti` must be positive, `y_min < y_max`, and `y0` within `[y_min, y_max]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PI {
    /// Proportional gain.
    pub kp: f64,
    /// Integral time (s).
    pub ti: f64,
    /// Lower output limit.
    pub y_min: f64,
    /// Upper output limit.
    pub y_max: f64,
    /// Initial integral part (the output at the start when the error is zero).
    pub y0: f64,
}

impl Default for PI {
    /// `kp = 1`, `ti = 1 s`, output within `[−1, 1]`, starting at 0.
    fn default() -> Self {
        PI {
            kp: 1.0,
            ti: 1.0,
            y_min: -1.0,
            y_max: 1.0,
            y0: 0.0,
        }
    }
}

/// The parameters of the limited PI law, as expressions.
struct PiLaw {
    kp: Expr,
    ti: Expr,
    lo: Expr,
    hi: Expr,
    y0: Expr,
}

impl PiLaw {
    /// States the law of [`PI`] for the error `error` and the output `y`, declaring `e`, `x`
    /// (from `y0`) and `v`.
    fn state(self, s: &mut Scope, error: Expr, y: &Expr) -> Result<(), ModelError> {
        let e = s.var("e", "1")?;
        let x = s.var_start("x", "1", self.y0)?;
        let v = s.var("v", "1")?;
        s.eq(&e, error)?;
        s.eq(&v, &self.kp * &e + &x)?;
        s.eq(y, v.clamp(self.lo, self.hi))?;
        s.eq(der(&x), (self.kp * &e + y - &v) / self.ti)
    }
}

impl Component for PI {
    fn type_name(&self) -> &'static str {
        "PI"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let kp = s.param("kp", self.kp, SIGNAL, Check::Positive)?;
        let ti = s.param("ti", self.ti, "s", Check::Positive)?;
        let lo = s.param("y_min", self.y_min, SIGNAL, Check::Finite)?;
        let hi = s.param("y_max", self.y_max, SIGNAL, Check::Finite)?;
        s.require("y_min", Order::Below, "y_max")?;
        let y0 = s.param("y0", self.y0, SIGNAL, Check::Finite)?;
        s.require("y0", Order::AtLeast, "y_min")?;
        s.require("y0", Order::AtMost, "y_max")?;
        let u_s = s.input("u_s", Domain::Real)?;
        let u_m = s.input("u_m", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        PiLaw { kp, ti, lo, hi, y0 }.state(s, u_s - u_m, &y)
    }
}

/// Holds a motor at the speed set-point `w_set` with its armature voltage: input `w`
/// (measured speed, rad/s), output `u` (voltage command, V) limited to `[0, u_max]`.
///
/// The law of [`PI`] with limits `[0, u_max]`, starting from 0 V: `e = w_set − w`,
/// `v = kp·e + x`, `u = clamp(v, 0, u_max)`, `der(x) = (kp·e + u − v)/ti`, `x(0) = 0`, with the
/// anti-windup described there. Connect `u` to a [`VoltageSource`]'s `v` and `w` to a
/// [`SpeedSensor`] on the motor shaft; with the clutch open the motor then idles at `w_set`.
/// A pole-zero cancelling choice for a DC machine of resistance R, inertia J and constant k is
/// `ti = R·J/k²` (its mechanical time constant), giving a closed-loop time constant
/// `≈ ti·k/kp`. `w_set` must not be negative; `kp`, `ti`, `u_max` must be positive.
///
/// [`VoltageSource`]: crate::electrical::VoltageSource
/// [`SpeedSensor`]: crate::rotational::SpeedSensor
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdleSpeedController {
    /// Speed set-point ω0 (rad/s).
    pub w_set: f64,
    /// Proportional gain (V·s/rad).
    pub kp: f64,
    /// Integral time (s).
    pub ti: f64,
    /// Largest voltage command (V).
    pub u_max: f64,
}

impl Default for IdleSpeedController {
    /// Idling at 30 r/min (π rad/s) with `kp = 1 V·s/rad`, `ti = 0.1 s`, `u_max = 60 V`.
    fn default() -> Self {
        IdleSpeedController {
            w_set: std::f64::consts::PI,
            kp: 1.0,
            ti: 0.1,
            u_max: 60.0,
        }
    }
}

impl Component for IdleSpeedController {
    fn type_name(&self) -> &'static str {
        "IdleSpeedController"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w_set = s.param("w_set", self.w_set, "rad/s", Check::NonNegative)?;
        let kp = s.param("kp", self.kp, "V.s/rad", Check::Positive)?;
        let ti = s.param("ti", self.ti, "s", Check::Positive)?;
        let hi = s.param("u_max", self.u_max, "V", Check::Positive)?;
        let w = s.input("w", Domain::Real)?;
        let u = s.output("u", Domain::Real)?;
        let law = PiLaw {
            kp,
            ti,
            lo: Expr::zero(),
            hi,
            y0: Expr::zero(),
        };
        law.state(s, w_set - w, &u)
    }
}

/// A drive's torque and power limits (an inverter's envelope): input `tau_ref` (the torque
/// asked for, N·m) and `w` (the shaft's speed, rad/s), output `tau` (the torque granted):
/// `tau = clamp(tau_ref, −m, m)` with `m = min(tau_max, p_max/|w|)`, the constant-torque
/// region below the base speed `p_max/tau_max` and the constant-power region above it.
/// Computed as `m = p_max/max(|w|, p_max/tau_max)`, finite at standstill. A continuous
/// clamp: no events. `tau_max` and `p_max` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriveLimits {
    /// The largest torque (N·m).
    pub tau_max: f64,
    /// The largest mechanical power (W).
    pub p_max: f64,
}

impl Default for DriveLimits {
    /// 200 N·m up to 50 kW (a base speed of 250 rad/s).
    fn default() -> Self {
        DriveLimits {
            tau_max: 200.0,
            p_max: 50e3,
        }
    }
}

impl Component for DriveLimits {
    fn type_name(&self) -> &'static str {
        "DriveLimits"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let tau_max = s.param("tau_max", self.tau_max, "N.m", Check::Positive)?;
        let p_max = s.param("p_max", self.p_max, "W", Check::Positive)?;
        let tau_ref = s.input("tau_ref", Domain::Real)?;
        let w = s.input("w", Domain::Real)?;
        let tau = s.output("tau", Domain::Real)?;
        let base = &p_max / tau_max;
        let m = s.var("limit", "N.m")?;
        s.eq(&m, p_max / w.abs().max(base))?;
        s.eq(tau, tau_ref.clamp(-&m, m))
    }
}
