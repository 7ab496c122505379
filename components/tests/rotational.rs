//! Rotational basics against closed-form results.

use clutchwork_components::rotational::{Inertia, SpeedSource, TorqueSource};
use clutchwork_components::signals::{Constant, Sine, Step};
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions};

#[test]
fn constant_torque_accelerates_an_inertia_uniformly() {
    let mut m = Model::new("accel");
    m.add("torque", Constant { k: 2.0 }).unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("body", Inertia::new(4.0)).unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "body.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(2.0).every(0.5)).unwrap();
    for (k, &t) in res.time.iter().enumerate() {
        let w = res.column("body.w").unwrap()[k];
        let phi = res.column("body.phi").unwrap()[k];
        assert!((w - 0.5 * t).abs() < 1e-9, "w({t}) = {w}");
        assert!((phi - 0.25 * t * t).abs() < 1e-8, "phi({t}) = {phi}");
        assert!((res.column("body.a").unwrap()[k] - 0.5).abs() < 1e-12);
    }
}

#[test]
fn prescribed_speed_needs_the_torque_of_its_acceleration() {
    let mut m = Model::new("speed");
    m.add("wave", Sine::new(3.0, 0.5, 0.0)).unwrap();
    m.add("drive", SpeedSource).unwrap();
    m.add("body", Inertia::new(2.0)).unwrap();
    m.connect("wave.y", "drive.w_ref").unwrap();
    m.connect("drive.flange", "body.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(
        &sys,
        &SimOptions::until(2.0).every(0.25).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let omega = std::f64::consts::PI;
    for (k, &t) in res.time.iter().enumerate() {
        let w = res.column("body.w").unwrap()[k];
        assert!((w - 3.0 * (omega * t).sin()).abs() < 1e-7, "w({t}) = {w}");
        // The source delivers J·dw/dt into the body's flange.
        let tau = res.column("body.flange_a.tau").unwrap()[k];
        assert!(
            (tau - 2.0 * 3.0 * omega * (omega * t).cos()).abs() < 1e-6,
            "tau({t}) = {tau}"
        );
    }
}

#[test]
fn a_torque_step_is_a_time_event() {
    let mut m = Model::new("step");
    m.add(
        "torque",
        Step {
            height: 1.0,
            offset: 0.0,
            start: 0.3,
        },
    )
    .unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("body", Inertia::new(1.0)).unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "body.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).every(0.1)).unwrap();
    assert_eq!(res.stats.time_events, 1);
    assert!((res.value_at("body.w", 1.0).unwrap() - 0.7).abs() < 1e-9);
    let rows: Vec<usize> = (0..res.time.len())
        .filter(|&k| res.time[k] == 0.3)
        .collect();
    assert_eq!(rows.len(), 2, "before and after the step");
    let a = res.column("body.a").unwrap();
    assert_eq!((a[rows[0]], a[rows[1]]), (0.0, 1.0));
}

#[test]
fn a_speed_step_jerks_the_inertia_to_the_new_speed() {
    // The step is a time event that changes a constraint, not a transition: the body must
    // still jump to the prescribed speed, with the angular impulse J·Δw from the source.
    let mut m = Model::new("speed_step");
    m.add(
        "speed",
        Step {
            height: 2.0,
            offset: 0.5,
            start: 0.4,
        },
    )
    .unwrap();
    m.add("drive", SpeedSource).unwrap();
    m.add("body", Inertia::new(3.0)).unwrap();
    m.connect("speed.y", "drive.w_ref").unwrap();
    m.connect("drive.flange", "body.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).every(0.1)).unwrap();
    assert!((res.value_at("body.w", 0.3).unwrap() - 0.5).abs() < 1e-12);
    assert!((res.value_at("body.w", 1.0).unwrap() - 2.5).abs() < 1e-12);
    // The angle integrates the speed that was actually followed.
    let phi = res.value_at("body.phi", 1.0).unwrap();
    assert!((phi - (0.5 * 0.4 + 2.5 * 0.6)).abs() < 1e-9, "phi = {phi}");
    let step = res
        .events
        .iter()
        .find(|e| (e.time - 0.4).abs() < 1e-12)
        .expect("the step is an event");
    let impulse: f64 = step
        .impulses
        .iter()
        .map(|(_, h)| h.abs())
        .fold(0.0, f64::max);
    assert!(
        (impulse - 3.0 * 2.0).abs() < 1e-9,
        "impulses {:?}",
        step.impulses
    );
}

#[test]
fn rigidly_joined_bodies_with_different_start_speeds_are_rejected() {
    let mut m = Model::new("joined");
    m.add("hub", Inertia::spinning(1.0, 10.0)).unwrap();
    m.add("rim", Inertia::spinning(2.0, 4.0)).unwrap();
    m.connect("hub.flange_b", "rim.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let err = simulate(&sys, &SimOptions::until(1.0)).unwrap_err();
    let text = err.to_string();
    assert!(
        text.contains("hub.w") && text.contains("rim.w") && text.contains("starts at"),
        "{text}"
    );
    // Agreeing start values are accepted and kept.
    let mut m = Model::new("joined");
    m.add("hub", Inertia::spinning(1.0, 4.0)).unwrap();
    m.add("rim", Inertia::spinning(2.0, 4.0)).unwrap();
    m.connect("hub.flange_b", "rim.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0)).unwrap();
    assert_eq!(res.value_at("hub.w", 1.0), Some(4.0));
}
