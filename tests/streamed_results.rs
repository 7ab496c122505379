//! A long run's results are streamed to `results.csv` as they are taken: the memory a run
//! holds is that of its recorded variables, not of its length (issue 13: `stop = 1e5` with
//! every variable recorded every 10 ms took 3.3 GB to write a 1.8 GB file).

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use clutchwork::cli::{run, Terminal};

/// The system allocator, counting the bytes held and their peak.
struct Counting;

static HELD: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = System.alloc(layout);
        if !p.is_null() {
            let held = HELD.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(held, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        HELD.fetch_sub(layout.size(), Ordering::Relaxed);
        System.dealloc(p, layout);
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// The most memory held above what was held before, while `clutchwork ARGS` ran.
fn peak_of(args: &[&str]) -> usize {
    let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    let before = HELD.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let mut out = Vec::new();
    run(&args, &mut out, Terminal { progress: false }).expect("the run succeeds");
    PEAK.load(Ordering::Relaxed) - before
}

#[test]
fn a_long_run_holds_one_sample_at_a_time() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("streamed");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // The lock-up, 500,000 samples of one variable: 8 MB as columns, and as many output times.
    let text = std::fs::read_to_string("tests/data/good/lockup.toml").unwrap();
    let (model, _) = text.split_once("[simulation]").unwrap();
    let file = dir.join("long.toml");
    let simulation = "[simulation]\nstop = 5000\ninterval = \"10 ms\"\nrecord = [\"wheel.w\"]\n";
    std::fs::write(&file, format!("{model}{simulation}")).unwrap();
    let file = file.to_str().unwrap();
    let csv_dir = dir.join("csv");
    let streamed = peak_of(&["simulate", file, "--out", csv_dir.to_str().unwrap()]);
    let rows = std::fs::read_to_string(csv_dir.join("results.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(
        rows,
        1 + 500_001 + 1,
        "a header, the grid and the lock-up's second row"
    );
    // The whole result, as JSON writes it, holds every sample: the measure sees them.
    let json_dir = dir.join("json");
    let whole = peak_of(&[
        "simulate",
        file,
        "--format",
        "json",
        "--out",
        json_dir.to_str().unwrap(),
    ]);
    eprintln!("streamed: {streamed} B, whole: {whole} B");
    assert!(whole > 8_000_000, "the whole result: {whole} B");
    assert!(streamed < 2_000_000, "streamed: {streamed} B");
}
