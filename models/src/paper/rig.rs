//! The laboratory test rig (the paper's §5, Table 2), assembled from the component library:
//! a separately excited driving motor with a flywheel, a clutch, and the loading motor (an
//! inertia here: it is not loaded electrically) held by a disc brake whose static friction
//! exceeds its sliding friction.

use clutchwork_components::electrical::{DcEeMachine, DcField, Ground, VoltageSource};
use clutchwork_components::friction::{BearingFriction, FrictionLaw};
use clutchwork_components::rotational::{Fixed, Inertia};
use clutchwork_components::signals::Constant;
use clutchwork_core::{Model, ModelError};

use super::params::Rig;
use super::run::{Paths, Start};
use super::starting::{add_supply, couple};

/// The variables a run of the rig records.
pub fn paths() -> Paths {
    Paths {
        current: "motor.la.i".into(),
        motor_speed: "motor.rotor.w".into(),
        load_speed: "load.w".into(),
        load_friction: "brake".into(),
        clutch: "clutch".into(),
    }
}

/// Builds the rig for a start.
///
/// The field is excited from `U_f` before the start (the machine starts at `I_f`). Direct
/// start: the armature voltage steps to [`Rig::direct_voltage`] at `start`, the driving end
/// rigidly coupled to the loading motor. Clutch start: the driving end idles on `K·ω₀` and the
/// clutch engages at `start`. The brake's torque follows a Stribeck curve from its static
/// value (`static_ratio × steady_load`) down to the steady load.
pub fn build(p: &Rig, start: Start) -> Result<Model, ModelError> {
    let mut m = Model::new(format!("rig_{}", start.label()));
    let idle = start.initial_speed();
    add_supply(&mut m, start, p.start, p.direct_voltage(), |n| {
        p.idle_voltage(n)
    })?;
    m.add("source", VoltageSource)?;
    m.add("field_supply", Constant { k: p.field_voltage })?;
    m.add("field_source", VoltageSource)?;
    m.add("ground", Ground)?;
    let mut motor = DcEeMachine::from_rating(
        p.rated_voltage,
        p.rated_current,
        p.rated_speed_rpm,
        p.r_a,
        p.l_a,
        p.j_e,
        DcField {
            u_f: p.field_voltage,
            i_f: p.field_current,
            l_f: p.l_f,
        },
    );
    motor.w0 = idle;
    m.add("motor", motor)?;
    let mut flywheel = Inertia::new(p.flywheel);
    flywheel.w0 = idle;
    m.add("flywheel", flywheel)?;
    m.add("load", Inertia::new(p.j_m))?;
    m.add(
        "brake",
        BearingFriction {
            peak: 1.0,
            law: FrictionLaw::Stribeck {
                static_: p.static_load(),
                kinetic: p.steady_load,
                w_s: p.brake_stribeck_speed,
                delta: 1.0,
                viscous: 0.0,
            },
            use_heat_port: false,
        },
    )?;
    m.add("housing", Fixed)?;
    for (a, b) in [
        ("supply.y", "source.v"),
        ("source.p", "motor.p"),
        ("source.n", "motor.n"),
        ("field_supply.y", "field_source.v"),
        ("field_source.p", "motor.fp"),
        ("field_source.n", "motor.fn"),
        ("source.n", "ground.p"),
        ("field_source.n", "ground.p"),
        ("motor.flange", "flywheel.flange_a"),
        ("load.flange_b", "brake.flange_a"),
        ("brake.support", "housing.flange"),
    ] {
        m.connect(a, b)?;
    }
    couple(
        &mut m,
        start,
        p.engagement,
        p.start,
        "flywheel.flange_b",
        "load.flange_a",
    )?;
    Ok(m)
}
