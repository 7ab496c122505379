//! The simulated in-wheel EV drive (the paper's §4, Table 1), assembled from the component
//! library: a voltage-fed hub DC motor driving the wheel directly ("direct start") or through
//! a clutch after idling ("clutch start").

use clutchwork_components::electrical::{DcPmMachine, Ground, VoltageSource};
use clutchwork_components::friction::{BearingFriction, FrictionLaw, RollingResistance};
use clutchwork_components::rotational::{Fixed, IdealGear, Inertia};
use clutchwork_components::translational::{IdealWheel, Mass};
use clutchwork_core::{Model, ModelError};

use super::params::Vehicle;
use super::run::{Paths, Start};
use super::starting::{add_supply, couple};

/// How the vehicle's mass is represented.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// Wheel (radius r_w), mass M and rolling resistance on the road: the physical parts.
    Composed,
    /// The paper's eq. (4): an inertia `J_v = M r_w²/G²` at the motor shaft, with the
    /// resistance as a static-kinetic friction torque on it.
    Lumped,
}

/// The variables a run of the vehicle records.
pub fn paths(form: Form) -> Paths {
    Paths {
        current: "motor.la.i".into(),
        motor_speed: "motor.rotor.w".into(),
        load_speed: match form {
            Form::Composed => "wheel.flange_a.w".into(),
            Form::Lumped => "vehicle.w".into(),
        },
        load_friction: "road".into(),
        clutch: "clutch".into(),
    }
}

/// Builds the vehicle for a start.
///
/// Direct start: the armature voltage steps from 0 to [`Vehicle::direct_voltage`] at
/// `start`, the motor rigidly geared to the wheel. Clutch start: the motor idles at the idle
/// speed on the voltage `K·ω₀` (no load, so no current), and the clutch engages at `start`;
/// the voltage is held, so after lock-up the wheel creeps at the speed where the motor
/// torque balances the rolling resistance.
pub fn build(p: &Vehicle, start: Start, form: Form) -> Result<Model, ModelError> {
    let mut m = Model::new(format!("vehicle_{}", start.label()));
    let idle = start.initial_speed();
    add_supply(&mut m, start, p.start, p.direct_voltage(), |n| {
        p.idle_voltage(n)
    })?;
    m.add("source", VoltageSource)?;
    m.add("ground", Ground)?;
    let mut motor = DcPmMachine::from_rating(
        p.rated_voltage,
        p.rated_current,
        p.rated_speed_rpm,
        p.r_a,
        p.l_a,
        p.j_e,
    );
    motor.w0 = idle;
    m.add("motor", motor)?;
    m.add(
        "gear",
        IdealGear {
            ratio: p.gear_ratio,
        },
    )?;
    for (a, b) in [
        ("supply.y", "source.v"),
        ("source.p", "motor.p"),
        ("source.n", "motor.n"),
        ("source.n", "ground.p"),
    ] {
        m.connect(a, b)?;
    }
    couple(
        &mut m,
        start,
        p.engagement,
        p.start,
        "motor.flange",
        "gear.flange_a",
    )?;
    match form {
        Form::Composed => {
            m.add(
                "wheel",
                IdealWheel {
                    radius: p.wheel_radius,
                },
            )?;
            m.add("body", Mass::new(p.mass))?;
            let mut road = RollingResistance::new(p.mass, p.f_static, p.f_dynamic);
            road.g = p.g;
            m.add("road", road)?;
            m.connect("gear.flange_b", "wheel.flange_a")?;
            m.connect("wheel.flange_b", "body.flange_a")?;
            m.connect("body.flange_b", "road.flange")?;
        }
        Form::Lumped => {
            // The wheel-side inertia M·r_w² and resistance torques f·M·g·r_w, behind the gear,
            // which refers them to the motor shaft as J_v = M·r_w²/G² and f·M·g·r_w/G: eq. (5).
            let g2 = p.gear_ratio * p.gear_ratio;
            m.add("vehicle", Inertia::new(p.j_v() * g2))?;
            m.add(
                "road",
                BearingFriction {
                    peak: 1.0,
                    law: FrictionLaw::StaticKinetic {
                        mu_static: p.static_torque() * p.gear_ratio,
                        mu_kinetic: p.dynamic_torque() * p.gear_ratio,
                    },
                    use_heat_port: false,
                },
            )?;
            m.add("earth", Fixed)?;
            m.connect("gear.flange_b", "vehicle.flange_a")?;
            m.connect("vehicle.flange_b", "road.flange_a")?;
            m.connect("road.support", "earth.flange")?;
        }
    }
    Ok(m)
}
