//! The friction elements of the Modelica Standard Library's Rotational package: clutch,
//! brake, bearing friction and one-way clutch.

use clutchwork_core::{Check, Component, Domain, Expr, ModelError, Scope};
use serde::{Deserialize, Serialize};

use super::law::FrictionLaw;
use super::machine::{Directions, Sliding, StickSlip};
use crate::interfaces::{relative_flanges, supported_shaft, Compliant};

/// The unit of a rotational element's Stribeck speed (its speeds are in rad/s).
const ROTATIONAL: &str = "1/s";

/// Declares `fn_max`, `cgeo`, the input `f_normalized` and `fn = fn_max·f_normalized`;
/// returns `(fn, cgeo)`.
fn normal_force(s: &mut Scope, fn_max: f64, cgeo: f64) -> Result<(Expr, Expr), ModelError> {
    let fn_max = s.param("fn_max", fn_max, "N", Check::Positive)?;
    let cgeo = s.param("cgeo", cgeo, "m", Check::Positive)?;
    let f_normalized = s.input("f_normalized", Domain::Real)?;
    let fnv = s.var("fn", "N")?;
    s.eq(&fnv, fn_max * f_normalized)?;
    Ok((fnv, cgeo))
}

/// A friction clutch (the library's `Clutch`) between `flange_a` and `flange_b`, pressed by
/// the normal force `fn = fn_max·f_normalized` (input `f_normalized`, nominally 0…1).
///
/// Equations: `w_rel = flange_b.w − flange_a.w`, `der(phi_rel) = w_rel` (`phi_rel` from 0),
/// `flange_b.tau = tau`, `flange_a.tau = −tau`; with the law's `μ(|w|)` and `μ_s`:
/// - free (`fn ≤ 0`): `tau = 0`;
/// - stuck: `w_rel = 0` (a constraint; `tau` is the holding torque);
/// - forward: `tau = cgeo·fn·μ(|w_rel|)`; backward: `tau = −cgeo·fn·μ(|w_rel|)`.
///
/// Modes (variable `mode`, observed with the Modelica library's codes −1 backward, 0 stuck,
/// 1 forward, 2 free, and its flags `free`, `locked`, `startForward`, `startBackward` as
/// 0/1 variables): `free`, `stuck`, `forward`, `backward`. Guards: stuck → forward
/// when `tau > cgeo·fn·μ_s`, → backward when `tau < −cgeo·fn·μ_s`; forward → stuck when
/// `w_rel` falls through 0, backward → stuck when it rises through 0; → free when `fn ≤ 0`;
/// free → forward / backward / stuck by the sign of `w_rel` when `fn > 0`. See the module
/// documentation for the semantics shared by every friction element.
///
/// Parameters: `fn_max > 0` (N), `cgeo > 0` (m: the effective radius times the number of
/// surfaces), `peak ≥ 1` (`μ_s = peak·μ(0)` for the Coulomb
/// and table laws; must be 1 for laws with their own static coefficient), and the law's
/// coefficients (see [`FrictionLaw`]). Bad values are an
/// [`InvalidParameter`](ModelError::InvalidParameter) error naming the clutch and parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Clutch {
    /// The normal force at `f_normalized = 1` (N).
    pub fn_max: f64,
    /// The geometry constant (effective radius times number of surfaces, m).
    pub cgeo: f64,
    /// The static coefficient over the value at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction law.
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for Clutch {
    /// The Modelica library's defaults: `fn_max = 1 N`, `cgeo = 1`, Coulomb `mu = 0.5`.
    fn default() -> Self {
        Clutch::new(1.0, FrictionLaw::default())
    }
}

impl Clutch {
    /// A clutch with `cgeo = 1` and `peak = 1`.
    pub fn new(fn_max: f64, law: FrictionLaw) -> Clutch {
        Clutch {
            fn_max,
            cgeo: 1.0,
            peak: 1.0,
            law,
            use_heat_port: false,
        }
    }
}

impl Component for Clutch {
    fn type_name(&self) -> &'static str {
        "Clutch"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "rad/s"), ("values", "1")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (fnv, cgeo) = normal_force(s, self.fn_max, self.cgeo)?;
        let r = relative_flanges(s, self.use_heat_port)?;
        pressed_friction(s, r, (fnv, cgeo), self.peak, &self.law, ROTATIONAL)
    }
}

/// The stick/slip machine of a friction pair pressed by the normal force `fnv`: sliding
/// torque `cgeo·fn·μ(|w_rel|)`, static limit `cgeo·fn·μ_s` (shared by [`Clutch`] and
/// [`Brake`], which differ only in what slides against what).
pub(crate) fn pressed_friction(
    s: &mut Scope,
    r: Compliant,
    (fnv, cgeo): (Expr, Expr),
    peak: f64,
    law: &FrictionLaw,
    speed_unit: &'static str,
) -> Result<(), ModelError> {
    let mu = law.declare(s, &r.w_rel.abs(), peak, ("1", speed_unit))?;
    let scale = cgeo * &fnv;
    StickSlip::friction(
        r.slip,
        r.tau,
        Some(fnv),
        Sliding::symmetric(&scale * mu.sliding, scale * mu.at_rest),
        Directions::Both,
    )
    .build(s)?;
    Ok(())
}

/// A brake (the library's `Brake`): `flange_a` and `flange_b` are one rigid shaft, braked
/// against `support` (connect it to a `Fixed` or a housing) by the normal force
/// `fn = fn_max·f_normalized`.
///
/// Equations: `flange_a.w = flange_b.w = w`, `w_rel = w − support.w`,
/// `flange_a.tau + flange_b.tau = tau`, `support.tau = −tau`, and the clutch's friction
/// torque (see [`Clutch`]): free `tau = 0`; stuck `w_rel = 0`; sliding
/// `tau = ±cgeo·fn·μ(|w_rel|)`. The braked shaft feels `−tau`.
///
/// Modes (variable `mode`), guards and parameters (`fn_max > 0`, `cgeo > 0`, `peak ≥ 1`,
/// the law's) as for [`Clutch`].
///
/// Stuck, it holds by a bounded torque, which carries no impulse: if a clutch locks
/// impulsively onto the braked shaft, the brake breaks away under the impact (recorded as a
/// transition) and then slides or sticks again by its law. To hold through an impact, model
/// the rigid support as a kinematic constraint instead (a [`crate::rotational::Fixed`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Brake {
    /// The normal force at `f_normalized = 1` (N).
    pub fn_max: f64,
    /// The geometry constant (m).
    pub cgeo: f64,
    /// The static coefficient over the value at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction law.
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for Brake {
    /// The Modelica library's defaults: `fn_max = 1 N`, `cgeo = 1`, Coulomb `mu = 0.5`.
    fn default() -> Self {
        Brake::new(1.0, FrictionLaw::default())
    }
}

impl Brake {
    /// A brake with `cgeo = 1` and `peak = 1`.
    pub fn new(fn_max: f64, law: FrictionLaw) -> Brake {
        Brake {
            fn_max,
            cgeo: 1.0,
            peak: 1.0,
            law,
            use_heat_port: false,
        }
    }
}

impl Component for Brake {
    fn type_name(&self) -> &'static str {
        "Brake"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "rad/s"), ("values", "1")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (fnv, cgeo) = normal_force(s, self.fn_max, self.cgeo)?;
        let r = supported_shaft(s, self.use_heat_port)?;
        pressed_friction(s, r, (fnv, cgeo), self.peak, &self.law, ROTATIONAL)
    }
}

/// Bearing friction (the library's `BearingFriction`): `flange_a` and `flange_b` are one
/// rigid shaft turning in `support`, with a friction torque given by the law directly (its
/// coefficients are torques in N·m; no normal force, always engaged).
///
/// Equations: `flange_a.w = flange_b.w = w`, `w_rel = w − support.w`,
/// `flange_a.tau + flange_b.tau = tau`, `support.tau = −tau`; stuck `w_rel = 0`; sliding
/// `tau = ±μ(|w_rel|)`.
///
/// Modes (variable `mode`): `free` (only until the event iteration at the start, which puts
/// it stuck or sliding by the sign of `w_rel`), `stuck`, `forward`, `backward`; guards as for
/// [`Clutch`] with the static limit `μ_s` (N·m). Parameters: `peak ≥ 1` and the law's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BearingFriction {
    /// The static torque over the torque at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction torque law (N·m).
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for BearingFriction {
    /// The Modelica library's default: a Coulomb torque of 1 N·m.
    fn default() -> Self {
        BearingFriction {
            peak: 1.0,
            law: FrictionLaw::Coulomb { mu: 1.0 },
            use_heat_port: false,
        }
    }
}

impl Component for BearingFriction {
    fn type_name(&self) -> &'static str {
        "BearingFriction"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "rad/s"), ("values", "N.m")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r = supported_shaft(s, self.use_heat_port)?;
        support_friction(s, r, self.peak, &self.law, ("N.m", ROTATIONAL))
    }
}

/// Friction against a support without a normal force (bearing friction, its translational
/// counterpart): the law gives the torque or force itself, in `units` (its own, its speed's).
pub(crate) fn support_friction(
    s: &mut Scope,
    r: Compliant,
    peak: f64,
    law: &FrictionLaw,
    units: (&'static str, &'static str),
) -> Result<(), ModelError> {
    let friction = law.declare(s, &r.w_rel.abs(), peak, units)?;
    StickSlip::friction(
        r.slip,
        r.tau,
        None,
        Sliding::symmetric(friction.sliding, friction.at_rest),
        Directions::Both,
    )
    .build(s)?;
    Ok(())
}

/// A one-way clutch (the library's `OneWayClutch`): a freewheel in series with a friction
/// clutch between `flange_a` and `flange_b`. The freewheel blocks backward relative motion
/// (`w_rel < 0`) with whatever torque it takes; forward relative motion is resisted by the
/// clutch, pressed by `fn = fn_max·f_normalized`.
///
/// Equations: `w_rel = flange_b.w − flange_a.w`, `der(phi_rel) = w_rel`,
/// `flange_b.tau = tau`, `flange_a.tau = −tau`;
/// - stuck: `w_rel = 0` (a constraint; `tau` is the holding torque, unlimited below 0);
/// - forward: `tau = cgeo·max(fn, 0)·μ(|w_rel|)` (0 while the clutch is released).
///
/// Modes (variable `mode`): `free` (only until the event iteration at the start), `stuck`,
/// `forward`. Guards: stuck → forward when `tau > cgeo·max(fn, 0)·μ_s` (so with the clutch
/// released it freewheels as soon as the holding torque turns positive); forward → stuck
/// when `w_rel` falls through 0. Starting with `w_rel < 0` locks the freewheel at once (an
/// inelastic collision).
///
/// Simplification against the library: it keeps a tiny static limit
/// `1e-4·μ(0)·cgeo·fn_max` while released; here the limit is 0, which holds the element
/// exactly while the holding torque is `≤ 0`. Parameters as for [`Clutch`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OneWayClutch {
    /// The normal force at `f_normalized = 1` (N).
    pub fn_max: f64,
    /// The geometry constant (m).
    pub cgeo: f64,
    /// The static coefficient over the value at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction law.
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for OneWayClutch {
    /// The Modelica library's defaults: `fn_max = 1 N`, `cgeo = 1`, Coulomb `mu = 0.5`.
    fn default() -> Self {
        OneWayClutch {
            fn_max: 1.0,
            cgeo: 1.0,
            peak: 1.0,
            law: FrictionLaw::default(),
            use_heat_port: false,
        }
    }
}

impl Component for OneWayClutch {
    fn type_name(&self) -> &'static str {
        "OneWayClutch"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "rad/s"), ("values", "1")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (fnv, cgeo) = normal_force(s, self.fn_max, self.cgeo)?;
        let r = relative_flanges(s, self.use_heat_port)?;
        let mu = self
            .law
            .declare(s, &r.w_rel.abs(), self.peak, ("1", ROTATIONAL))?;
        let scale = cgeo * fnv.max(0.0);
        StickSlip::friction(
            r.slip,
            r.tau,
            None,
            Sliding::symmetric(&scale * mu.sliding, scale * mu.at_rest),
            Directions::ForwardOnly,
        )
        .build(s)?;
        Ok(())
    }
}
