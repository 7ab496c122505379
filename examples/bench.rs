//! Benchmark figures, one JSON object per case (median time, steps, evaluations, events), so
//! that results can be compared between commits: `cargo run --release --example bench`.
//! `--quick` runs fewer repetitions and skips the largest chain.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering::Relaxed};
use std::time::Instant;

use clutchwork::modeling::ModelError;
use clutchwork::models::benchmarks::{
    chain_burst_case, chain_case, coupled_clutches_case, idle_sweep, vehicle_case, Case,
};
use clutchwork::models::paper::run::Start;
use clutchwork::solvers::{Method, Stats};

/// The median of `reps` timings of `f` (seconds).
fn median(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn report(name: &str, seconds: f64, stats: Option<&Stats>, extra: &str) {
    let s = stats.map_or(String::new(), |s| {
        format!(
            ",\"steps\":{},\"rejected\":{},\"rhs\":{},\"jacobians\":{},\"factorisations\":{},\"events\":{}",
            s.steps,
            s.rejected_steps,
            s.rhs_evaluations,
            s.jacobian_evaluations,
            s.factorisations,
            s.time_events + s.state_events
        )
    });
    println!(
        "{{\"case\":\"{name}\",\"median_ms\":{:.4}{s}{extra}}}",
        seconds * 1e3
    );
}

fn case(name: &str, c: &Case, reps: usize) -> Result<(), Box<dyn std::error::Error>> {
    let stats = c.run()?.stats;
    let t = median(reps, || {
        let _ = c.run();
    });
    report(name, t, Some(&stats), "");
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let quick = std::env::args().any(|a| a == "--quick");
    let reps = if quick { 11 } else { 101 };
    case(
        "vehicle_clutch_start",
        &vehicle_case(Start::Clutch { idle_rpm: 30.0 })?,
        reps,
    )?;
    case("vehicle_direct_start", &vehicle_case(Start::Direct)?, reps)?;
    case("coupled_clutches", &coupled_clutches_case()?, reps)?;
    // What the energy ledger's quadrature costs.
    for (name, mut c) in [
        (
            "vehicle_clutch_start_without_ledger",
            vehicle_case(Start::Clutch { idle_rpm: 30.0 })?,
        ),
        ("coupled_clutches_without_ledger", coupled_clutches_case()?),
    ] {
        c.options.energy_ledger = false;
        case(name, &c, reps)?;
    }
    // The one-step methods restart without an order ramp; compare them where events are many.
    for method in [Method::Esdirk34, Method::TrBdf2] {
        let mut c = coupled_clutches_case()?;
        c.options.method = method;
        case(
            &format!("coupled_clutches_{method:?}").to_lowercase(),
            &c,
            reps,
        )?;
        let mut v = vehicle_case(Start::Clutch { idle_rpm: 30.0 })?;
        v.options.method = method;
        case(
            &format!("vehicle_clutch_start_{method:?}").to_lowercase(),
            &v,
            reps,
        )?;
    }
    for (name, parallel) in [
        ("idle_sweep_121_serial", false),
        ("idle_sweep_121_parallel", true),
    ] {
        let t = median(reps.min(21), || {
            let _ = idle_sweep(parallel);
        });
        report(
            name,
            t,
            None,
            &format!(
                ",\"threads\":{}",
                if parallel {
                    rayon::current_num_threads()
                } else {
                    1
                }
            ),
        );
    }
    let t = median(reps.min(21), || {
        let c = vehicle_case(Start::Clutch { idle_rpm: 30.0 }).expect("builds");
        let d = c.system.initial_discretes(0.0);
        let _ = c.system.mode(&d);
    });
    report("build_vehicle", t, None, "");
    // The chain at ten engagements per simulated second, for every size (the largest only
    // without --quick), and with every clutch engaging within the second, for the sizes
    // whose events stay affordable (their cost per event grows with N: docs/limitations.md);
    // medians of three runs from fresh models (one with --quick).
    let runs = if quick { 1 } else { 3 };
    let sizes: &[usize] = if quick {
        &[10, 100, 1000]
    } else {
        &[10, 100, 1000, 10_000]
    };
    for &n in sizes {
        chain_report(&format!("chain_{n}"), runs, || chain_case(n))?;
    }
    for n in [10, 100] {
        chain_report(&format!("chain_burst_{n}"), runs, || chain_burst_case(n))?;
    }
    Ok(())
}

/// Chain runs from fresh models, so that their modes are compiled in them, reported as
/// medians of `runs` with the build time (the model built by `build`, prepared for
/// simulation, and its initial mode flattened and compiled), the modes it compiled, the
/// peak of the heap the model and its run hold (from the build on, with the cache's default
/// budget),
/// and the time of the same run again with every mode compiled and kept.
fn chain_report(
    name: &str,
    runs: usize,
    build: impl Fn() -> Result<Case, ModelError>,
) -> Result<(), Box<dyn std::error::Error>> {
    let (mut built, mut fresh, mut compiled) = (Vec::new(), Vec::new(), Vec::new());
    let (mut peaks, mut modes) = (Vec::new(), 0);
    let mut last = None;
    for _ in 0..runs {
        count_memory();
        let started = Instant::now();
        let c = build()?;
        let _ = c.system.mode(&c.system.initial_discretes(0.0))?;
        built.push(started.elapsed().as_secs_f64());
        let start = Instant::now();
        let r = c.run()?;
        fresh.push(start.elapsed().as_secs_f64());
        modes = c.system.compiled_modes();
        peaks.push(peak_memory_mb());
        // Every mode compiled and kept: the cache's budget lifted, the run made once to
        // compile them, then timed.
        c.system.set_cache_budget(usize::MAX);
        c.run()?;
        let again = Instant::now();
        c.run()?;
        compiled.push(again.elapsed().as_secs_f64());
        last = Some((c, r));
    }
    let Some((c, r)) = last else {
        return Ok(());
    };
    let peak = mid(&mut peaks);
    let run = mid(&mut fresh);
    report(
        name,
        run,
        Some(&r.stats),
        &format!(
            ",\"runs\":{runs},\"build_ms\":{:.3},\"per_simulated_second_ms\":{:.3},\"modes\":{modes},\"compiled_run_ms\":{:.3},\"peak_memory_mb\":{peak:.0}",
            mid(&mut built) * 1e3,
            run * 1e3 / (c.options.stop - c.options.start),
            mid(&mut compiled) * 1e3
        ),
    );
    Ok(())
}

/// The median of `t`.
fn mid(t: &mut [f64]) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// The system allocator, counting the bytes live and their peak while `COUNTING` is set
/// (the chain runs), so that a run's peak memory is measured whatever the allocator keeps
/// from earlier cases.
struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Relaxed) {
            let live = LIVE.fetch_add(layout.size(), Relaxed) + layout.size();
            PEAK.fetch_max(live, Relaxed);
        }
        // SAFETY: the caller's obligations are the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if COUNTING.load(Relaxed) {
            // Bytes allocated before counting started may be freed while it runs.
            let _ = LIVE.fetch_update(Relaxed, Relaxed, |l| Some(l.saturating_sub(layout.size())));
        }
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if COUNTING.load(Relaxed) {
            if size > layout.size() {
                let live = LIVE.fetch_add(size - layout.size(), Relaxed) + size - layout.size();
                PEAK.fetch_max(live, Relaxed);
            } else {
                let shrunk = layout.size() - size;
                let _ = LIVE.fetch_update(Relaxed, Relaxed, |l| Some(l.saturating_sub(shrunk)));
            }
        }
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Starts counting heap bytes from zero.
fn count_memory() {
    LIVE.store(0, Relaxed);
    PEAK.store(0, Relaxed);
    COUNTING.store(true, Relaxed);
}

/// Stops counting; the peak of the bytes allocated since [`count_memory`] and live at once,
/// in MB.
fn peak_memory_mb() -> f64 {
    COUNTING.store(false, Relaxed);
    PEAK.load(Relaxed) as f64 / 1e6
}
