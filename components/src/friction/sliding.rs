//! Friction on a sliding body: the translational counterparts of the rotational brake and
//! bearing friction, from the same stick/slip machine and friction laws.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Domain, Expr, ModelError, Scope};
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
