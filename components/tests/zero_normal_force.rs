//! Friction elements engaged and released through zero normal force, as the Modelica
//! library's `free = fn <= 0`: an element pressed by a ramp, sine or table that starts at
//! exactly zero engages where the force starts to rise, its torque growing from zero, and
//! is released where the force falls back to zero. Each case against its closed form.

use std::error::Error;

use clutchwork_components::friction::{Brake, Clutch, FrictionLaw, OneWayClutch};
use clutchwork_components::rotational::{Fixed, Inertia, TorqueSource};
use clutchwork_components::signals::{Constant, Ramp, Sine, TimeTable};
use clutchwork_core::{Component, HybridSystem, Model};
use clutchwork_solvers::{simulate, EventKind, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )?)
}

/// `motor` (J = 1, spinning at 10 rad/s) and `wheel` (J = 2, at rest) joined by a clutch
/// (fn_max = 100 N, μ = 0.5) pressed by the signal `press`.
fn two_inertias(press: impl Component) -> Result<Model, Box<dyn Error>> {
    let mut m = Model::new("engage");
    m.add("motor", Inertia::spinning(1.0, 10.0))?;
    m.add(
        "clutch",
        Clutch::new(100.0, FrictionLaw::Coulomb { mu: 0.5 }),
    )?;
    m.add("wheel", Inertia::new(2.0))?;
    m.add("press", press)?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("press.y", "clutch.f_normalized")?;
    Ok(m)
}

/// The clutch's `(time, from, to)` mode changes after the start.
fn clutch_modes(res: &SimResult, component: &str) -> Vec<(f64, String, String)> {
    res.events
        .iter()
        .flat_map(|e| {
            e.transitions
                .iter()
                .filter(|t| t.component == component)
                .map(move |t| (e.time, t.from.clone(), t.to.clone()))
        })
        .collect()
}

fn names(modes: &[(f64, String, String)]) -> Vec<(&str, &str)> {
    modes
        .iter()
        .map(|(_, a, b)| (a.as_str(), b.as_str()))
        .collect()
}

fn final_value(res: &SimResult, name: &str) -> Result<f64, Box<dyn Error>> {
    res.column(name)
        .and_then(|c| c.last().copied())
        .ok_or_else(|| format!("no column {name}").into())
}

/// The slip `w_wheel − w_motor` of [`two_inertias`] under a sliding torque of magnitude
/// `μ·fn_max·f(t) = 50·f(t)` starts at −10 and closes as `(1/J_m + 1/J_w)·50·∫f = 75·∫f`; it sticks
/// where that reaches 10, at the common speed `J_m·w0/(J_m + J_w) = 10/3` rad/s.
fn check_lock_up(res: &SimResult, t_stick: f64) -> TestResult {
    let modes = clutch_modes(res, "clutch");
    assert_eq!(
        names(&modes),
        [("free", "backward"), ("backward", "stuck")],
        "{:#?}",
        res.events
    );
    assert!(
        (modes[1].0 - t_stick).abs() < 1e-8,
        "sticks at {} (closed form {t_stick})",
        modes[1].0
    );
    for e in &res.events {
        assert!(e.impulses.is_empty() && e.energy_lost == 0.0, "{e:?}");
    }
    for v in ["motor.w", "wheel.w"] {
        let w = final_value(res, v)?;
        assert!((w - 10.0 / 3.0).abs() < 1e-8, "{v} = {w}");
    }
    Ok(())
}

#[test]
fn a_clutch_ramped_in_from_zero_slides_at_once_and_sticks() -> TestResult {
    // The reported case: a ramp from 0 starting at 1 s over 0.5 s used to abort as a Zeno
    // point. The slip closes as 75·(t − 1)²/(2·0.5): it sticks at 1 + √(2/15) s.
    let ramp = Ramp {
        height: 1.0,
        duration: 0.5,
        offset: 0.0,
        start: 1.0,
    };
    let res = run(two_inertias(ramp)?, 3.0)?;
    let modes = clutch_modes(&res, "clutch");
    assert_eq!(modes[0].0, 1.0, "engages where the ramp starts");
    check_lock_up(&res, 1.0 + (2.0f64 / 15.0).sqrt())
}

#[test]
fn a_clutch_ramped_in_from_the_start_of_the_run_engages_at_the_initial_event() -> TestResult {
    let ramp = Ramp {
        height: 1.0,
        duration: 0.5,
        offset: 0.0,
        start: 0.0,
    };
    let res = run(two_inertias(ramp)?, 2.0)?;
    assert_eq!(res.events[0].kind, EventKind::Initial);
    assert_eq!(
        clutch_modes(&res, "clutch")[0],
        (0.0, "free".into(), "backward".into())
    );
    check_lock_up(&res, (2.0f64 / 15.0).sqrt())
}

#[test]
fn a_clutch_pressed_by_a_table_from_zero_is_the_ramp() -> TestResult {
    let table = TimeTable {
        times: vec![0.0, 1.0, 1.5],
        values: vec![0.0, 0.0, 1.0],
    };
    let res = run(two_inertias(table)?, 3.0)?;
    check_lock_up(&res, 1.0 + (2.0f64 / 15.0).sqrt())
}

#[test]
fn a_sine_engages_releases_at_zero_stays_free_below_and_engages_again() -> TestResult {
    // f = sin(2πt): the slip closes as 75·(1 − cos 2πt)/(2π) and sticks where that is 10;
    // the clutch is free from t = 0.5 (f falls through zero) while f < 0, engages again at
    // t = 1 with nothing slipping (so stuck), free again at 1.5.
    let res = run(two_inertias(Sine::new(1.0, 1.0, 0.0))?, 1.75)?;
    let modes = clutch_modes(&res, "clutch");
    assert_eq!(
        names(&modes),
        [
            ("free", "backward"),
            ("backward", "stuck"),
            ("stuck", "free"),
            ("free", "stuck"),
            ("stuck", "free"),
        ],
        "{:#?}",
        res.events
    );
    let t_stick = (1.0 - 20.0 * std::f64::consts::PI / 75.0).acos() / (2.0 * std::f64::consts::PI);
    let expected = [0.0, t_stick, 0.5, 1.0, 1.5];
    for ((t, ..), want) in modes.iter().zip(expected) {
        assert!((t - want).abs() < 1e-8, "{t} vs {want}");
    }
    for v in ["motor.w", "wheel.w"] {
        let w = final_value(&res, v)?;
        assert!((w - 10.0 / 3.0).abs() < 1e-8, "{v} = {w}");
    }
    Ok(())
}

#[test]
fn a_normal_force_that_touches_zero_and_rises_releases_nothing() -> TestResult {
    // Locked together at 10/3 rad/s by t = 0.5, then pressed by a V that touches zero at
    // t = 1 (a breakpoint, so an event exactly there) and rises: with no torque to hold,
    // nothing slips and nothing is released.
    let table = TimeTable {
        times: vec![0.0, 0.1, 0.5, 1.0, 1.5],
        values: vec![0.0, 1.0, 1.0, 0.0, 1.0],
    };
    let res = run(two_inertias(table)?, 2.0)?;
    let modes = clutch_modes(&res, "clutch");
    assert_eq!(
        names(&modes),
        [("free", "backward"), ("backward", "stuck")],
        "{:#?}",
        res.events
    );
    assert!(res.events.iter().any(|e| e.time == 1.0));
    Ok(())
}

#[test]
fn a_negative_normal_force_is_free_until_it_rises_through_zero() -> TestResult {
    // f ramps from −1 to 1 over [0, 2]: free while negative, engages where it crosses zero
    // (t = 1, a zero crossing inside the segment), then slides with a torque growing from
    // zero: f = t − 1, so the slip closes as 75·(t − 1)²/2: it sticks at 1 + √(4/15) s.
    let ramp = Ramp {
        height: 2.0,
        duration: 2.0,
        offset: -1.0,
        start: 0.0,
    };
    let res = run(two_inertias(ramp)?, 3.0)?;
    let modes = clutch_modes(&res, "clutch");
    assert!((modes[0].0 - 1.0).abs() < 1e-9, "engages at {}", modes[0].0);
    let t_stick = 1.0 + (4.0f64 / 15.0).sqrt();
    assert!((modes[1].0 - t_stick).abs() < 1e-8, "{modes:?}");
    Ok(())
}

#[test]
fn a_torque_against_a_clutch_ramped_in_from_zero_slides_it_before_it_holds() -> TestResult {
    // Both at rest, a torque of 20 N·m on the motor, the clutch ramped in from zero at t = 0
    // over 1 s: the static limit starts at zero, so the clutch slides at once (the motor
    // runs ahead: backward) instead of sticking with an impossible holding torque. Sliding,
    // a_motor = 20 − 50t, a_wheel = 25t: the slip w_w − w_m closes as −20t + 37.5t², zero
    // again at t = 20/37.5, where the holding torque (20·2/3) is within 50·t.
    let mut m = Model::new("drive");
    m.add("motor", Inertia::new(1.0))?;
    m.add(
        "clutch",
        Clutch::new(100.0, FrictionLaw::Coulomb { mu: 0.5 }),
    )?;
    m.add("wheel", Inertia::new(2.0))?;
    m.add(
        "press",
        Ramp {
            height: 1.0,
            duration: 1.0,
            offset: 0.0,
            start: 0.0,
        },
    )?;
    m.add("torque", Constant { k: 20.0 })?;
    m.add("drive", TorqueSource)?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "motor.flange_a")?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("press.y", "clutch.f_normalized")?;
    let res = run(m, 1.0)?;
    let modes = clutch_modes(&res, "clutch");
    assert_eq!(
        names(&modes),
        [
            ("free", "stuck"),
            ("stuck", "backward"),
            ("backward", "stuck")
        ],
        "{:#?}",
        res.events
    );
    assert_eq!((modes[0].0, modes[1].0), (0.0, 0.0));
    assert!((modes[2].0 - 20.0 / 37.5).abs() < 1e-8, "{modes:?}");
    Ok(())
}

#[test]
fn a_brake_ramped_in_from_zero_stops_a_spinning_wheel() -> TestResult {
    // J = 1 at 10 rad/s, braked from t = 1 by 50·(t − 1)/0.5 N·m: w = 10 − 50·(t − 1)²,
    // stopped at 1 + √0.2 s and held.
    let mut m = Model::new("stop");
    m.add("wheel", Inertia::spinning(1.0, 10.0))?;
    m.add("brake", Brake::new(100.0, FrictionLaw::Coulomb { mu: 0.5 }))?;
    m.add("ground", Fixed)?;
    m.add(
        "press",
        Ramp {
            height: 1.0,
            duration: 0.5,
            offset: 0.0,
            start: 1.0,
        },
    )?;
    m.connect("wheel.flange_b", "brake.flange_a")?;
    m.connect("brake.support", "ground.flange")?;
    m.connect("press.y", "brake.f_normalized")?;
    let res = run(m, 3.0)?;
    let modes = clutch_modes(&res, "brake");
    assert_eq!(
        names(&modes),
        [("free", "forward"), ("forward", "stuck")],
        "{:#?}",
        res.events
    );
    assert_eq!(modes[0].0, 1.0);
    assert!(
        (modes[1].0 - (1.0 + 0.2f64.sqrt())).abs() < 1e-8,
        "{modes:?}"
    );
    assert!(final_value(&res, "wheel.w")?.abs() < 1e-9);
    Ok(())
}

#[test]
fn a_one_way_clutch_pressed_from_zero_closes_a_forward_slip_and_locks_a_backward_one() -> TestResult
{
    // The freewheel blocks backward relative motion (w_b < w_a) and lets forward motion be
    // resisted by its clutch. The wheel ahead by 10 rad/s: sliding forward with no torque
    // until the ramp starts at t = 1, then the slip closes as 75·(t − 1)².
    let freewheel = |motor: f64, wheel: f64| -> Result<SimResult, Box<dyn Error>> {
        let mut m = Model::new("freewheel");
        m.add("motor", Inertia::spinning(1.0, motor))?;
        m.add(
            "clutch",
            OneWayClutch {
                fn_max: 100.0,
                law: FrictionLaw::Coulomb { mu: 0.5 },
                ..OneWayClutch::default()
            },
        )?;
        m.add("wheel", Inertia::spinning(2.0, wheel))?;
        m.add(
            "press",
            Ramp {
                height: 1.0,
                duration: 0.5,
                offset: 0.0,
                start: 1.0,
            },
        )?;
        m.connect("motor.flange_b", "clutch.flange_a")?;
        m.connect("clutch.flange_b", "wheel.flange_a")?;
        m.connect("press.y", "clutch.f_normalized")?;
        run(m, 3.0)
    };
    let res = freewheel(0.0, 10.0)?;
    let modes = clutch_modes(&res, "clutch");
    assert_eq!(names(&modes), [("free", "forward"), ("forward", "stuck")]);
    assert!((modes[1].0 - (1.0 + (2.0f64 / 15.0).sqrt())).abs() < 1e-8);
    let w = final_value(&res, "wheel.w")?;
    assert!((w - 10.0 * 2.0 / 3.0).abs() < 1e-8, "{w}");
    // The motor ahead: the freewheel locks at the start whatever its clutch does, an
    // inelastic collision conserving momentum: both at 10/3 rad/s.
    let res = freewheel(10.0, 0.0)?;
    assert_eq!(
        names(&clutch_modes(&res, "clutch")),
        [("free", "stuck")],
        "{:#?}",
        res.events
    );
    for v in ["motor.w", "wheel.w"] {
        assert!((final_value(&res, v)? - 10.0 / 3.0).abs() < 1e-8);
    }
    Ok(())
}
