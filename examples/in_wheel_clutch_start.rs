//! The front door: the paper's vehicle and test rig, direct and clutch starts, the idle-speed
//! sweeps and the variable-idle strategy; writes every figure (CSV, SVG, PNG) and prints each
//! claim of the paper next to our number; then the vehicle as a drive (a battery, a current
//! limit, a lossy gear, a winding), with each start's winding temperature rise.
//!
//! `cargo run --release --example in_wheel_clutch_start [-- OUT_DIR]` (default `out/`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use clutchwork::file::{open, read::Override};
use clutchwork::models::paper::claims::{claims, Verdict};
use clutchwork::models::paper::figures;
use clutchwork::models::paper::params::to_rpm;
use clutchwork::models::paper::run::StartMetrics;
use clutchwork::models::paper::study::Study;
use clutchwork::solvers::simulate;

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

/// The vehicle as a drive (a battery, a current-limited converter, a lossy gear, a winding
/// that heats): each start's winding temperature rise.
fn drive_starts() -> Result<(), Box<dyn std::error::Error>> {
    let shipped = "models/data/models/vehicle_drive.toml";
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(shipped);
    println!(
        "\nThe vehicle as a drive ({shipped}): battery, current limit 112 A, 97 % gear, \
         winding 1 kJ/K:"
    );
    for (name, sets) in [
        ("direct start", &["w_idle=0rpm"][..]),
        ("clutch start, 30 r/min", &[][..]),
    ] {
        let sets = sets
            .iter()
            .map(|a| Override::from_argument(a))
            .collect::<Result<_, _>>()?;
        let built = open(&file, sets).map_err(|e| e.report())?;
        let r = simulate(&built.system, &built.options)?;
        let model = built.system.model();
        let air = model.params()[model.param_id("winding.T0")?.index()].value;
        let stop = built.options.stop;
        let rise = r.value_at("winding.port.T", stop).ok_or("no winding")? - air;
        let peak =
            (r.column("motor.la.i").ok_or("no current")?.iter()).fold(0.0f64, |a, &b| a.max(b));
        let speed = r.value_at("wheel.flange_a.w", stop).ok_or("no wheel")? * 0.3 * 3.6;
        println!(
            "  {name:<34} winding +{rise:.2} K in {stop} s, peak {peak:.0} A, {speed:.1} km/h"
        );
    }
    println!("  (with its current limited, the limit, not the start, sets the winding's heat)");
    Ok(())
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

    drive_starts()?;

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
