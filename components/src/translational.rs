//! Translational mechanics and vehicle loads: masses, supports, force sources, the ideal
//! wheel between rotation and translation, grade and aerodynamic drag.
//!
//! Sign conventions as in the Modelica Standard Library: a translational flange carries the
//! velocity `v` (positive along +x) and the force `f` acting on the component at that flange
//! (positive into it). Connecting flanges makes their velocities equal and their forces sum
//! to zero, so a load that pushes its flange with force `F` along +x states `flange.f = −F`.
//! The vehicle moves forwards along +x.

use crate::G_N;
use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, ModelError, Scope};
use serde::{Deserialize, Serialize};

/// A rigid sliding body: `m·der(v) = flange_a.f + flange_b.f`, `der(s) = v`, `a = der(v)`.
/// Stores `½·m·v²`. `m` must be positive, `v0` and `s0` finite.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Mass {
    /// Mass (kg).
    pub m: f64,
    /// Initial velocity (m/s).
    pub v0: f64,
    /// Initial position (m).
    pub s0: f64,
}

impl Default for Mass {
    /// `m = 1 kg` (the Modelica library's default), at rest at the origin.
    fn default() -> Self {
        Mass::new(1.0)
    }
}

impl Mass {
    /// A mass at rest at the origin.
    pub fn new(m: f64) -> Mass {
        Mass {
            m,
            v0: 0.0,
            s0: 0.0,
        }
    }

    /// A mass moving at `v0`, starting at the origin.
    pub fn moving(m: f64, v0: f64) -> Mass {
        Mass { m, v0, s0: 0.0 }
    }
}

impl Component for Mass {
    fn type_name(&self) -> &'static str {
        "Mass"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let m = s.param("m", self.m, "kg", Check::Positive)?;
        let v0 = s.param("v0", self.v0, "m/s", Check::Finite)?;
        let s0 = s.param("s0", self.s0, "m", Check::Finite)?;
        let v = s.var_start("v", "m/s", v0)?;
        let pos = s.var_start("s", "m", s0)?;
        let a = s.var("a", "m/s2")?;
        let fa = s.port_on("flange_a", Domain::Translational, &v)?;
        let fb = s.port_on("flange_b", Domain::Translational, &v)?;
        s.eq(der(&pos), &v)?;
        s.eq(&a, der(&v))?;
        s.eq(&m * &a, fa.f() + fb.f())?;
        s.energy(0.5 * &m * &v * &v);
        Ok(())
    }
}

/// A translational flange held still: `v = 0` (a kinematic constraint).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FixedTranslational;

impl Component for FixedTranslational {
    fn type_name(&self) -> &'static str {
        "FixedTranslational"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.port("flange", Domain::Translational)?;
        s.constraint(f.v().clone())
    }
}

/// Pushes its flange along +x with the input force `f` (reacting on a fixed support):
/// `flange.f = −f`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ForceSource;

impl Component for ForceSource {
    fn type_name(&self) -> &'static str {
        "ForceSource"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let force = s.input("f", Domain::Real)?;
        let f = s.port("flange", Domain::Translational)?;
        s.supply(&force * f.v());
        s.eq(f.f(), -force)
    }
}

/// A wheel rolling without slip, without inertia (MSL `IdealRollingWheel`): rotational flange
/// `flange_a` (the axle), translational flange `flange_b` (the contact with the vehicle body):
/// `flange_b.v = radius·flange_a.w` (a kinematic constraint), `0 = radius·flange_b.f +
/// flange_a.tau` (power balance `tau·w + f·v = 0`). A driving torque τ on the axle pushes
/// the body with `τ/radius`. `radius` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdealWheel {
    /// Rolling radius (m).
    pub radius: f64,
}

impl Default for IdealWheel {
    /// `radius = 0.3 m` (a passenger-car tyre).
    fn default() -> Self {
        IdealWheel { radius: 0.3 }
    }
}

impl Component for IdealWheel {
    fn type_name(&self) -> &'static str {
        "IdealWheel"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let r = s.param("radius", self.radius, "m", Check::Positive)?;
        let axle = s.flange("flange_a")?;
        let road = s.port("flange_b", Domain::Translational)?;
        s.constraint(road.v() - &r * axle.w())?;
        s.eq(r * road.f() + axle.tau(), 0.0)
    }
}

/// The downhill pull of gravity on a vehicle on a grade of angle θ: a force `m·g·sin θ`
/// against +x, `flange.f = m·g·sin θ` (θ > 0 uphill in the direction of motion). `mass` and
/// `g` must be positive, `grade` within [−π/2, π/2].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GradeForce {
    /// Vehicle mass (kg).
    pub mass: f64,
    /// Road angle θ (rad), positive uphill along +x.
    pub grade: f64,
    /// Gravitational acceleration (m/s²).
    pub g: f64,
}

impl Default for GradeForce {
    /// 1000 kg on level ground under standard gravity.
    fn default() -> Self {
        GradeForce::percent(1000.0, 0.0)
    }
}

impl GradeForce {
    /// A grade given in percent (rise per 100 m of run) under standard gravity.
    pub fn percent(mass: f64, percent: f64) -> GradeForce {
        GradeForce {
            mass,
            grade: (percent / 100.0).atan(),
            g: G_N,
        }
    }
}

impl Component for GradeForce {
    fn type_name(&self) -> &'static str {
        "GradeForce"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let half_pi = std::f64::consts::FRAC_PI_2;
        let m = s.param("mass", self.mass, "kg", Check::Positive)?;
        let theta = s.param("grade", self.grade, "rad", Check::Within(-half_pi, half_pi))?;
        let g = s.param("g", self.g, "m/s2", Check::Positive)?;
        let f = s.port("flange", Domain::Translational)?;
        // Gravity's work: the vehicle's potential energy is not a state of the model.
        s.supply(-(f.f() * f.v()));
        s.eq(f.f(), m * g * theta.sin())
    }
}

/// Aerodynamic drag against the motion: a force `½·ρ·c_d·A·v·|v|` opposing the velocity,
/// `flange.f = ½·ρ·c_d·A·v·|v|` (still air). `rho`, `cd`, `area` must be positive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AerodynamicDrag {
    /// Air density ρ (kg/m³).
    pub rho: f64,
    /// Drag coefficient c_d.
    pub cd: f64,
    /// Frontal area A (m²).
    pub area: f64,
}

impl Default for AerodynamicDrag {
    /// Air at 20 °C (`rho = 1.2 kg/m³`), `cd = 0.3`, `area = 2 m²`.
    fn default() -> Self {
        AerodynamicDrag {
            rho: 1.2,
            cd: 0.3,
            area: 2.0,
        }
    }
}

impl Component for AerodynamicDrag {
    fn type_name(&self) -> &'static str {
        "AerodynamicDrag"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let rho = s.param("rho", self.rho, "kg/m3", Check::Positive)?;
        let cd = s.param("cd", self.cd, "1", Check::Positive)?;
        let area = s.param("area", self.area, "m2", Check::Positive)?;
        let f = s.port("flange", Domain::Translational)?;
        let v = f.v();
        s.dissipation(f.f() * v);
        s.eq(f.f(), 0.5 * rho * cd * area * v * v.abs())
    }
}
