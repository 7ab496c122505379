//! Build figures of a large model, one JSON object: a ring of 50,000 inertias and 50,000
//! springs (100,000 components, `models::benchmarks::spring_ring`) made, prepared for
//! simulation (`HybridSystem::new`) and its initial mode compiled, each timed, as medians
//! of five builds, with the processor time a build used and the process's peak resident
//! memory (Linux), and the mode's size:
//! `cargo run --release --example build_bench`. `--components N` sets the size.

use std::time::Instant;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::benchmarks::spring_ring;

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The processor time this process has used, in seconds, where the system reports it
/// (Linux, at its usual 100 ticks a second): on a shared machine, what a build costs.
fn cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command name, which is in parentheses.
    let rest = &stat[stat.rfind(')')? + 2..];
    let field = |k: usize| rest.split_whitespace().nth(k)?.parse::<f64>().ok();
    Some((field(11)? + field(12)?) / 100.0)
}

/// The peak resident set of this process in MB, where the system reports it.
fn peak_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let components = match args.iter().position(|a| a == "--components") {
        Some(i) => args
            .get(i + 1)
            .ok_or("--components needs a number")?
            .parse()?,
        None => 100_000usize,
    };
    let n = components / 2;
    let (mut model, mut system, mut mode, mut total) = (vec![], vec![], vec![], vec![]);
    let mut cpu = Vec::new();
    let mut size = (0, 0);
    for _ in 0..5 {
        let cpu_start = cpu_s();
        let start = Instant::now();
        let m = spring_ring(n)?;
        let built = start.elapsed().as_secs_f64();
        let sys = HybridSystem::new(m)?;
        let prepared = start.elapsed().as_secs_f64();
        let compiled = sys.mode(&sys.initial_discretes(0.0))?;
        let done = start.elapsed().as_secs_f64();
        if let (Some(a), Some(b)) = (cpu_start, cpu_s()) {
            cpu.push(b - a);
        }
        size = (compiled.n_states(), compiled.rhs.len());
        model.push(built);
        system.push(prepared - built);
        mode.push(done - prepared);
        total.push(done);
    }
    let peak = peak_mb().map_or("null".to_string(), |mb| format!("{mb:.0}"));
    let cpu = if cpu.is_empty() {
        "null".to_string()
    } else {
        format!("{:.2}", median(cpu))
    };
    println!(
        "{{\"case\":\"build_spring_ring\",\"components\":{},\"builds\":5,\"median_s\":{:.3},\"cpu_s\":{cpu},\"model_s\":{:.3},\"system_s\":{:.3},\"mode_s\":{:.3},\"peak_rss_mb\":{peak},\"states\":{},\"rhs_instructions\":{}}}",
        2 * n,
        median(total),
        median(model),
        median(system),
        median(mode),
        size.0,
        size.1
    );
    Ok(())
}
