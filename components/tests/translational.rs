//! Translational components and vehicle loads against closed-form results.

use std::error::Error;

use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::Constant;
use clutchwork_components::translational::{
    AerodynamicDrag, FixedTranslational, ForceSource, GradeForce, IdealWheel, Mass,
};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

mod support;
use support::LockingClutch;

type TestResult = Result<(), Box<dyn Error>>;

fn run(m: Model, stop: f64, every: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop)
            .every(every)
            .tolerances(1e-10, 1e-12),
    )?)
}

fn col<'a>(res: &'a SimResult, name: &str) -> Result<&'a [f64], Box<dyn Error>> {
    res.column(name)
        .ok_or_else(|| format!("no column {name}").into())
}

#[test]
fn wheel_rolls_a_mass_with_the_reflected_inertia() -> TestResult {
    // The paper's vehicle: M = 1000 kg, r = 0.3 m; the motor's J_e = 0.5 kg m² on the axle.
    let (tau, j, r, mass) = (150.0, 0.5, 0.3, 1000.0);
    let mut m = Model::new("rolling");
    m.add("torque", Constant { k: tau })?;
    m.add("drive", TorqueSource)?;
    m.add("axle", Inertia::new(j))?;
    m.add("wheel", IdealWheel { radius: r })?;
    m.add("body", Mass::new(mass))?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "axle.flange_a")?;
    m.connect("axle.flange_b", "wheel.flange_a")?;
    m.connect("wheel.flange_b", "body.flange_a")?;
    let res = run(m, 4.0, 0.5)?;
    let a = tau / (r * (mass + j / (r * r)));
    for (k, &t) in res.time.iter().enumerate() {
        let (v, s) = (col(&res, "body.v")?[k], col(&res, "body.s")?[k]);
        assert!((v - a * t).abs() < 1e-9 * a, "v({t}) = {v}");
        assert!((s - 0.5 * a * t * t).abs() < 1e-8 * a, "s({t}) = {s}");
        assert!(
            (col(&res, "body.a")?[k] - a).abs() < 1e-9 * a,
            "a({t}) = {} vs {a}, axle.a = {}",
            col(&res, "body.a")?[k],
            col(&res, "axle.a")?[k]
        );
        assert!((col(&res, "axle.w")?[k] * r - v).abs() < 1e-12);
        // The tyre pushes the body with m·a; the axle gets back −r·m·a.
        assert!((col(&res, "body.flange_a.f")?[k] - mass * a).abs() < 1e-8 * mass * a);
        assert!((col(&res, "wheel.flange_a.tau")?[k] - r * mass * a).abs() < 1e-8 * tau);
    }
    Ok(())
}

#[test]
fn a_fixed_flange_holds_a_pushed_mass() -> TestResult {
    let mut m = Model::new("held");
    m.add("force", Constant { k: 40.0 })?;
    m.add("push", ForceSource)?;
    m.add("body", Mass::new(2.0))?;
    m.add("wall", FixedTranslational)?;
    m.connect("force.y", "push.f")?;
    m.connect("push.flange", "body.flange_a")?;
    m.connect("body.flange_b", "wall.flange")?;
    let res = run(m, 1.0, 0.5)?;
    for k in 0..res.time.len() {
        assert_eq!(col(&res, "body.v")?[k], 0.0);
        // The wall pushes back with the applied force.
        assert!((col(&res, "wall.flange.f")?[k] - 40.0).abs() < 1e-12);
    }
    Ok(())
}

#[test]
fn an_idling_motor_locked_onto_the_wheel_shares_its_momentum() -> TestResult {
    // The paper's eq. (12): the motor (J_e = 0.5 kg m², idling at 30 r/min) locks onto the
    // wheel of the 1000 kg vehicle (r = 0.3 m, J_v = M·r²): ω1 = J_e·ω0/(J_e + J_v).
    let (j_e, w0, r, mass, t_lock) = (0.5, std::f64::consts::PI, 0.3, 1000.0, 0.1);
    let mut m = Model::new("clutch_start");
    m.add("motor", Inertia::spinning(j_e, w0))?;
    m.add("clutch", LockingClutch { t_lock })?;
    m.add("wheel", IdealWheel { radius: r })?;
    m.add("vehicle", Mass::new(mass))?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("wheel.flange_b", "vehicle.flange_a")?;
    let res = run(m, 0.2, 0.1)?;
    let j_v = mass * r * r;
    let w1 = j_e * w0 / (j_e + j_v);
    assert!((res.value_at("motor.w", 0.2).ok_or("no w")? - w1).abs() < 1e-12 * w0);
    assert!((res.value_at("vehicle.v", 0.2).ok_or("no v")? - r * w1).abs() < 1e-12 * w0);
    let lock = res
        .events
        .iter()
        .find(|e| e.time == t_lock)
        .ok_or("no lock event")?;
    let expected = 0.5 * j_e * w0 * w0 * j_v / (j_e + j_v);
    assert!(
        (lock.energy_lost - expected).abs() < 1e-9 * expected,
        "lost {}, expected {expected}",
        lock.energy_lost
    );
    Ok(())
}

/// A body of `mass` coasting from `v0` with `load` on its flange_b.
fn coasting(mass: f64, v0: f64, load: impl Component) -> Result<Model, ModelError> {
    let mut m = Model::new("coasting");
    m.add("body", Mass::moving(mass, v0))?;
    m.add("load", load)?;
    m.connect("body.flange_b", "load.flange")?;
    Ok(m)
}

#[test]
fn grade_decelerates_by_g_sin_theta() -> TestResult {
    let (mass, v0) = (1000.0, 10.0);
    for (grade, theta) in [
        (GradeForce::percent(mass, 10.0), 0.1f64.atan()),
        (
            GradeForce {
                mass,
                grade: -0.05,
                g: 9.81,
            },
            -0.05,
        ),
    ] {
        let g = grade.g;
        let res = run(coasting(mass, v0, grade)?, 2.0, 0.5)?;
        let a = -g * theta.sin();
        for (k, &t) in res.time.iter().enumerate() {
            assert!(
                (col(&res, "body.v")?[k] - (v0 + a * t)).abs() < 1e-9 * v0,
                "t = {t}"
            );
            assert!((col(&res, "load.flange.f")?[k] - mass * g * theta.sin()).abs() < 1e-9);
        }
    }
    Ok(())
}

#[test]
fn drag_slows_a_coasting_mass_hyperbolically() -> TestResult {
    let (mass, v0) = (1200.0, 30.0);
    let drag = AerodynamicDrag {
        rho: 1.2,
        cd: 0.3,
        area: 2.2,
    };
    let k = 0.5 * drag.rho * drag.cd * drag.area;
    let res = run(coasting(mass, v0, drag)?, 60.0, 5.0)?;
    for (i, &t) in res.time.iter().enumerate() {
        // m·dv/dt = −k·v² ⇒ v = v0/(1 + k·v0·t/m).
        let exact = v0 / (1.0 + k * v0 * t / mass);
        assert!(
            (col(&res, "body.v")?[i] - exact).abs() < 1e-8 * v0,
            "v({t})"
        );
    }
    // Backwards, the drag still opposes the motion.
    let res = run(
        coasting(
            mass,
            -v0,
            AerodynamicDrag {
                rho: 1.2,
                cd: 0.3,
                area: 2.2,
            },
        )?,
        1.0,
        0.5,
    )?;
    assert!(col(&res, "load.flange.f")?[0] < 0.0);
    assert!(col(&res, "body.v")?[2] > -v0);
    Ok(())
}

fn expect_invalid(c: impl Component, parameter: &str) {
    let mut m = Model::new("bad");
    match m.add("x", c) {
        Err(ModelError::InvalidParameter {
            component,
            parameter: p,
            ..
        }) => assert_eq!((component.as_str(), p.as_str()), ("x", parameter)),
        other => panic!("expected an invalid '{parameter}', got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    expect_invalid(Mass::new(0.0), "m");
    expect_invalid(Mass::moving(1.0, f64::NAN), "v0");
    expect_invalid(IdealWheel { radius: -0.3 }, "radius");
    expect_invalid(
        GradeForce {
            mass: 1000.0,
            grade: 2.0,
            g: 9.81,
        },
        "grade",
    );
    expect_invalid(GradeForce::percent(-1.0, 5.0), "mass");
    expect_invalid(
        AerodynamicDrag {
            rho: 1.2,
            cd: f64::NAN,
            area: 2.0,
        },
        "cd",
    );
}
