//! LossyGearDemo1 against the Modelica Standard Library's reference result: a sine drive and
//! a ramp load through a gear of efficiency 0.5 that rolls backward, sticks, rolls forward,
//! sticks and rolls backward again. Every comparison signal inside csv-compare's tube (2e-3),
//! the gear's mode included, the mode sequence identical and the event times within 1e-4 s;
//! the model file of the example runs the same. LossyGearDemo2 (bearing friction on the same
//! shaft) is not reproduced yet: see its test. `cargo test --test msl_lossy_gear_demo --
//! --nocapture` prints the deviations and event times.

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
    let built = clutchwork::file::open(
        std::path::Path::new("models/data/models/msl_lossy_gear_demo1.toml"),
        Vec::new(),
    )
    .unwrap_or_else(|e| panic!("{}", e.report()));
    let res = simulate(&built.system, &built.options).unwrap();
    let cmp = compare("LossyGearDemo1", &res, 2e-3).unwrap();
    assert_eq!(cmp.signals.len(), 3);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    let rust = run_demo1();
    for name in ["Inertia2.phi", "Inertia2.w", "gear.mode"] {
        let (a, b) = (res.column(name).unwrap(), rust.column(name).unwrap());
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                "{name}: {x} vs {y}"
            );
        }
    }
}

/// LossyGearDemo2 is not reproduced yet. Its bearing friction and its gear both hold the
/// input shaft when it is at rest, which happens at the start and three times after: the
/// split of the holding torque between two stuck elements on one degree of freedom is not
/// unique (the example's documentation says so), and the engine refuses the mode
/// (`docs/hybrid-semantics.md`, Known limitation). The reference's modes record Dymola's
/// split (`data/reference/README.md`), so matching them needs the stuck elements solved
/// together and that choice made the same way. Until then the run stops at the start with
/// the error that names both.
#[test]
fn lossy_gear_demo2_stops_where_two_stuck_elements_hold_one_shaft() {
    let (model, opts) = lossy_gear_demo2().unwrap();
    let err = simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap_err();
    let text = err.to_string();
    println!("{text}");
    assert!(
        text.contains("bearingFriction") && text.contains("gear"),
        "{text}"
    );
}
