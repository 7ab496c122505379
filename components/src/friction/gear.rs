//! The lossy gear: an ideal gear with mesh efficiency and bearing friction, which can stick.

use clutchwork_core::{Check, Component, Expr, ModelError, Scope};
use serde::{Deserialize, Serialize};

use super::law::check_speeds;
use super::machine::{Directions, Sliding, StickSlip};
use crate::interfaces::{invalid, lose};

/// A gear with mesh efficiency and bearing friction that may stick at zero speed (MSL
/// `Rotational.Components.LossyGear`), its housing fixed (the library's support connected to
/// a `Fixed`).
///
/// Equations, with `w_a = flange_a.w` and `tau_a = flange_a.tau`:
/// - `w_a = ratio·flange_b.w` (a kinematic constraint, in every mode);
/// - `0 = flange_b.tau + ratio·(tau_a − tauLoss)`: `tauLoss` is the torque the teeth and
///   bearings lose, referred to `flange_a`; they dissipate `tauLoss·w_a`.
///
/// The loss table gives, at `|w_a|`, the mesh efficiencies `eta_mf1` (`flange_a` drives) and
/// `eta_mf2` (`flange_b` drives) and the bearing friction torques `tau_bf1`, `tau_bf2`
/// referred to `flange_a` (when `flange_a`, `flange_b` drives), linear between its rows and
/// held beyond the last. Rolling, the loss is that of the quadrant the power flows in:
/// - forward (`w_a > 0`): `q1 = (1 − eta_mf1)·tau_a + tau_bf1` if `flange_a` drives,
///   `q2 = (1 − 1/eta_mf2)·tau_a + tau_bf2` if `flange_b` does;
/// - backward (`w_a < 0`): `q3 = (1 − eta_mf1)·tau_a − tau_bf1` if `flange_a` drives,
///   `q4 = (1 − 1/eta_mf2)·tau_a − tau_bf2` if `flange_b` does.
///
/// The library decides which side drives by the sign of `tau_a ∓ tau_bf_a` (`tau_bf_a`, the
/// bearing friction on `flange_a`'s side, is defined so that the two quadrants' losses are
/// equal there). As `eta_mf1 ≤ 1 ≤ 1/eta_mf2`, its choice is always the loss of the larger
/// magnitude: `tauLoss = max(q1, q2)` forward, `min(q3, q4)` backward. So rolling forward
/// with `flange_a` driving, `−flange_b.tau = ratio·(eta_mf1·tau_a − tau_bf1)`; with `flange_b`
/// driving, `−tau_a = eta_mf2·(flange_b.tau/ratio − tau_bf2)`. (With both efficiencies 1 and `tau_bf1 ≠ tau_bf2` the library's split of the bearing
/// friction is arbitrary, its documentation says: it switches between the two at
/// `tau_a = ±tau_bf1/2`; here the larger holds.)
///
/// Modes (variable `mode`, the library's codes −1 backward, 0 stuck, 1 forward, 2 free, and
/// the flags `free`, `locked`, `startForward`, `startBackward`): `free` (only until the event
/// iteration at the start, which puts it stuck or rolling by the sign of `w_a`), `stuck`
/// (`w_a = 0`, a holding constraint; `tauLoss` is the loss torque that holds it), `forward`,
/// `backward`. Guards: stuck → forward when `tauLoss` exceeds `max(q1, q2)` at rest (the
/// table's first row), → backward when it falls below `min(q3, q4)` at rest; forward → stuck
/// when `w_a` falls through 0, backward → stuck when it rises through 0. These are the
/// library's `startForward`/`startBackward` conditions and its `mode` machine; see the
/// module documentation for what is shared with every friction element.
///
/// A lossless table (every row `eta_mf1 = eta_mf2 = 1`, no bearing friction) is an ideal
/// gear, `tauLoss = 0`, its `mode` always 2 (the library's `ideal`).
///
/// Parameters: `ratio ≠ 0` (`flange_a.phi/flange_b.phi`); the table's columns `speeds`
/// (rad/s, from 0, strictly increasing), `eta_mf1`, `eta_mf2` (in (0, 1]), `tau_bf1`,
/// `tau_bf2` (N·m, ≥ 0), one value per speed. Bad values are an
/// [`InvalidParameter`](ModelError::InvalidParameter) error naming the gear and the entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LossyGear {
    /// Transmission ratio `flange_a.phi/flange_b.phi`.
    pub ratio: f64,
    /// The loss table's speeds `|w_a|` (rad/s).
    pub speeds: Vec<f64>,
    /// The mesh efficiency when `flange_a` drives, at each speed.
    pub eta_mf1: Vec<f64>,
    /// The mesh efficiency when `flange_b` drives, at each speed.
    pub eta_mf2: Vec<f64>,
    /// The bearing friction referred to `flange_a` when `flange_a` drives (N·m).
    pub tau_bf1: Vec<f64>,
    /// The bearing friction referred to `flange_a` when `flange_b` drives (N·m).
    pub tau_bf2: Vec<f64>,
    /// Whether its losses leave through a heat port, `heat_port` (MSL's `useHeatPort`),
    /// to warm what it is connected to, instead of being dissipated.
    pub use_heat_port: bool,
}

impl Default for LossyGear {
    /// The Modelica library's defaults: `ratio = 1`, the lossless table `[0, 1, 1, 0, 0]`.
    fn default() -> Self {
        LossyGear::constant(1.0, [1.0, 1.0, 0.0, 0.0])
    }
}

impl LossyGear {
    /// A gear whose losses do not depend on speed: a one-row table
    /// `[eta_mf1, eta_mf2, tau_bf1, tau_bf2]`.
    pub fn constant(ratio: f64, [eta_mf1, eta_mf2, tau_bf1, tau_bf2]: [f64; 4]) -> LossyGear {
        LossyGear {
            ratio,
            speeds: vec![0.0],
            eta_mf1: vec![eta_mf1],
            eta_mf2: vec![eta_mf2],
            tau_bf1: vec![tau_bf1],
            tau_bf2: vec![tau_bf2],
            use_heat_port: false,
        }
    }

    /// The table's columns after the speeds, by name, with their lossless values (an
    /// efficiency's 1, a friction torque's 0).
    fn columns(&self) -> [(&'static str, &[f64], f64); 4] {
        [
            ("eta_mf1", &self.eta_mf1, 1.0),
            ("eta_mf2", &self.eta_mf2, 1.0),
            ("tau_bf1", &self.tau_bf1, 0.0),
            ("tau_bf2", &self.tau_bf2, 0.0),
        ]
    }

    /// Checks the loss table: speeds from 0, strictly increasing, and in every column one
    /// value per speed, an efficiency in (0, 1], a friction torque `≥ 0`.
    fn check_table(&self, s: &Scope) -> Result<(), ModelError> {
        if self.speeds.is_empty() {
            return Err(invalid(
                s,
                "speeds",
                0.0,
                "the loss table needs at least one row",
            ));
        }
        check_speeds(s, &self.speeds)?;
        for (name, values, lossless) in self.columns() {
            if values.len() != self.speeds.len() {
                return Err(invalid(
                    s,
                    name,
                    values.len() as f64,
                    &format!("one value per speed: {} speeds", self.speeds.len()),
                ));
            }
            for (k, &v) in values.iter().enumerate() {
                let reason = if lossless == 1.0 {
                    (!(v > 0.0 && v <= 1.0)).then(|| "an efficiency must lie in (0, 1]".into())
                } else {
                    Check::NonNegative.violation(v)
                };
                if let Some(reason) = reason {
                    return Err(invalid(s, &format!("{name}[{k}]"), v, &reason));
                }
            }
        }
        Ok(())
    }
}

/// A column of the loss table as a function of `speed` (a constant if it does not vary).
fn column(
    s: &mut Scope,
    name: &str,
    speed: &Expr,
    xs: &[f64],
    ys: &[f64],
) -> Result<Expr, ModelError> {
    match ys.iter().all(|&y| y == ys[0]) {
        true => Ok(Expr::c(ys[0])),
        false => s.table(name, speed.clone(), xs.to_vec(), ys.to_vec()),
    }
}

/// The losses of the two quadrants of one direction of rolling, `(a drives, b drives)`:
/// `(1 − eta_mf1)·tau_a ± tau_bf1` and `(1 − 1/eta_mf2)·tau_a ± tau_bf2`, the bearing
/// friction's sign `sign` that of the speed.
fn quadrants(tau_a: &Expr, [eta1, eta2, bf1, bf2]: &[Expr; 4], sign: f64) -> (Expr, Expr) {
    (
        (1.0 - eta1) * tau_a + sign * bf1,
        (1.0 - 1.0 / eta2) * tau_a + sign * bf2,
    )
}

impl Component for LossyGear {
    fn type_name(&self) -> &'static str {
        "LossyGear"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        &[
            ("speeds", "rad/s"),
            ("eta_mf1", "1"),
            ("eta_mf2", "1"),
            ("tau_bf1", "N.m"),
            ("tau_bf2", "N.m"),
        ]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let ratio = s.param("ratio", self.ratio, "1", Check::NonZero)?;
        self.check_table(s)?;
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let w_a = s.var("w_a", "rad/s")?;
        let tau_loss = s.var("tauLoss", "N.m")?;
        s.eq(&w_a, a.w())?;
        s.constraint(a.w() - &ratio * b.w())?;
        s.eq(b.tau() + ratio * (a.tau() - &tau_loss), 0.0)?;
        lose(s, &tau_loss * &w_a, self.use_heat_port)?;

        let columns = self.columns();
        if columns
            .iter()
            .all(|(_, values, lossless)| values.iter().all(|v| v == lossless))
        {
            s.observe("mode", "1", 2.0)?;
            return s.eq(&tau_loss, 0.0);
        }
        // The losses while rolling, at `|w_a|`, and at rest (the table's first row).
        let speed = w_a.abs();
        let mut at_speed =
            |(name, values, _): (&str, &[f64], f64)| column(s, name, &speed, &self.speeds, values);
        let rolling = [
            at_speed(columns[0])?,
            at_speed(columns[1])?,
            at_speed(columns[2])?,
            at_speed(columns[3])?,
        ];
        let rest = columns.map(|(_, values, _)| Expr::c(values[0]));
        let tau_a = a.tau();
        let (q1, q2) = quadrants(tau_a, &rolling, 1.0);
        let (q3, q4) = quadrants(tau_a, &rolling, -1.0);
        let (q1_0, q2_0) = quadrants(tau_a, &rest, 1.0);
        let (q3_0, q4_0) = quadrants(tau_a, &rest, -1.0);
        StickSlip::friction(
            a.w().clone(),
            tau_loss,
            None,
            Sliding {
                forward: q1.max(q2),
                backward: q3.min(q4),
                upper: q1_0.max(q2_0),
                lower: q3_0.min(q4_0),
            },
            Directions::Both,
        )
        .build(s)?;
        Ok(())
    }
}
