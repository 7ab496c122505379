//! Modelica's Translational.Examples.Vehicle against the library's reference result: three
//! vehicles, one pulling a trailer, driven through acceleration, a 5 % slope, braking and
//! coasting to a stop. Every vehicle's position and velocity inside csv-compare's tube
//! (2e-3), with the library's regularised rolling resistance and with ours that sticks;
//! the stop against its closed form. `cargo test --test msl_vehicle -- --nocapture` prints
//! the deviations and events.

mod support;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::vehicle::{compare, vehicle_example, Rolling};
use clutchwork::solvers::{simulate, EventKind, SimResult};

fn run(rolling: Rolling) -> SimResult {
    let (model, opts) = vehicle_example(rolling).unwrap();
    simulate(&HybridSystem::new(model).unwrap(), &opts).unwrap()
}

#[test]
fn the_vehicle_example_reproduces_the_reference() {
    let res = run(Rolling::Regularised);
    let cmp = compare(&res, 2e-3).unwrap();
    println!("largest deviation from the reference (relative to the signal's range):");
    for r in &cmp.signals {
        println!(
            "  {:<12} {:.3e} at t = {:.4}, outside the tube by {:.1e}",
            r.signal, r.max_deviation, r.max_deviation_time, r.worst_excess
        );
    }
    println!("events, ours: {:?}", cmp.events);
    println!("events, the reference: {:?}", cmp.reference_events);
    assert_eq!(cmp.signals.len(), 6);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    // Ours are the table's jumps, each one of the reference's events. The reference has
    // two more, where its speed crosses the edge of the regularisation band (|v| = 1 mm/s,
    // a relation of Modelica's, an event there, a kink without one here): our speed crosses
    // that edge between the samples around each.
    assert_eq!(cmp.events, [5.0, 10.8, 20.0, 25.0, 50.0, 55.0]);
    let extra: Vec<f64> = (cmp.reference_events.iter())
        .filter(|t| !cmp.events.iter().any(|e| (*e - **t).abs() < 1e-9))
        .copied()
        .collect();
    assert_eq!(extra.len(), 2, "{extra:?}");
    let v = res.column("vehicle.v").unwrap();
    for t in extra {
        let k = res.time.partition_point(|&s| s <= t);
        let (before, after) = (v[k - 1].abs() - 1e-3, v[k].abs() - 1e-3);
        assert!(
            before * after <= 0.0,
            "|v| - 1 mm/s: {before} then {after} around {t}"
        );
    }
}

#[test]
fn a_vehicle_that_sticks_stops_where_the_closed_form_says_and_stays() {
    let res = run(Rolling::StickSlip);
    // Still inside the tube: sticking and the library's creeping differ by under 1 mm/s.
    let cmp = compare(&res, 2e-3).unwrap();
    for r in &cmp.signals {
        println!("  {:<12} {:.3e}", r.signal, r.max_deviation);
        assert!(r.passed(), "{r:?}");
    }
    // From 55 s it coasts against drag and rolling resistance alone,
    // m·dv/dt = −k·v² − c with k = ½·rho·cd·area and c = f·m·g, and stops at
    // 55 + m/√(kc)·atan(v(55)·√(k/c)), where it sticks for good.
    let (m, k, c): (f64, f64, f64) = (100.0, 0.5 * 1.2 * 0.5 * 1.0, 0.01 * 100.0 * 9.80665);
    let v55 = res.value_at("vehicle.v", 55.0).unwrap();
    let t_stop = 55.0 + m / (k * c).sqrt() * (v55 * (k / c).sqrt()).atan();
    let stop = res
        .events_of("vehicle")
        .find(|e| e.kind == EventKind::State && e.transitions.iter().any(|t| t.to == "stuck"))
        .expect("the vehicle sticks");
    println!("stops at {} (closed form {t_stop})", stop.time);
    assert!(
        (stop.time - t_stop).abs() < 1e-6,
        "{} vs {t_stop}",
        stop.time
    );
    assert_eq!(res.value_at("vehicle.v", 60.0), Some(0.0));
    // At the start both driven vehicles stand stuck until the torque comes at 5 s.
    assert_eq!(res.value_at("vehicle.s", 4.9), Some(0.0));
}

#[test]
fn the_model_file_of_the_example_reproduces_the_reference_too() {
    let res = support::run_file("models/data/models/msl_vehicle.toml");
    let cmp = compare(&res, 2e-3).unwrap();
    assert_eq!(cmp.signals.len(), 6);
    for r in &cmp.signals {
        assert!(r.passed() && r.max_deviation < 1e-5, "{r:?}");
    }
    // The Rust model's run, to round-off.
    support::assert_same_samples(
        &res,
        &run(Rolling::Regularised),
        &["vehicle.v", "trailer.s"],
    );
}
