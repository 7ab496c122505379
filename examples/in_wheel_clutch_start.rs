//! The front door: the paper's vehicle and test rig, direct and clutch starts, the idle-speed
//! sweeps and the variable-idle strategy; writes every figure (CSV, SVG, PNG) and prints each
//! claim of the paper next to our number.
//!
//! `cargo run --release --example in_wheel_clutch_start [-- OUT_DIR]` (default `out/`).

use std::path::PathBuf;
use std::time::Instant;

use clutchwork::models::paper::claims::{claims, Verdict};
use clutchwork::models::paper::figures;
use clutchwork::models::paper::params::to_rpm;
use clutchwork::models::paper::run::StartMetrics;
use clutchwork::models::paper::study::Study;

fn row(name: &str, m: &StartMetrics) {
    println!(
        "  {name:<34} peak {:>5.2} p.u.  Q* {:>6.2}  max jerk {:>8.2}  moves at {:>6}  final {:>6.2} r/min{}",
        m.peak_current_pu,
        m.heating_pu,
        m.max_jerk,
        m.load_moves_at.map_or("—".into(), |t| format!("{t:.3}")),
        to_rpm(m.final_load_speed),
        if m.fell_back { "  (fell back)" } else { "" }
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("out"), PathBuf::from);
    let clock = Instant::now();
    let study = Study::run()?;
    let simulated = clock.elapsed();
    let v = &study.vehicle;
    let r = &study.rig;
    println!("In-wheel EV drive, clutch start vs direct start (Xiong & Gu 2017)\n");
    println!("Vehicle (Table 1), jerk in m/s³:");
    row("direct start", &v.direct.metrics);
    row(
        &format!("clutch start, {} r/min, ideal clutch", v.params.idle_rpm),
        &v.clutch.metrics,
    );
    row(
        &format!(
            "clutch start, {} r/min, finite engagement",
            v.params.idle_rpm
        ),
        &v.clutch_slipping.metrics,
    );
    if let Some((idle, run)) = &v.strategy_start {
        row(
            &format!("variable-idle strategy: {idle:.1} r/min"),
            &run.metrics,
        );
    }
    println!("Rig (Table 2), jerk in rad/s³:");
    row("direct start", &r.direct.metrics);
    row("clutch start, 22 r/min", &r.idle_22.metrics);
    row("clutch start, 32 r/min", &r.idle_32.metrics);

    println!("\nThe paper's claims and ours:\n");
    let all = claims(&study);
    for c in &all {
        println!("{c}\n");
    }
    let agree = all.iter().filter(|c| c.verdict == Verdict::Agrees).count();
    println!(
        "{agree} of {} claims agree within ±25 % (docs/paper.md: why the others differ)",
        all.len()
    );

    for fig in figures::all(&study) {
        fig.write(&out)?;
    }
    println!(
        "\nfigures written to {} (CSV, SVG, PNG); simulations {:.0} ms, total {:.0} ms",
        out.display(),
        simulated.as_secs_f64() * 1e3,
        clock.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}
