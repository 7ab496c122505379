//! LossyGearDemo1 against the Modelica Standard Library's reference result: a sine drive and
//! a ramp load through a gear of efficiency 0.5 that rolls backward, sticks, rolls forward,
//! sticks and rolls backward again. Every comparison signal inside csv-compare's tube (2e-3),
//! the gear's mode included, the mode sequence identical and the event times within 1e-4 s;
//! the model file of the example runs the same. LossyGearDemo2 (bearing friction on the same
//! shaft): its motion, with its own split of what two stuck elements hold (see its test). `cargo test --test msl_lossy_gear_demo --
//! --nocapture` prints the deviations and event times.

mod support;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::lossy_gear_demo::{compare, lossy_gear_demo1, lossy_gear_demo2};
use clutchwork::models::reference::{reference_dir, sequence, Table};
use clutchwork::solvers::{simulate, EventKind, SimResult};

fn run_demo1() -> SimResult {
    let (model, opts) = lossy_gear_demo1().unwrap();
    simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap()
}

#[test]
fn lossy_gear_demo1_reproduces_the_reference() {
    let res = run_demo1();
    let cmp = compare("LossyGearDemo1", &res, 2e-3).unwrap();
    // The mode's largest pointwise deviation is at t = 0 (ours −1, the reference's 0 for
    // 4.75e-11 s, see below): inside the tube, whose time width is 1e-3 s.
    println!("largest deviation from the reference (relative to the signal's range):");
    for r in &cmp.signals {
        println!(
            "  {:<14} {:.3e} at t = {:.4}, outside the tube by {:.1e}",
            r.signal, r.max_deviation, r.max_deviation_time, r.worst_excess
        );
    }
    assert_eq!(cmp.signals.len(), 3);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    for r in cmp.signals.iter().filter(|r| r.signal != "gear.mode") {
        assert!(r.max_deviation < 1e-5, "{r:?}");
    }

    // The library's gear starts stuck (its `mode` starts at `Free`, which locks it at the
    // initialisation) and breaks away backward at its first step, 4.75e-11 s; ours breaks
    // away in the event iteration at the start. The other four events are one each.
    let (first, reference) = cmp.reference_events.split_first().unwrap();
    assert!(*first < 1e-10, "{:?}", cmp.reference_events);
    let start = &res.events[0];
    assert_eq!(start.kind, EventKind::Initial);
    let moves: Vec<(&str, &str)> = (start.transitions.iter())
        .map(|t| (t.from.as_str(), t.to.as_str()))
        .collect();
    assert_eq!(moves, [("free", "stuck"), ("stuck", "backward")]);
    println!("event times (ours, the reference, difference):");
    for (ours, reference) in cmp.events.iter().zip(reference) {
        println!("  {ours:.10}  {reference:.10}  {:+.2e} s", ours - reference);
    }
    assert_eq!(cmp.events.len(), 4, "{:#?}", res.events);
    assert_eq!(reference.len(), 4);
    for (ours, reference) in cmp.events.iter().zip(reference) {
        assert!((ours - reference).abs() < 1e-4, "{ours} vs {reference}");
    }
    assert_eq!((res.stats.time_events, res.stats.state_events), (0, 4));
}

#[test]
fn the_gear_runs_through_the_reference_mode_sequence() {
    let res = run_demo1();
    let reference = Table::read(&reference_dir().join("LossyGearDemo1.csv")).unwrap();
    let ours = sequence(res.column("gear.mode").unwrap());
    // The reference's first value is its 4.75e-11 s of stuck before the breakaway.
    let expected = sequence(reference.column("gear.mode").unwrap());
    assert_eq!(expected, [0.0, -1.0, 0.0, 1.0, 0.0, -1.0]);
    assert_eq!(ours, expected[1..]);
    // Its flags: a breakaway's instant each (while the speed is still exactly zero), never
    // free after the start.
    let flags = |name: &str| sequence(res.column(&format!("gear.{name}")).unwrap());
    assert_eq!(flags("startForward"), [0.0, 1.0, 0.0]);
    assert_eq!(flags("startBackward"), [1.0, 0.0, 1.0, 0.0]);
    assert_eq!(flags("free"), [0.0]);
}

#[test]
fn the_gear_dissipates_what_the_inertias_and_sources_do_not_keep() {
    let res = run_demo1();
    let e = &res.energy;
    let gear = e.component("gear").expect("a gear entry");
    // What the gear takes in at its flanges it dissipates: it stores nothing.
    assert!(gear.dissipated > 0.0, "{gear:?}");
    assert!(
        (gear.port_work - gear.dissipated).abs() <= 1e-6 * gear.dissipated,
        "{gear:?}"
    );
    assert!(e.relative_residual() <= 1e-6, "{e:#?}");
}

#[test]
fn the_model_file_of_demo1_is_the_rust_model() {
    let res = support::run_file("models/data/models/msl_lossy_gear_demo1.toml");
    let cmp = compare("LossyGearDemo1", &res, 2e-3).unwrap();
    assert_eq!(cmp.signals.len(), 3);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    let names = ["Inertia2.phi", "Inertia2.w", "gear.mode"];
    support::assert_same_samples(&res, &run_demo1(), &names);
}

/// LossyGearDemo2: the bearing friction and the gear both hold the input shaft whenever it
/// stands (at 0.0636 s and 0.3083 s), and how the holding torque splits between two stuck
/// elements on one shaft is undetermined (the example's documentation says so). Ours: the
/// element whose constraint the other's already imposes holds nothing, so the other holds
/// all; when that one's torque passes its limit it breaks away and the first holds alone.
/// The motion is the reference's: the inertia's angle and speed inside the tube by 5e-6,
/// and the shaft stops and starts at the reference's instants. The mode columns record the
/// split, Dymola's arbitrary one there (its bearing shows `forward` from 0.0636 s with the
/// speed frozen at 1e-10, and `startForward` while held), so they leave the tube: the test
/// states ours.
#[test]
fn lossy_gear_demo2_moves_as_the_reference_with_its_own_split_of_the_holding() {
    let (model, opts) = lossy_gear_demo2().unwrap();
    let res = simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap();
    let cmp = compare("LossyGearDemo2", &res, 2e-3).unwrap();
    assert_eq!(cmp.signals.len(), 6);
    for r in cmp
        .signals
        .iter()
        .filter(|r| r.signal.starts_with("Inertia2"))
    {
        println!(
            "  {:<14} {:.3e} at t = {:.4}",
            r.signal, r.max_deviation, r.max_deviation_time
        );
        assert!(r.passed() && r.max_deviation < 1e-5, "{r:?}");
    }
    // The shaft stops at 0.0636 s and 0.3083 s and moves again at 0.2304 s and 0.4727 s:
    // ours within 1e-7 s of the reference's (its first event is its start, 5.9e-11 s).
    let reference = &cmp.reference_events;
    for t in [reference[1], reference[2], reference[3], reference[5]] {
        let ours = cmp
            .events
            .iter()
            .map(|e| (e - t).abs())
            .fold(f64::INFINITY, f64::min);
        println!("  reference event {t:.10}: ours {ours:.1e} s from it");
        assert!(ours < 1e-7, "{t}: {:?}", cmp.events);
    }
    // Ours besides: the gear giving way at 0.1995 s while the bearing holds, the bearing
    // giving way backward at 0.3331 s while the gear holds (the reference's gear gives way
    // at 0.4562 s instead).
    assert_eq!(cmp.events.len(), 6, "{:?}", cmp.events);
    let modes = |name: &str| sequence(res.column(name).unwrap());
    assert_eq!(modes("gear.mode"), [-1.0, 0.0, 1.0, 0.0, -1.0]);
    assert_eq!(modes("bearingFriction.mode"), [-1.0, 0.0, 1.0, 0.0, -1.0]);
    assert!(res.energy.relative_residual() < 1e-6);
}

#[test]
fn the_model_file_of_demo2_is_the_rust_model() {
    let file = support::run_file("models/data/models/msl_lossy_gear_demo2.toml");
    let (model, opts) = lossy_gear_demo2().unwrap();
    let rust = simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap();
    let names = [
        "Inertia1.phi",
        "Inertia1.w",
        "gear.mode",
        "bearingFriction.mode",
    ];
    support::assert_same_samples(&file, &rust, &names);
}
