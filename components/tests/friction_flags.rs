//! The Modelica library's flags a friction element observes, as results users compare with
//! the library's: `mode` with its codes (−1 backward, 0 stuck, 1 forward, 2 free), `free`
//! and `locked` (1 exactly in those modes), and `startForward` / `startBackward` (1 at the
//! instant the element breaks away that way, while its slip is still zero); and which
//! elements have which: the start flags only where the element can slide that way.

use clutchwork_components::friction::{FrictionLaw, IdealClutch, OneWayClutch};
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::{BooleanSchedule, Constant, TimeTable};
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

fn run(m: Model, stop: f64) -> SimResult {
    let sys = HybridSystem::new(m).unwrap();
    simulate(
        &sys,
        &SimOptions::until(stop).every(0.05).tolerances(1e-10, 1e-12),
    )
    .unwrap()
}

/// The successive distinct values of a column.
fn sequence(res: &SimResult, name: &str) -> Vec<f64> {
    let column = res
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}: {:?}", res.variables));
    let mut out: Vec<f64> = Vec::new();
    for &v in column {
        if out.last() != Some(&v) {
            out.push(v);
        }
    }
    out
}

/// Two unit inertias joined by an ideal clutch of capacity 2 N·m, engaged from the start
/// and released at `release`; the motor is driven by a ramp `10·t` until 1 s, then nothing.
/// The clutch holds until 0.4 s (`tau = −5·t` reaches −2), slips backward until the speeds
/// meet at 1.45 s, holds again, and is open after `release` (see `friction.rs` for the
/// closed forms of the times).
fn capacity_clutch(release: f64) -> SimResult {
    let mut m = Model::new("capacity");
    m.add(
        "torque",
        TimeTable {
            times: vec![0.0, 1.0, 1.0],
            values: vec![0.0, 10.0, 0.0],
        },
    )
    .unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("motor", Inertia::new(1.0)).unwrap();
    m.add("load", Inertia::new(1.0)).unwrap();
    m.add(
        "clutch",
        IdealClutch {
            capacity: Some(2.0),
        },
    )
    .unwrap();
    m.add(
        "command",
        BooleanSchedule {
            initial: true,
            times: vec![release],
        },
    )
    .unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "motor.flange_a").unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "load.flange_a").unwrap();
    m.connect("command.y", "clutch.engaged").unwrap();
    run(m, 2.0)
}

/// Locked, slipping backward, locked, open: the library's codes 0, −1, 0, 2, and `free`
/// and `locked` set exactly in their modes.
#[test]
fn the_mode_codes_and_the_free_and_locked_flags_follow_the_modes() {
    let res = capacity_clutch(1.8);
    assert_eq!(sequence(&res, "clutch.mode"), [0.0, -1.0, 0.0, 2.0]);
    let mode = res.column("clutch.mode").unwrap();
    let free = res.column("clutch.free").unwrap();
    let locked = res.column("clutch.locked").unwrap();
    for (k, &t) in res.time.iter().enumerate() {
        let expect = |code: f64| f64::from(u8::from(mode[k] == code));
        assert_eq!(free[k], expect(2.0), "free at {t} (mode {})", mode[k]);
        assert_eq!(locked[k], expect(0.0), "locked at {t} (mode {})", mode[k]);
    }
}

/// The breakaway at 0.4 s is backward: `startBackward` is 1 at that instant (the slip is
/// still zero) and 0 before and after; `startForward` never rises.
#[test]
fn start_backward_marks_the_instant_of_a_backward_breakaway() {
    let res = capacity_clutch(10.0);
    assert_eq!(sequence(&res, "clutch.startBackward"), [0.0, 1.0, 0.0]);
    assert_eq!(sequence(&res, "clutch.startForward"), [0.0]);
    let start = res.column("clutch.startBackward").unwrap();
    for (k, &t) in res.time.iter().enumerate() {
        if start[k] == 1.0 {
            assert!((t - 0.4).abs() < 1e-9, "startBackward at {t}");
        }
    }
}

/// A freewheel driven by a torque that turns negative at 1 s: it holds until then and
/// breaks away forward at 1 s (see `friction.rs`). It flags `startForward` at that instant,
/// and, sliding forward only, has no `startBackward`.
#[test]
fn a_freewheel_flags_its_forward_breakaway_and_has_no_backward_flag() {
    let mut m = Model::new("freewheel");
    m.add(
        "torque",
        TimeTable {
            times: vec![1.0, 1.0],
            values: vec![2.0, -2.0],
        },
    )
    .unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("a", Inertia::new(1.0)).unwrap();
    m.add("b", Inertia::new(1.0)).unwrap();
    m.add("pedal", Constant { k: 0.0 }).unwrap();
    m.add(
        "freewheel",
        OneWayClutch {
            fn_max: 1.0,
            cgeo: 1.0,
            peak: 1.1,
            law: FrictionLaw::Coulomb { mu: 0.5 },
            use_heat_port: false,
        },
    )
    .unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "a.flange_a").unwrap();
    m.connect("a.flange_b", "freewheel.flange_a").unwrap();
    m.connect("freewheel.flange_b", "b.flange_a").unwrap();
    m.connect("pedal.y", "freewheel.f_normalized").unwrap();
    let res = run(m, 2.0);
    assert_eq!(sequence(&res, "freewheel.mode"), [0.0, 1.0]);
    assert_eq!(sequence(&res, "freewheel.startForward"), [0.0, 1.0, 0.0]);
    let start = res.column("freewheel.startForward").unwrap();
    for (k, &t) in res.time.iter().enumerate() {
        if start[k] == 1.0 {
            assert_eq!(t, 1.0, "startForward at {t}");
        }
    }
    assert!(res.column("freewheel.startBackward").is_none());
}

/// An ideal clutch without a capacity never slides: it observes `free` and `locked`, and no
/// start flags.
#[test]
fn an_ideal_clutch_without_capacity_has_no_start_flags() {
    let mut m = Model::new("lock");
    m.add("motor", Inertia::spinning(1.0, 2.0)).unwrap();
    m.add("load", Inertia::new(1.0)).unwrap();
    m.add("clutch", IdealClutch::default()).unwrap();
    m.add("command", BooleanSchedule::on_at(0.5)).unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "load.flange_a").unwrap();
    m.connect("command.y", "clutch.engaged").unwrap();
    let res = run(m, 1.0);
    assert_eq!(sequence(&res, "clutch.mode"), [2.0, 0.0]);
    assert_eq!(sequence(&res, "clutch.free"), [1.0, 0.0]);
    assert_eq!(sequence(&res, "clutch.locked"), [0.0, 1.0]);
    for flag in ["startForward", "startBackward"] {
        let name = format!("clutch.{flag}");
        assert!(res.column(&name).is_none(), "{name}: {:?}", res.variables);
    }
}
