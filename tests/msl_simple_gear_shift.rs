//! SimpleGearShift against the Modelica Standard Library's reference result: a clutch ramped
//! in from zero normal force while a brake is released to zero, through a planetary gear set.
//! Every comparison signal inside csv-compare's tube (2e-3), modes and flags included, the
//! mode sequences identical and the event times within 1e-4 s.
//! `cargo test --test msl_simple_gear_shift -- --nocapture` prints the deviations.

mod support;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::simple_gear_shift::{compare, simple_gear_shift};
use clutchwork::models::reference::{reference_dir, sequence, Table};
use clutchwork::solvers::{simulate, SimResult};

fn run() -> SimResult {
    let (model, opts) = simple_gear_shift().unwrap();
    simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap()
}

#[test]
fn simple_gear_shift_reproduces_the_reference() {
    let res = run();
    let cmp = compare(&res, 2e-3).unwrap();
    println!("largest deviation from the reference (relative to the signal's range):");
    for r in &cmp.signals {
        println!(
            "  {:<22} {:.3e} at t = {:.4}, outside the tube by {:.1e}",
            r.signal, r.max_deviation, r.max_deviation_time, r.worst_excess
        );
    }
    assert_eq!(cmp.signals.len(), 12);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    println!("event times (ours, the reference, difference):");
    for (ours, reference) in cmp.events.iter().zip(&cmp.reference_events) {
        println!("  {ours:.10}  {reference:.10}  {:+.2e} s", ours - reference);
    }
    // The torque step, the ramp's start (the clutch engages), the brake's breakaway, the
    // ramp's end (the brake is free) and the clutch sticking.
    assert_eq!(cmp.reference_events.len(), 5, "{:?}", cmp.reference_events);
    assert_eq!(cmp.events.len(), 5, "{:#?}", res.events);
    for (ours, reference) in cmp.events.iter().zip(&cmp.reference_events) {
        assert!((ours - reference).abs() < 1e-4, "{ours} vs {reference}");
    }
}

#[test]
fn the_modes_run_through_the_reference_sequences() {
    let res = run();
    let reference = Table::read(&reference_dir().join("SimpleGearShift.csv")).unwrap();
    for element in ["clutch", "brake"] {
        for flag in ["mode", "startBackward", "startForward"] {
            let name = format!("{element}.{flag}");
            let expected = sequence(reference.column(&name).unwrap());
            let ours = sequence(res.column(&name).unwrap());
            println!("{name}: {ours:?}");
            assert_eq!(ours, expected, "{name}");
        }
    }
    // The clutch: free, then sliding backward from the ramp's start, then stuck; the brake:
    // stuck, breaking away forward, free from the ramp's end.
    assert_eq!(
        sequence(res.column("clutch.mode").unwrap()),
        [2.0, -1.0, 0.0]
    );
    assert_eq!(sequence(res.column("brake.mode").unwrap()), [0.0, 1.0, 2.0]);
}

#[test]
fn the_model_file_of_the_example_is_the_rust_model() {
    let file = support::run_file("models/data/models/msl_simple_gear_shift.toml");
    let names = [
        "engine.w",
        "load.w",
        "idealPlanetary.ring.w",
        "clutch.mode",
        "brake.mode",
    ];
    support::assert_same_samples(&file, &run(), &names);
}
