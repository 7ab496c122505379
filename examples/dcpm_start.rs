//! Runs MSL's DCPM_Start (a permanent-magnet DC machine started by a voltage ramp, then
//! loaded) and prints how far each compared signal lies from the reference result.
//!
//! `cargo run --example dcpm_start`

use std::error::Error;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::dcpm_start::{compare, dcpm_start, TUBE};
use clutchwork::solvers::simulate;

fn main() -> Result<(), Box<dyn Error>> {
    let (model, options) = dcpm_start()?;
    let sys = HybridSystem::new(model)?;
    let result = simulate(&sys, &options)?;
    println!(
        "DCPM_Start: {} steps, {} time events, {} samples",
        result.stats.steps,
        result.stats.time_events,
        result.time.len()
    );
    println!("largest deviation from the reference (relative to each signal's range):");
    for r in compare(&result, TUBE)? {
        println!(
            "  {:<16} {:.3e} at t = {:.5} s  (tube {TUBE:e}: {})",
            r.signal,
            r.max_deviation,
            r.max_deviation_time,
            if r.passed() { "inside" } else { "OUTSIDE" }
        );
    }
    Ok(())
}
