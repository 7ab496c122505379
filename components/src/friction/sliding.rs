//! Friction on a sliding body: the translational counterparts of the rotational brake and
//! bearing friction, from the same stick/slip machine and friction laws.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Condition, Domain, Expr, ModelError, Relation, Scope};
use serde::{Deserialize, Serialize};

use super::elements::{pressed_friction, support_friction};
use super::law::FrictionLaw;
use crate::interfaces::supported_slider;

/// A brake on a sliding body (MSL `Translational.Components.Brake`): `flange_a` and
/// `flange_b` are one rigid body, braked against `support` (connect it to a
/// `FixedTranslational` or a moving carrier) by the normal force `fn = fn_max·f_normalized`
/// (input `f_normalized`, nominally 0…1).
///
/// Equations: `flange_a.v = flange_b.v = v`, `v_rel = v − support.v`,
/// `flange_a.f + flange_b.f = f`, `support.f = −f`; with the law's `μ(|v_rel|)` and `μ_s`:
/// free (`fn ≤ 0`) `f = 0`; stuck `v_rel = 0` (a constraint; `f` is the holding force);
/// sliding `f = ±fn·μ(|v_rel|)`. The braked body feels `−f`.
///
/// Modes (variable `mode`, with the Modelica library's codes and flags) and guards as for the
/// rotational [`Brake`](super::Brake), with forces for torques and `cgeo = 1`. Parameters:
/// `fn_max > 0` (N), `peak ≥ 1` and the law's (its speeds in m/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TranslationalBrake {
    /// The largest normal force (N), at `f_normalized = 1`.
    pub fn_max: f64,
    /// The static friction coefficient over the one at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction coefficient's law over the sliding speed.
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for TranslationalBrake {
    /// 1 N at full pressure, the library's default Coulomb coefficient 0.5.
    fn default() -> Self {
        TranslationalBrake {
            fn_max: 1.0,
            peak: 1.0,
            law: FrictionLaw::Coulomb { mu: 0.5 },
            use_heat_port: false,
        }
    }
}

impl Component for TranslationalBrake {
    fn type_name(&self) -> &'static str {
        "TranslationalBrake"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "m/s"), ("values", "1")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let fn_max = s.param("fn_max", self.fn_max, "N", Check::Positive)?;
        let f_normalized = s.input("f_normalized", Domain::Real)?;
        let fnv = s.var("fn", "N")?;
        s.eq(&fnv, fn_max * f_normalized)?;
        let r = supported_slider(s, self.use_heat_port)?;
        // No geometry factor: the force is the coefficient times the normal force.
        pressed_friction(s, r, (fnv, Expr::one()), self.peak, &self.law, "m/s")
    }
}

/// Friction of a sliding body against its support (MSL's translational `SupportFriction`):
/// `flange_a` and `flange_b` are one rigid body, held or slowed against
/// `support` by a force the law gives directly (no normal force: its coefficients are
/// forces in N, its speeds in m/s).
///
/// Equations: `flange_a.v = flange_b.v = v`, `v_rel = v − support.v`,
/// `flange_a.f + flange_b.f = f`, `support.f = −f`; stuck `v_rel = 0` (a constraint; `f` the
/// holding force); sliding `f = ±F(|v_rel|)`.
///
/// Modes (variable `mode`) and guards as for the rotational
/// [`BearingFriction`](super::BearingFriction), with forces for torques: stuck → sliding when
/// the holding force exceeds the static limit `F_s`, sliding → stuck when `v_rel` crosses 0.
/// Parameters: `peak ≥ 1` and the law's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupportFriction {
    /// The static force over the force at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction force's law over the sliding speed (N).
    pub law: FrictionLaw,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for SupportFriction {
    /// A Coulomb force of 1 N (the library's default table, 1 N at every speed).
    fn default() -> Self {
        SupportFriction {
            peak: 1.0,
            law: FrictionLaw::Coulomb { mu: 1.0 },
            use_heat_port: false,
        }
    }
}

impl Component for SupportFriction {
    fn type_name(&self) -> &'static str {
        "SupportFriction"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "m/s"), ("values", "N")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r = supported_slider(s, self.use_heat_port)?;
        support_friction(s, r, self.peak, &self.law, ("N", "m/s"))
    }
}

/// A sliding mass with hard stops and friction against the ground (MSL
/// `Translational.Components.MassWithStopAndFriction`): `flange_a` and `flange_b` are one
/// rigid body of mass `m` and length `L`, its centre at `s`, sliding on a fixed surface
/// between stops that hold its ends within `[s_min, s_max]`.
///
/// Equations: `der(s) = v`, `m·der(v) = flange_a.f + flange_b.f − f`, with `f` the force
/// of the surface and the stops (positive against forward motion). Modes (variable `mode`,
/// with MSL's codes: 1 forward, 0 stuck or at a stop, −1 backward, 2 free only until the
/// start's event iteration; `stopped` is MSL's −1 / 0 / 1 for the stop the mass rests at):
/// - `forward` / `backward`: `f = ±F(|v|)`, the law's sliding force;
/// - `stuck` (between the stops): `v = 0` held by `f` up to the law's static force `F_s`
///   (a bounded hold, which carries no impulse);
/// - `at_min` / `at_max`: `v = 0` as a rigid stop, which also carries the impact: the mass
///   hits it inelastically (its kinetic energy is lost at the event).
///
/// Guards: forward → stuck when `v` falls through 0, → at_max when the front end reaches
/// `s_max` (`s + L/2 − s_max` rises through 0); backward the mirror image; stuck → forward
/// when `f > F_s` and the front is short of `s_max`, → backward when `f < −F_s` and the back
/// is short of `s_min`; at_max → backward when `f < −F_s` (pulled away against the static
/// friction), at_min → forward when `f > F_s`. The start's mode follows from `v0` and `s0`
/// (at a stop and not moving away: held there).
///
/// MSL's example parameters `F_Coulomb`, `F_Stribeck`, `fexp`, `F_prop` are the Stribeck law
/// `{ static = F_Coulomb + F_Stribeck, kinetic = F_Coulomb, w_s = 1/fexp, viscous = F_prop }`
/// (its `f0_max = 1.001·f0` is `static` here). Stores `½·m·v²`, dissipates `f·v`.
/// Parameters: `m > 0` (kg), `L ≥ 0` (m), `s_min + L < s_max`, `s0` with the body within the
/// stops, `v0` finite, `peak ≥ 1` and the law's (forces in N, speeds in m/s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MassWithStopAndFriction {
    /// The mass (kg).
    pub m: f64,
    /// The body's length (m): its ends are `s ± L/2`.
    #[serde(rename = "L")]
    pub l: f64,
    /// The stop the back end rests against (m).
    pub s_min: f64,
    /// The stop the front end rests against (m).
    pub s_max: f64,
    /// The centre's position at the start (m).
    pub s0: f64,
    /// The velocity at the start (m/s).
    pub v0: f64,
    /// The static force over the force at rest, for the Coulomb and table laws.
    pub peak: f64,
    /// The friction force's law over the sliding speed (N).
    pub law: FrictionLaw,
    /// Whether its friction losses leave through a heat port, `heat_port` (MSL's
    /// `useHeatPort`), instead of being dissipated (the impacts' are not friction).
    pub use_heat_port: bool,
}

impl Default for MassWithStopAndFriction {
    /// MSL's starting values: 1 kg, stops at ±25 m, a Coulomb force of 5 N, at rest at 0.
    fn default() -> Self {
        MassWithStopAndFriction {
            m: 1.0,
            l: 0.0,
            s_min: -25.0,
            s_max: 25.0,
            s0: 0.0,
            v0: 0.0,
            peak: 1.0,
            law: FrictionLaw::Coulomb { mu: 5.0 },
            use_heat_port: false,
        }
    }
}

/// The modes of a [`MassWithStopAndFriction`] with MSL's codes, in index order.
const STOP_MODES: [(&str, i32); 6] = [
    ("free", 2),
    ("stuck", 0),
    ("forward", 1),
    ("backward", -1),
    ("at_min", 0),
    ("at_max", 0),
];

impl Component for MassWithStopAndFriction {
    fn type_name(&self) -> &'static str {
        "MassWithStopAndFriction"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("speeds", "m/s"), ("values", "N")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let m = s.param("m", self.m, "kg", Check::Positive)?;
        let l = s.param("L", self.l, "m", Check::NonNegative)?;
        let lo = s.param("s_min", self.s_min, "m", Check::Finite)?;
        let hi = s.param("s_max", self.s_max, "m", Check::Finite)?;
        let half = 0.5 * &l;
        if self.s_min + self.l >= self.s_max {
            return Err(crate::interfaces::invalid(
                s,
                "s_max",
                self.s_max,
                "the stops must leave room for the body: s_min + L < s_max",
            ));
        }
        let room = 0.5 * self.l;
        if self.s0 - room < self.s_min || self.s0 + room > self.s_max {
            return Err(crate::interfaces::invalid(
                s,
                "s0",
                self.s0,
                "the body must start within the stops: s_min <= s0 - L/2, s0 + L/2 <= s_max",
            ));
        }
        let s0 = s.param("s0", self.s0, "m", Check::Finite)?;
        let v0 = s.param("v0", self.v0, "m/s", Check::Finite)?;
        let v = s.var_start("v", "m/s", v0)?;
        let pos = s.var_start("s", "m", s0)?;
        let a = s.port_on("flange_a", Domain::Translational, &v)?;
        let b = s.port_on("flange_b", Domain::Translational, &v)?;
        let f = s.var("f", "N")?;
        s.eq(der(&pos), &v)?;
        s.eq(&m * der(&v), a.f() + b.f() - &f)?;
        s.energy(0.5 * &m * &v * &v);
        crate::interfaces::lose(s, &f * &v, self.use_heat_port)?;
        let force = self.law.declare(s, &v.abs(), self.peak, ("N", "m/s"))?;
        let (sliding, limit) = (force.sliding, force.at_rest);

        let mode = s.coded_modes("mode", &STOP_MODES, 0)?;
        let (free, stuck, forward, backward, at_min, at_max) = (0, 1, 2, 3, 4, 5);
        let stop = |k: u32| {
            if k == at_min {
                -1.0
            } else if k == at_max {
                1.0
            } else {
                0.0
            }
        };
        s.observe(
            "stopped",
            "1",
            mode.select((0..6).map(|k| Expr::c(stop(k))).collect()),
        )?;
        s.eq_in(mode.is(&[free]), &f, 0.0)?;
        s.eq_in(mode.is(&[forward]), &f, &sliding)?;
        s.eq_in(mode.is(&[backward]), &f, -&sliding)?;
        s.holding_constraint_in(mode.is(&[stuck]), v.clone(), &f, mode, forward, backward)?;
        s.constraint_in(mode.is(&[at_min, at_max]), v.clone())?;

        // The start's relations, judged at the instant.
        let at = |e: &Expr, r: Relation| Condition::Now(e.clone(), r);
        let front = &pos + &half - &hi;
        let back = &pos - &half - &lo;
        let edges = [
            (
                free,
                at_max,
                at(&front, Relation::Ge).and(at(&v, Relation::Ge)),
                "free -> at_max (at the stop)",
            ),
            (
                free,
                at_min,
                at(&back, Relation::Le).and(at(&v, Relation::Le)),
                "free -> at_min (at the stop)",
            ),
            (
                free,
                forward,
                Condition::now_gt(v.clone()),
                "free -> forward (moving)",
            ),
            (
                free,
                backward,
                Condition::now_lt(v.clone()),
                "free -> backward (moving)",
            ),
            (
                free,
                stuck,
                Condition::All(Vec::new()),
                "free -> stuck (at rest)",
            ),
            (
                forward,
                stuck,
                Condition::falls(v.clone()),
                "forward -> stuck (sticks)",
            ),
            (
                backward,
                stuck,
                Condition::rises(v.clone()),
                "backward -> stuck (sticks)",
            ),
            (
                forward,
                at_max,
                Condition::rises(front.clone()),
                "forward -> at_max (hits the stop)",
            ),
            (
                backward,
                at_min,
                Condition::falls(back.clone()),
                "backward -> at_min (hits the stop)",
            ),
            (
                stuck,
                forward,
                Condition::gt(&f - &limit).and(Condition::lt(front.clone())),
                "stuck -> forward (breakaway)",
            ),
            (
                stuck,
                backward,
                Condition::lt(&f + &limit).and(Condition::gt(back.clone())),
                "stuck -> backward (breakaway)",
            ),
            (
                at_max,
                backward,
                Condition::lt(&f + &limit),
                "at_max -> backward (pulled away)",
            ),
            (
                at_min,
                forward,
                Condition::gt(&f - &limit),
                "at_min -> forward (pushed away)",
            ),
        ];
        for (from, to, guard, label) in edges {
            s.transition(mode, &[from], to, guard, label)?;
        }
        Ok(())
    }
}
