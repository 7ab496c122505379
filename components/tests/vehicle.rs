//! The one-block vehicle against the separate blocks it replaces (the same run to round-off),
//! against the closed forms of standing on a slope (held up to its static coefficient, rolling
//! back beyond it), with its energy balance closed, and its keys checked.

use std::error::Error;

use clutchwork_components::friction::RollingResistance;
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::TimeTable;
use clutchwork_components::translational::{AerodynamicDrag, GradeForce, IdealWheel, Mass};
use clutchwork_components::vehicle::Vehicle;
use clutchwork_components::G_N;
use clutchwork_core::{HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

/// A car of 1200 kg on a 4 % slope, wheels of 0.3 m with 1.5 kg·m² at the axle, driven by
/// a torque table: held back at first, pulling away, then released to roll back down.
fn car() -> Vehicle {
    Vehicle {
        m: 1200.0,
        j: 1.5,
        r: 0.3,
        f_static: 0.02,
        f_dynamic: 0.012,
        inclination: 0.04,
        cd: 0.32,
        area: 2.1,
        v_wind: -3.0,
        ..Vehicle::default()
    }
}

fn drive() -> TimeTable {
    TimeTable {
        times: vec![0.0, 1.0, 1.0, 6.0, 6.0],
        values: vec![100.0, 100.0, 900.0, 900.0, 0.0],
    }
}

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )?)
}

/// The car driven at its axle by `drive`, as one block.
fn one_block(car: &Vehicle) -> Result<Model, ModelError> {
    let mut m = Model::new("one");
    m.add("drive", drive())?;
    m.add("torque", TorqueSource)?;
    m.add("car", car.clone())?;
    m.connect("drive.y", "torque.tau")?;
    m.connect("torque.flange", "car.flange_r")?;
    Ok(m)
}

#[test]
fn the_vehicle_block_runs_as_the_blocks_it_replaces() -> TestResult {
    let c = car();
    let one = run(one_block(&c)?, 30.0)?;
    // The same car from the separate blocks: an inertia, a wheel, a body, rolling
    // resistance, a grade and drag (in still air: the wind is the block's own).
    let mut m = Model::new("parts");
    let angle = c.inclination.atan();
    m.add("drive", drive())?;
    m.add("torque", TorqueSource)?;
    m.add("axle", Inertia::new(c.j))?;
    m.add("wheel", IdealWheel { radius: c.r })?;
    m.add("body", Mass::new(c.m))?;
    m.add(
        "road",
        RollingResistance {
            grade: angle,
            ..RollingResistance::new(c.m, c.f_static, c.f_dynamic)
        },
    )?;
    m.add(
        "hill",
        GradeForce {
            mass: c.m,
            grade: angle,
            g: G_N,
        },
    )?;
    m.add(
        "air",
        AerodynamicDrag {
            rho: c.rho,
            cd: c.cd,
            area: c.area,
        },
    )?;
    m.connect("drive.y", "torque.tau")?;
    m.connect("torque.flange", "axle.flange_a")?;
    m.connect("axle.flange_b", "wheel.flange_a")?;
    m.connect("wheel.flange_b", "body.flange_a")?;
    m.connect("body.flange_b", "road.flange")?;
    m.connect("body.flange_b", "hill.flange")?;
    m.connect("body.flange_b", "air.flange")?;
    let still = run(
        one_block(&Vehicle {
            v_wind: 0.0,
            ..c.clone()
        })?,
        30.0,
    )?;
    let parts = run(m, 30.0)?;
    for (a, b) in [
        ("car.v", "body.v"),
        ("car.s", "body.s"),
        ("car.mode", "road.mode"),
    ] {
        let (x, y) = (still.column(a).ok_or(a)?, parts.column(b).ok_or(b)?);
        assert_eq!(x.len(), y.len());
        for k in 0..x.len() {
            assert!(
                (x[k] - y[k]).abs() <= 1e-7 * y[k].abs().max(1.0),
                "{a} at {}: {} vs {}",
                still.time[k],
                x[k],
                y[k]
            );
        }
    }
    // The car: held until 1 s, pulling away, then (no longer driven from 6 s) stopping and
    // rolling back at the same instant, its pull down the slope beyond the static hold.
    let changes: Vec<(f64, &str)> = (one.events_of("car"))
        .flat_map(|e| e.transitions.iter().map(move |t| (e.time, t.to.as_str())))
        .collect();
    let names: Vec<&str> = changes.iter().map(|(_, to)| *to).collect();
    assert_eq!(
        names,
        ["stuck", "forward", "stuck", "backward"],
        "{changes:?}"
    );
    assert_eq!(changes[1].0, 1.0);
    assert!(
        changes[2].0 > 6.0 && changes[2].0 == changes[3].0,
        "{changes:?}"
    );
    let (v_head, v_still) = (
        one.value_at("car.v", 5.0).ok_or("no v")?,
        still.value_at("car.v", 5.0).ok_or("no v")?,
    );
    assert!(v_head < v_still && v_head > 0.0, "{v_head} vs {v_still}");
    let ledger = &one.energy;
    assert!(
        ledger.relative_residual() < 1e-7,
        "{:e}",
        ledger.relative_residual()
    );
    let car = ledger.component("car").ok_or("no car entry")?;
    assert!(car.dissipated > 0.0 && car.supplied != 0.0, "{car:?}");
    Ok(())
}

#[test]
fn a_vehicle_standing_on_a_slope_holds_up_to_its_static_coefficient() -> TestResult {
    // Standing, undriven: the grade's pull m·g·sin α against a hold of up to
    // f_static·m·g·cos α, so it stands while tan α ≤ f_static.
    let standing = |inclination: f64| -> Result<SimResult, Box<dyn Error>> {
        let mut m = Model::new("slope");
        m.add(
            "car",
            Vehicle {
                inclination,
                f_static: 0.05,
                f_dynamic: 0.02,
                ..Vehicle::default()
            },
        )?;
        run(m, 2.0)
    };
    let r = standing(0.049)?;
    assert_eq!(r.value_at("car.v", 2.0), Some(0.0));
    let hold = r.value_at("car.f_roll", 1.0).ok_or("no f_roll")?;
    let alpha = 0.049_f64.atan();
    let pull = 1000.0 * G_N * alpha.sin();
    assert!(
        (hold + pull).abs() < 1e-9 * pull,
        "holds {hold} against {pull}"
    );
    // Beyond it, it rolls back from the start at a = −g·(sin α − f_dynamic·cos α).
    let r = standing(0.051)?;
    let alpha = 0.051_f64.atan();
    let a = -G_N * (alpha.sin() - 0.02 * alpha.cos());
    let v = r.value_at("car.v", 2.0).ok_or("no v")?;
    // Drag in still air slows it a little.
    assert!(
        v < 0.0 && (v - 2.0 * a).abs() < 2e-3 * (2.0 * a).abs(),
        "{v} vs {}",
        2.0 * a
    );
    Ok(())
}

#[test]
fn a_vehicle_refuses_keys_it_cannot_drive_on() {
    for (bad, key) in [
        (
            Vehicle {
                m: 0.0,
                ..Vehicle::default()
            },
            "'m'",
        ),
        (
            Vehicle {
                r: -0.3,
                ..Vehicle::default()
            },
            "'r'",
        ),
        (
            Vehicle {
                j: -1.0,
                ..Vehicle::default()
            },
            "'j'",
        ),
        (
            Vehicle {
                v_reg: -1.0,
                ..Vehicle::default()
            },
            "'v_reg'",
        ),
        (
            Vehicle {
                inclination: f64::NAN,
                ..Vehicle::default()
            },
            "'inclination'",
        ),
    ] {
        let e = Model::new("m").add("car", bad).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    let e = Model::new("m")
        .add(
            "car",
            Vehicle {
                inclination: 0.05,
                use_inclination_input: true,
                ..Vehicle::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'inclination'"), "{e}");
    let e = Model::new("m")
        .add(
            "car",
            Vehicle {
                f_static: 0.005,
                ..Vehicle::default()
            },
        )
        .unwrap_err();
    assert!(matches!(e, ModelError::RelationBroken { .. }), "{e}");
}
