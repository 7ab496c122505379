//! A road vehicle in one block (MSL `Translational.Components.Vehicle`): its body, wheels,
//! rolling resistance, aerodynamic drag and grade, with the mass, `g` and the road's
//! inclination entered once.

use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, ModelError, Order, Scope};
use serde::{Deserialize, Serialize};

use crate::friction::rolling;
use crate::interfaces::checked;
use crate::G_N;

/// A vehicle driven at its axle (MSL `Vehicle`, with the library's stick/slip rolling
/// resistance instead of MSL's regularised one).
///
/// Connectors: `flange_r`, the driven axle (rotational; leave it unconnected for a trailer),
/// and `flange_t`, the body's tow point (translational, moving with the body; leave it
/// unconnected if nothing is coupled). With `use_inclination_input`, the real input
/// `inclination` replaces the key of that name.
///
/// Equations, with `v` the body's velocity (a state, `v(0) = v0`), `s` its position
/// (`s(0) = s0`), `a = der(v)`, the road's angle `α = atan(inclination)` (inclination is the
/// road's rise over its run, `0.05` or `"5 %"` for 5 %) and `N = m·g·cos α`:
/// - the wheels roll without slip: `v = r·flange_r.w`;
/// - the axle: `r·F = flange_r.tau − j·a/r`, where `F` (`f_traction`) pushes the body and `j`
///   is the rotating inertia of the wheels and what turns with them (0: massless);
/// - the body: `m·a = F + flange_t.f − f_roll − f_drag − f_grade`, with the grade's pull
///   `f_grade = m·g·sin α`, the drag `f_drag = ½·rho·cd·area·(v − v_wind)·|v − v_wind|`
///   (`v_wind` the wind's velocity along the road) and the rolling resistance `f_roll`: held
///   up to `f_static·N` while the vehicle stands (a constraint `v = 0`), `f_dynamic·N`
///   against the motion while it rolls.
///
/// Modes (variable `mode`): those of [`RollingResistance`](crate::friction::RollingResistance)
/// (`free` until the start's event iteration, `stuck`, `forward`, `backward`), with its
/// guards: breakaway when the force on the standing vehicle passes `±f_static·N`, a stop when
/// `v` crosses 0. With `v_reg > 0` instead (MSL's `reg = Linear`, `vReg`), no modes:
/// `f_roll = f_dynamic·N·clamp(v/v_reg, −1, 1)`. Two vehicles coupled at their tow points
/// and standing together would hold the same constraint twice (how much each tyre holds is
/// undetermined), which the run refuses: couple them with `v_reg > 0` on one.
///
/// Stores `½·m·v² + ½·j·(v/r)²`; the drag (relative to the air) and the rolling resistance
/// dissipate; the grade and the wind (`−f_drag·v_wind`) supply.
///
/// Parameters: `m > 0` (kg), `j ≥ 0` (kg·m²), `r > 0` (m), `g > 0` (m/s², default
/// [`G_N`]), `f_dynamic > 0`, `f_static ≥ f_dynamic`, `rho`, `cd`, `area` not negative,
/// `inclination` finite; else an error naming the vehicle and the key.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Vehicle {
    /// The vehicle's mass (kg).
    pub m: f64,
    /// The rotating inertia of the wheels and what turns with them, at the axle (kg·m²).
    pub j: f64,
    /// The wheels' rolling radius (m).
    pub r: f64,
    /// The acceleration of gravity (m/s²).
    pub g: f64,
    /// The static rolling-resistance coefficient (the force to start rolling over `N`).
    pub f_static: f64,
    /// The dynamic rolling-resistance coefficient (while rolling).
    pub f_dynamic: f64,
    /// 0 for rolling resistance that sticks at standstill; a positive speed (m/s) for MSL's
    /// regularised one instead, `f_dynamic·N·clamp(v/v_reg, −1, 1)`, without a stuck mode.
    pub v_reg: f64,
    /// The road's rise over its run, `tan α` (positive uphill along +x).
    pub inclination: f64,
    /// Whether the inclination is the real input `inclination` instead of the key.
    pub use_inclination_input: bool,
    /// The air's density (kg/m³).
    pub rho: f64,
    /// The drag coefficient.
    pub cd: f64,
    /// The frontal area (m²).
    pub area: f64,
    /// The wind's velocity along +x (m/s).
    pub v_wind: f64,
    /// The velocity at the start (m/s).
    pub v0: f64,
    /// The position at the start (m).
    pub s0: f64,
}

impl Default for Vehicle {
    /// The paper's car (Table 1): 1000 kg on wheels of 0.3 m, rolling resistance 0.03
    /// static and 0.01 dynamic, drag of `cd = 0.3` on 2 m² in air of 1.2 kg/m³, on level
    /// ground, standing at the origin; wheels without inertia.
    fn default() -> Self {
        Vehicle {
            m: 1000.0,
            j: 0.0,
            r: 0.3,
            g: G_N,
            f_static: 0.03,
            f_dynamic: 0.01,
            v_reg: 0.0,
            inclination: 0.0,
            use_inclination_input: false,
            rho: 1.2,
            cd: 0.3,
            area: 2.0,
            v_wind: 0.0,
            v0: 0.0,
            s0: 0.0,
        }
    }
}

impl Component for Vehicle {
    fn type_name(&self) -> &'static str {
        "Vehicle"
    }
    fn key_units(&self) -> &'static [(&'static str, &'static str)] {
        // A parameter only where it regularises (v_reg > 0).
        &[("v_reg", "m/s")]
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let m = s.param("m", self.m, "kg", Check::Positive)?;
        let j = s.param("j", self.j, "kg.m2", Check::NonNegative)?;
        let r = s.param("r", self.r, "m", Check::Positive)?;
        let g = s.param("g", self.g, "m/s2", Check::Positive)?;
        let f_dynamic = s.param("f_dynamic", self.f_dynamic, "1", Check::Positive)?;
        let f_static = s.param("f_static", self.f_static, "1", Check::Positive)?;
        s.require("f_static", Order::AtLeast, "f_dynamic")?;
        let rho = s.param("rho", self.rho, "kg/m3", Check::NonNegative)?;
        let cd = s.param("cd", self.cd, "1", Check::NonNegative)?;
        let area = s.param("area", self.area, "m2", Check::NonNegative)?;
        let v_wind = s.param("v_wind", self.v_wind, "m/s", Check::Finite)?;
        let v0 = s.param("v0", self.v0, "m/s", Check::Finite)?;
        let s0 = s.param("s0", self.s0, "m", Check::Finite)?;
        let inclination = if self.use_inclination_input {
            if self.inclination != 0.0 {
                return Err(ModelError::InvalidParameter {
                    component: s.path(),
                    parameter: "inclination".into(),
                    value: self.inclination,
                    reason: "with use_inclination_input the inclination is the input of that \
                             name: leave the key out"
                        .into(),
                });
            }
            s.input("inclination", Domain::Real)?
        } else {
            s.param("inclination", self.inclination, "1", Check::Finite)?
        };
        let v = s.var_start("v", "m/s", v0)?;
        let pos = s.var_start("s", "m", s0)?;
        let a = s.var("a", "m/s2")?;
        let traction = s.var("f_traction", "N")?;
        let axle = s.flange("flange_r")?;
        let tow = s.port_on("flange_t", Domain::Translational, &v)?;
        s.eq(der(&pos), &v)?;
        s.eq(&a, der(&v))?;
        s.constraint(&v - &r * axle.w())?;
        s.eq(&r * &traction, axle.tau() - &j * &a / &r)?;
        // cos α and sin α of α = atan(inclination).
        let hypotenuse = (1.0 + &inclination * &inclination).sqrt();
        let normal = s.var("normal", "N")?;
        s.eq(&normal, &m * &g / &hypotenuse)?;
        let grade = s.var("f_grade", "N")?;
        s.eq(&grade, &m * &g * inclination / hypotenuse)?;
        s.supply(-(&grade * &v));
        let relative = &v - &v_wind;
        let drag = s.var("f_drag", "N")?;
        s.eq(&drag, 0.5 * rho * cd * area * &relative * relative.abs())?;
        // The drag dissipates its power relative to the air; the wind supplies the rest.
        s.dissipation(&drag * &relative);
        s.supply(-(&drag * v_wind));
        let roll = s.var("f_roll", "N")?;
        if self.v_reg > 0.0 {
            let v_reg = s.param("v_reg", self.v_reg, "m/s", Check::Positive)?;
            s.eq(&roll, f_dynamic * normal * (&v / v_reg).clamp(-1.0, 1.0))?;
            s.dissipation(&roll * &v);
        } else {
            checked(s, "v_reg", self.v_reg, Check::NonNegative)?;
            rolling(s, &v, roll.clone(), normal, f_static, f_dynamic)?;
        }
        s.eq(&m * &a, traction + tow.f() - roll - drag - grade)?;
        s.energy(0.5 * &m * &v * &v + 0.5 * j * (&v / &r) * (&v / r));
        Ok(())
    }
}
