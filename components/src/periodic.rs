//! Periodic sources of time (MSL `Sources.Pulse`, `Sources.Trapezoid`,
//! `Logical.Sources.BooleanPulse`): one period's shape as a table of time, repeated from
//! `start` on without end or for `nperiod` periods, `offset` before and after. Every edge
//! is a time event, hit exactly by the integrator.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Domain, Expr, ModelError, Scope};
use serde::{Deserialize, Serialize};

use crate::interfaces::{check_time, checked, invalid};
use crate::signals::SIGNAL;

/// The periods of a periodic source: `nperiod` of them, or without end for −1 (the
/// Modelica library's convention).
const ENDLESS: i64 = -1;

/// What a periodic source repeats.
enum Shape {
    /// One period's shape: breakpoints from 0, values from 0 to 1.
    Period(Vec<f64>, Vec<f64>),
    /// 1 for every whole period.
    High,
}

/// The timing of a periodic source, from its keys: `nperiod` periods (−1: without end) of
/// `period` seconds from `start` on.
struct Timing {
    period: f64,
    start: f64,
    nperiod: i64,
}

impl Timing {
    /// Checks the keys. They lay out a table of time, so they are not parameters that could
    /// change after the build.
    fn new(s: &Scope, period: f64, start: f64, nperiod: i64) -> Result<Timing, ModelError> {
        checked(s, "period", period, Check::Positive)?;
        check_time(s, "start", start)?;
        if nperiod < ENDLESS {
            return Err(invalid(
                s,
                "nperiod",
                nperiod as f64,
                "it must be a number of periods, or -1 for no end",
            ));
        }
        Ok(Timing {
            period,
            start,
            nperiod,
        })
    }

    /// The shape repeated, 0 before `start` and after the last period.
    fn repeat(&self, s: &mut Scope, shape: Shape) -> Result<Expr, ModelError> {
        if self.nperiod == 0 {
            return Ok(Expr::zero());
        }
        let start = self.start;
        let signal = match shape {
            Shape::Period(xs, ys) => {
                let xs = xs.into_iter().map(|x| start + x).collect();
                s.periodic_time_table("shape", xs, ys, self.period)?
            }
            Shape::High => s.time_table("shape", vec![start, start], vec![0.0, 1.0])?,
        };
        if self.nperiod == ENDLESS {
            return Ok(signal);
        }
        let end = start + self.nperiod as f64 * self.period;
        let window = s.time_table("window", vec![end, end], vec![1.0, 0.0])?;
        Ok(signal * window)
    }
}

/// A pulse train (MSL `Pulse`): `offset + amplitude` for the share `width` of every `period`
/// from `start` on, `offset` otherwise; `nperiod` pulses, or without end for −1. A width of
/// 1 is a step at `start` (to the end of the last period). The width is a share, not MSL's
/// percentage: a model file writes 0.25 or "25 %".
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Pulse {
    /// The pulse's height above `offset`.
    pub amplitude: f64,
    /// The pulse's share of a period, in (0, 1].
    pub width: f64,
    /// The period (s).
    pub period: f64,
    /// The number of pulses, −1 for no end.
    pub nperiod: i64,
    /// The value between pulses.
    pub offset: f64,
    /// When the first pulse rises (s).
    pub start: f64,
}

impl Default for Pulse {
    /// Pulses of 1 for half of every second from `t = 0` on, without end (the Modelica
    /// library's default).
    fn default() -> Self {
        Pulse {
            amplitude: 1.0,
            width: 0.5,
            period: 1.0,
            nperiod: ENDLESS,
            offset: 0.0,
            start: 0.0,
        }
    }
}

/// The real output `y = offset + amplitude·shape` of a source whose shape runs from 0 to 1.
fn scaled_output(
    s: &mut Scope,
    amplitude: f64,
    offset: f64,
    shape: Expr,
) -> Result<(), ModelError> {
    let amplitude = s.param("amplitude", amplitude, SIGNAL, Check::Finite)?;
    let offset = s.param("offset", offset, SIGNAL, Check::Finite)?;
    let y = s.output("y", Domain::Real)?;
    s.eq(y, offset + amplitude * shape)
}

/// A pulse's shape on one period: 1 for its first share `width`.
fn pulse_shape(s: &Scope, width: f64, period: f64) -> Result<Shape, ModelError> {
    checked(s, "width", width, Check::Positive)?;
    if width > 1.0 {
        return Err(invalid(
            s,
            "width",
            width,
            "it is a share of the period, at most 1 (0.5 or \"50 %\" for half)",
        ));
    }
    let high = period * width;
    Ok(if high < period {
        Shape::Period(vec![0.0, 0.0, high, high], vec![0.0, 1.0, 1.0, 0.0])
    } else {
        Shape::High
    })
}

impl Component for Pulse {
    fn type_name(&self) -> &'static str {
        "Pulse"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[
            ("width", "1"),
            ("period", "s"),
            ("start", "s"),
            ("nperiod", "1"),
        ]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let timing = Timing::new(s, self.period, self.start, self.nperiod)?;
        let shape = pulse_shape(s, self.width, self.period)?;
        let shape = timing.repeat(s, shape)?;
        scaled_output(s, self.amplitude, self.offset, shape)
    }
}

/// A trapezoid train (MSL `Trapezoid`): from `start` on, every `period` rises linearly from
/// `offset` by `amplitude` in `rising`, holds for `width`, falls back in `falling` and stays
/// at `offset` for the rest of the period; `nperiod` periods, or without end for −1. The
/// three durations must not be negative and must fit in the period.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Trapezoid {
    /// The height of the flat top above `offset`.
    pub amplitude: f64,
    /// The rise's duration (s).
    pub rising: f64,
    /// The flat top's duration (s).
    pub width: f64,
    /// The fall's duration (s).
    pub falling: f64,
    /// The period (s).
    pub period: f64,
    /// The number of periods, −1 for no end.
    pub nperiod: i64,
    /// The value between trapezoids.
    pub offset: f64,
    /// When the first rise starts (s).
    pub start: f64,
}

impl Default for Trapezoid {
    /// Rising in 0 s, flat for 0.5 s, falling in 0 s, every 2 s from 0 on, without end (the
    /// Modelica library's default).
    fn default() -> Self {
        Trapezoid {
            amplitude: 1.0,
            rising: 0.0,
            width: 0.5,
            falling: 0.0,
            period: 2.0,
            nperiod: ENDLESS,
            offset: 0.0,
            start: 0.0,
        }
    }
}

impl Component for Trapezoid {
    fn type_name(&self) -> &'static str {
        "Trapezoid"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[
            ("rising", "s"),
            ("width", "s"),
            ("falling", "s"),
            ("period", "s"),
            ("start", "s"),
            ("nperiod", "1"),
        ]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let timing = Timing::new(s, self.period, self.start, self.nperiod)?;
        let period = self.period;
        for (key, d) in [
            ("rising", self.rising),
            ("width", self.width),
            ("falling", self.falling),
        ] {
            if !(d.is_finite() && d >= 0.0) {
                return Err(invalid(s, key, d, "it must be a duration, not negative"));
            }
        }
        let (up, top, down) = (
            self.rising,
            self.rising + self.width,
            self.rising + self.width + self.falling,
        );
        if down > period {
            return Err(invalid(
                s,
                "period",
                period,
                &format!("it must hold rising + width + falling = {down} s"),
            ));
        }
        // A fall that ends with the period is the last segment of the table's period, which
        // runs back to its first value.
        let (mut xs, mut ys) = (vec![0.0, up, top], vec![0.0, 1.0, 1.0]);
        if down < period {
            xs.push(down);
            ys.push(0.0);
        }
        let shape = timing.repeat(s, Shape::Period(xs, ys))?;
        scaled_output(s, self.amplitude, self.offset, shape)
    }
}

/// A boolean pulse train (MSL `BooleanPulse`): true for the share `width` of every `period`
/// from `start` on, false otherwise; `nperiod` pulses, or without end for −1. The width is a
/// share, as [`Pulse`]'s.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BooleanPulse {
    /// The pulse's share of a period, in (0, 1].
    pub width: f64,
    /// The period (s).
    pub period: f64,
    /// The number of pulses, −1 for no end.
    pub nperiod: i64,
    /// When the first pulse rises (s).
    pub start: f64,
}

impl Default for BooleanPulse {
    /// True for half of every second from `t = 0` on, without end (the Modelica library's
    /// default).
    fn default() -> Self {
        BooleanPulse {
            width: 0.5,
            period: 1.0,
            nperiod: ENDLESS,
            start: 0.0,
        }
    }
}

impl Component for BooleanPulse {
    fn type_name(&self) -> &'static str {
        "BooleanPulse"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[
            ("width", "1"),
            ("period", "s"),
            ("start", "s"),
            ("nperiod", "1"),
        ]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let timing = Timing::new(s, self.period, self.start, self.nperiod)?;
        let shape = pulse_shape(s, self.width, self.period)?;
        let shape = timing.repeat(s, shape)?;
        let y = s.output("y", Domain::Boolean)?;
        s.eq(y, shape)
    }
}
