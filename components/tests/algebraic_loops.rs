//! Algebraic loops and redundant equations as users write them: a signal fed back into
//! itself is rejected by name when the loop is singular and solved when it is not; a value
//! that stops being finite during a run stops it; equations that say nothing (`0 = 0`) point
//! at what is missing or doubled.

use clutchwork_components::friction::{Brake, Clutch, FrictionLaw};
use clutchwork_components::rotational::{
    Damper, Fixed, Inertia, QuadraticSpeedDependentTorque, SpeedSource, Spring, TorqueSource,
};
use clutchwork_components::signals::{Add, Constant, Gain, Ramp};
use clutchwork_core::{HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, simulate_with, SimError, SimOptions};

/// `y = k1·1 + k2·y`: `add`'s output fed back into its second input.
fn fed_back_add(k2: f64) -> Model {
    let mut m = Model::new("loop");
    m.add("one", Constant { k: 1.0 }).unwrap();
    m.add("add", Add { k1: 1.0, k2 }).unwrap();
    m.connect("one.y", "add.u1").unwrap();
    m.connect("add.y", "add.u2").unwrap();
    m
}

/// The error of compiling the initial mode.
fn initial_mode_error(m: Model) -> ModelError {
    let sys = HybridSystem::new(m).unwrap();
    sys.mode(&sys.initial_discretes(0.0)).unwrap_err()
}

#[test]
fn a_loop_that_reads_one_equals_zero_is_rejected_naming_its_parts() {
    // y = 1 + y has no solution.
    let e = initial_mode_error(fed_back_add(1.0));
    let text = e.to_string();
    assert!(matches!(e, ModelError::SingularLoop { .. }), "{text}");
    assert!(text.contains("no solution"), "{text}");
    assert!(
        text.contains("add, one") && text.contains("connected at add.u2, one.y"),
        "{text}"
    );
}

#[test]
fn a_gain_of_one_fed_back_into_itself_is_rejected_as_leaving_its_output_free() {
    // y = y: any value satisfies it (it used to give y = 0 silently).
    let mut m = Model::new("echo");
    m.add("g", Gain { k: 1.0 }).unwrap();
    m.connect("g.y", "g.u").unwrap();
    let text = initial_mode_error(m).to_string();
    assert!(
        text.contains("holds for any value") && text.contains("g.u"),
        "{text}"
    );
}

#[test]
fn a_regular_feedback_loop_is_solved() {
    // y = 1 + y/2: y = 2.
    let sys = HybridSystem::new(fed_back_add(0.5)).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).every(0.5)).unwrap();
    assert_eq!(res.value_at("add.y", 1.0), Some(2.0));
}

#[test]
fn a_loop_made_singular_by_changed_parameters_stops_the_run_by_name() {
    // Built regular, run with k2 = 1 (as a sweep would): no value may be inf or NaN.
    let sys = HybridSystem::new(fed_back_add(0.5)).unwrap();
    let mut p = sys.model().param_values();
    let k2 = sys.model().param_id("add.k2").unwrap();
    p[k2.index()] = 1.0;
    let e = simulate_with(&sys, &p, &SimOptions::until(1.0).every(0.5)).unwrap_err();
    match &e {
        SimError::NonFinite {
            variable,
            component,
            time,
            ..
        } => {
            assert_eq!((component.as_str(), *time), ("add", 0.0), "{e}");
            assert!(variable.starts_with("add."), "{e}");
        }
        other => panic!("{other}"),
    }
}

fn under_determined_hints(m: Model) -> (ModelError, String) {
    let e = initial_mode_error(m);
    let text = e.to_string();
    assert!(matches!(e, ModelError::UnderDetermined { .. }), "{text}");
    (e, text)
}

#[test]
fn a_lone_spring_says_its_flanges_are_unconnected() {
    let mut m = Model::new("lone");
    m.add("s", Spring::default()).unwrap();
    let (_, text) = under_determined_hints(m);
    assert!(
        text.contains("nothing is connected to s.flange_a, s.flange_b")
            && !text.contains("conflict"),
        "{text}"
    );
}

#[test]
fn an_unconnected_brake_support_is_named() {
    let mut m = Model::new("brake");
    m.add("wheel", Inertia::spinning(1.0, 1.0)).unwrap();
    m.add("brake", Brake::new(1.0, FrictionLaw::default()))
        .unwrap();
    m.add("press", Constant { k: 1.0 }).unwrap();
    m.connect("wheel.flange_b", "brake.flange_a").unwrap();
    m.connect("press.y", "brake.f_normalized").unwrap();
    let (_, text) = under_determined_hints(m);
    assert!(
        text.contains("nothing is connected to brake.support;"),
        "{text}"
    );
    // The shaft's open far end is no fault.
    assert!(!text.contains("brake.flange_b"), "{text}");
    // Connected, it runs.
    let mut m = Model::new("brake");
    m.add("wheel", Inertia::spinning(1.0, 1.0)).unwrap();
    m.add("brake", Brake::new(1.0, FrictionLaw::default()))
        .unwrap();
    m.add("press", Constant { k: 1.0 }).unwrap();
    m.add("ground", Fixed).unwrap();
    m.connect("wheel.flange_b", "brake.flange_a").unwrap();
    m.connect("press.y", "brake.f_normalized").unwrap();
    m.connect("brake.support", "ground.flange").unwrap();
    assert!(simulate(&HybridSystem::new(m).unwrap(), &SimOptions::until(3.0)).is_ok());
}

#[test]
fn a_clutch_connected_to_itself_is_named() {
    let mut m = Model::new("self");
    m.add("motor", Inertia::new(1.0)).unwrap();
    m.add("clutch", Clutch::new(1.0, FrictionLaw::default()))
        .unwrap();
    m.add("press", Constant { k: 1.0 }).unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_a", "clutch.flange_b").unwrap();
    m.connect("press.y", "clutch.f_normalized").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let text = simulate(&sys, &SimOptions::until(1.0))
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("clutch is connected to itself (clutch.flange_a to clutch.flange_b)"),
        "{text}"
    );
}

#[test]
fn an_inertia_held_twice_names_the_two_holders() {
    let mut m = Model::new("held");
    m.add("shaft", Inertia::new(1.0)).unwrap();
    m.add("left", Fixed).unwrap();
    m.add("right", Fixed).unwrap();
    m.connect("shaft.flange_a", "left.flange").unwrap();
    m.connect("shaft.flange_b", "right.flange").unwrap();
    let (_, text) = under_determined_hints(m);
    assert!(
        text.contains("left and right state the same constraint twice"),
        "{text}"
    );
}

/// A massless shaft between a damper (`d`) and a fan load `tau = −w²`: its speed solves
/// `d·(w_in − w) = w²`, an algebraic loop that is not linear.
fn fan_behind_a_damper(m: &mut Model, d: f64) {
    m.add(
        "coupling",
        Damper {
            d,
            use_heat_port: false,
        },
    )
    .unwrap();
    m.add(
        "fan",
        QuadraticSpeedDependentTorque {
            tau_nominal: -1.0,
            w_nominal: 1.0,
            same_direction: true,
        },
    )
    .unwrap();
    m.connect("coupling.flange_b", "fan.flange").unwrap();
}

#[test]
fn a_nonlinear_loop_is_solved_by_newton_along_a_ramp() {
    // w_in ramps 0 → 8 over 1 s, d = 2: w² + 2w − 2·w_in = 0, so w = √(1 + 2·w_in) − 1.
    let mut m = Model::new("fan");
    m.add(
        "speed",
        Ramp {
            height: 8.0,
            duration: 1.0,
            offset: 0.0,
            start: 0.0,
        },
    )
    .unwrap();
    m.add("drive", SpeedSource).unwrap();
    m.connect("speed.y", "drive.w_ref").unwrap();
    fan_behind_a_damper(&mut m, 2.0);
    m.connect("drive.flange", "coupling.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.5).every(0.05)).unwrap();
    for (k, &t) in res.time.iter().enumerate() {
        let w_in = 8.0 * t.min(1.0);
        let w = res.column("fan.flange.w").unwrap()[k];
        let exact = (1.0 + 2.0 * w_in).sqrt() - 1.0;
        assert!((w - exact).abs() < 1e-10, "w({t}) = {w}, exact {exact}");
    }
}

#[test]
fn a_nonlinear_loop_inside_the_dynamics_reaches_its_steady_state() {
    // T = 9 drives J = 1; through d = 3 to the fan: in steady state T = w_fan², so the fan
    // runs at 3 rad/s and the inertia at 3 + T/d = 6. The ODE's Jacobian differentiates
    // through the loop (implicit function theorem).
    let mut m = Model::new("driven_fan");
    m.add("torque", Constant { k: 9.0 }).unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("rotor", Inertia::new(1.0)).unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "rotor.flange_a").unwrap();
    fan_behind_a_damper(&mut m, 3.0);
    m.connect("rotor.flange_b", "coupling.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(
        &sys,
        &SimOptions::until(30.0).every(1.0).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let (rotor, fan) = (
        res.value_at("rotor.w", 30.0).unwrap(),
        res.value_at("fan.flange.w", 30.0).unwrap(),
    );
    assert!(
        (rotor - 6.0).abs() < 1e-6 && (fan - 3.0).abs() < 1e-6,
        "{rotor} {fan}"
    );
    // Everywhere on the way the loop holds: 3·(w_rotor − w_fan) = w_fan².
    for k in 0..res.time.len() {
        let (r, f) = (
            res.column("rotor.w").unwrap()[k],
            res.column("fan.flange.w").unwrap()[k],
        );
        assert!((3.0 * (r - f) - f * f).abs() < 1e-9, "at {}", res.time[k]);
    }
}
