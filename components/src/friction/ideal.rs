//! The ideal clutch: open or locked, with an optional torque capacity.

use clutchwork_core::{Check, Component, Domain, ModelError, Scope};
use serde::{Deserialize, Serialize};

use super::machine::{Directions, Engage, Sliding, StickSlip};
use crate::interfaces::relative_flanges;

/// An ideal clutch between `flange_a` and `flange_b`, switched by the boolean input
/// `engaged` (connect a [`BooleanSchedule`](crate::signals::BooleanSchedule)).
///
/// Equations: `w_rel = flange_b.w − flange_a.w`, `der(phi_rel) = w_rel`,
/// `flange_b.tau = tau`, `flange_a.tau = −tau`;
/// - open: `tau = 0`;
/// - locked: `w_rel = 0` (a constraint; `tau` is whatever holds it). Locking while the
///   sides slip is an inelastic collision: the engine's impulse conserves the momentum the
///   lock allows, e.g. the paper's eq. (12) `ω₁ = J_e·ω₀/(J_e + J_v)` for two inertias, and
///   dissipates `½·J_e·J_v/(J_e + J_v)·ω₀²`;
/// - with a `capacity` C: slipping forward / backward, `tau = ±C`.
///
/// Modes (variable `mode`, observed with the friction elements' codes: open 2, locked 0,
/// slipping_forward 1, slipping_backward −1; flags `free` and `locked`, with a capacity
/// `startForward` and `startBackward`): `open`, `locked`, and with a capacity
/// `slipping_forward`, `slipping_backward`. Guards: → open when `engaged` turns false (priority); when it turns
/// true, open → locked at once without a capacity (the impulsive lock), or with a capacity
/// → slipping in the direction of `w_rel` (locked if there is no slip), so that the sides
/// synchronise under `±C` in a finite time — the paper's eqs. (6)–(11), with
/// `t_c = J_e·J_v·ω₀ / (J_v·(C − T_e) + J_e·(C − T_L))`; locked → slipping_forward when
/// `tau > C`, → slipping_backward when `tau < −C`; slipping → locked when `w_rel` crosses
/// zero (while engaged).
///
/// Parameters: `capacity > 0` (N·m) if given, else an
/// [`InvalidParameter`](ModelError::InvalidParameter) error naming the clutch.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdealClutch {
    /// The largest torque a locked clutch holds (N·m); `None`: unlimited.
    pub capacity: Option<f64>,
}

/// The ideal clutch's mode names, indexed like the friction machine's modes.
const IDEAL_MODES: [&str; 4] = ["open", "locked", "slipping_forward", "slipping_backward"];

impl Component for IdealClutch {
    fn type_name(&self) -> &'static str {
        "IdealClutch"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[("capacity", "N.m")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let engaged = s.input("engaged", Domain::Boolean)?;
        let r = relative_flanges(s, false)?;
        let sliding = match self.capacity {
            Some(c) => {
                let c = s.param("capacity", c, "N.m", Check::Positive)?;
                Some(Sliding::symmetric(c.clone(), c))
            }
            None => None,
        };
        StickSlip {
            slip: r.slip,
            tau: r.tau,
            normal: Some(engaged - 0.5),
            sliding,
            engage: if self.capacity.is_some() {
                Engage::BySlip
            } else {
                Engage::Lock
            },
            directions: Directions::Both,
            names: IDEAL_MODES,
        }
        .build(s)?;
        Ok(())
    }
}
