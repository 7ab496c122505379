//! Signal sources and blocks: causal real and boolean outputs of time and of other signals.
//!
//! Piecewise sources (steps, ramps, tables, schedules) are tables of time: their breakpoints
//! are time events, hit exactly by the integrator. Booleans are carried as 0 and 1.

use clutchwork_core::model::Check;
use serde::{Deserialize, Serialize};

/// The unit of a value that a signal block passes on: whatever its signal carries (a voltage,
/// a speed, …), so it is not fixed (`""`), and model files do not check its dimension.
pub const SIGNAL: &str = "";
use clutchwork_core::{Component, Domain, Expr, ModelError, Order, Scope};

use crate::interfaces::{check_time, invalid};

/// A constant: `y = k`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Constant {
    /// The value.
    pub k: f64,
}

impl Default for Constant {
    /// `k = 1` (the Modelica library's default).
    fn default() -> Self {
        Constant { k: 1.0 }
    }
}

impl Component for Constant {
    fn type_name(&self) -> &'static str {
        "Constant"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, k)
    }
}

/// A step: `y = offset` before `start`, `offset + height` from `start` on.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Step {
    /// The jump.
    pub height: f64,
    /// The value before the jump.
    pub offset: f64,
    /// When it jumps (s).
    pub start: f64,
}

impl Default for Step {
    /// A unit step at `t = 0` (the Modelica library's default).
    fn default() -> Self {
        Step {
            height: 1.0,
            offset: 0.0,
            start: 0.0,
        }
    }
}

impl Component for Step {
    fn type_name(&self) -> &'static str {
        "Step"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("start", "s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let height = s.param("height", self.height, SIGNAL, Check::Finite)?;
        let offset = s.param("offset", self.offset, SIGNAL, Check::Finite)?;
        check_time(s, "start", self.start)?;
        let unit = s.time_table("jump", vec![self.start, self.start], vec![0.0, 1.0])?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, offset + height * unit)
    }
}

/// A ramp: `offset` before `start`, rising linearly by `height` over `duration`, then held.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ramp {
    /// The rise.
    pub height: f64,
    /// How long the rise takes (s); 0 makes a step.
    pub duration: f64,
    /// The value before the rise.
    pub offset: f64,
    /// When the rise starts (s).
    pub start: f64,
}

impl Default for Ramp {
    /// A rise by 1 over 2 s from `t = 0` (the Modelica library's default).
    fn default() -> Self {
        Ramp {
            height: 1.0,
            duration: 2.0,
            offset: 0.0,
            start: 0.0,
        }
    }
}

impl Component for Ramp {
    fn type_name(&self) -> &'static str {
        "Ramp"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("start", "s"), ("duration", "s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let height = s.param("height", self.height, SIGNAL, Check::Finite)?;
        let offset = s.param("offset", self.offset, SIGNAL, Check::Finite)?;
        check_time(s, "start", self.start)?;
        check_time(s, "duration", self.duration)?;
        if self.duration < 0.0 {
            return Err(invalid(
                s,
                "duration",
                self.duration,
                "it must not be negative",
            ));
        }
        let unit = s.time_table(
            "rise",
            vec![self.start, self.start + self.duration],
            vec![0.0, 1.0],
        )?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, offset + height * unit)
    }
}

/// A sine: `offset + amplitude·sin(2π·frequency·(t − start) + phase)` from `start` on,
/// `offset` before.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sine {
    /// The amplitude.
    pub amplitude: f64,
    /// The frequency (Hz).
    pub frequency: f64,
    /// The phase (rad).
    pub phase: f64,
    /// The offset.
    pub offset: f64,
    /// When it starts (s).
    pub start: f64,
}

impl Default for Sine {
    /// A unit sine of 1 Hz from `t = 0` (the Modelica library's default).
    fn default() -> Self {
        Sine::new(1.0, 1.0, 0.0)
    }
}

impl Sine {
    /// `amplitude·sin(2π·frequency·t + phase)` from t = 0.
    pub fn new(amplitude: f64, frequency: f64, phase: f64) -> Sine {
        Sine {
            amplitude,
            frequency,
            phase,
            offset: 0.0,
            start: 0.0,
        }
    }
}

impl Component for Sine {
    fn type_name(&self) -> &'static str {
        "Sine"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("start", "s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.param("amplitude", self.amplitude, SIGNAL, Check::Finite)?;
        let f = s.param("frequency", self.frequency, "Hz", Check::NonNegative)?;
        let phase = s.param("phase", self.phase, "rad", Check::Finite)?;
        let offset = s.param("offset", self.offset, SIGNAL, Check::Finite)?;
        check_time(s, "start", self.start)?;
        let y = s.output("y", Domain::Real)?;
        let wave = a * (2.0 * std::f64::consts::PI * f * (Expr::time() - self.start) + phase).sin();
        // Switched on at `start` (a time event) unless it starts at the beginning of time.
        let on = if self.start > 0.0 {
            s.time_table("on", vec![self.start, self.start], vec![0.0, 1.0])?
        } else {
            Expr::one()
        };
        s.eq(y, offset + on * wave)
    }
}

/// A piecewise-linear table of time (repeated times make jumps), held outside its range.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimeTable {
    /// Breakpoint times (s), non-decreasing.
    pub times: Vec<f64>,
    /// Values at the breakpoints.
    pub values: Vec<f64>,
}

impl Default for TimeTable {
    /// A unit ramp: 0 at `t = 0`, 1 from `t = 1 s` on.
    fn default() -> Self {
        TimeTable {
            times: vec![0.0, 1.0],
            values: vec![0.0, 1.0],
        }
    }
}

impl Component for TimeTable {
    fn type_name(&self) -> &'static str {
        "TimeTable"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("times", "s"), ("values", "")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let table = s.time_table("table", self.times.clone(), self.values.clone())?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, table)
    }
}

/// A boolean that switches at given times, starting from `initial`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BooleanSchedule {
    /// The value at the start.
    pub initial: bool,
    /// The switching times (s), ascending.
    pub times: Vec<f64>,
}

impl Default for BooleanSchedule {
    /// False, never switching.
    fn default() -> Self {
        BooleanSchedule {
            initial: false,
            times: Vec::new(),
        }
    }
}

impl BooleanSchedule {
    /// False until `t`, true from then on.
    pub fn on_at(t: f64) -> BooleanSchedule {
        BooleanSchedule {
            initial: false,
            times: vec![t],
        }
    }
}

impl Component for BooleanSchedule {
    fn type_name(&self) -> &'static str {
        "BooleanSchedule"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("times", "s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let y = s.output("y", Domain::Boolean)?;
        let mut xs = Vec::with_capacity(2 * self.times.len());
        let mut ys = Vec::with_capacity(2 * self.times.len());
        let mut value = self.initial;
        for (k, &t) in self.times.iter().enumerate() {
            check_time(s, &format!("times[{k}]"), t)?;
            xs.extend([t, t]);
            ys.extend([f64::from(u8::from(value)), f64::from(u8::from(!value))]);
            value = !value;
        }
        let signal = if xs.is_empty() {
            Expr::c(f64::from(u8::from(self.initial)))
        } else {
            s.time_table("schedule", xs, ys)?
        };
        s.eq(y, signal)
    }
}

/// `y = k·u`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Gain {
    /// The gain.
    pub k: f64,
}

impl Default for Gain {
    /// `k = 1`.
    fn default() -> Self {
        Gain { k: 1.0 }
    }
}

impl Component for Gain {
    fn type_name(&self) -> &'static str {
        "Gain"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k = s.param("k", self.k, SIGNAL, Check::Finite)?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, k * u)
    }
}

/// `y = k1·u1 + k2·u2`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Add {
    /// Gain of `u1`.
    pub k1: f64,
    /// Gain of `u2`.
    pub k2: f64,
}

impl Default for Add {
    /// `k1 = k2 = 1`.
    fn default() -> Self {
        Add { k1: 1.0, k2: 1.0 }
    }
}

impl Component for Add {
    fn type_name(&self) -> &'static str {
        "Add"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let k1 = s.param("k1", self.k1, SIGNAL, Check::Finite)?;
        let k2 = s.param("k2", self.k2, SIGNAL, Check::Finite)?;
        let u1 = s.input("u1", Domain::Real)?;
        let u2 = s.input("u2", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, k1 * u1 + k2 * u2)
    }
}

/// The difference of its inputs (MSL `Feedback`): `y = u1 − u2` (a control error, or one
/// signal's complement: `1 − u`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Feedback;

impl Component for Feedback {
    fn type_name(&self) -> &'static str {
        "Feedback"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let u1 = s.input("u1", Domain::Real)?;
        let u2 = s.input("u2", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, u1 - u2)
    }
}

/// `y = u` limited to `[u_min, u_max]` (MSL `Limiter`, `uMax`, `uMin`); `u_min ≤ u_max`. The
/// keys were `min` and `max` before the library's keys followed MSL's names, and those
/// still read (in a file and as parameter paths).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limiter {
    /// The lower limit.
    #[serde(alias = "min")]
    pub u_min: f64,
    /// The upper limit.
    #[serde(alias = "max")]
    pub u_max: f64,
}

impl Default for Limiter {
    /// `[−1, 1]` (the Modelica library's default).
    fn default() -> Self {
        Limiter {
            u_min: -1.0,
            u_max: 1.0,
        }
    }
}

impl Component for Limiter {
    fn type_name(&self) -> &'static str {
        "Limiter"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let lo = s.param("u_min", self.u_min, SIGNAL, Check::Finite)?;
        let hi = s.param("u_max", self.u_max, SIGNAL, Check::Finite)?;
        s.require("u_min", Order::AtMost, "u_max")?;
        s.expose_param("min", "u_min")?;
        s.expose_param("max", "u_max")?;
        let u = s.input("u", Domain::Real)?;
        let y = s.output("y", Domain::Real)?;
        s.eq(y, u.clamp(lo, hi))
    }
}
