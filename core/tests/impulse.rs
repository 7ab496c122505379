//! Impulse equations: inelastic lock-ups conserve momentum (the paper's eq. 12) and report
//! the energy lost and the impulse each through variable carries.

mod common;

use clutchwork_core::compile::impulse::ImpulseReport;
use clutchwork_core::{HybridSystem, Model, ModelError};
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
    HybridSystem::new(lockup_model(motor, wheel)).unwrap()
}

/// The model of [`lockup`], to add to.
fn lockup_model(motor: (f64, f64), wheel: (f64, f64)) -> Model {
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
    m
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

/// What entering, at t = 1 and from the start values of `m`, the mode where the clutches
/// `locking` are locked does: the system, the values just before and just after, and the
/// impulse's report or error.
struct Entry {
    sys: HybridSystem,
    before: Vec<f64>,
    after: Vec<f64>,
    report: Result<ImpulseReport, ModelError>,
}

fn enter_locked(m: Model, locking: &[&str]) -> Entry {
    let sys = HybridSystem::new(m).unwrap();
    let p = sys.model().param_values();
    let before = sys.start_values(&p).unwrap();
    let mut d = sys.initial_discretes(0.0);
    for clutch in locking {
        d[discrete(&sys, &format!("{clutch}.mode"))] = 1;
    }
    let mut after = before.clone();
    let report = sys.impulse(1.0, &p, &d, &mut after);
    Entry {
        sys,
        before,
        after,
        report,
    }
}

/// The report lists the impulse of each torque on the clutch's path, and none for a finite
/// torque (a constant source driving the motor) or a free flange: over the instant of a
/// lock-up only the new constraint's torques are impulsive.
#[test]
fn only_the_torques_on_the_clutchs_path_carry_the_lock_up_impulse() {
    let (je, jv, w0) = (0.5, 90.0, 20.0);
    let mut m = lockup_model((je, w0), (jv, 0.0));
    m.add("source", Torque { tau: 7.0 }).unwrap();
    m.connect("source.flange", "motor.flange_a").unwrap();
    let Entry { sys, report, .. } = enter_locked(m, &["clutch"]);
    let report = report.unwrap();
    // The wheel gains J_v·w1, taken from the motor through the clutch (eq. 12).
    let w1 = je * w0 / (je + jv);
    let expected = [
        ("motor.flange_b.tau", -jv * w1),
        ("clutch.flange_a.tau", jv * w1),
        ("clutch.flange_b.tau", -jv * w1),
        ("wheel.flange_a.tau", jv * w1),
    ];
    let carried: Vec<&str> = report
        .impulses
        .iter()
        .map(|(v, _)| sys.model().vars()[v.index()].path.as_str())
        .collect();
    let names: Vec<&str> = expected.iter().map(|(n, _)| *n).collect();
    assert_eq!(carried, names, "{report:?}");
    for ((_, impulse), (name, closed_form)) in report.impulses.iter().zip(expected) {
        assert!(
            rel(*impulse, closed_form) < 1e-13,
            "{name}: {impulse} vs {closed_form}"
        );
    }
}

/// Whether a lock-up is an impact is judged relative to the speeds: at 1000 rad/s, sides
/// 1e-13 apart (the rounding of an integration) lock without a jump; at 1 mrad/s, sides
/// 1e-10 apart (relative) collide, and lock at the momentum-weighted speed.
#[test]
fn whether_a_lock_up_jumps_is_judged_relative_to_the_speeds() {
    let (je, jv) = (0.5, 90.0);
    let lock = |w: f64, apart: f64| {
        let entry = enter_locked(lockup_model((je, w), (jv, w * (1.0 - apart))), &["clutch"]);
        let speeds = |v: &[f64]| {
            (
                value(&entry.sys, v, "motor.w"),
                value(&entry.sys, v, "wheel.w"),
            )
        };
        (
            entry.report.unwrap(),
            speeds(&entry.before),
            speeds(&entry.after),
        )
    };
    let (report, before, after) = lock(1000.0, 1e-13);
    assert!(report.violation > 0.0, "{report:?}");
    assert!(report.impulses.is_empty(), "{report:?}");
    assert_eq!(after, before);
    let w = 1e-3;
    let (report, (wa, wb), (a, b)) = lock(w, 1e-10);
    assert!(report.violation > 0.0, "{report:?}");
    let w1 = (je * wa + jv * wb) / (je + jv);
    for (side, speed) in [("motor.w", a), ("wheel.w", b)] {
        assert!(
            (speed - w1).abs() <= 4.0 * f64::EPSILON * w,
            "{side}: {speed} vs {w1} (before: {wa}, {wb})"
        );
    }
}

/// Two inertias joined rigidly are one body: start values that disagree are an error naming
/// both and their values; values that agree to the 13 digits a user writes are accepted.
#[test]
fn rigidly_joined_inertias_need_agreeing_start_values() {
    let joined = |wa: f64, wb: f64| {
        let mut m = Model::new("joined");
        m.add("a", Inertia { j: 1.0, w0: wa }).unwrap();
        m.add("b", Inertia { j: 2.0, w0: wb }).unwrap();
        m.connect("a.flange_b", "b.flange_a").unwrap();
        let sys = HybridSystem::new(m).unwrap();
        sys.start_values(&sys.model().param_values())
    };
    let w = 1000.0 / 3.0;
    for (wa, wb) in [
        (0.0, 0.0),
        (w, w),
        (w, 333.333_333_333_3),
        (333.333_333_333_3, w),
    ] {
        if let Err(e) = joined(wa, wb) {
            panic!("{wa} and {wb}: {e}");
        }
    }
    for (wa, wb) in [(1.0, 1.5), (w, 333.333_333_3)] {
        match joined(wa, wb) {
            Err(ModelError::ConflictingStart {
                var,
                start,
                with,
                implied,
            }) => {
                // Whichever of the two is expressed in the other's terms.
                let with = with.expect("tied to the other inertia");
                let pair = [(var.as_str(), start), (with.as_str(), implied)];
                assert!(
                    pair == [("b.w", wb), ("a.w", wa)] || pair == [("a.w", wa), ("b.w", wb)],
                    "{pair:?}"
                );
            }
            other => panic!("{wa} and {wb}: {other:?}"),
        }
    }
}

/// A speed gauge on a flange that starts its speed at 100 rad/s, as an initial value
/// (`set_start`) or as a guess (`set_guess`); it takes no torque.
struct StartedGauge {
    guess: bool,
}

impl clutchwork_core::Component for StartedGauge {
    fn type_name(&self) -> &'static str {
        "StartedGauge"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        if self.guess {
            s.set_guess(f.w(), 100.0)?;
        } else {
            s.set_start(f.w(), 100.0)?;
        }
        s.eq(f.tau(), 0.0)
    }
}

/// A gauge on an inertia at 5 rad/s, added before or after it: a start of 100 rad/s is an
/// initial value that disagrees, an error naming both; a guess gives way, and the gauge
/// starts at the inertia's speed.
#[test]
fn a_guess_gives_way_to_the_speed_it_is_tied_to() {
    for gauge_first in [false, true] {
        let gauged = |guess: bool| {
            let mut m = Model::new("gauged");
            if gauge_first {
                m.add("gauge", StartedGauge { guess }).unwrap();
            }
            m.add("rotor", Inertia { j: 1.0, w0: 5.0 }).unwrap();
            if !gauge_first {
                m.add("gauge", StartedGauge { guess }).unwrap();
            }
            m.connect("rotor.flange_b", "gauge.flange").unwrap();
            let sys = HybridSystem::new(m).unwrap();
            let start = sys.start_values(&sys.model().param_values())?;
            // The mode's states from their start values, and every variable from those.
            let d = sys.initial_discretes(0.0);
            let mode = sys.mode(&d).unwrap();
            let x: Vec<f64> = mode.states.iter().map(|v| start[v.index()]).collect();
            let values = mode_values(&sys, &d, 0.0, &x);
            let at = |name: &str| values[sys.model().var_id(name).unwrap().index()];
            Ok::<_, ModelError>((at("gauge.flange.w"), at("rotor.w")))
        };
        match gauged(false) {
            Err(ModelError::ConflictingStart {
                var,
                with: Some(with),
                ..
            }) => {
                let mut pair = [var, with];
                pair.sort();
                assert_eq!(
                    pair,
                    ["gauge.flange.w", "rotor.w"],
                    "gauge first: {gauge_first}"
                );
            }
            other => panic!("gauge first: {gauge_first}: {other:?}"),
        }
        assert_eq!(
            gauged(true).unwrap(),
            (5.0, 5.0),
            "gauge first: {gauge_first}"
        );
    }
}

/// A lock-up elsewhere in the model does not break a held element away for the rounding its
/// speed carries: whether a holding constraint is left violated is judged against the size
/// of the impact (here speeds of 1000 rad/s and an impulse of some 500 N·m·s), not 1.
#[test]
fn a_lock_up_leaves_an_element_held_to_rounding_held() {
    let (je, jv, w0) = (0.5, 90.0, 1000.0);
    let mut m = lockup_model((je, w0), (jv, 0.0));
    m.add("spindle", Inertia { j: 1.0, w0: 1e-12 }).unwrap();
    m.add("bearing", HeldBearing).unwrap();
    m.connect("spindle.flange_a", "bearing.flange").unwrap();
    let Entry {
        sys, after, report, ..
    } = enter_locked(m, &["clutch"]);
    let report = report.unwrap();
    let w1 = je * w0 / (je + jv);
    let w = value(&sys, &after, "wheel.w");
    assert!((w - w1).abs() < 4.0 * f64::EPSILON * w0, "{w} vs {w1}");
    assert!(report.releases.is_empty(), "{report:?}");
}

/// Two clutches locking in parallel between the same two inertias state one constraint twice
/// (how the impulse divides between them is undetermined): the impulse problem is singular,
/// and the error names the mode and the speeds after the jump that the doubled constraint
/// binds.
#[test]
fn clutches_locking_in_parallel_make_a_singular_impulse_naming_them() {
    let mut m = lockup_model((0.5, 3.0), (2.0, 0.0));
    m.add(
        "twin",
        Clutch {
            t_lock: 1.0,
            initially_locked: false,
        },
    )
    .unwrap();
    m.connect("motor.flange_a", "twin.flange_a").unwrap();
    m.connect("twin.flange_b", "wheel.flange_b").unwrap();
    match enter_locked(m, &["clutch", "twin"]).report {
        Err(ModelError::SingularImpulse { mode, mut unknowns }) => {
            assert_eq!(mode, "clutch.mode=locked, twin.mode=locked");
            unknowns.sort();
            assert_eq!(unknowns, ["motor.w(+)", "wheel.w(+)"]);
        }
        other => panic!("{other:?}"),
    }
}

/// A rotor whose gauge reads its speed through a gear chosen by the mode: `gauge =
/// select(mode, [w, 2·w])` in every mode, so the model's aliases differ from mode to mode
/// and each is flattened from scratch.
struct GearedGauge;

impl clutchwork_core::Component for GearedGauge {
    fn type_name(&self) -> &'static str {
        "GearedGauge"
    }
    fn build(&self, s: &mut clutchwork_core::Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "rad/s", 3.0)?;
        let gauge = s.var("gauge", "rad/s")?;
        let mode = s.modes("gear", &["direct", "double"], 0)?;
        s.eq(clutchwork_core::model::expr::der(&w), 0.0)?;
        s.eq(&gauge, mode.select(vec![w.clone(), 2.0 * &w]))
    }
}

/// Entering each mode sets the aliases by that mode's relation, not by the first one an
/// impulse problem was built for (a model whose aliases are its invariant ones shares them).
#[test]
fn aliases_that_differ_by_mode_follow_the_mode_entered() {
    let mut m = Model::new("geared");
    m.add("rotor", GearedGauge).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let p = sys.model().param_values();
    let mut values = vec![0.0; sys.model().vars().len()];
    values[sys.model().var_id("rotor.w").unwrap().index()] = 3.0;
    for (gear, gauge) in [(0, 3.0), (1, 6.0), (0, 3.0)] {
        sys.impulse(0.0, &p, &[gear], &mut values).unwrap();
        assert_eq!(value(&sys, &values, "rotor.gauge"), gauge, "gear {gear}");
    }
}
