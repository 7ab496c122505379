//! The parts of a gear shift against closed forms: the planetary gear set, the torque step,
//! the quadratic speed-dependent torque and the feedback block.

use std::error::Error;

use clutchwork_components::rotational::{
    Fixed, IdealPlanetary, Inertia, QuadraticSpeedDependentTorque, TorqueSource, TorqueStep,
};
use clutchwork_components::signals::{Constant, Feedback};
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(0.1).tolerances(1e-11, 1e-12),
    )?)
}

fn at(res: &SimResult, name: &str, t: f64) -> Result<f64, Box<dyn Error>> {
    res.value_at(name, t)
        .ok_or_else(|| format!("no variable {name}").into())
}

#[test]
fn a_planetary_with_its_ring_held_reduces_by_one_plus_the_ratio() -> TestResult {
    // Torque T = 6 on the sun's inertia J_s = 1, the carrier's J_c = 8, the ring fixed, ratio
    // r = 3: w_c = w_s/(1 + r), so the sun accelerates at T/(J_s + J_c/(1 + r)²) = 4; the
    // carrier feels (1 + r)·(the sun's share) and the ring's support r times it.
    let mut m = Model::new("planetary");
    m.add("torque", Constant { k: 6.0 })?;
    m.add("drive", TorqueSource)?;
    m.add("sun", Inertia::new(1.0))?;
    m.add("gear", IdealPlanetary { ratio: 3.0 })?;
    m.add("carrier", Inertia::new(8.0))?;
    m.add("ground", Fixed)?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "sun.flange_a")?;
    m.connect("sun.flange_b", "gear.sun")?;
    m.connect("gear.carrier", "carrier.flange_a")?;
    m.connect("gear.ring", "ground.flange")?;
    let res = run(m, 2.0)?;
    let (w_s, w_c) = (at(&res, "sun.w", 2.0)?, at(&res, "carrier.w", 2.0)?);
    assert!((w_s - 8.0).abs() < 1e-9, "sun {w_s}");
    assert!((w_c - 2.0).abs() < 1e-9, "carrier {w_c}");
    // The sun's flange passes T − J_s·a_s = 2 N·m into the gear; the carrier takes 4 times
    // that (J_c·a_c = 8·1) and the ring's support reacts with 3 times it.
    let sun_tau = at(&res, "gear.sun.tau", 2.0)?;
    assert!((sun_tau - 2.0).abs() < 1e-9, "{sun_tau}");
    assert!((at(&res, "gear.carrier.tau", 2.0)? + 8.0).abs() < 1e-9);
    assert!((at(&res, "gear.ring.tau", 2.0)? - 6.0).abs() < 1e-9);
    Ok(())
}

#[test]
fn a_torque_step_accelerates_from_its_start() -> TestResult {
    // 1 N·m from t = 0, 3 N·m more from t = 1, on J = 2: w = t/2, then + 3(t − 1)/2.
    let mut m = Model::new("step");
    m.add(
        "torque",
        TorqueStep {
            step_torque: 3.0,
            offset_torque: 1.0,
            start: 1.0,
        },
    )?;
    m.add("body", Inertia::new(2.0))?;
    m.connect("torque.flange", "body.flange_a")?;
    let res = run(m, 2.0)?;
    assert!((at(&res, "body.w", 0.5)? - 0.25).abs() < 1e-9);
    assert!((at(&res, "body.w", 2.0)? - (1.0 + 1.5)).abs() < 1e-9);
    assert!(res.events.iter().any(|e| e.time == 1.0));
    Ok(())
}

#[test]
fn a_quadratic_load_slows_an_inertia_hyperbolically() -> TestResult {
    // J·w' = τ_n·(w/w_n)² with τ_n = −4, w_n = 2, J = 1: w' = −w², w = w0/(1 + w0·t).
    // Odd in the speed (same_direction = false) the load brakes a backward spin too.
    for (same_direction, w0) in [(true, 3.0), (false, 3.0), (false, -3.0)] {
        let mut m = Model::new("fan");
        m.add("body", Inertia::spinning(1.0, w0))?;
        m.add(
            "load",
            QuadraticSpeedDependentTorque {
                tau_nominal: -4.0,
                w_nominal: 2.0,
                same_direction,
            },
        )?;
        m.connect("body.flange_b", "load.flange")?;
        let res = run(m, 2.0)?;
        let w = at(&res, "body.w", 2.0)?;
        let expected = w0 / (1.0 + w0.abs() * 2.0);
        assert!(
            (w - expected).abs() < 1e-8,
            "{same_direction} {w0}: {w} vs {expected}"
        );
    }
    Ok(())
}

#[test]
fn feedback_subtracts_its_second_input() -> TestResult {
    let mut m = Model::new("feedback");
    m.add("a", Constant { k: 5.0 })?;
    m.add("b", Constant { k: 1.5 })?;
    m.add("error", Feedback)?;
    m.connect("a.y", "error.u1")?;
    m.connect("b.y", "error.u2")?;
    let res = run(m, 1.0)?;
    assert_eq!(at(&res, "error.y", 0.5)?, 3.5);
    Ok(())
}
