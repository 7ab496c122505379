//! Rotational mechanics: inertias, supports, sources, sensors, compliant elements and gears.
//!
//! Sign conventions as in the Modelica Standard Library: a flange's torque is the torque
//! acting on the component at that flange (positive into it); connecting flanges makes their
//! speeds equal and their torques sum to zero.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Condition, Domain, Expr, ModelError, Scope};
use serde::{Deserialize, Serialize};

use crate::interfaces::{compliant, lose, Compliant};

/// A rigid rotating body: `J·der(w) = flange_a.tau + flange_b.tau`, `der(phi) = w`,
/// `a = der(w)`. Stores `½·J·w²`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Inertia {
    /// Moment of inertia (kg·m²).
    #[serde(rename = "J")]
    pub j: f64,
    /// Initial speed (rad/s).
    pub w0: f64,
    /// Initial angle (rad).
    pub phi0: f64,
}

impl Default for Inertia {
    /// `J = 1 kg·m²` (the Modelica library's default), at rest at angle 0.
    fn default() -> Self {
        Inertia::new(1.0)
    }
}

impl Inertia {
    /// An inertia at rest.
    pub fn new(j: f64) -> Inertia {
        Inertia {
            j,
            w0: 0.0,
            phi0: 0.0,
        }
    }

    /// An inertia spinning at `w0`.
    pub fn spinning(j: f64, w0: f64) -> Inertia {
        Inertia { j, w0, phi0: 0.0 }
    }
}

impl Component for Inertia {
    fn type_name(&self) -> &'static str {
        "Inertia"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let j = s.param("J", self.j, "kg.m2", Check::Positive)?;
        let w0 = s.param("w0", self.w0, "rad/s", Check::Finite)?;
        let phi0 = s.param("phi0", self.phi0, "rad", Check::Finite)?;
        let w = s.var_start("w", "rad/s", w0)?;
        let phi = s.var_start("phi", "rad", phi0)?;
        let a = s.var("a", "rad/s2")?;
        let fa = s.port_on("flange_a", Domain::Rotational, &w)?;
        let fb = s.port_on("flange_b", Domain::Rotational, &w)?;
        s.eq(der(&phi), &w)?;
        s.eq(&a, der(&w))?;
        s.eq(&j * &a, fa.tau() + fb.tau())?;
        s.energy(0.5 * &j * &w * &w);
        Ok(())
    }
}

/// A flange held still: `w = 0` (a kinematic constraint; an impulse stops what hits it).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Fixed;

impl Component for Fixed {
    fn type_name(&self) -> &'static str {
        "Fixed"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        s.constraint(f.w().clone())
    }
}

/// Drives its flange with the input torque `tau` (reacting on a fixed support):
/// `flange.tau = −tau`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TorqueSource;

impl Component for TorqueSource {
    fn type_name(&self) -> &'static str {
        "TorqueSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let tau = s.input("tau", Domain::Real)?;
        let f = s.flange("flange")?;
        s.supply(&tau * f.w());
        s.eq(f.tau(), -tau)
    }
}

/// A torque step (MSL `TorqueStep`) driving its flange (reacting on a fixed support):
/// `tau = offset_torque + (t < start ? 0 : step_torque)`, `flange.tau = −tau`. A negative
/// torque acts as a load. The step is a time event.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueStep {
    /// The height of the step (N·m).
    pub step_torque: f64,
    /// The torque before the step (N·m).
    pub offset_torque: f64,
    /// When it steps (s).
    pub start: f64,
}

impl Default for TorqueStep {
    /// A step of 1 N·m at `t = 0` (the Modelica library's defaults).
    fn default() -> Self {
        TorqueStep {
            step_torque: 1.0,
            offset_torque: 0.0,
            start: 0.0,
        }
    }
}

impl Component for TorqueStep {
    fn type_name(&self) -> &'static str {
        "TorqueStep"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("start", "s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let step = s.param("step_torque", self.step_torque, "N.m", Check::Finite)?;
        let offset = s.param("offset_torque", self.offset_torque, "N.m", Check::Finite)?;
        crate::interfaces::check_time(s, "start", self.start)?;
        let unit = s.time_table("jump", vec![self.start, self.start], vec![0.0, 1.0])?;
        let f = s.flange("flange")?;
        let tau = s.var("tau", "N.m")?;
        s.eq(&tau, offset + step * unit)?;
        s.supply(&tau * f.w());
        s.eq(f.tau(), -tau)
    }
}

/// A torque quadratic in its flange's speed (MSL `QuadraticSpeedDependentTorque`), reacting
/// on a fixed support: `tau = tau_nominal·(w/w_nominal)²`, or with `same_direction = false`
/// `tau = tau_nominal·w·|w|/w_nominal²` (odd in the speed, as the library's
/// `TorqueDirection = false`); `flange.tau = −tau`. A negative `tau_nominal` is a load in
/// the positive direction (a fan, aerodynamic drag). `w_nominal` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuadraticSpeedDependentTorque {
    /// The torque at `w_nominal` (N·m).
    pub tau_nominal: f64,
    /// The speed at which the torque is `tau_nominal` (rad/s).
    pub w_nominal: f64,
    /// The same sign of torque in both directions of rotation (the library's
    /// `TorqueDirection`).
    pub same_direction: bool,
}

impl Default for QuadraticSpeedDependentTorque {
    /// A load of 1 N·m at 1 rad/s, the same in both directions.
    fn default() -> Self {
        QuadraticSpeedDependentTorque {
            tau_nominal: -1.0,
            w_nominal: 1.0,
            same_direction: true,
        }
    }
}

impl Component for QuadraticSpeedDependentTorque {
    fn type_name(&self) -> &'static str {
        "QuadraticSpeedDependentTorque"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let same = self.same_direction;
        speed_dependent_torque(s, self.tau_nominal, self.w_nominal, |r| match same {
            true => &r * &r,
            false => &r * r.abs(),
        })
    }
}

/// The torque of a speed-dependent source on a fixed support: the parameters `tau_nominal`
/// and `w_nominal`, `tau = tau_nominal·shape(w/w_nominal)` supplied to the model, and
/// `flange.tau = −tau`.
fn speed_dependent_torque(
    s: &mut Scope,
    tau_nominal: f64,
    w_nominal: f64,
    shape: impl Fn(Expr) -> Expr,
) -> Result<(), ModelError> {
    let tau_nominal = s.param("tau_nominal", tau_nominal, "N.m", Check::Finite)?;
    let w_nominal = s.param("w_nominal", w_nominal, "rad/s", Check::Positive)?;
    let f = s.flange("flange")?;
    let tau = s.var("tau", "N.m")?;
    s.eq(&tau, tau_nominal * shape(f.w() / w_nominal))?;
    s.supply(&tau * f.w());
    s.eq(f.tau(), -tau)
}

/// A torque linear in its flange's speed (MSL `LinearSpeedDependentTorque`), reacting on a
/// fixed support: `tau = tau_nominal·|w|/w_nominal`, or with `same_direction = false`
/// `tau = tau_nominal·w/w_nominal` (a viscous load when `tau_nominal` is negative: an
/// inertia `J` spinning at `w0` then slows as `w0·exp(tau_nominal·t/(J·w_nominal))`);
/// `flange.tau = −tau`. `w_nominal` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearSpeedDependentTorque {
    /// The torque at `w_nominal` (N·m).
    pub tau_nominal: f64,
    /// The speed at which the torque is `tau_nominal` (rad/s).
    pub w_nominal: f64,
    /// The same sign of torque in both directions of rotation (the library's
    /// `TorqueDirection`).
    pub same_direction: bool,
}

impl Default for LinearSpeedDependentTorque {
    /// A load of 1 N·m at 1 rad/s, the same in both directions.
    fn default() -> Self {
        LinearSpeedDependentTorque {
            tau_nominal: -1.0,
            w_nominal: 1.0,
            same_direction: true,
        }
    }
}

impl Component for LinearSpeedDependentTorque {
    fn type_name(&self) -> &'static str {
        "LinearSpeedDependentTorque"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let same = self.same_direction;
        speed_dependent_torque(s, self.tau_nominal, self.w_nominal, |r| match same {
            true => r.abs(),
            false => r,
        })
    }
}

/// Prescribes its flange's speed from the input `w_ref`: `flange.w = w_ref` (a kinematic
/// constraint: on an inertia the integrator uses `der(w) = der(w_ref)`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SpeedSource;

impl Component for SpeedSource {
    fn type_name(&self) -> &'static str {
        "SpeedSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w_ref = s.input("w_ref", Domain::Real)?;
        let f = s.flange("flange")?;
        // What holds the speed takes the flange's torque from the support.
        s.supply(-(f.tau() * f.w()));
        s.constraint(f.w() - w_ref)
    }
}

/// Measures its flange's speed: output `w`; carries no torque.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SpeedSensor;

impl Component for SpeedSensor {
    fn type_name(&self) -> &'static str {
        "SpeedSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        let y = s.output("w", Domain::Real)?;
        s.eq(f.tau(), 0.0)?;
        s.eq(y, f.w().clone())
    }
}

/// Measures its flange's angle (integrating its speed from `phi0`): output `phi`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AngleSensor {
    /// The angle at the start (rad).
    pub phi0: f64,
}

impl Component for AngleSensor {
    fn type_name(&self) -> &'static str {
        "AngleSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let phi0 = s.param("phi0", self.phi0, "rad", Check::Finite)?;
        let f = s.flange("flange")?;
        let y = s.output("phi", Domain::Real)?;
        s.set_start(&y, phi0)?;
        s.eq(f.tau(), 0.0)?;
        s.eq(der(&y), f.w().clone())
    }
}

/// Measures the torque transmitted from `flange_a` to `flange_b` (a rigid connection):
/// output `tau = flange_a.tau`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TorqueSensor;

impl Component for TorqueSensor {
    fn type_name(&self) -> &'static str {
        "TorqueSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let y = s.output("tau", Domain::Real)?;
        s.constraint(a.w() - b.w())?;
        s.eq(a.tau() + b.tau(), 0.0)?;
        s.eq(y, a.tau().clone())
    }
}

/// Measures the power transmitted from `flange_a` to `flange_b`: output `power = tau·w`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PowerSensor;

impl Component for PowerSensor {
    fn type_name(&self) -> &'static str {
        "PowerSensor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let y = s.output("power", Domain::Real)?;
        s.constraint(a.w() - b.w())?;
        s.eq(a.tau() + b.tau(), 0.0)?;
        s.eq(y, a.tau() * a.w())
    }
}

/// The relative angle of a compliant element: `phi_rel` a state, `der(phi_rel) = w_rel`,
/// starting at `phi_rel_start` (default: relaxed, at `phi_rel0`). Declares `c` and
/// `phi_rel0`; returns `c` and the stretch `phi_rel − phi_rel0`.
fn spring(
    s: &mut Scope,
    rel: &Compliant,
    c: f64,
    phi_rel0: f64,
    phi_rel_start: Option<f64>,
) -> Result<(Expr, Expr), ModelError> {
    let c = s.param("c", c, "N.m/rad", Check::Positive)?;
    let relaxed = s.param("phi_rel0", phi_rel0, "rad", Check::Finite)?;
    // Its own parameter, so that `[initial]` sets the start, not where the spring relaxes.
    let start = phi_rel_start.unwrap_or(phi_rel0);
    let start = s.param("phi_rel_start", start, "rad", Check::Finite)?;
    let phi_rel = s.var_start("phi_rel", "rad", start)?;
    s.eq(der(&phi_rel), &rel.w_rel)?;
    Ok((c, phi_rel - relaxed))
}

/// The spring part of a linear compliant element ([`spring`]): returns the spring torque
/// `c·(phi_rel − phi_rel0)` and declares its energy `½·c·(phi_rel − phi_rel0)²`.
fn spring_torque(
    s: &mut Scope,
    rel: &Compliant,
    c: f64,
    phi_rel0: f64,
    phi_rel_start: Option<f64>,
) -> Result<Expr, ModelError> {
    let (c, stretch) = spring(s, rel, c, phi_rel0, phi_rel_start)?;
    s.energy(0.5 * &c * &stretch * &stretch);
    Ok(c * stretch)
}

/// A linear torsional spring: `tau = c·(phi_rel − phi_rel0)` with
/// `der(phi_rel) = w_rel = flange_b.w − flange_a.w`, `flange_b.tau = tau = −flange_a.tau`.
/// The relative angle `phi_rel` starts at `phi_rel_start`, by default relaxed at `phi_rel0`.
/// Stores `½·c·(phi_rel − phi_rel0)²`. `c` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Spring {
    /// Stiffness (N·m/rad).
    pub c: f64,
    /// Relative angle of the relaxed spring (rad).
    pub phi_rel0: f64,
    /// Relative angle at the start (rad); none: relaxed, `phi_rel0`.
    pub phi_rel_start: Option<f64>,
}

impl Default for Spring {
    /// `c = 1e5 N·m/rad`, relaxed at `phi_rel0 = 0`.
    fn default() -> Self {
        Spring {
            c: 1e5,
            phi_rel0: 0.0,
            phi_rel_start: None,
        }
    }
}

impl Component for Spring {
    fn type_name(&self) -> &'static str {
        "Spring"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let rel = compliant(s)?;
        let spring = spring_torque(s, &rel, self.c, self.phi_rel0, self.phi_rel_start)?;
        s.eq(&rel.tau, spring)
    }
}

/// A linear torsional damper: `tau = d·w_rel`, `w_rel = flange_b.w − flange_a.w`,
/// `flange_b.tau = tau = −flange_a.tau`. `d` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Damper {
    /// Damping (N·m·s/rad).
    pub d: f64,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for Damper {
    /// `d = 1 N·m·s/rad`.
    fn default() -> Self {
        Damper {
            d: 1.0,
            use_heat_port: false,
        }
    }
}

impl Component for Damper {
    fn type_name(&self) -> &'static str {
        "Damper"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let d = s.param("d", self.d, "N.m.s/rad", Check::Positive)?;
        let rel = compliant(s)?;
        lose(s, &rel.tau * &rel.w_rel, self.use_heat_port)?;
        s.eq(&rel.tau, d * &rel.w_rel)
    }
}

/// A spring and a damper in parallel: `tau = c·(phi_rel − phi_rel0) + d·w_rel` with
/// `der(phi_rel) = w_rel = flange_b.w − flange_a.w`, `flange_b.tau = tau = −flange_a.tau`.
/// The relative angle starts at `phi_rel_start`, by default relaxed at `phi_rel0`. Stores
/// `½·c·(phi_rel − phi_rel0)²`. `c` and `d` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SpringDamper {
    /// Stiffness (N·m/rad).
    pub c: f64,
    /// Damping (N·m·s/rad).
    pub d: f64,
    /// Relative angle of the relaxed spring (rad).
    pub phi_rel0: f64,
    /// Relative angle at the start (rad); none: relaxed, `phi_rel0`.
    pub phi_rel_start: Option<f64>,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for SpringDamper {
    /// `c = 1e5 N·m/rad`, `d = 1 N·m·s/rad`, relaxed at `phi_rel0 = 0`.
    fn default() -> Self {
        SpringDamper {
            c: 1e5,
            d: 1.0,
            phi_rel0: 0.0,
            phi_rel_start: None,
            use_heat_port: false,
        }
    }
}

impl Component for SpringDamper {
    fn type_name(&self) -> &'static str {
        "SpringDamper"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let d = s.param("d", self.d, "N.m.s/rad", Check::Positive)?;
        let rel = compliant(s)?;
        let spring = spring_torque(s, &rel, self.c, self.phi_rel0, self.phi_rel_start)?;
        lose(s, &d * &rel.w_rel * &rel.w_rel, self.use_heat_port)?;
        s.eq(&rel.tau, spring + d * &rel.w_rel)
    }
}

/// Backlash in series with a spring and a damper (MSL `ElastoBacklash`): no torque inside
/// the gap `|phi_rel − phi_rel0| ≤ b/2`, elastic contact outside it, and a contact that only
/// pushes.
///
/// With `phi_diff = phi_rel − phi_rel0`, `der(phi_rel) = w_rel = flange_b.w − flange_a.w`,
/// `flange_b.tau = tau = −flange_a.tau`: in the gap `tau = 0`; in contact ahead
/// (`phi_diff > b/2`) `tau_c = c·(phi_diff − b/2)`, `tau_d = d·w_rel` and
/// `tau = max(0, tau_c + min(tau_c, tau_d))`; behind (`phi_diff < −b/2`)
/// `tau_c = c·(phi_diff + b/2)` and `tau = min(0, tau_c + max(tau_c, tau_d))`. So the
/// damper's torque never exceeds the spring's (the torque starts from zero at contact, no
/// jump) and a separating contact does not pull: MSL's two fixes of a spring-damper contact.
///
/// Where MSL leaves the `min`/`max` kinks to the integrator, each is a mode here, so that
/// the integrator never steps across one. The mode `contact` (observed as MSL's side: 1
/// ahead, 0 gap, −1 behind): `gap`; `forward_impact` (`tau = 2·tau_c`, the damper held to
/// the spring's torque), `forward` (`tau = tau_c + tau_d`), `forward_released` (`tau = 0`,
/// the contact would pull); and the same three `backward_…`. Guards: gap → forward_impact
/// when `phi_diff − b/2 > 0`; forward_impact ⇄ forward where `tau_d − tau_c` changes sign;
/// forward ⇄ forward_released where `tau_c + tau_d` does; back to the gap when
/// `phi_diff − b/2 < 0`; mirrored behind. The start's mode follows from `phi_rel_start`.
/// A backlash `b ≤ 1e-10 rad` is none (MSL's `bEps`): a plain spring-damper,
/// `tau = c·phi_diff + d·w_rel`, without modes; `b` keeps the side of 1e-10 it was built on.
///
/// Energy: stores `½·tau_c²/c` in contact; dissipates `(tau − tau_c)·w_rel ≥ 0` (the damper,
/// and the spring's energy when a separating contact lets go faster than it relaxes).
/// `c > 0`, `d ≥ 0`, `b ≥ 0`, `phi_rel0` and `phi_rel_start` finite.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ElastoBacklash {
    /// Contact stiffness (N·m/rad).
    pub c: f64,
    /// Contact damping (N·m·s/rad).
    pub d: f64,
    /// The total backlash (rad): the gap is `b/2` either side of `phi_rel0`. At most
    /// 1e-10 rad is none (a spring-damper); a later change keeps `b` on the side of 1e-10
    /// it was built on, as the modes are built for it.
    pub b: f64,
    /// The gap's centre (rad).
    pub phi_rel0: f64,
    /// Relative angle at the start (rad); none: `phi_rel0`, the gap's centre.
    pub phi_rel_start: Option<f64>,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for ElastoBacklash {
    /// `c = 1e5 N·m/rad`, `d = 0`, `b = 0` (the Modelica library's starting values).
    fn default() -> Self {
        ElastoBacklash {
            c: 1e5,
            d: 0.0,
            b: 0.0,
            phi_rel0: 0.0,
            phi_rel_start: None,
            use_heat_port: false,
        }
    }
}

/// MSL's `bEps`: a smaller backlash is none.
const NO_BACKLASH: f64 = 1e-10;

/// The modes of an [`ElastoBacklash`], with the side of contact each is observed as.
const BACKLASH_MODES: [(&str, i32); 7] = [
    ("gap", 0),
    ("forward_impact", 1),
    ("forward", 1),
    ("forward_released", 1),
    ("backward_impact", -1),
    ("backward", -1),
    ("backward_released", -1),
];

impl Component for ElastoBacklash {
    fn type_name(&self) -> &'static str {
        "ElastoBacklash"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let d = s.param("d", self.d, "N.m.s/rad", Check::NonNegative)?;
        let rel = compliant(s)?;
        let (c, phi_diff) = spring(s, &rel, self.c, self.phi_rel0, self.phi_rel_start)?;
        let tau_d = d * &rel.w_rel;
        if self.b <= NO_BACKLASH || self.b.is_nan() {
            s.param("b", self.b, "rad", Check::Within(0.0, NO_BACKLASH))?;
            let tau_c = &c * &phi_diff;
            s.energy(0.5 * &tau_c * &phi_diff);
            lose(s, &tau_d * &rel.w_rel, self.use_heat_port)?;
            return s.eq(&rel.tau, tau_c + tau_d);
        }
        let half = 0.5 * s.param("b", self.b, "rad", Check::AtLeast(NO_BACKLASH))?;
        let contact = s.coded_modes("contact", &BACKLASH_MODES, 0)?;
        let ahead = &phi_diff - &half;
        let behind = &phi_diff + &half;
        let spring_ahead = &c * &ahead;
        let spring_behind = &c * &behind;
        let tau_c = contact.select(vec![
            Expr::c(0.0),
            spring_ahead.clone(),
            spring_ahead.clone(),
            spring_ahead.clone(),
            spring_behind.clone(),
            spring_behind.clone(),
            spring_behind.clone(),
        ]);
        let zero = Expr::c(0.0);
        let tau = contact.select(vec![
            zero.clone(),
            2.0 * &spring_ahead,
            &spring_ahead + &tau_d,
            zero.clone(),
            2.0 * &spring_behind,
            &spring_behind + &tau_d,
            zero,
        ]);
        s.eq(&rel.tau, tau)?;
        s.energy(0.5 * &tau_c * &tau_c / &c);
        lose(s, (&rel.tau - &tau_c) * &rel.w_rel, self.use_heat_port)?;
        // Mode indices as in BACKLASH_MODES.
        let (gap, f_impact, f_push, f_free, b_impact, b_push, b_free) = (0, 1, 2, 3, 4, 5, 6);
        let damper_over = |spring: &Expr| &tau_d - spring;
        let net = |spring: &Expr| spring + &tau_d;
        let edges = [
            (
                &[gap][..],
                f_impact,
                Condition::gt(&ahead),
                "gap -> forward_impact (contact)",
            ),
            (
                &[f_impact],
                f_push,
                Condition::lt(damper_over(&spring_ahead)),
                "forward_impact -> forward (the damper below the spring)",
            ),
            (
                &[f_push],
                f_impact,
                Condition::gt(damper_over(&spring_ahead)),
                "forward -> forward_impact (the damper above the spring)",
            ),
            (
                &[f_push],
                f_free,
                Condition::lt(net(&spring_ahead)),
                "forward -> forward_released (the contact would pull)",
            ),
            (
                &[f_free],
                f_push,
                Condition::gt(net(&spring_ahead)),
                "forward_released -> forward (pushing again)",
            ),
            (
                &[f_impact, f_push, f_free],
                gap,
                Condition::lt(&ahead),
                "forward -> gap (apart)",
            ),
            (
                &[gap],
                b_impact,
                Condition::lt(&behind),
                "gap -> backward_impact (contact)",
            ),
            (
                &[b_impact],
                b_push,
                Condition::gt(damper_over(&spring_behind)),
                "backward_impact -> backward (the damper below the spring)",
            ),
            (
                &[b_push],
                b_impact,
                Condition::lt(damper_over(&spring_behind)),
                "backward -> backward_impact (the damper above the spring)",
            ),
            (
                &[b_push],
                b_free,
                Condition::gt(net(&spring_behind)),
                "backward -> backward_released (the contact would pull)",
            ),
            (
                &[b_free],
                b_push,
                Condition::lt(net(&spring_behind)),
                "backward_released -> backward (pushing again)",
            ),
            (
                &[b_impact, b_push, b_free],
                gap,
                Condition::gt(&behind),
                "backward -> gap (apart)",
            ),
        ];
        for (from, to, guard, label) in edges {
            s.transition(contact, from, to, guard, label)?;
        }
        Ok(())
    }
}

/// An ideal planetary gear set without inertia or losses (MSL `IdealPlanetary`): a sun, a
/// ring and the planet carrier, with `ratio` the ring's teeth over the sun's (> 0, e.g.
/// 100/50). `(1 + ratio)·carrier.w = sun.w + ratio·ring.w` (a kinematic constraint),
/// `ring.tau = ratio·sun.tau`, `carrier.tau = −(1 + ratio)·sun.tau` (power balance). With
/// the ring held the carrier turns at `sun.w/(1 + ratio)`; with sun and ring locked
/// together, everything turns as one.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdealPlanetary {
    /// Ring teeth over sun teeth.
    pub ratio: f64,
}

impl Default for IdealPlanetary {
    /// `ratio = 100/50` (the Modelica library's start value).
    fn default() -> Self {
        IdealPlanetary { ratio: 2.0 }
    }
}

impl Component for IdealPlanetary {
    fn type_name(&self) -> &'static str {
        "IdealPlanetary"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let ratio = s.param("ratio", self.ratio, "1", Check::Positive)?;
        let sun = s.flange("sun")?;
        let carrier = s.flange("carrier")?;
        let ring = s.flange("ring")?;
        s.constraint((1.0 + &ratio) * carrier.w() - sun.w() - &ratio * ring.w())?;
        s.eq(ring.tau(), &ratio * sun.tau())?;
        s.eq(carrier.tau(), -(1.0 + ratio) * sun.tau())
    }
}

/// An ideal gear without inertia or losses (MSL `IdealGear`): `w_a = ratio·w_b` (a kinematic
/// constraint, so it works between inertias), `0 = ratio·flange_a.tau + flange_b.tau` (power
/// balance). `ratio` is `flange_a.phi/flange_b.phi`: above 1 it reduces speed towards
/// `flange_b`; negative reverses the direction; it must not be zero.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdealGear {
    /// Transmission ratio `w_a/w_b`.
    pub ratio: f64,
}

impl Default for IdealGear {
    /// `ratio = 1` (a rigid connection).
    fn default() -> Self {
        IdealGear { ratio: 1.0 }
    }
}

impl Component for IdealGear {
    fn type_name(&self) -> &'static str {
        "IdealGear"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let ratio = s.param("ratio", self.ratio, "1", Check::NonZero)?;
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        s.constraint(a.w() - &ratio * b.w())?;
        s.eq(ratio * a.tau() + b.tau(), 0.0)
    }
}
