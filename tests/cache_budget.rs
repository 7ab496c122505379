//! The cache of compiled modes within its memory budget: what it drops is compiled again
//! when a run meets its mode again, with the same results to the bit; what it holds stays
//! within the budget, and so does what a run that meets a new mode at every event keeps.
//!
//! The memory is counted by this binary's allocator, so its tests take turns (the harness
//! runs a binary's tests in parallel threads).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::sync::{Mutex, MutexGuard};

use clutchwork::models::benchmarks::{chain_case, coupled_clutches_case, Case};
use clutchwork::solvers::SimResult;

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let live = LIVE.fetch_add(bytes, Relaxed) + bytes;
    PEAK.fetch_max(live, Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        // SAFETY: the caller's obligations are the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Relaxed);
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        if size > layout.size() {
            grew(size - layout.size());
        } else {
            LIVE.fetch_sub(layout.size() - size, Relaxed);
        }
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// One test at a time, so that one's allocations are not counted in another's.
fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

fn assert_same_run(a: &SimResult, b: &SimResult) {
    assert_eq!(a.time, b.time);
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.events, b.events);
}

/// With nothing cached, a run compiles a mode again whenever it asks for one it met before:
/// CoupledClutches meets its modes again (its clutches lock and slip twice over), and every
/// run asks for a mode more than once around an event (its impulse problem, then its ODE).
/// The runs are the same to the bit.
#[test]
fn a_run_with_nothing_cached_is_the_run_with_everything_cached() {
    let _turn = serial();
    for (name, make) in [
        ("CoupledClutches", coupled_clutches_case as fn() -> _),
        ("chain", || chain_case(40)),
    ] {
        let kept: Case = make().unwrap();
        kept.system.set_cache_budget(usize::MAX);
        let whole = kept.run().unwrap();
        let dropped: Case = make().unwrap();
        dropped.system.set_cache_budget(0);
        let again = dropped.run().unwrap();
        assert_same_run(&whole, &again);
        let distinct = kept.system.compiled_modes();
        assert_eq!(kept.system.cached_modes(), distinct, "{name}");
        assert!(dropped.system.cached_modes() <= 1, "{name}");
        assert!(
            dropped.system.cached_bytes() > 0,
            "{name}: the last piece stays"
        );
        assert!(
            dropped.system.compiled_modes() > distinct,
            "{name}: {} compiled, {distinct} distinct",
            dropped.system.compiled_modes()
        );
    }
}

/// A mode's estimate is within a factor of two of what compiling it keeps; a run of the
/// chain (a new mode at each of its twenty events) with a budget of four modes keeps about
/// four modes' worth, where without a budget it keeps all twenty-one.
#[test]
fn the_budget_bounds_the_memory_a_run_keeps() {
    let _turn = serial();
    let n = 1500;
    let case = chain_case(n).unwrap();
    case.system.set_cache_budget(usize::MAX);
    let d = case.system.initial_discretes(0.0);
    let before = LIVE.load(Relaxed);
    let mode = case.system.mode(&d).unwrap();
    let kept = LIVE.load(Relaxed) - before;
    let estimate = mode.heap_bytes();
    assert!(
        kept / 2 <= estimate && estimate <= 2 * kept,
        "estimated {estimate} bytes, compiling kept {kept}"
    );
    drop(mode);
    // The start's impulse problem (built by `start_values`) is counted as well, and its
    // estimate is as close to what building it keeps.
    let cached = case.system.cached_bytes();
    let before = LIVE.load(Relaxed);
    let starts = case.system.start_values(&case.params).unwrap();
    let kept = LIVE.load(Relaxed) - before - std::mem::size_of_val(starts.as_slice());
    let impulse = case.system.cached_bytes() - cached;
    assert!(
        kept / 2 <= impulse && impulse <= 2 * kept,
        "estimated {impulse} bytes for the impulse problem, building it kept {kept}"
    );

    let mut growth = Vec::new();
    for budget in [usize::MAX, 4 * estimate] {
        let case = chain_case(n).unwrap();
        case.system.set_cache_budget(budget);
        let start = LIVE.load(Relaxed);
        PEAK.store(start, Relaxed);
        let result = case.run().unwrap();
        assert_eq!(case.system.compiled_modes(), 21);
        assert!(case.system.cached_bytes() <= budget.max(estimate));
        growth.push((PEAK.load(Relaxed) - start, LIVE.load(Relaxed) - start));
        drop(result);
    }
    let [(_, unbounded), (peak, bounded)] = growth[..] else {
        unreachable!()
    };
    // Each mode comes with its impulse problem, about as large: twenty-one of each kept
    // without a budget; with one, the budget's worth and the mode in use at any time.
    assert!(
        unbounded > 30 * estimate,
        "{unbounded} kept, {estimate} a mode"
    );
    assert!(bounded <= 6 * estimate, "{bounded} kept, {estimate} a mode");
    assert!(
        peak <= 10 * estimate,
        "{peak} at the peak, {estimate} a mode"
    );
}
