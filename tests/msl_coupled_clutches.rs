//! CoupledClutches against the Modelica Standard Library's reference result: every
//! comparison signal inside csv-compare's tube (2e-3), each clutch's mode sequence, and
//! every event time within 1e-4 s. `cargo test --test msl_coupled_clutches -- --nocapture`
//! prints the largest deviation of each signal and the event-time differences.

mod support;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::coupled_clutches::{compare, coupled_clutches, CLUTCHES};
use clutchwork::models::reference::{reference_dir, sequence, Table};
use clutchwork::solvers::{simulate, SimResult};

fn run() -> (HybridSystem, SimResult) {
    let (model, opts) = coupled_clutches().unwrap();
    let sys = HybridSystem::new(model).unwrap();
    let res = simulate(&sys, &opts).unwrap();
    (sys, res)
}

#[test]
fn coupled_clutches_reproduces_the_reference() {
    let (_, res) = run();
    let cmp = compare(&res, 2e-3).unwrap();

    // A mode column is a step signal: any time offset of a mode change makes a pointwise
    // deviation of the whole step (1 or 2) at the change; the tube allows 3e-3 s.
    println!("largest deviation from the reference (relative to the signal's range):");
    for r in &cmp.signals {
        println!(
            "  {:<22} {:.3e} at t = {:.4}, outside the tube by {:.1e}",
            r.signal, r.max_deviation, r.max_deviation_time, r.worst_excess
        );
    }
    // Every signal of the list, the clutches' modes and start flags among them.
    assert_eq!(cmp.signals.len(), 17);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }

    // The event instants: the reference's two events of a breakaway (1.3e-10 and
    // 2.2e-10 s apart) count as one instant, as they are one event here.
    println!("event times (ours, the reference, difference):");
    for (ours, reference) in cmp.events.iter().zip(&cmp.reference_events) {
        println!("  {ours:.10}  {reference:.10}  {:+.2e} s", ours - reference);
    }
    assert_eq!(cmp.reference_events.len(), 9, "{:?}", cmp.reference_events);
    assert_eq!(cmp.events.len(), 9, "{:#?}", res.events);
    for (ours, reference) in cmp.events.iter().zip(&cmp.reference_events) {
        assert!((ours - reference).abs() < 1e-4, "{ours} vs {reference}");
    }
    // No event without a mode change: 2 time events (the steps) and the 7 state events.
    assert_eq!((res.stats.time_events, res.stats.state_events), (2, 7));
}

#[test]
fn each_clutch_runs_through_the_reference_mode_sequence() {
    let (_, res) = run();
    let reference = Table::read(&reference_dir().join("CoupledClutches.csv")).unwrap();
    for clutch in CLUTCHES {
        for flag in ["mode", "startBackward", "startForward"] {
            let name = format!("{clutch}.{flag}");
            let expected = sequence(reference.column(&name).unwrap());
            let ours = sequence(res.column(&name).unwrap());
            println!("{name}: {ours:?}");
            assert_eq!(ours, expected, "{name}");
        }
    }
    // As the reference describes it (−1 backward, 0 stuck, 2 free), and the breakaways
    // flagged at their instants.
    let c1 = sequence(res.column("clutch1.mode").unwrap());
    assert_eq!(c1, [-1.0, 0.0, -1.0, 0.0, -1.0, 2.0]);
    let starts = sequence(res.column("clutch1.startBackward").unwrap());
    assert_eq!(starts, [0.0, 1.0, 0.0, 1.0, 0.0]);
}

#[test]
fn the_model_file_of_the_example_is_the_rust_model() {
    let file = support::run_file("models/data/models/msl_coupled_clutches.toml");
    let (_, rust) = run();
    let names = ["J1.w", "J2.w", "J3.w", "J4.w"];
    let modes = CLUTCHES.map(|c| format!("{c}.mode"));
    let modes: Vec<&str> = modes.iter().map(String::as_str).collect();
    support::assert_same_samples(&file, &rust, &[&names[..], &modes].concat());
}
