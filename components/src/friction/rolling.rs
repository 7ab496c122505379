//! Rolling resistance with static and dynamic coefficients.

use clutchwork_core::{Check, Component, Domain, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use super::machine::{Directions, Sliding, StickSlip};
use crate::interfaces::invalid;
use crate::G_N;

/// Rolling resistance of a vehicle on the ground (the paper's `f_s` / `f_r` model), on one
/// translational `flange` (velocity `v` relative to the ground, force `f`).
///
/// Equations: normal force `N = mass·g·cos(grade)`, `flange.f = f` (the vehicle feels `−f`);
/// - stuck: `v = 0` (a constraint; `f` is the holding force);
/// - sliding forward / backward: `f = ±f_dynamic·N` (against the motion).
///
/// Modes (variable `mode`): `free` (only until the event iteration at the start, which puts
/// it stuck or rolling by the sign of `v`), `stuck`, `forward`, `backward`. Guards: stuck →
/// forward when `f > f_static·N`, → backward when `f < −f_static·N` (breakaway); forward →
/// stuck when `v` falls through 0, backward → stuck when it rises through 0.
///
/// Parameters: `mass > 0` (kg), `g > 0` (m/s², default [`G_N`]), `f_dynamic > 0`,
/// `f_static ≥ f_dynamic`, `|grade| < π/2` (rad, default 0); else an
/// [`InvalidParameter`](ModelError::InvalidParameter) error naming the component.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RollingResistance {
    /// The vehicle's mass (kg).
    pub mass: f64,
    /// The acceleration of gravity (m/s²).
    pub g: f64,
    /// The static coefficient (the force to start motion over `N`).
    pub f_static: f64,
    /// The dynamic coefficient (while rolling).
    pub f_dynamic: f64,
    /// The road's inclination (rad).
    pub grade: f64,
}

impl Default for RollingResistance {
    /// The paper's vehicle (Table 1): 1000 kg, `f_static = 0.03`, `f_dynamic = 0.01`.
    fn default() -> Self {
        RollingResistance::new(1000.0, 0.03, 0.01)
    }
}

impl RollingResistance {
    /// Rolling resistance on level ground under standard gravity.
    pub fn new(mass: f64, f_static: f64, f_dynamic: f64) -> RollingResistance {
        RollingResistance {
            mass,
            g: G_N,
            f_static,
            f_dynamic,
            grade: 0.0,
        }
    }
}

impl Component for RollingResistance {
    fn type_name(&self) -> &'static str {
        "RollingResistance"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let mass = s.param("mass", self.mass, "kg", Check::Positive)?;
        let g = s.param("g", self.g, "m/s2", Check::Positive)?;
        let f_dynamic = s.param("f_dynamic", self.f_dynamic, "1", Check::Positive)?;
        let f_static = s.param("f_static", self.f_static, "1", Check::Positive)?;
        s.require("f_static", Order::AtLeast, "f_dynamic")?;
        let right = std::f64::consts::FRAC_PI_2;
        let grade = s.param("grade", self.grade, "rad", Check::Within(-right, right))?;
        if self.grade.abs() >= right {
            return Err(invalid(
                s,
                "grade",
                self.grade,
                "it must lie within (-π/2, π/2)",
            ));
        }
        let flange = s.port("flange", Domain::Translational)?;
        let f = s.var("f", "N")?;
        let normal = s.var("normal", "N")?;
        s.eq(&normal, mass * g * grade.cos())?;
        s.eq(flange.f(), &f)?;
        rolling(s, flange.v(), f, normal, f_static, f_dynamic)
    }
}

/// The rolling resistance `f` (against the motion at `v`) for the normal force `normal`:
/// held by `f_static·normal` while stuck, `f_dynamic·normal` while rolling; what it does
/// is dissipated. The machine of [`RollingResistance`] and of a vehicle's tyres.
pub(crate) fn rolling(
    s: &mut Scope,
    v: &Expr,
    f: Expr,
    normal: Expr,
    f_static: Expr,
    f_dynamic: Expr,
) -> Result<(), ModelError> {
    s.dissipation(&f * v);
    StickSlip::friction(
        v.clone(),
        f,
        None,
        Sliding::symmetric(f_dynamic * &normal, f_static * normal),
        Directions::Both,
    )
    .build(s)?;
    Ok(())
}
