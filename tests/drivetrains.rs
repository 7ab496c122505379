//! The corpus of drivetrains as users write them (`tests/data/drivetrains`): every file runs
//! to its stop time, its event log is snapshotted (`tests/snapshots/drivetrains/<file>.snap`:
//! each element's mode sequence and every event, times to 6 significant digits), and where
//! its header states a closed form, the run matches it.
//!
//! A new file is covered as soon as it is in the directory (write its snapshot with
//! `INSTA_UPDATE=always cargo test --test drivetrains`, or `cargo insta review`); a closed
//! form is one entry of [`CLOSED_FORMS`]; a check every file must pass goes in
//! [`check_every_file`]. `cargo test --test drivetrains -- --nocapture` prints every
//! closed-form comparison with its error.
//!
//! Files a user would reasonably write that the engine cannot run yet are kept out of the
//! corpus, in `tests/data/drivetrains-failing`, each with its failure in its header.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use clutchwork::file::{open, Built};
use clutchwork::solvers::{simulate, EventKind, EventRecord, SimResult};

const CORPUS: &str = "tests/data/drivetrains";

/// One file of the corpus, run.
struct Run {
    /// The file's stem.
    name: String,
    path: PathBuf,
    built: Built,
    result: SimResult,
}

impl Run {
    /// The value of the built model's parameter `path` (a key the file set, or its default).
    fn param(&self, path: &str) -> f64 {
        let model = self.built.system.model();
        let id = model
            .param_id(path)
            .unwrap_or_else(|e| panic!("{}: no parameter {path}: {e}", self.name));
        model.params()[id.index()].value
    }

    /// The samples of `var`.
    fn column(&self, var: &str) -> &[f64] {
        self.result
            .column(var)
            .unwrap_or_else(|| panic!("{}: {var} is not recorded", self.name))
    }

    /// `var` at `t`, interpolated between samples (at an event instant, the value after it).
    fn at(&self, var: &str, t: f64) -> f64 {
        self.result
            .value_at(var, t)
            .unwrap_or_else(|| panic!("{}: {var} is not recorded", self.name))
    }

    /// `var` at the stop time.
    fn last(&self, var: &str) -> f64 {
        *self.column(var).last().expect("samples")
    }

    /// `var` just before the instant `t` (the first of an event's two rows).
    fn before(&self, var: &str, t: f64) -> f64 {
        let ts = &self.result.time;
        let ys = self.column(var);
        let k = ts.partition_point(|&s| s < t);
        if k < ts.len() && ts[k] == t {
            return ys[k];
        }
        assert!(
            k > 0 && k < ts.len(),
            "{}: {t} is outside the run",
            self.name
        );
        ys[k - 1] + (ys[k] - ys[k - 1]) * (t - ts[k - 1]) / (ts[k] - ts[k - 1])
    }

    /// The first event at which `component` enters `mode`.
    fn entering(&self, component: &str, mode: &str) -> &EventRecord {
        self.entries(component, mode).next().unwrap_or_else(|| {
            panic!(
                "{}: {component} never enters {mode}:\n{}",
                self.name,
                event_log(self)
            )
        })
    }

    /// The events at which `component` enters `mode`.
    fn entries<'a>(
        &'a self,
        component: &str,
        mode: &str,
    ) -> impl Iterator<Item = &'a EventRecord> + 'a {
        let (component, mode) = (component.to_string(), mode.to_string());
        self.result.events.iter().filter(move |e| {
            e.transitions
                .iter()
                .any(|t| t.component == component && t.to == mode)
        })
    }

    /// Every sample time with the value of `var` there.
    fn samples<'a>(&'a self, var: &str) -> impl Iterator<Item = (f64, f64)> + 'a {
        self.result
            .time
            .iter()
            .copied()
            .zip(self.column(var).iter().copied())
    }
}

/// How close a run must come to a closed form: within `rel` of the closed form's magnitude
/// plus `abs`.
#[derive(Clone, Copy, Debug)]
struct Tol {
    rel: f64,
    abs: f64,
}

/// Within `x` relative.
const fn rel(x: f64) -> Tol {
    Tol { rel: x, abs: 0.0 }
}

/// Within `x` absolute.
const fn abs(x: f64) -> Tol {
    Tol { rel: 0.0, abs: x }
}

impl Run {
    /// Asserts `got` within `tol` of the closed form's `want`, and prints the comparison
    /// (`--nocapture` shows them all).
    fn expect(&self, what: &str, got: f64, want: f64, tol: Tol) {
        let err = (got - want).abs();
        let allowed = tol.abs + tol.rel * want.abs();
        println!(
            "{:<32} {what:<46} {got:>17.10e} want {want:>17.10e}  err {err:.2e}",
            self.name
        );
        assert!(
            err <= allowed,
            "{}: {what} is {got}, the closed form gives {want} (error {err:.3e}, allowed {allowed:.3e})",
            self.name,
        );
    }
}

/// Asserts that `sum(J*w)` over `parts` stays `want` at every sample.
fn momentum(run: &Run, parts: &[(&str, f64)], want: impl Fn(f64) -> f64, tol: Tol) {
    let columns: Vec<&[f64]> = parts.iter().map(|(v, _)| run.column(v)).collect();
    let mut worst = (0.0, 0.0, 0.0);
    for (k, &t) in run.result.time.iter().enumerate() {
        let l: f64 = parts.iter().zip(&columns).map(|((_, j), c)| j * c[k]).sum();
        let err = (l - want(t)).abs();
        if err >= worst.0 {
            worst = (err, t, l);
        }
    }
    let (_, t, l) = worst;
    run.expect(&format!("momentum (worst at t = {t:.4})"), l, want(t), tol);
}

/// Formats `x` to 6 significant digits (`0` as `0`).
fn sig6(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&magnitude) {
        return format!("{x:.5e}");
    }
    let decimals = (5 - magnitude).max(0) as usize;
    let s = format!("{x:.decimals$}");
    // Rounding may carry into a new digit (9.999995 -> 10.00000): one decimal too many then.
    if s.trim_start_matches('-')
        .replace('.', "")
        .trim_start_matches('0')
        .len()
        > 6
    {
        return format!("{x:.0$}", decimals.saturating_sub(1));
    }
    s
}

/// The event log as the snapshot shows it: each element's mode sequence, then every event.
fn event_log(run: &Run) -> String {
    let mut out = String::new();
    let events = &run.result.events;
    // Mode sequences, in order of each component's first transition.
    let mut sequences: Vec<(String, Vec<String>)> = Vec::new();
    for tr in events.iter().flat_map(|e| &e.transitions) {
        match sequences.iter_mut().find(|(c, _)| *c == tr.component) {
            Some((_, modes)) => modes.push(tr.to.clone()),
            None => sequences.push((tr.component.clone(), vec![tr.from.clone(), tr.to.clone()])),
        }
    }
    writeln!(out, "modes:").unwrap();
    for (component, modes) in &sequences {
        writeln!(out, "  {component}: {}", modes.join(" -> ")).unwrap();
    }
    writeln!(out, "events:").unwrap();
    for e in events {
        let kind = e.kind.as_str();
        write!(out, "  t = {:<9} {kind}", sig6(e.time)).unwrap();
        if !e.impulses.is_empty() {
            write!(out, ", impulse, {} J lost", sig6(e.energy_lost)).unwrap();
        }
        writeln!(out).unwrap();
        for tr in &e.transitions {
            writeln!(out, "    {}: {}", tr.component, tr.transition).unwrap();
        }
    }
    out
}

/// Reads and runs one file, recording every variable.
fn run_file(path: &Path) -> Result<Run, String> {
    let name = path.file_stem().unwrap().to_string_lossy().into_owned();
    let mut built = open(path, Vec::new()).map_err(|e| e.report())?;
    built.options.record.clear();
    let result = simulate(&built.system, &built.options)
        .map_err(|e| format!("{}: the run fails: {e}", path.display()))?;
    Ok(Run {
        name,
        path: path.to_path_buf(),
        built,
        result,
    })
}

/// A named check of a run: it panics (asserts) when the run fails it.
type Check = (&'static str, fn(&Run));

/// What every file of the corpus must do, by name: the place for a check of every run (an
/// energy ledger, say) is one more entry here.
const EVERY_FILE: &[Check] = &[
    ("runs to its stop time", runs_to_its_stop_time),
    ("records finite values only", records_finite_values_only),
    (
        "has the event log of its snapshot",
        has_the_event_log_of_its_snapshot,
    ),
    ("closes its energy ledger", closes_its_energy_ledger),
];

/// Every component's energy balance, and the whole's, close to 1e-6 of the energy that
/// flowed through the model, and the ledger's losses at events are the event log's. A
/// balance's residual is the integration's global error in energy, which the tolerances
/// bound only step by step (at the corpus's rtol 1e-6 it reaches 1e-5 of the throughput on
/// long braking runs), so the balance is checked on a second run 100 times tighter.
fn closes_its_energy_ledger(run: &Run) {
    let mut tight = run.built.options.clone();
    tight.rtol *= 1e-2;
    tight.atol *= 1e-2;
    let result = simulate(&run.built.system, &tight).expect("the tighter run");
    let ledger = &result.energy;
    assert!(ledger.throughput > 0.0, "no energy flowed");
    let worst = ledger
        .components
        .iter()
        .max_by(|a, b| a.residual.abs().total_cmp(&b.residual.abs()));
    assert!(
        ledger.relative_residual() <= 1e-6,
        "the balance closes to {:.2e} of {:.6e} J only; the worst component: {worst:?}",
        ledger.relative_residual(),
        ledger.throughput
    );
    let logged: f64 = result.events.iter().map(|e| e.energy_lost).sum();
    assert!(
        (ledger.lost_at_events() - logged).abs() <= 1e-9 * ledger.throughput,
        "the ledger loses {} J at events, the event log {logged} J",
        ledger.lost_at_events()
    );
}

fn runs_to_its_stop_time(run: &Run) {
    let stop = run.built.options.stop;
    let end = *run.result.time.last().expect("samples");
    assert_eq!(end, stop, "the run ends at {end}, not {stop}");
}

fn records_finite_values_only(run: &Run) {
    for (var, column) in run.result.variables.iter().zip(&run.result.columns) {
        assert!(column.iter().all(|x| x.is_finite()), "{var} is not finite");
    }
}

/// One snapshot per file: `tests/snapshots/drivetrains/<stem>.snap`.
fn has_the_event_log_of_its_snapshot(run: &Run) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("snapshots/drivetrains");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    settings.set_description(run.path.display().to_string());
    settings.bind(|| insta::assert_snapshot!(run.name.clone(), event_log(run)));
}

/// The message of a caught panic.
fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

/// The corpus's files, sorted.
fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(CORPUS)
        .expect("the corpus directory")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml" || x == "json"))
        .collect();
    files.sort();
    files
}

/// Runs every file (on two threads), then checks each; reports every failing file at once.
#[test]
fn every_drivetrain_runs_and_matches_its_snapshot_and_closed_form() {
    let files = corpus();
    assert!(files.len() >= 25, "the corpus has {} files", files.len());
    let next = AtomicUsize::new(0);
    let runs: Mutex<Vec<(usize, Result<Run, String>)>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(path) = files.get(k) else { break };
                let run = catch_unwind(|| run_file(path)).unwrap_or_else(|panic| {
                    Err(format!(
                        "{}: the run panicked: {}",
                        path.display(),
                        panic_message(&*panic)
                    ))
                });
                runs.lock().unwrap().push((k, run));
            });
        }
    });
    let mut runs = runs.into_inner().unwrap();
    runs.sort_by_key(|(k, _)| *k);
    let mut failures = Vec::new();
    for (_, run) in runs {
        let run = match run {
            Ok(run) => run,
            Err(message) => {
                failures.push(message);
                continue;
            }
        };
        let closed_form = CLOSED_FORMS
            .iter()
            .find(|(n, _)| *n == run.name)
            .map(|&(_, check)| ("matches its closed form", check));
        for (what, check) in EVERY_FILE.iter().copied().chain(closed_form) {
            if let Err(panic) = catch_unwind(AssertUnwindSafe(|| check(&run))) {
                let message = panic_message(&*panic);
                failures.push(format!("{}: {what}: {message}", run.path.display()));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} files fail:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}

#[test]
fn every_closed_form_is_of_a_file_in_the_corpus() {
    let names: Vec<String> = corpus()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for (name, _) in CLOSED_FORMS {
        assert!(
            names.iter().any(|n| n == name),
            "no file {name} in {CORPUS}"
        );
    }
}

/// The files in `tests/data/drivetrains-failing` still fail (`--ignored`): one that runs now
/// belongs in the corpus (with its snapshot and closed form), its header's finding resolved.
#[test]
#[ignore = "the known failures; run with --ignored to see which still fail"]
fn the_failing_cases_still_fail() {
    let mut files: Vec<PathBuf> = std::fs::read_dir("tests/data/drivetrains-failing")
        .expect("the directory of failing cases")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut running = Vec::new();
    for path in &files {
        match run_file(path) {
            Err(message) => println!("fails as recorded: {message}"),
            Ok(_) => running.push(path.display().to_string()),
        }
    }
    assert!(running.is_empty(), "these run now: {running:?}");
}

#[test]
fn six_significant_digits() {
    assert_eq!(sig6(0.0), "0");
    assert_eq!(sig6(1.0), "1.00000");
    assert_eq!(sig6(2.1875), "2.18750");
    assert_eq!(sig6(0.000269351), "0.000269351");
    assert_eq!(sig6(9.9999996), "10.0000");
    assert_eq!(sig6(6337.5), "6337.50");
    assert_eq!(sig6(-12.0), "-12.0000");
    assert_eq!(sig6(1.5e-9), "1.50000e-9");
}

// ---------------------------------------------------------------------------------------
// Closed forms, one function per file (the header of each file derives its numbers).

/// The closed-form check of each file that has one, by file stem (its header derives the
/// numbers).
const CLOSED_FORMS: &[Check] = &[
    ("clutch_release_table", clutch_release_table),
    (
        "clutch_pulsed_while_transmitting",
        clutch_pulsed_while_transmitting,
    ),
    ("ideal_lockup", ideal_lockup),
    ("ideal_lockup_through_gear", ideal_lockup_through_gear),
    ("ideal_lock_and_release", ideal_lock_and_release),
    ("ideal_clutch_capacity_start", ideal_clutch_capacity_start),
    ("ideal_lock_three_inertias", ideal_lock_three_inertias),
    ("ideal_lock_onto_brake", ideal_lock_onto_brake),
    ("ideal_lock_governed_engine", ideal_lock_governed_engine),
    ("ideal_lock_massless_spring", ideal_lock_massless_spring),
    (
        "ideal_clutch_capacity_breakaway",
        ideal_clutch_capacity_breakaway,
    ),
    ("clutch_constant_force_lock", clutch_constant_force_lock),
    ("clutch_ramp_from_zero", clutch_ramp_from_zero),
    ("clutch_ramp_at_t0", clutch_ramp_at_t0),
    ("clutch_sine", clutch_sine),
    ("clutch_timetable", clutch_timetable),
    ("clutch_pi_launch", clutch_pi_launch),
    ("clutch_table_law", clutch_table_law),
    ("clutch_launch_from_rest", clutch_launch_from_rest),
    ("clutch_judder", clutch_judder),
    ("clutch_released_by_step", clutch_released_by_step),
    ("normal_force_falls_to_zero", normal_force_falls_to_zero),
    ("normal_force_touches_zero", normal_force_touches_zero),
    ("normal_force_negative", normal_force_negative),
    ("one_way_overrun", one_way_overrun),
    ("one_way_clutch_pressed", one_way_clutch_pressed),
    ("disengage_at_speed", disengage_at_speed),
    ("elastic_lockup", elastic_lockup),
    ("elastic_ideal_lockup", elastic_ideal_lockup),
    ("brake_release_ramp", brake_release_ramp),
    ("brake_ramp_in", brake_ramp_in),
    ("brake_sine", brake_sine),
    ("brake_pulsed_sine", brake_pulsed_sine),
    ("brake_pulsed_against_torque", brake_pulsed_against_torque),
    ("brake_stop_static_kinetic", brake_stop_static_kinetic),
    ("brake_stop_stribeck", brake_stop_stribeck),
    ("breakaway_ramped_torque", breakaway_ramped_torque),
    ("reversal_through_zero", reversal_through_zero),
    ("coast_up_grade_rollback", coast_up_grade_rollback),
    ("hill_start_rollback", hill_start_rollback),
    ("hill_start_hold", hill_start_hold),
    (
        "hill_start_rolling_resistance",
        hill_start_rolling_resistance,
    ),
    ("brake_on_bearing_shaft", brake_on_bearing_shaft),
    ("two_braked_wheels", two_braked_wheels),
    ("stall_dc_motor", stall_dc_motor),
    ("stall_under_load", stall_under_load),
    ("dcpm_no_load_start", dcpm_no_load_start),
    ("dcpm_clutch_ramp", dcpm_clutch_ramp),
    ("vehicle_grade", vehicle_grade),
    ("two_motors_two_wheels", two_motors_two_wheels),
    ("two_speed_shift", two_speed_shift),
    ("planetary_ring_brake_release", planetary_ring_brake_release),
];

/// Tolerances. An impulse, a momentum balance and a constant speed are exact up to rounding
/// (`EXACT`, relative). A trajectory is integrated to the files' rtol 1e-6, and the error
/// accumulates over a run to a few times that: `INTEGRATED`, relative (to the quantity's
/// value, or given as `abs` to its scale where it passes near zero). A state event is located
/// on the integrated solution, so its time carries that error divided by the guard's slope:
/// for these runs (tens of rad/s closing at tens to hundreds of rad/s²) about 1e-6 s, allowed
/// `EVENT_TIME`. A time event and what is set exactly are compared `EXACTLY`.
const EXACT: Tol = rel(1e-9);
const INTEGRATED: Tol = rel(1e-5);
const EVENT_TIME: Tol = abs(1e-5);
const EXACTLY: Tol = abs(0.0);

/// A piecewise-linear signal of time, held constant beyond its ends (a `Ramp` or a
/// `TimeTable`), as a normal force the element feels only while positive.
struct Profile(Vec<(f64, f64)>);

impl Profile {
    /// A `Ramp`: `offset` until `start`, rising by `height` over `duration`.
    fn ramp(offset: f64, height: f64, start: f64, duration: f64) -> Profile {
        Profile(vec![(start, offset), (start + duration, offset + height)])
    }

    /// `∫ max(f, 0) dt` from `t0` to `t`, exactly (each segment split where it crosses zero).
    fn positive_integral(&self, t0: f64, t: f64) -> f64 {
        let pts = &self.0;
        let value = |s: f64| -> f64 {
            if s <= pts[0].0 {
                return pts[0].1;
            }
            for w in pts.windows(2) {
                let ((a, fa), (b, fb)) = (w[0], w[1]);
                if s <= b {
                    return if b > a {
                        fa + (fb - fa) * (s - a) / (b - a)
                    } else {
                        fb
                    };
                }
            }
            pts[pts.len() - 1].1
        };
        // Breakpoints inside (t0, t), and the zero crossings of each piece between them.
        let mut cuts = vec![t0];
        cuts.extend(pts.iter().map(|p| p.0).filter(|&s| s > t0 && s < t));
        cuts.push(t);
        let mut total = 0.0;
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (fa, fb) = (value(a), value(b));
            total += if fa >= 0.0 && fb >= 0.0 {
                (fa + fb) / 2.0 * (b - a)
            } else if fa <= 0.0 && fb <= 0.0 {
                0.0
            } else {
                // One sign change: the positive triangle.
                let z = a + (b - a) * fa / (fa - fb);
                if fa > 0.0 {
                    fa / 2.0 * (z - a)
                } else {
                    fb / 2.0 * (b - z)
                }
            };
        }
        total
    }

    /// When a slip of `slip` is closed at `rate·max(f, 0)` (rad/s² per unit of f), from `t0`.
    fn closing_time(&self, t0: f64, rate: f64, slip: f64) -> f64 {
        solve_increasing(
            |t| rate * self.positive_integral(t0, t) - slip,
            t0,
            t0 + 1e3,
        )
    }
}

/// The root of an increasing function on `[lo, hi]`, by bisection to rounding.
fn solve_increasing(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!(f(lo) <= 0.0 && f(hi) >= 0.0, "no root in [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The friction torque at full normal force of a clutch or brake with a Coulomb law.
fn full_torque(run: &Run, element: &str) -> f64 {
    run.param(&format!("{element}.cgeo"))
        * run.param(&format!("{element}.fn_max"))
        * run.param(&format!("{element}.mu"))
}

/// `J` and start speed `w0` of inertia `name`.
fn inertia(run: &Run, name: &str) -> (f64, f64) {
    (
        run.param(&format!("{name}.J")),
        run.param(&format!("{name}.w0")),
    )
}

/// Two inertias `a` and `b` with no external torque, joined by `element` (a clutch) pressed
/// by `profile`: it locks when the slip is closed, at the momentum speed, which every sample
/// keeps.
fn friction_lockup(run: &Run, a: &str, b: &str, element: &str, profile: &Profile, t0: f64) {
    let ((j1, w1), (j2, w2)) = (inertia(run, a), inertia(run, b));
    let rate = full_torque(run, element) * (1.0 / j1 + 1.0 / j2);
    let t_lock = profile.closing_time(t0, rate, (w1 - w2).abs());
    let lock = run.entering(element, "stuck");
    run.expect("lock-up time (s)", lock.time, t_lock, EVENT_TIME);
    let w = (j1 * w1 + j2 * w2) / (j1 + j2);
    let (wa, wb) = (format!("{a}.w"), format!("{b}.w"));
    run.expect(&format!("{wa} at the stop"), run.last(&wa), w, EXACT);
    run.expect(&format!("{wb} at the stop"), run.last(&wb), w, EXACT);
    momentum(run, &[(&wa, j1), (&wb, j2)], |_| j1 * w1 + j2 * w2, EXACT);
}

/// An ideal clutch's lock-up of inertia `name` (`ja` at `wa`) onto `jb` at `wb` (what the
/// other side reflects to the clutch): the speed just after conserves momentum, and the
/// impact dissipates `½·ja·jb/(ja + jb)·(wa − wb)²`.
fn ideal_lock(
    run: &Run,
    lock: &EventRecord,
    name: &str,
    (ja, wa): (f64, f64),
    (jb, wb): (f64, f64),
) {
    let (na, w) = (name, (ja * wa + jb * wb) / (ja + jb));
    run.expect(
        &format!("{na}.w before the lock"),
        run.before(&format!("{na}.w"), lock.time),
        wa,
        INTEGRATED,
    );
    run.expect(
        &format!("{na}.w after the lock"),
        run.at(&format!("{na}.w"), lock.time),
        w,
        EXACT,
    );
    let lost = 0.5 * ja * jb / (ja + jb) * (wa - wb).powi(2);
    run.expect(
        "energy lost at the lock (J)",
        lock.energy_lost,
        lost,
        INTEGRATED,
    );
}

fn ideal_lockup(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "engine"), inertia(run, "vehicle"));
    let lock = run.entering("clutch", "locked");
    run.expect("lock time (s)", lock.time, 0.5, EXACTLY);
    ideal_lock(run, lock, "engine", (j1, w1), (j2, w2));
    let w = (j1 * w1 + j2 * w2) / (j1 + j2);
    run.expect("vehicle.w at the stop", run.last("vehicle.w"), w, EXACT);
    run.expect("energy lost (J)", lock.energy_lost, 6337.5, EXACT);
}

fn ideal_lockup_through_gear(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "motor"), inertia(run, "load"));
    let g = run.param("gear.ratio");
    let lock = run.entering("clutch", "locked");
    // The load reflected to the clutch: J2/G² at G·w2.
    ideal_lock(run, lock, "motor", (j1, w1), (j2 / (g * g), g * w2));
    let w = (j1 * w1 + j2 / g * w2) / (j1 + j2 / (g * g));
    run.expect("w_motor after the lock", run.last("motor.w"), w, EXACT);
    run.expect("w_load after the lock", run.last("load.w"), w / g, EXACT);
    run.expect(
        "energy lost (J)",
        lock.energy_lost,
        1136.3636363636363,
        EXACT,
    );
}

fn ideal_lock_and_release(run: &Run) {
    let ((j1, _), (j2, w2)) = (inertia(run, "motor"), inertia(run, "load"));
    let torque = run.param("drive.k");
    let lock = run.entering("clutch", "locked");
    run.expect("lock time (s)", lock.time, 1.0, EXACTLY);
    ideal_lock(run, lock, "motor", (j1, torque / j1), (j2, w2));
    let w_lock = (torque + j2 * w2) / (j1 + j2);
    let w_release = w_lock + torque / (j1 + j2) * 2.0;
    let release = run.entering("clutch", "open");
    run.expect("release time (s)", release.time, 3.0, EXACTLY);
    assert!(
        release.impulses.is_empty(),
        "the release carries no impulse"
    );
    run.expect(
        "load.w at the release",
        run.at("load.w", 3.0),
        w_release,
        INTEGRATED,
    );
    run.expect(
        "load.w at the stop (coasting)",
        run.last("load.w"),
        w_release,
        INTEGRATED,
    );
    run.expect(
        "motor.w at the stop",
        run.last("motor.w"),
        w_release + torque / j1,
        INTEGRATED,
    );
}

fn ideal_clutch_capacity_start(run: &Run) {
    let ((je, w0), (jv, _)) = (inertia(run, "motor"), inertia(run, "vehicle"));
    let (te, tl, c) = (
        run.param("torque.k"),
        run.param("road.mu"),
        run.param("clutch.capacity"),
    );
    let w_engage = w0 + te / je * 0.5;
    run.expect(
        "motor.w at the engagement",
        run.at("motor.w", 0.5),
        w_engage,
        INTEGRATED,
    );
    let tc = je * jv * w_engage / (jv * (c - te) + je * (c - tl));
    let lock = run.entering("clutch", "locked");
    run.expect("lock time (s)", lock.time, 0.5 + tc, EVENT_TIME);
    let w_lock = (c - tl) / jv * tc;
    run.expect(
        "vehicle.w at the lock",
        run.at("vehicle.w", lock.time),
        w_lock,
        INTEGRATED,
    );
    let w_end = w_lock + (te - tl) / (je + jv) * (2.0 - lock.time);
    run.expect(
        "vehicle.w at the stop",
        run.last("vehicle.w"),
        w_end,
        INTEGRATED,
    );
    run.expect(
        "motor.w at the stop",
        run.last("motor.w"),
        w_end,
        INTEGRATED,
    );
}

fn clutch_constant_force_lock(run: &Run) {
    let profile = Profile(vec![(0.0, 1.0)]);
    friction_lockup(run, "flywheel", "load", "clutch", &profile, 0.0);
    run.expect(
        "lock-up time, header (s)",
        run.entering("clutch", "stuck").time,
        2.0 + 2.0 / 15.0,
        EVENT_TIME,
    );
}

fn clutch_ramp_from_zero(run: &Run) {
    friction_lockup(
        run,
        "input",
        "output",
        "clutch",
        &Profile::ramp(0.0, 1.0, 1.0, 0.5),
        0.0,
    );
    run.expect(
        "lock-up time, header (s)",
        run.entering("clutch", "stuck").time,
        2.1875,
        EVENT_TIME,
    );
    // Free until the ramp starts.
    run.expect(
        "input.w at the ramp's start",
        run.at("input.w", 1.0),
        50.0,
        EXACT,
    );
}

fn clutch_ramp_at_t0(run: &Run) {
    friction_lockup(
        run,
        "engine",
        "vehicle",
        "clutch",
        &Profile::ramp(0.0, 1.0, 0.0, 1.0),
        0.0,
    );
    run.expect(
        "lock-up time, header (s)",
        run.entering("clutch", "stuck").time,
        (200.0f64 / 288.75).sqrt(),
        EVENT_TIME,
    );
}

fn clutch_sine(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "driver"), inertia(run, "driven"));
    let rate = full_torque(run, "clutch") * (1.0 / j1 + 1.0 / j2);
    let f = run.param("dither.frequency");
    let lobe = rate / (PI * f);
    let rest = (w1 - w2) - 2.0 * lobe;
    let omega = 2.0 * PI * f;
    let t_lock = 0.2 + 2.0 / f + (1.0 - rest * omega / rate).acos() / omega;
    let lock = run.entering("clutch", "stuck");
    run.expect("lock-up time (s)", lock.time, t_lock, EVENT_TIME);
    let w = (j1 * w1 + j2 * w2) / (j1 + j2);
    run.expect("driven.w at the stop", run.last("driven.w"), w, EXACT);
    momentum(
        run,
        &[("driver.w", j1), ("driven.w", j2)],
        |_| j1 * w1 + j2 * w2,
        EXACT,
    );
    // Free in every negative half period: released at each zero crossing downwards.
    let releases: Vec<f64> = run.entries("clutch", "free").map(|e| e.time).collect();
    assert_eq!(releases.len(), 5, "{releases:?}");
    for (k, t) in releases.iter().enumerate() {
        run.expect(
            "release at a downward zero",
            *t,
            0.45 + 0.5 * k as f64,
            EVENT_TIME,
        );
    }
}

fn clutch_timetable(run: &Run) {
    let fill = Profile(vec![
        (0.0, 0.0),
        (0.3, 0.0),
        (0.5, 0.4),
        (1.0, 0.4),
        (1.2, 1.0),
    ]);
    friction_lockup(run, "engine", "vehicle", "clutch", &fill, 0.0);
}

fn clutch_pi_launch(run: &Run) {
    // The loop (plant 100 N.m per unit of f on 1 kg.m2, kp = 0.05, ti = 0.5 s) has
    // s^2 + 5s + 10: it settles at 2.5 /s, so over the 3.5 s hold a tracking error of a few
    // rad/s decays to ~1e-3 rad/s: 1e-4 of the set-point.
    let set = 60.0;
    run.expect(
        "vehicle.w at the stop (set-point)",
        run.last("vehicle.w"),
        set,
        rel(1e-4),
    );
    let f = run.param("load.mu") / full_torque(run, "clutch");
    run.expect(
        "f_normalized at the stop (load alone)",
        run.last("clutch.f_normalized"),
        f,
        rel(1e-4),
    );
    assert!(
        run.entries("clutch", "stuck").next().is_none(),
        "the clutch never locks"
    );
    // Engaged from exactly zero force when the set-point ramp starts.
    run.expect(
        "clutch engaged (s)",
        run.entering("clutch", "backward").time,
        0.5,
        EXACTLY,
    );
}

fn normal_force_falls_to_zero(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "left"), inertia(run, "right"));
    let rate = full_torque(run, "clutch") * (1.0 / j1 + 1.0 / j2);
    let force = Profile(vec![(0.0, 1.0), (0.5, 1.0), (0.8, 0.0)]);
    let closed = rate * force.positive_integral(0.0, 2.0);
    assert!(closed < w1 - w2, "it must not lock");
    assert!(
        run.entries("clutch", "stuck").next().is_none(),
        "the clutch never locks"
    );
    run.expect(
        "released at zero force (s)",
        run.entering("clutch", "free").time,
        0.8,
        EXACTLY,
    );
    // Each side takes its share of the slip closed:
    // Δw1 = −closed·J2/(J1 + J2), Δw2 = closed·J1/(J1 + J2).
    run.expect(
        "left.w at the stop",
        run.last("left.w"),
        w1 - closed * j2 / (j1 + j2),
        INTEGRATED,
    );
    run.expect(
        "right.w at the stop",
        run.last("right.w"),
        w2 + closed * j1 / (j1 + j2),
        INTEGRATED,
    );
    run.expect(
        "right.w at the stop, header",
        run.last("right.w"),
        13.0,
        INTEGRATED,
    );
    momentum(
        run,
        &[("left.w", j1), ("right.w", j2)],
        |_| j1 * w1 + j2 * w2,
        EXACT,
    );
}

fn normal_force_touches_zero(run: &Run) {
    let force = Profile(vec![(0.0, 0.0), (0.2, 1.0), (0.4, 0.0), (0.6, 1.0)]);
    friction_lockup(run, "left", "right", "clutch", &force, 0.0);
    run.expect(
        "lock-up time, header (s)",
        run.entering("clutch", "stuck").time,
        1.9,
        EVENT_TIME,
    );
}

fn normal_force_negative(run: &Run) {
    let force = Profile(vec![
        (0.0, 0.5),
        (0.3, 0.5),
        (0.6, -0.5),
        (0.9, -0.5),
        (1.2, 1.0),
    ]);
    friction_lockup(run, "left", "right", "clutch", &force, 0.0);
    run.expect(
        "lock-up time, header (s)",
        run.entering("clutch", "stuck").time,
        2.1625,
        EVENT_TIME,
    );
    let free: Vec<f64> = run.entries("clutch", "free").map(|e| e.time).collect();
    assert_eq!(free.len(), 1, "{free:?}");
    run.expect("free from the zero crossing (s)", free[0], 0.45, EVENT_TIME);
    run.expect(
        "engaged again at the zero crossing (s)",
        run.entries("clutch", "backward")
            .nth(1)
            .expect("re-engaged")
            .time,
        1.0,
        EVENT_TIME,
    );
}

fn one_way_overrun(run: &Run) {
    let ((j1, _), (j2, _)) = (inertia(run, "driver"), inertia(run, "load"));
    let (drive, back) = (10.0, -4.0);
    let w1 = drive / (j1 + j2);
    run.expect("load.w at 1 s", run.at("load.w", 1.0), w1, INTEGRATED);
    run.expect(
        "overrun starts (s)",
        run.entering("freewheel", "forward").time,
        1.0,
        EXACTLY,
    );
    run.expect(
        "load.w at 2 s (coasting)",
        run.at("load.w", 2.0),
        w1,
        INTEGRATED,
    );
    let w_driver = w1 + back / j1;
    run.expect(
        "driver.w at 2 s",
        run.at("driver.w", 2.0),
        w_driver,
        INTEGRATED,
    );
    let t_catch = 2.0 + (w1 - w_driver) / (drive / j1);
    let relock = run
        .entries("freewheel", "stuck")
        .nth(1)
        .expect("the freewheel locks again");
    run.expect("locks again (s)", relock.time, t_catch, EVENT_TIME);
    assert!(relock.impulses.is_empty(), "no impact: equal speeds");
    run.expect(
        "load.w at the stop",
        run.last("load.w"),
        w1 + drive / (j1 + j2) * (3.0 - t_catch),
        INTEGRATED,
    );
}

fn one_way_clutch_pressed(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "driver"), inertia(run, "load"));
    let rate = full_torque(run, "one_way") * (1.0 / j1 + 1.0 / j2);
    let t_lock = Profile::ramp(0.0, 1.0, 0.5, 0.5).closing_time(0.0, rate, w2 - w1);
    run.expect(
        "lock-up time (s)",
        run.entering("one_way", "stuck").time,
        t_lock,
        EVENT_TIME,
    );
    let w = (j1 * w1 + j2 * w2) / (j1 + j2);
    run.expect("driver.w at the stop", run.last("driver.w"), w, EXACT);
    momentum(
        run,
        &[("driver.w", j1), ("load.w", j2)],
        |_| j1 * w1 + j2 * w2,
        EXACT,
    );
}

/// The torque a locked clutch between `motor` (driven by `drive.k`) and `load` holds.
fn holding_torque(run: &Run) -> f64 {
    let ((j1, _), (j2, _)) = (inertia(run, "motor"), inertia(run, "load"));
    j2 * run.param("drive.k") / (j1 + j2)
}

/// Locked, the clutch holds `J2·τ/(J1 + J2)`; the table eases `f` from 1 to 0.2 over the
/// first second, so it breaks away where `cap·f(t)` falls to that, with momentum kept.
fn clutch_release_table(run: &Run) {
    let ratio = holding_torque(run) / full_torque(run, "clutch");
    run.expect(
        "breakaway (s)",
        run.entering("clutch", "backward").time,
        (1.0 - ratio) / 0.8,
        EVENT_TIME,
    );
    let ((j1, w0), (j2, _)) = (inertia(run, "motor"), inertia(run, "load"));
    let torque = run.param("drive.k");
    momentum(
        run,
        &[("motor.w", j1), ("load.w", j2)],
        |t| (j1 + j2) * w0 + torque * t,
        INTEGRATED,
    );
}

/// `f = 0.5 + 0.5·cos(2πt)`: the first breakaway where `cap·f` falls to the holding torque.
fn clutch_pulsed_while_transmitting(run: &Run) {
    let ratio = holding_torque(run) / full_torque(run, "clutch");
    let t_b = (2.0 * ratio - 1.0).acos() / (2.0 * PI);
    run.expect(
        "first breakaway (s)",
        run.entering("clutch", "backward").time,
        t_b,
        EVENT_TIME,
    );
}

fn disengage_at_speed(run: &Run) {
    let ((j1, w0), (j2, _)) = (inertia(run, "motor"), inertia(run, "load"));
    let torque = run.param("drive.k");
    let cap = full_torque(run, "clutch");
    let hold = j2 * torque / (j1 + j2);
    let t_b = 1.0 + 0.5 * (1.0 - hold / cap);
    run.expect(
        "breakaway (s)",
        run.entering("clutch", "backward").time,
        t_b,
        EVENT_TIME,
    );
    let w_b = w0 + torque / (j1 + j2) * t_b;
    // Sliding, the load feels cap·(1 − 2(t − 1)) = cap·(3 − 2t) until 1.5 s.
    let prim = |t: f64| 3.0 * t - t * t;
    let w2 = w_b + cap / j2 * (prim(1.5) - prim(t_b));
    run.expect(
        "load.w at the stop (coasting)",
        run.last("load.w"),
        w2,
        INTEGRATED,
    );
    run.expect("load.w at 1.5 s", run.at("load.w", 1.5), w2, INTEGRATED);
    momentum(
        run,
        &[("motor.w", j1), ("load.w", j2)],
        |t| (j1 + j2) * w0 + torque * t,
        INTEGRATED,
    );
}

/// The momentum of the engine, disc and vehicle, the speed they end at, and the spring
/// relaxed at the end.
fn elastic_rings_out(run: &Run) {
    let (je, we) = inertia(run, "engine");
    let (jd, _) = inertia(run, "disc");
    let (jv, _) = inertia(run, "vehicle");
    let l = je * we;
    momentum(
        run,
        &[("engine.w", je), ("disc.w", jd), ("vehicle.w", jv)],
        |_| l,
        EXACT,
    );
    let w = l / (je + jd + jv);
    for part in ["engine.w", "disc.w", "vehicle.w"] {
        run.expect(&format!("{part} at the stop"), run.last(part), w, rel(1e-4));
    }
    let peak = run
        .column("shaft.tau")
        .iter()
        .map(|t| t.abs())
        .fold(0.0, f64::max);
    run.expect(
        "shaft torque at the stop (rung out)",
        run.last("shaft.tau"),
        0.0,
        abs(1e-4 * peak),
    );
}

fn elastic_lockup(run: &Run) {
    let ((je, we), (jd, _), (jv, _)) = (
        inertia(run, "engine"),
        inertia(run, "disc"),
        inertia(run, "vehicle"),
    );
    // Once the spring has wound up to the clutch torque, the disc follows the vehicle.
    let torque = full_torque(run, "clutch");
    let t_lock = 0.1 + we / (torque / je + torque / (jd + jv));
    run.expect(
        "lock-up time (s)",
        run.entering("clutch", "stuck").time,
        t_lock,
        EVENT_TIME,
    );
    assert_eq!(
        run.entries("clutch", "backward").count(),
        1,
        "the clutch holds once locked"
    );
    elastic_rings_out(run);
}

fn elastic_ideal_lockup(run: &Run) {
    let ((je, we), (jd, wd)) = (inertia(run, "engine"), inertia(run, "disc"));
    let lock = run.entering("clutch", "locked");
    run.expect("lock time (s)", lock.time, 0.1, EXACTLY);
    ideal_lock(run, lock, "engine", (je, we), (jd, wd));
    run.expect(
        "disc.w after the lock",
        run.at("disc.w", 0.1),
        (je * we + jd * wd) / (je + jd),
        EXACT,
    );
    elastic_rings_out(run);
}

fn brake_release_ramp(run: &Run) {
    let (j, _) = inertia(run, "shaft");
    let torque = run.param("drive.k");
    let cap = full_torque(run, "brake");
    let t_b = 1.0 + (1.0 - torque / cap);
    run.expect(
        "breakaway (s)",
        run.entering("brake", "forward").time,
        t_b,
        EVENT_TIME,
    );
    run.expect(
        "held until the breakaway",
        run.at("shaft.w", t_b),
        0.0,
        abs(1e-12),
    );
    // Sliding: J·dw/dt = T − cap·(2 − t).
    let prim = |t: f64| torque * t - cap * (2.0 * t - t * t / 2.0);
    let w2 = (prim(2.0) - prim(t_b)) / j;
    run.expect("shaft.w at 2 s", run.at("shaft.w", 2.0), w2, INTEGRATED);
    run.expect(
        "shaft.w at 2 s, header",
        run.at("shaft.w", 2.0),
        4.5,
        INTEGRATED,
    );
    run.expect(
        "shaft.w at the stop",
        run.last("shaft.w"),
        w2 + torque / j,
        INTEGRATED,
    );
}

/// `var` stops at `t_stop`, where `element` first sticks after the start, and stays stopped.
fn stops_and_stays(run: &Run, var: &str, element: &str, t_stop: f64) {
    let stop = run
        .entries(element, "stuck")
        .find(|e| e.kind != EventKind::Initial)
        .unwrap_or_else(|| panic!("{}: {element} never sticks:\n{}", run.name, event_log(run)));
    run.expect("stop time (s)", stop.time, t_stop, EVENT_TIME);
    let moving: f64 = run
        .samples(var)
        .filter(|&(t, _)| t >= stop.time)
        .map(|(_, w)| w.abs())
        .fold(0.0, f64::max);
    run.expect(
        &format!("largest |{var}| after the stop"),
        moving,
        0.0,
        abs(1e-12),
    );
}

fn brake_ramp_in(run: &Run) {
    let (j, w0) = inertia(run, "wheel");
    let rate = full_torque(run, "brake") / j;
    let t_stop = Profile::ramp(0.0, 1.0, 0.5, 1.0).closing_time(0.0, rate, w0);
    stops_and_stays(run, "wheel.w", "brake", t_stop);
    run.expect("stop time, header (s)", t_stop, 1.0 + 2.0 / 3.0, rel(1e-12));
}

fn brake_sine(run: &Run) {
    let (j, w0) = inertia(run, "rotor");
    let rate = full_torque(run, "brake") / j;
    let omega = 2.0 * PI * run.param("pulses.frequency");
    let lobe = 2.0 * rate / omega;
    let rest = w0 - 2.0 * lobe;
    let t_stop = 2.0 * (2.0 * PI / omega) + (1.0 - rest * omega / rate).acos() / omega;
    stops_and_stays(run, "rotor.w", "brake", t_stop);
}

fn brake_pulsed_sine(run: &Run) {
    let (j, w0) = inertia(run, "rotor");
    let k = full_torque(run, "brake") / j;
    let w = |t: f64| w0 - k * (t / 2.0 - (2.0 * PI * t).sin() / (4.0 * PI));
    let t_stop = solve_increasing(|t| -w(t), 0.0, 4.0);
    for t in [0.5, 1.0, 2.0, 2.5] {
        run.expect(
            &format!("rotor.w at {t} s"),
            run.at("rotor.w", t),
            w(t),
            abs(INTEGRATED.rel * w0),
        );
    }
    stops_and_stays(run, "rotor.w", "brake", t_stop);
}

fn brake_stop_static_kinetic(run: &Run) {
    let (j, w0) = inertia(run, "wheel");
    let kinetic =
        run.param("brake.cgeo") * run.param("brake.fn_max") * run.param("brake.mu_kinetic");
    let t_stop = j * w0 / (kinetic - run.param("drive.k"));
    stops_and_stays(run, "wheel.w", "brake", t_stop);
}

fn brake_stop_stribeck(run: &Run) {
    let (j, w0) = inertia(run, "wheel");
    let scale = run.param("brake.cgeo") * run.param("brake.fn_max");
    let drive = run.param("drive.k");
    let fastest = j * w0 / (scale * run.param("brake.static") - drive);
    let slowest = j * w0 / (scale * run.param("brake.kinetic") - drive);
    let stop = run.entering("brake", "stuck").time;
    println!(
        "{:<28} stop at {stop} s, within [{fastest}, {slowest}]",
        run.name
    );
    assert!(
        fastest < stop && stop < slowest,
        "{}: the stop at {stop} s is outside [{fastest}, {slowest}]",
        run.name
    );
    stops_and_stays(run, "wheel.w", "brake", stop);
}

fn breakaway_ramped_torque(run: &Run) {
    let (j, _) = inertia(run, "rotor");
    let slope = run.param("command.height") / 2.0;
    let (mu_s, mu_k) = (
        run.param("bearing.mu_static"),
        run.param("bearing.mu_kinetic"),
    );
    let t_b = 0.5 + mu_s / slope;
    run.expect(
        "breakaway (s)",
        run.entering("bearing", "forward").time,
        t_b,
        EVENT_TIME,
    );
    let s = |t: f64| t - 0.5;
    let w = |t: f64| (slope * (s(t).powi(2) - s(t_b).powi(2)) / 2.0 - mu_k * (t - t_b)) / j;
    run.expect(
        "rotor.w at 2.5 s",
        run.at("rotor.w", 2.5),
        w(2.5),
        INTEGRATED,
    );
    let top = run.param("command.height");
    run.expect(
        "rotor.w at the stop",
        run.last("rotor.w"),
        w(2.5) + (top - mu_k) / j * 0.5,
        INTEGRATED,
    );
}

fn reversal_through_zero(run: &Run) {
    let (j, w0) = inertia(run, "rotor");
    let (torque, mu) = (-run.param("reverse.k"), run.param("bearing.mu"));
    let t1 = j * w0 / (torque + mu);
    let reversal = run.entering("bearing", "backward");
    run.expect("reversal (s)", reversal.time, t1, EVENT_TIME);
    assert!(
        reversal.transitions.iter().any(|t| t.to == "stuck"),
        "it sticks for the instant"
    );
    run.expect(
        "rotor.w at the stop",
        run.last("rotor.w"),
        -(torque - mu) / j * (4.0 - t1),
        INTEGRATED,
    );
}

fn coast_up_grade_rollback(run: &Run) {
    let m = run.param("car.m");
    let v0 = run.param("car.v0");
    let slope = run.param("slope.mass") * run.param("slope.g") * run.param("slope.grade").sin();
    let rolling = run.param("tyres.f_dynamic")
        * run.param("tyres.mass")
        * run.param("tyres.g")
        * run.param("tyres.grade").cos();
    let t1 = m * v0 / (slope + rolling);
    let reversal = run.entering("tyres", "backward");
    run.expect("reversal (s)", reversal.time, t1, EVENT_TIME);
    run.expect(
        "car.v at 2 s",
        run.at("car.v", 2.0),
        v0 - (slope + rolling) / m * 2.0,
        INTEGRATED,
    );
    run.expect(
        "car.v at the stop",
        run.last("car.v"),
        -(slope - rolling) / m * (6.0 - t1),
        INTEGRATED,
    );
}

/// A hill start: the slope's torque at the axle against the motor's, the brake ramped out
/// from 1 s to 1.5 s; breakaway, held before it, and the wheel's speed after.
fn hill_start(run: &Run) -> f64 {
    let (m, r, g_ratio) = (
        run.param("body.m"),
        run.param("wheel.radius"),
        run.param("gear.ratio"),
    );
    let slope = run.param("slope.mass") * run.param("slope.g") * run.param("slope.grade").sin() * r;
    let motor = run.param("motor_torque.height") * g_ratio;
    let j = m * r * r + run.param("motor.J") * g_ratio * g_ratio;
    let cap = full_torque(run, "brake");
    let net = motor - slope;
    let t_b = 1.0 + 0.5 * (1.0 - net.abs() / cap);
    let way = if net > 0.0 { "forward" } else { "backward" };
    run.expect(
        "breakaway (s)",
        run.entering("brake", way).time,
        t_b,
        EVENT_TIME,
    );
    let held: f64 = run
        .samples("brake.w")
        .filter(|&(t, _)| t <= t_b)
        .map(|(_, w)| w.abs())
        .fold(0.0, f64::max);
    run.expect("largest |w| while held", held, 0.0, abs(1e-12));
    // Sliding: J·dw/dt = net − sign(net)·2·cap·(1.5 − t), then net alone.
    let d = 1.5 - t_b;
    let w15 = (net * d - net.signum() * cap * d * d) / j;
    run.expect(
        "wheel speed at 1.5 s",
        run.at("brake.w", 1.5),
        w15,
        INTEGRATED,
    );
    run.expect(
        "wheel speed at the stop",
        run.last("brake.w"),
        w15 + net / j * 1.5,
        INTEGRATED,
    );
    net
}

fn hill_start_rollback(run: &Run) {
    assert!(hill_start(run) < 0.0);
    run.expect(
        "rolls back: w at the stop, header",
        run.last("brake.w"),
        -1.00661,
        rel(1e-5),
    );
}

fn hill_start_hold(run: &Run) {
    assert!(hill_start(run) > 0.0);
    let least = run
        .column("brake.w")
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    run.expect("no roll-back: least wheel speed", least, 0.0, abs(1e-12));
}

/// The largest `|var|` after `t`.
fn largest_after(run: &Run, var: &str, t: f64) -> f64 {
    (run.samples(var).filter(|&(at, _)| at > t))
        .map(|(_, x)| x.abs())
        .fold(0.0, f64::max)
}

fn hill_start_rolling_resistance(run: &Run) {
    let r = run.param("wheel.radius");
    let slope = run.param("slope.mass") * run.param("slope.g") * run.param("slope.grade").sin() * r;
    let net = run.param("motor_torque.height") * run.param("gear.ratio") - slope;
    let (mass, g, grade) = (
        run.param("tyres.mass"),
        run.param("tyres.g"),
        run.param("tyres.grade"),
    );
    let tyres = run.param("tyres.f_static") * mass * g * grade.cos() * r;
    let cap = full_torque(run, "brake");
    // The brake holds all until its ramped capacity falls below the net torque; the tyres
    // hold what its sliding torque (its Coulomb limit) leaves, up to their static limit.
    let gives_way = 1.0 + 0.5 * (1.0 - net / cap);
    let moves = 1.0 + 0.5 * (1.0 - (net - tyres) / cap);
    let brake = run.entering("brake", "forward").time;
    run.expect("the brake gives way (s)", brake, gives_way, EVENT_TIME);
    let rolls = run.entering("tyres", "forward").time;
    run.expect("the vehicle moves (s)", rolls, moves, EVENT_TIME);
    let held = (run.samples("brake.w").filter(|&(t, _)| t <= moves))
        .map(|(_, w)| w.abs())
        .fold(0.0, f64::max);
    run.expect("largest |w| while held", held, 0.0, abs(1e-12));
}

fn brake_on_bearing_shaft(run: &Run) {
    let (j, w0) = inertia(run, "rotor");
    let (bearing, brake) = (run.param("bearing.mu"), full_torque(run, "brake"));
    // The bearing alone to 0.5 s, the brake ramped in over 0.5 s, then both in full.
    let w1 = w0 - bearing * 1.0 / j - brake * 0.25 / j;
    let stop = 1.0 + w1 * j / (bearing + brake);
    run.expect(
        "stop (s)",
        run.entering("brake", "stuck").time,
        stop,
        EVENT_TIME,
    );
    run.expect("w at 1 s", run.at("rotor.w", 1.0), w1, INTEGRATED);
    run.expect(
        "largest |w| after the stop",
        largest_after(run, "rotor.w", stop),
        0.0,
        abs(1e-12),
    );
}

fn two_braked_wheels(run: &Run) {
    let r = run.param("front_wheel.radius");
    let j = run.param("body.m") * r * r + 2.0 * run.param("front_hub.J");
    let w0 = run.param("body.v0") / r;
    let torque = full_torque(run, "front_brake") + full_torque(run, "rear_brake");
    // The pedal's ramp over 0.3 s takes half its full torque's worth, then the full torque.
    let w1 = w0 - torque * 0.15 / j;
    let stop = 0.5 + w1 * j / torque;
    let stuck = run.entering("front_brake", "stuck").time;
    run.expect("stop (s)", stuck, stop, EVENT_TIME);
    run.expect("w at 0.5 s", run.at("front_hub.w", 0.5), w1, INTEGRATED);
    let after = largest_after(run, "front_hub.w", stop);
    run.expect("largest |w| after the stop", after, 0.0, abs(1e-12));
}

fn stall_dc_motor(run: &Run) {
    let (u, r, l, k) = (
        run.param("battery.k"),
        run.param("motor.ra.R"),
        run.param("motor.la.L"),
        run.param("motor.emf.k"),
    );
    let moving = run
        .column("load.w")
        .iter()
        .map(|w| w.abs())
        .fold(0.0, f64::max);
    run.expect("largest |w| (stalled)", moving, 0.0, abs(1e-12));
    for t in [0.005, 0.02, 0.1, 0.5] {
        let i = u / r * (1.0 - (-t * r / l).exp());
        run.expect(
            &format!("armature current at {t} s"),
            run.at("motor.la.i", t),
            i,
            INTEGRATED,
        );
    }
    run.expect(
        "bearing torque = k*i at the stop",
        run.last("bearing.tau"),
        k * run.last("motor.la.i"),
        EXACT,
    );
    assert!(
        run.entries("bearing", "forward").next().is_none(),
        "it never moves"
    );
}

fn stall_under_load(run: &Run) {
    let (u, r) = (run.param("battery.k"), run.param("motor.ra.R"));
    let stop = run.entering("bearing", "stuck").time;
    stops_and_stays(run, "load.w", "bearing", stop);
    run.expect(
        "armature current at the stop (U/R)",
        run.last("motor.la.i"),
        u / r,
        INTEGRATED,
    );
}

fn dcpm_no_load_start(run: &Run) {
    let (u, r, l, k) = (
        run.param("switch_on.height"),
        run.param("motor.ra.R"),
        run.param("motor.la.L"),
        run.param("motor.emf.k"),
    );
    let j = run.param("motor.rotor.J") + run.param("flywheel.J");
    // s² + (R/L)·s + k²/(L·J): poles p1, p2 (real for these values).
    let (b, c) = (r / l, k * k / (l * j));
    let disc = (b * b / 4.0 - c).sqrt();
    let (p1, p2) = (-b / 2.0 + disc, -b / 2.0 - disc);
    let w_inf = u / k;
    let w = |tau: f64| w_inf * (1.0 - (p2 * (p1 * tau).exp() - p1 * (p2 * tau).exp()) / (p2 - p1));
    let i = |tau: f64| j / k * w_inf * p1 * p2 / (p2 - p1) * ((p2 * tau).exp() - (p1 * tau).exp());
    for t in [0.1, 0.12, 0.15, 0.2, 0.3, 0.5, 1.0] {
        run.expect(
            &format!("flywheel.w at {t} s"),
            run.at("flywheel.w", t),
            w(t - 0.1),
            abs(INTEGRATED.rel * w_inf),
        );
        run.expect(
            &format!("armature current at {t} s"),
            run.at("motor.la.i", t),
            i(t - 0.1),
            abs(INTEGRATED.rel * u / r),
        );
    }
    run.expect("no-load speed, header", w_inf, 80.0, rel(1e-12));
}

fn dcpm_clutch_ramp(run: &Run) {
    let (u, r, k) = (
        run.param("supply.k"),
        run.param("motor.ra.R"),
        run.param("motor.emf.k"),
    );
    let tl = run.param("road.mu");
    let breakaway = run.entering("road", "forward").time;
    run.expect(
        "vehicle breaks away (s)",
        breakaway,
        1.0 + tl / full_torque(run, "clutch"),
        EVENT_TIME,
    );
    run.entering("clutch", "stuck");
    let w = (u - r * tl / k) / k;
    run.expect(
        "vehicle.w at the stop (steady)",
        run.last("vehicle.w"),
        w,
        rel(1e-6),
    );
    run.expect(
        "armature current at the stop",
        run.last("motor.la.i"),
        tl / k,
        abs(1e-4),
    );
}

fn vehicle_grade(run: &Run) {
    let (u, r_a, k) = (
        run.param("battery.k"),
        run.param("motor.ra.R"),
        run.param("motor.emf.k"),
    );
    let (g, r) = (run.param("gear.ratio"), run.param("wheel.radius"));
    let grade = run.param("grade.mass") * run.param("grade.g") * run.param("grade.grade").sin();
    let rolling = run.param("tyres.f_dynamic")
        * run.param("tyres.mass")
        * run.param("tyres.g")
        * run.param("tyres.grade").cos();
    let drag = 0.5 * run.param("air.rho") * run.param("air.cd") * run.param("air.area");
    let surplus = |v: f64| g * k * (u - k * g * v / r) / (r_a * r) - grade - rolling - drag * v * v;
    let v = solve_increasing(|v| -surplus(v), 0.0, u / k * r / g);
    run.expect(
        "body.v at the stop (steady)",
        run.last("body.v"),
        v,
        rel(1e-6),
    );
    // It creeps back first: the grade beats the static rolling resistance at t = 0, and the
    // rising armature current stops it within a millisecond: v = 0 again at about
    // 2*(grade - rolling)/(G*k*U/(L*r)) = 0.586 ms (ignoring R and the back emf); then it
    // drives up.
    let back = run.entering("tyres", "backward");
    run.expect("rolls back from t = 0", back.time, 0.0, EXACTLY);
    let stops = run
        .entries("tyres", "stuck")
        .find(|e| e.kind != EventKind::Initial)
        .expect("it stops rolling back")
        .time;
    let push = g * k * u / (run.param("motor.la.L") * r);
    let estimate = 2.0 * (grade - rolling) / push;
    run.expect(
        "roll-back ends (s; estimate, to 5 %)",
        stops,
        estimate,
        rel(0.05),
    );
    assert!(
        run.entering("tyres", "forward").time > stops,
        "then it drives up"
    );
}

fn two_motors_two_wheels(run: &Run) {
    let (u1, u2) = (run.param("left_supply.k"), run.param("right_supply.k"));
    let (r, l, k) = (
        run.param("left_motor.ra.R"),
        run.param("left_motor.la.L"),
        run.param("left_motor.emf.k"),
    );
    let (g, radius) = (run.param("left_gear.ratio"), run.param("left_wheel.radius"));
    let (m, grav) = (run.param("tyres.mass"), run.param("tyres.g"));
    let f_static = run.param("tyres.f_static") * m * grav;
    let f_dynamic = run.param("tyres.f_dynamic") * m * grav;
    // At rest the currents rise as R-L circuits until the wheels' force beats static friction.
    let needed = f_static * radius / (g * k);
    let t_b = -(1.0 - needed * r / (u1 + u2)).ln() * l / r;
    run.expect(
        "breakaway (s)",
        run.entering("tyres", "forward").time,
        t_b,
        EVENT_TIME,
    );
    let w = (u1 + u2 - f_dynamic * r * radius / (k * g)) / (2.0 * k);
    run.expect(
        "left rotor speed at the stop",
        run.last("left_motor.rotor.w"),
        w,
        rel(1e-6),
    );
    run.expect(
        "right rotor speed at the stop",
        run.last("right_motor.rotor.w"),
        w,
        rel(1e-6),
    );
    run.expect(
        "body.v at the stop",
        run.last("body.v"),
        w * radius / g,
        rel(1e-6),
    );
    run.expect(
        "left current (motoring)",
        run.last("left_motor.la.i"),
        (u1 - k * w) / r,
        rel(1e-5),
    );
    run.expect(
        "right current (generating)",
        run.last("right_motor.la.i"),
        (u2 - k * w) / r,
        rel(1e-5),
    );
}

fn two_speed_shift(run: &Run) {
    let (je, jo) = (run.param("engine.J"), run.param("output.J"));
    let torque = run.param("throttle.k");
    let (g1, g2) = (run.param("first.ratio"), run.param("second.ratio"));
    let (tau_n, w_n) = (-run.param("drag.tau_nominal"), run.param("drag.w_nominal"));
    // In gear G, (J_o + G²·J_e)·dw/dt = G·T − tau_n·(w/w_n)²: w = a·tanh(a·(t − t0)/b + atanh(w0/a))
    // with a = w_n·sqrt(G·T/tau_n), b = (J_o + G²·J_e)·w_n²/tau_n.
    let in_gear = |g: f64, t0: f64, w0: f64, t: f64| {
        let a = w_n * (g * torque / tau_n).sqrt();
        let b = (jo + g * g * je) * w_n * w_n / tau_n;
        a * (a * (t - t0) / b + (w0 / a).atanh()).tanh()
    };
    for t in [0.5, 1.0, 2.0] {
        run.expect(
            &format!("output.w at {t} s (first)"),
            run.before("output.w", t),
            in_gear(g1, 0.0, 0.0, t),
            INTEGRATED,
        );
        run.expect(
            &format!("engine/output at {t} s"),
            run.before("engine.w", t) / run.before("output.w", t),
            g1,
            EXACT,
        );
    }
    let lock = run.entering("clutch2", "stuck");
    let w_lock = run.at("output.w", lock.time);
    for t in [5.0, 10.0, 20.0] {
        run.expect(
            &format!("output.w at {t} s (second)"),
            run.at("output.w", t),
            in_gear(g2, lock.time, w_lock, t),
            INTEGRATED,
        );
        run.expect(
            &format!("engine/output at {t} s"),
            run.at("engine.w", t) / run.at("output.w", t),
            g2,
            EXACT,
        );
    }
    run.expect(
        "off-going clutch free at the ramp's end (s)",
        run.entering("clutch1", "free").time,
        2.2,
        EXACTLY,
    );
}

fn ideal_lock_three_inertias(run: &Run) {
    let parts = [
        inertia(run, "input"),
        inertia(run, "shaft"),
        inertia(run, "output"),
    ];
    let j: f64 = parts.iter().map(|p| p.0).sum();
    let l: f64 = parts.iter().map(|p| p.0 * p.1).sum();
    let lock = run.entering("clutch1", "locked");
    assert!(
        lock.transitions
            .iter()
            .any(|t| t.component == "clutch2" && t.to == "locked"),
        "one impact, both clutches"
    );
    for part in ["input.w", "shaft.w", "output.w"] {
        run.expect(
            &format!("{part} after the lock"),
            run.at(part, lock.time),
            l / j,
            EXACT,
        );
    }
    let before: f64 = parts.iter().map(|p| 0.5 * p.0 * p.1 * p.1).sum();
    run.expect(
        "energy lost (J)",
        lock.energy_lost,
        before - 0.5 * l * l / j,
        INTEGRATED,
    );
    run.expect(
        "energy lost, header (J)",
        lock.energy_lost,
        300.0,
        INTEGRATED,
    );
}

fn ideal_lock_onto_brake(run: &Run) {
    let ((je, we), (jw, ww)) = (inertia(run, "engine"), inertia(run, "wheel"));
    let lock = run.entering("clutch", "locked");
    assert!(
        lock.transitions
            .iter()
            .any(|t| t.component == "brake" && t.to == "forward"),
        "the brake breaks away under the impact"
    );
    ideal_lock(run, lock, "engine", (je, we), (jw, ww));
    let w = (je * we + jw * ww) / (je + jw);
    let t_stop = lock.time + w * (je + jw) / full_torque(run, "brake");
    stops_and_stays(run, "wheel.w", "brake", t_stop);
    run.expect(
        "engine.w at the stop",
        run.last("engine.w"),
        0.0,
        abs(1e-12),
    );
}

fn ideal_lock_governed_engine(run: &Run) {
    let (j, w0) = inertia(run, "vehicle");
    let w = run.param("governor.k");
    let lock = run.entering("clutch", "locked");
    run.expect(
        "vehicle.w after the lock",
        run.at("vehicle.w", lock.time),
        w,
        EXACT,
    );
    run.expect("vehicle.w at the stop", run.last("vehicle.w"), w, EXACT);
    let impulse = j * (w - w0);
    let stored = 0.5 * j * (w * w - w0 * w0);
    let delivered = impulse * w;
    // Stored before minus after: what the impact dissipated (delivered − stored) less what
    // the source delivered.
    run.expect(
        "energy lost (dissipated - delivered, J)",
        lock.energy_lost,
        (delivered - stored) - delivered,
        EXACT,
    );
}

fn ideal_lock_massless_spring(run: &Run) {
    let (je, we) = inertia(run, "engine");
    let (jv, _) = inertia(run, "vehicle");
    let lock = run.entering("clutch", "locked");
    run.expect(
        "engine.w just after the lock",
        run.at("engine.w", lock.time),
        we,
        EXACT,
    );
    run.expect(
        "energy lost at the lock (J)",
        lock.energy_lost,
        0.0,
        abs(1e-9 * 0.5 * je * we * we),
    );
    momentum(
        run,
        &[("engine.w", je), ("vehicle.w", jv)],
        |_| je * we,
        EXACT,
    );
    let w = je * we / (je + jv);
    for part in ["engine.w", "vehicle.w"] {
        run.expect(&format!("{part} at the stop"), run.last(part), w, rel(1e-4));
    }
}

fn clutch_table_law(run: &Run) {
    let ((j1, w1), (j2, w2)) = (inertia(run, "input"), inertia(run, "output"));
    run.entering("clutch", "stuck");
    let w = (j1 * w1 + j2 * w2) / (j1 + j2);
    run.expect("output.w at the stop", run.last("output.w"), w, EXACT);
    momentum(
        run,
        &[("input.w", j1), ("output.w", j2)],
        |_| j1 * w1 + j2 * w2,
        EXACT,
    );
}

fn brake_pulsed_against_torque(run: &Run) {
    let (j, _) = inertia(run, "shaft");
    let torque = run.param("drive.k");
    let cap = full_torque(run, "brake");
    let omega = 2.0 * PI * run.param("pulses.frequency");
    // Sliding from t0 (at rest): J·w = (T − cap/2)·(t − t0) + cap/2·(sin(ωt) − sin(ωt0))/ω.
    let w = |t0: f64, t: f64| {
        ((torque - cap / 2.0) * (t - t0)
            + cap / 2.0 * ((omega * t).sin() - (omega * t0).sin()) / omega)
            / j
    };
    let t1 = solve_increasing(|t| -w(0.0, t), 0.5, 0.7);
    // Engaged at t = 0 from zero force it sticks and breaks away at once (the limit is zero);
    // the second entry into stuck is the stop.
    let stick = run
        .entries("brake", "stuck")
        .nth(1)
        .expect("the brake sticks");
    run.expect("sticks (s)", stick.time, t1, EVENT_TIME);
    let t2 = 1.0 - (1.0 - 2.0 * torque / cap).acos() / omega;
    run.expect(
        "breaks away again (s)",
        run.entries("brake", "forward").last().unwrap().time,
        t2,
        EVENT_TIME,
    );
    for t in [0.3, 1.5, 3.0] {
        let want = if t < t1 { w(0.0, t) } else { w(t2, t) };
        run.expect(
            &format!("shaft.w at {t} s"),
            run.at("shaft.w", t),
            want,
            INTEGRATED,
        );
    }
}

fn clutch_launch_from_rest(run: &Run) {
    let ((j1, _), (j2, _)) = (inertia(run, "engine"), inertia(run, "vehicle"));
    let torque = run.param("drive.k");
    // The pedal ramps the clutch torque from zero at k = full torque per its 1 s.
    let k = full_torque(run, "clutch") / 1.0;
    let engaged = run.entering("clutch", "backward");
    run.expect(
        "slides from the first instant (s)",
        engaged.time,
        0.0,
        EXACTLY,
    );
    let t_lock = 2.0 * (torque / j1) / (k * (1.0 / j1 + 1.0 / j2));
    let lock = run.entries("clutch", "stuck").nth(1).expect("it locks");
    run.expect("lock-up time (s)", lock.time, t_lock, EVENT_TIME);
    momentum(
        run,
        &[("engine.w", j1), ("vehicle.w", j2)],
        |t| torque * t,
        EXACT,
    );
    let w = torque * 2.0 / (j1 + j2);
    run.expect(
        "vehicle.w at the stop",
        run.last("vehicle.w"),
        w,
        INTEGRATED,
    );
}

fn ideal_clutch_capacity_breakaway(run: &Run) {
    let ((j1, _), (j2, _)) = (inertia(run, "motor"), inertia(run, "load"));
    let c = run.param("clutch.capacity");
    let slope = run.param("torque.height") / 2.0;
    let lock = run.entering("clutch", "locked");
    run.expect("locked (s)", lock.time, 0.5, EXACTLY);
    assert!(lock.impulses.is_empty(), "no impact: both at rest");
    let t_b = 1.0 + c * (j1 + j2) / (j2 * slope);
    run.expect(
        "slips (s)",
        run.entering("clutch", "slipping_backward").time,
        t_b,
        EVENT_TIME,
    );
    let w_b = slope * (t_b - 1.0).powi(2) / 2.0 / (j1 + j2);
    run.expect(
        "load.w at the breakaway",
        run.at("load.w", t_b),
        w_b,
        INTEGRATED,
    );
    let w_load = w_b + c / j2 * (3.0 - t_b);
    run.expect("load.w at the stop", run.last("load.w"), w_load, INTEGRATED);
    let prim = |t: f64| (slope * (t - 1.0).powi(2) / 2.0 - c * t) / j1;
    let w_motor = w_b + prim(3.0) - prim(t_b);
    run.expect(
        "motor.w at the stop",
        run.last("motor.w"),
        w_motor,
        INTEGRATED,
    );
}

fn planetary_ring_brake_release(run: &Run) {
    let torque = run.param("drive.k");
    let r = run.param("gearset.ratio");
    let (jm, jv, jr) = (
        run.param("motor.J"),
        run.param("vehicle.J"),
        run.param("ring.J"),
    );
    // Ring held: the vehicle reflected to the sun is J_v/(1 + r)^2.
    let j_sun = jm + jv / (1.0 + r).powi(2);
    let a_sun = torque / j_sun;
    let hold = r * (torque - jm * a_sun);
    let cap = full_torque(run, "ring_brake");
    let t_b = 1.0 + 0.5 * (1.0 - hold / cap);
    run.expect(
        "ring brake breaks away (s)",
        run.entering("ring_brake", "backward").time,
        t_b,
        EVENT_TIME,
    );
    run.expect(
        "motor.w at the breakaway",
        run.at("motor.w", t_b),
        a_sun * t_b,
        INTEGRATED,
    );
    let w_c = run.at("vehicle.w", t_b);
    run.expect(
        "vehicle.w at the breakaway",
        w_c,
        a_sun * t_b / (1.0 + r),
        INTEGRATED,
    );
    // The gear's kinematics, exact at every instant: (1 + r)·w_carrier = w_sun + r·w_ring.
    for t in [0.5, 1.25, 1.75, 2.0] {
        let (s, c, g) = (
            run.at("motor.w", t),
            run.at("vehicle.w", t),
            run.at("ring.w", t),
        );
        run.expect(
            &format!("planetary kinematics at {t} s"),
            (1.0 + r) * c,
            s + r * g,
            EXACT,
        );
    }
    // Free from 1.5 s: only the motor's torque acts on the whole.
    let l =
        |t: f64| jm * run.at("motor.w", t) + jv * run.at("vehicle.w", t) + jr * run.at("ring.w", t);
    run.expect(
        "sum(J*w) at the stop",
        l(2.0),
        l(1.5) + torque * 0.5,
        INTEGRATED,
    );
}

fn clutch_judder(run: &Run) {
    let (j, c, d) = (
        run.param("vehicle.J"),
        run.param("shaft.c"),
        run.param("shaft.d"),
    );
    let w_engine = run.param("governor.k");
    let sticks: Vec<f64> = run.entries("clutch", "stuck").map(|e| e.time).collect();
    assert!(sticks.len() > 2, "it judders: {sticks:?}");
    let last = *sticks.last().unwrap();
    let breakaways = run
        .entries("clutch", "backward")
        .filter(|e| e.time > last)
        .count();
    assert_eq!(breakaways, 0, "it stays locked after {last} s");
    // The vehicle's speed crosses the engine's every half period of the damped oscillator.
    let crossings: Vec<f64> = run
        .samples("vehicle.w")
        .zip(run.samples("vehicle.w").skip(1))
        .filter(|&((t, _), _)| t > last)
        .filter(|&((_, a), (_, b))| (a - w_engine) * (b - w_engine) < 0.0)
        .map(|((t0, a), (t1, b))| t0 + (t1 - t0) * (w_engine - a) / (b - a))
        .collect();
    assert!(crossings.len() >= 4, "{crossings:?}");
    let w_d = (c / j - (d / (2.0 * j)).powi(2)).sqrt();
    let half = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    run.expect("half period of the ringing (s)", half, PI / w_d, rel(1e-4));
    run.expect(
        "disc.w at the stop (locked)",
        run.last("disc.w"),
        w_engine,
        EXACT,
    );
}

fn clutch_released_by_step(run: &Run) {
    let ((j1, w0), (j2, _)) = (inertia(run, "motor"), inertia(run, "load"));
    let torque = run.param("drive.k");
    let release = run.entering("clutch", "free");
    run.expect("released (s)", release.time, 1.0, EXACTLY);
    assert!(release.impulses.is_empty(), "nothing jumps");
    let w1 = w0 + torque / (j1 + j2);
    run.expect(
        "load.w at the release",
        run.at("load.w", 1.0),
        w1,
        INTEGRATED,
    );
    run.expect(
        "load.w at the stop (coasting)",
        run.last("load.w"),
        w1,
        INTEGRATED,
    );
    run.expect(
        "motor.w at the stop",
        run.last("motor.w"),
        w1 + torque / j1,
        INTEGRATED,
    );
}
