//! Impulse equations: inelastic lock-ups conserve momentum (the paper's eq. 12) and report
//! the energy lost and the impulse each through variable carries.

mod common;

use clutchwork_core::{HybridSystem, Model};
use common::*;

fn discrete(sys: &HybridSystem, path: &str) -> usize {
    sys.model()
        .discretes()
        .iter()
        .position(|i| i.path == path)
        .unwrap()
}

fn value(sys: &HybridSystem, values: &[f64], path: &str) -> f64 {
    values[sys.model().var_id(path).unwrap().index()]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A motor and a wheel (inertia, initial speed each) joined by an open clutch.
fn lockup(motor: (f64, f64), wheel: (f64, f64)) -> HybridSystem {
    let mut m = Model::new("lockup");
    m.add(
        "motor",
        Inertia {
            j: motor.0,
            w0: motor.1,
        },
    )
    .unwrap();
    m.add(
        "clutch",
        Clutch {
            t_lock: 1.0,
            initially_locked: false,
        },
    )
    .unwrap();
    m.add(
        "wheel",
        Inertia {
            j: wheel.0,
            w0: wheel.1,
        },
    )
    .unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "wheel.flange_a").unwrap();
    HybridSystem::new(m).unwrap()
}

#[test]
fn two_inertias_lock_at_the_momentum_weighted_speed() {
    let (je, jv, w0) = (0.5, 90.0, 30.0 * std::f64::consts::PI / 30.0);
    let sys = lockup((je, w0), (jv, 0.0));
    let p = sys.model().param_values();
    let mut values = sys.start_values(&p).unwrap();
    let mut d = sys.initial_discretes(0.0);
    d[discrete(&sys, "clutch.mode")] = 1;
    let report = sys.impulse(1.0, &p, &d, &mut values).unwrap();
    let w1 = je * w0 / (je + jv); // eq. (12)
    for side in ["motor.w", "wheel.w"] {
        let w = value(&sys, &values, side);
        // Exact to rounding at the scale of the problem (ω0).
        assert!(
            (w - w1).abs() < 4.0 * f64::EPSILON * w0,
            "{side}: {w} vs {w1}"
        );
    }
    let momentum = je * value(&sys, &values, "motor.w") + jv * value(&sys, &values, "wheel.w");
    assert!(
        rel(momentum, je * w0) < 1e-14,
        "momentum {momentum} vs {}",
        je * w0
    );
    let lost = 0.5 * je * jv / (je + jv) * w0 * w0;
    assert!(rel(report.energy_lost(), lost) < 1e-13, "{report:?}");
    assert!(rel(report.violation, w0) < 1e-15);
    // The clutch carries the angular impulse that brings the wheel to w1: J_v·w1.
    let clutch_b = sys.model().var_id("clutch.flange_b.tau").unwrap();
    let (_, impulse) = report
        .impulses
        .iter()
        .find(|(v, _)| *v == clutch_b)
        .copied()
        .expect("the clutch flange carries an impulse");
    assert!(rel(-impulse, jv * w1) < 1e-13, "{impulse}");
}

#[test]
fn three_inertias_locking_at_once_share_one_speed() {
    let js = [1.5, 0.7, 3.0];
    let ws = [10.0, -4.0, 2.5];
    let mut m = Model::new("three");
    for (k, (j, w)) in js.iter().zip(ws).enumerate() {
        m.add(&format!("j{k}"), Inertia { j: *j, w0: w }).unwrap();
    }
    m.add(
        "c1",
        Clutch {
            t_lock: 1.0,
            initially_locked: false,
        },
    )
    .unwrap();
    m.add(
        "c2",
        Clutch {
            t_lock: 1.0,
            initially_locked: false,
        },
    )
    .unwrap();
    for (a, b) in [
        ("j0.flange_b", "c1.flange_a"),
        ("c1.flange_b", "j1.flange_a"),
        ("j1.flange_b", "c2.flange_a"),
        ("c2.flange_b", "j2.flange_a"),
    ] {
        m.connect(a, b).unwrap();
    }
    let sys = HybridSystem::new(m).unwrap();
    let p = sys.model().param_values();
    let mut values = sys.start_values(&p).unwrap();
    let mut d = sys.initial_discretes(0.0);
    d[discrete(&sys, "c1.mode")] = 1;
    d[discrete(&sys, "c2.mode")] = 1;
    let momentum: f64 = js.iter().zip(ws).map(|(j, w)| j * w).sum();
    let common = momentum / js.iter().sum::<f64>();
    let report = sys.impulse(0.0, &p, &d, &mut values).unwrap();
    for k in 0..3 {
        let w = value(&sys, &values, &format!("j{k}.w"));
        assert!(rel(w, common) < 1e-14, "j{k}: {w} vs {common}");
    }
    let before: f64 = js.iter().zip(ws).map(|(j, w)| 0.5 * j * w * w).sum();
    let after = 0.5 * js.iter().sum::<f64>() * common * common;
    assert!(rel(report.energy_lost(), before - after) < 1e-13);
}

#[test]
fn clutch_locking_onto_a_stuck_brake_stops_both_sides() {
    let (ja, wa, jb, wb) = (2.0, 7.0, 0.5, 0.0);
    let mut m = Model::new("brake");
    m.add("a", Inertia { j: ja, w0: wa }).unwrap();
    m.add(
        "clutch",
        Clutch {
            t_lock: 1.0,
            initially_locked: false,
        },
    )
    .unwrap();
    m.add("b", Inertia { j: jb, w0: wb }).unwrap();
    m.add("brake", StuckBrake).unwrap();
    m.connect("a.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "b.flange_a").unwrap();
    m.connect("b.flange_b", "brake.flange").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let p = sys.model().param_values();
    let mut values = sys.start_values(&p).unwrap();
    let mut d = sys.initial_discretes(0.0);
    d[discrete(&sys, "clutch.mode")] = 1;
    let report = sys.impulse(1.0, &p, &d, &mut values).unwrap();
    assert_eq!(value(&sys, &values, "a.w"), 0.0);
    assert_eq!(value(&sys, &values, "b.w"), 0.0);
    // The brake takes all the angular momentum (J_a·w_a + J_b·w_b: the impulse into its
    // flange) and all the energy.
    let brake = sys.model().var_id("brake.flange.tau").unwrap();
    let (_, impulse) = report
        .impulses
        .iter()
        .find(|(v, _)| *v == brake)
        .copied()
        .unwrap();
    assert!(rel(impulse, ja * wa + jb * wb) < 1e-14, "{impulse}");
    assert!(rel(report.energy_lost(), 0.5 * ja * wa * wa) < 1e-14);
}

/// A clutch locking two inertias that already turn together adds a constraint that holds:
/// nothing jumps, no impulse, no energy lost, and the speeds stay to the bit.
#[test]
fn locking_what_already_turns_together_changes_nothing() {
    let w0 = 3.0;
    let sys = lockup((0.5, w0), (90.0, w0));
    let p = sys.model().param_values();
    let mut values = sys.start_values(&p).unwrap();
    let before = values.clone();
    let mut d = sys.initial_discretes(0.0);
    d[discrete(&sys, "clutch.mode")] = 1;
    let report = sys.impulse(1.0, &p, &d, &mut values).unwrap();
    assert_eq!(report.violation, 0.0, "{report:?}");
    assert!(report.impulses.is_empty(), "{report:?}");
    assert_eq!(report.energy_lost(), 0.0);
    for side in ["motor.w", "wheel.w"] {
        assert_eq!(value(&sys, &values, side), value(&sys, &before, side));
    }
    // Slightly apart, the same entry is an inelastic collision again.
    let mut values = before.clone();
    values[sys.model().var_id("wheel.w").unwrap().index()] = w0 * (1.0 - 1e-9);
    let report = sys.impulse(1.0, &p, &d, &mut values).unwrap();
    assert!(
        report.violation > 0.0 && !report.impulses.is_empty(),
        "{report:?}"
    );
    let (a, b) = (
        value(&sys, &values, "motor.w"),
        value(&sys, &values, "wheel.w"),
    );
    assert!((a - b).abs() <= 4.0 * f64::EPSILON * w0, "{a} vs {b}");
}
