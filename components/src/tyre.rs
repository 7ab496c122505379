//! A tyre that slips: its longitudinal force as a function of the slip between the wheel's
//! rolling speed and the road.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Domain, Expr, ModelError, Scope};
use serde::{Deserialize, Serialize};

/// The force coefficient `μ(κ)` of a tyre (its longitudinal force over its normal load) as a
/// function of the slip `κ`; odd in `κ`, so a wheel turning faster than it rolls pushes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SlipCurve {
    /// Linear up to saturation: `μ(κ) = clamp(stiffness·κ, −mu_max, mu_max)`.
    Linear {
        /// The slope at zero slip, the longitudinal slip stiffness over the load (> 0).
        stiffness: f64,
        /// The largest coefficient, reached at `κ = mu_max/stiffness` (> 0).
        mu_max: f64,
    },
    /// Pacejka's Magic Formula: `μ(κ) = D·sin(C·atan(B·κ − E·(B·κ − atan(B·κ))))`.
    Magic {
        /// The stiffness factor (> 0).
        #[serde(rename = "B")]
        b: f64,
        /// The shape factor (> 0; about 1.65 for longitudinal force).
        #[serde(rename = "C")]
        c: f64,
        /// The peak coefficient (> 0).
        #[serde(rename = "D")]
        d: f64,
        /// The curvature factor (≤ 1, so the curve rises to its peak).
        #[serde(rename = "E")]
        e: f64,
    },
}

impl Default for SlipCurve {
    /// The Magic Formula of a dry road: `B = 10`, `C = 1.9`, `D = 1`, `E = 0.97`.
    fn default() -> Self {
        SlipCurve::Magic {
            b: 10.0,
            c: 1.9,
            d: 1.0,
            e: 0.97,
        }
    }
}

impl SlipCurve {
    /// Declares the curve's coefficients as parameters (named as its keys) and returns
    /// `μ(kappa)`.
    fn declare(&self, s: &mut Scope, kappa: &Expr) -> Result<Expr, ModelError> {
        Ok(match self {
            SlipCurve::Linear { stiffness, mu_max } => {
                let k = s.param("stiffness", *stiffness, "1", Check::Positive)?;
                let top = s.param("mu_max", *mu_max, "1", Check::Positive)?;
                (k * kappa).clamp(-&top, top)
            }
            SlipCurve::Magic { b, c, d, e } => {
                let b = s.param("B", *b, "1", Check::Positive)?;
                let c = s.param("C", *c, "1", Check::Positive)?;
                let d = s.param("D", *d, "1", Check::Positive)?;
                let e = s.param("E", *e, "1", Check::AtMost(1.0))?;
                let bk = b * kappa;
                d * (c * (&bk - e * (&bk - bk.atan())).atan()).sin()
            }
        })
    }
}

/// A wheel whose tyre slips on the road, without inertia: the axle `flange_r` (rotational)
/// and the contact `flange_t` (translational, the body the tyre pushes: a `Mass`, or a
/// `Vehicle` at its `flange_t` with its own axle left unconnected).
///
/// Equations, with `w = flange_r.w`, `v = flange_t.v`:
/// - the slip speed `v_slip = radius·w − v` and the slip
///   `slip = v_slip / max(|v|, v_min)` (SAE's `κ`, its denominator kept from zero so that
///   standing and starting need no special case: below `v_min` the tyre acts as a stiff
///   damper on the slip speed);
/// - the force on the body `f = f_n·mu`, `mu = μ(slip)` of the [`SlipCurve`];
/// - `flange_t.f = −f`, `flange_r.tau = radius·f`.
///
/// Where nothing turns with the axle (a torque straight onto it), the slip is what makes
/// `μ(slip) = tau/(radius·f_n)`: a nonlinear equation the run solves at every step (beyond
/// the curve's peak no slip gives the torque: the run stops, naming the loop in `slip`).
///
/// Energy: dissipates `f·v_slip` (≥ 0: the force has the slip's sign), stores nothing.
/// Parameters: `radius > 0` (m), `f_n ≥ 0` (N), `v_min > 0` (m/s) and the curve's.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlipTyre {
    /// The rolling radius (m).
    pub radius: f64,
    /// The normal load on the tyre (N).
    pub f_n: f64,
    /// The speed below which the slip's denominator is held (m/s).
    pub v_min: f64,
    /// The force coefficient over the slip.
    pub curve: SlipCurve,
}

impl Default for SlipTyre {
    /// A car's tyre: 0.3 m, a quarter of 1600 kg (about 3923 N), `v_min = 0.1 m/s`, the dry
    /// Magic Formula.
    fn default() -> Self {
        SlipTyre {
            radius: 0.3,
            f_n: 400.0 * crate::G_N,
            v_min: 0.1,
            curve: SlipCurve::default(),
        }
    }
}

impl Component for SlipTyre {
    fn type_name(&self) -> &'static str {
        "SlipTyre"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let radius = s.param("radius", self.radius, "m", Check::Positive)?;
        let f_n = s.param("f_n", self.f_n, "N", Check::NonNegative)?;
        let v_min = s.param("v_min", self.v_min, "m/s", Check::Positive)?;
        let axle = s.flange("flange_r")?;
        let contact = s.port("flange_t", Domain::Translational)?;
        let v_slip = s.var("v_slip", "m/s")?;
        let slip = s.var("slip", "1")?;
        let mu = s.var("mu", "1")?;
        let f = s.var("f", "N")?;
        s.eq(&v_slip, &radius * axle.w() - contact.v())?;
        s.eq(&slip * contact.v().abs().max(v_min), &v_slip)?;
        let curve = self.curve.declare(s, &slip)?;
        s.eq(&mu, curve)?;
        s.eq(&f, f_n * &mu)?;
        s.eq(contact.f(), -&f)?;
        s.eq(axle.tau(), radius * &f)?;
        s.dissipation(f * v_slip);
        Ok(())
    }
}
