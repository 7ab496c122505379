//! Friction laws: the sliding coefficient as a function of the relative speed, and the
//! static coefficient that limits sticking.

use clutchwork_core::{Check, Expr, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::interfaces::invalid;

/// A friction characteristic, pluggable into every friction element of this module.
///
/// A law gives two dimensionless coefficients (or, for [`BearingFriction`](super::BearingFriction),
/// torques): `μ(|w|)`, used while sliding at relative speed `w`, and the static coefficient
/// `μ_s`, the largest holding coefficient while stuck. The element multiplies both by its
/// normal force (`cgeo·fn` for a clutch or brake). Every law satisfies `μ_s ≥ μ(0)`, so a
/// breakaway never starts against a torque that would at once stop it again.
///
/// The scalar coefficients become parameters of the element (named as the fields, the
/// Stribeck curve's `static_` as `static`), so they
/// can be changed with [`Model::set_param`](clutchwork_core::Model::set_param); the relations
/// between them (`mu_static ≥ mu_kinetic`, …) are checked when the element is built and on
/// every later change of either (`Scope::require`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum FrictionLaw {
    /// Coulomb friction: `μ(w) = mu` at every speed; `μ_s = peak·mu`.
    Coulomb {
        /// The friction coefficient (> 0).
        mu: f64,
    },
    /// Static-kinetic friction (the paper's `f_s` / `f_r` model): `μ(w) = mu_kinetic`,
    /// `μ_s = mu_static`.
    StaticKinetic {
        /// The static coefficient (≥ `mu_kinetic`).
        mu_static: f64,
        /// The kinetic (sliding) coefficient (> 0).
        mu_kinetic: f64,
    },
    /// The Stribeck curve:
    /// `μ(w) = kinetic + (static − kinetic)·exp(−(|w|/w_s)^delta) + viscous·|w|`,
    /// `μ_s = static_` (the curve's value at rest, so the torque does not drop at breakaway;
    /// it falls with speed).
    Stribeck {
        /// The coefficient at rest (≥ `kinetic`).
        #[serde(rename = "static")]
        static_: f64,
        /// The coefficient the curve falls to (> 0).
        kinetic: f64,
        /// The Stribeck speed (rad/s or m/s, > 0).
        w_s: f64,
        /// The exponent (≥ 1; below 1 the curve's slope at rest is infinite); 1 if not given.
        #[serde(default = "one")]
        delta: f64,
        /// The viscous coefficient per unit speed (≥ 0); 0 if not given.
        #[serde(default)]
        viscous: f64,
    },
    /// A table of `|w|` (like the Modelica library's `mu_pos`): linear between breakpoints,
    /// extrapolated through the last two (held at zero should that reach zero); a one-row
    /// table is a constant. `μ_s = peak·values[0]`.
    Table {
        /// Speeds, strictly increasing from 0.
        speeds: Vec<f64>,
        /// The coefficient at each speed (> 0).
        values: Vec<f64>,
    },
}

impl Default for FrictionLaw {
    /// Coulomb friction with `mu = 0.5` (the Modelica library's default table).
    fn default() -> Self {
        FrictionLaw::Coulomb { mu: 0.5 }
    }
}

/// The default Stribeck exponent.
fn one() -> f64 {
    1.0
}

/// A law's coefficients as expressions.
pub(crate) struct Coefficients {
    /// The sliding coefficient `μ(|w|)`.
    pub sliding: Expr,
    /// The static coefficient `μ_s`.
    pub at_rest: Expr,
}

impl FrictionLaw {
    /// Checks the law, declares its parameters (and `peak`, for the laws whose static
    /// coefficient is `peak` times the value at rest) and returns its coefficients at the
    /// speed `speed` (which must be `≥ 0`: the element passes `|w_rel|`), in `unit`; a
    /// Stribeck speed is in `speed_unit` (`1/s` for a rotational element's rad/s, `m/s` for
    /// a translational one's).
    pub(crate) fn declare(
        &self,
        s: &mut Scope,
        speed: &Expr,
        peak: f64,
        (unit, speed_unit): (&'static str, &'static str),
    ) -> Result<Coefficients, ModelError> {
        let own_static = |s: &Scope, law: &str| {
            if peak == 1.0 {
                Ok(())
            } else {
                Err(invalid(
                    s,
                    "peak",
                    peak,
                    &format!("the {law} law has its own static coefficient, so peak must be 1"),
                ))
            }
        };
        match self {
            FrictionLaw::Coulomb { mu } => {
                let peak = s.param("peak", peak, "1", Check::AtLeast(1.0))?;
                let mu = s.param("mu", *mu, unit, Check::Positive)?;
                Ok(Coefficients {
                    at_rest: peak * &mu,
                    sliding: mu,
                })
            }
            FrictionLaw::StaticKinetic {
                mu_static,
                mu_kinetic,
            } => {
                own_static(s, "static-kinetic")?;
                let kinetic = s.param("mu_kinetic", *mu_kinetic, unit, Check::Positive)?;
                let at_rest = s.param("mu_static", *mu_static, unit, Check::Positive)?;
                s.require("mu_static", Order::AtLeast, "mu_kinetic")?;
                Ok(Coefficients {
                    sliding: kinetic,
                    at_rest,
                })
            }
            FrictionLaw::Stribeck {
                static_,
                kinetic,
                w_s,
                delta,
                viscous,
            } => {
                own_static(s, "Stribeck")?;
                let kin = s.param("kinetic", *kinetic, unit, Check::Positive)?;
                let stat = s.param("static", *static_, unit, Check::Positive)?;
                s.require("static", Order::AtLeast, "kinetic")?;
                let w_s = s.param("w_s", *w_s, speed_unit, Check::Positive)?;
                let delta = s.param("delta", *delta, "1", Check::AtLeast(1.0))?;
                let viscous = s.param("viscous", *viscous, unit, Check::NonNegative)?;
                let decay = (-(speed / w_s).pow(delta)).exp();
                Ok(Coefficients {
                    sliding: &kin + (&stat - &kin) * decay + viscous * speed,
                    at_rest: stat,
                })
            }
            FrictionLaw::Table { speeds, values } => {
                check_table(s, speeds, values)?;
                let peak = s.param("peak", peak, "1", Check::AtLeast(1.0))?;
                let table = s.table("table", speed.clone(), speeds.clone(), values.clone())?;
                let n = speeds.len();
                let sliding = if n >= 2 {
                    // Beyond the last breakpoint: on through the last two points.
                    let slope = (values[n - 1] - values[n - 2]) / (speeds[n - 1] - speeds[n - 2]);
                    (table + slope * (speed - speeds[n - 1]).max(0.0)).max(0.0)
                } else {
                    table
                };
                Ok(Coefficients {
                    sliding,
                    at_rest: peak * values[0],
                })
            }
        }
    }
}

/// A friction table starts at speed 0, rises strictly and has positive values.
fn check_table(s: &Scope, speeds: &[f64], values: &[f64]) -> Result<(), ModelError> {
    if speeds.is_empty() || speeds.len() != values.len() {
        return Err(invalid(
            s,
            "values",
            values.len() as f64,
            &format!(
                "a friction table needs one value per speed and at least one row ({} speeds)",
                speeds.len()
            ),
        ));
    }
    check_speeds(s, speeds)?;
    for (k, &v) in values.iter().enumerate() {
        if let Some(reason) = Check::Positive.violation(v) {
            return Err(invalid(s, &format!("values[{k}]"), v, &reason));
        }
    }
    Ok(())
}

/// The speeds of a table of `|w|` (not empty) start at 0 and rise strictly.
pub(crate) fn check_speeds(s: &Scope, speeds: &[f64]) -> Result<(), ModelError> {
    if speeds[0] != 0.0 {
        return Err(invalid(
            s,
            "speeds[0]",
            speeds[0],
            "the table must start at speed 0",
        ));
    }
    for k in 1..speeds.len() {
        if !(speeds[k].is_finite() && speeds[k] > speeds[k - 1]) {
            return Err(invalid(
                s,
                &format!("speeds[{k}]"),
                speeds[k],
                "speeds must be finite and strictly increasing",
            ));
        }
    }
    Ok(())
}
