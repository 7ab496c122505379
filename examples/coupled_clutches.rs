//! The Modelica Standard Library's CoupledClutches example: runs it, prints the event log
//! and the largest deviation of each compared signal from the library's reference result.
//!
//! `cargo run --example coupled_clutches`

use std::process::ExitCode;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::coupled_clutches::{compare, coupled_clutches};
use clutchwork::solvers::simulate;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let (model, opts) = coupled_clutches()?;
    let sys = HybridSystem::new(model)?;
    let res = simulate(&sys, &opts)?;
    println!("events:");
    for e in &res.events {
        let changes: Vec<String> = e
            .transitions
            .iter()
            .map(|t| format!("{} {} -> {}", t.component, t.from, t.to))
            .collect();
        println!(
            "  t = {:<20} {:<8} {}",
            format!("{:.12}", e.time),
            format!("{:?}", e.kind),
            changes.join(", ")
        );
    }
    let cmp = compare(&res, 2e-3)?;
    println!("\nlargest deviation from the reference (relative to each signal's range):");
    for r in &cmp.signals {
        println!(
            "  {:<18} {:.3e} at t = {:.4}   {}",
            r.signal,
            r.max_deviation,
            r.max_deviation_time,
            if r.passed() {
                "inside the tube"
            } else {
                "OUTSIDE the tube"
            }
        );
    }
    println!("\nevent times (ours vs the reference):");
    for (ours, reference) in cmp.events.iter().zip(&cmp.reference_events) {
        println!(
            "  {ours:.9}  {reference:.9}  difference {:+.2e} s",
            ours - reference
        );
    }
    if cmp.events.len() != cmp.reference_events.len() {
        println!(
            "  (we have {} events, the reference {})",
            cmp.events.len(),
            cmp.reference_events.len()
        );
    }
    let s = &res.stats;
    println!(
        "\nsolver: {} steps ({} rejected), {} time events, {} state events",
        s.steps, s.rejected_steps, s.time_events, s.state_events
    );
    Ok(())
}
