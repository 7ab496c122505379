//! `sweep`: one run per value of a parameter, or per point of a grid of several (each
//! `--vary` an axis), in parallel on every core, and the metrics of each run.
//!
//! A parameter of the built model (`motor.rotor.w0`): the model is built once; each run
//! sets the parameter in its own copy of the parameter vector (`simulate_with`), so the
//! structure, the compiled modes and their caches are shared by every run and thread. A
//! parameter of the file's `[parameters]` (`w_idle`): each run reads and builds the file
//! with it set, so that every key, initial value and `[simulation]` setting computed from it
//! //! follows; the file is built at the first and last points before any run. Into the output
//! directory: `sweep.csv` (the varied parameters in the units written, then one column per
//! metric, then the error of a run that failed), `sweep.json` (the same in SI with the run
//! statistics: the pool's `workers`, one per core unless `--threads`, and the `threads` that
//! took runs) and `sweep_metrics.{svg,png,csv}` (each metric against the first parameter,
//! a line for each value of the others). A progress bar is drawn on stderr when stdout and stderr are terminals.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use clutchwork_core::model::error::number;
use clutchwork_core::model::expr::Node as ExprNode;
use clutchwork_core::{Model, ParamId};
use clutchwork_models::plot::{Figure, Panel, Series};
use clutchwork_solvers::{simulate_with, SimOptions};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use super::output::{check_dir, Staged};
use super::{json_bytes, run_warnings, say, warn, CliError, Terminal};
use crate::file::de::Reading;
use crate::file::error::did_you_mean;
use crate::file::node::{Origin, Source, Span};
use crate::file::read::check_unit;
use crate::file::read::{load, Setting};
use crate::file::units::{parse_quantity, parse_unit, Dimension, Quantity};
use crate::file::{build, Built, Diagnostic, Override};
use crate::metric::Metric;

/// What `sweep` was asked to do.
pub(crate) struct Request<'a> {
    /// The model file.
    pub file: &'a Path,
    /// Each `PATH=START:STOP:STEP`: the axes of the grid.
    pub vary: &'a [String],
    /// The metrics' texts.
    pub metrics: &'a [String],
    /// The output directory.
    pub dir: &'a Path,
    /// The command line's `--set`s.
    pub overrides: &'a [Override],
    /// The command line's `[simulation]` settings (`--max-steps`, …).
    pub settings: &'a [Setting],
    /// A sampled design instead of a grid, if asked for.
    pub samples: Option<Sampling>,
}

/// A sampled design: how many points, how they are drawn, and the seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Sampling {
    /// The number of runs.
    pub samples: usize,
    /// How each point is drawn.
    pub design: Design,
    /// The seed: the same seed draws the same points.
    pub seed: u64,
}

/// The largest number of runs in one sweep.
const MAX_POINTS: usize = 100_000;

/// One run's outcome: its metrics, or why it failed.
struct Point {
    /// The index of its value on each axis.
    at: Vec<usize>,
    outcome: Result<Vec<f64>, String>,
    thread: Option<usize>,
    /// What the run did that its options did not ask for.
    warnings: Vec<String>,
}

fn usage(message: String) -> CliError {
    CliError::Usage(message)
}

/// The parts of the range of `--vary PATH=…` (`range` is what follows the `=`), each
/// checked against the parameter's `unit`; a bare number takes the unit written in another
/// part (`0:60:0.5rpm` is in r/min throughout), read once that unit is known to fit.
fn range_parts(vary: &str, path: &str, range: &str, unit: &str) -> Result<Vec<Quantity>, CliError> {
    let source = Arc::new(Source {
        origin: Origin::Argument(format!("--vary {vary}")),
        text: range.to_string(),
    });
    let what = format!("parameter '{path}'");
    // Each part, checked against the unit; `at` is its place in the argument.
    let read = |text: &str, at: usize| -> Result<Quantity, CliError> {
        let span = Span {
            source: source.clone(),
            start: at,
            end: at + text.len(),
        };
        let q = parse_quantity(text).map_err(|e| usage(format!("--vary {vary}: {e}")))?;
        if let Some(unit_written) = &q.unit {
            let reading = Reading {
                key: String::new(),
                span,
                text: text.trim().to_string(),
                unit: unit_written.clone(),
            };
            check_unit(&reading, Some(unit), &what)?;
        }
        Ok(q)
    };
    let mut parts = Vec::new();
    let mut at = 0;
    for text in range.split(':') {
        parts.push((text, at, read(text, at)?));
        at += text.len() + 1;
    }
    let unit_written =
        (parts.iter().rev()).find_map(|(_, _, q)| q.unit.as_ref().map(|(u, _)| u.clone()));
    parts
        .into_iter()
        .map(|(text, at, q)| match (&unit_written, &q.unit) {
            (Some(u), None) => read(&format!("{} {u}", text.trim()), at),
            _ => Ok(q),
        })
        .collect()
}

/// The values of `--vary PATH=START:STOP:STEP` for the parameter `path` in `unit`. Each
/// value is START + k·STEP computed in the unit written and rounded to the decimals written,
/// so that `0:12:0.1` gives 0.3, not 0.30000000000000004.
fn grid(vary: &str, path: &str, range: &str, unit: &str) -> Result<Grid, CliError> {
    let parts = range_parts(vary, path, range, unit)?;
    let [a, b, h] = &parts[..] else {
        return Err(usage(format!(
            "--vary {vary}: write PATH=START:STOP:STEP, as clutch.capacity=50:150:10"
        )));
    };
    if !(h.si > 0.0 && b.si >= a.si && a.si.is_finite() && b.si.is_finite()) {
        return Err(usage(format!(
            "--vary {vary}: the step must be positive and STOP at least START"
        )));
    }
    let n = ((b.si - a.si) / h.si + 1e-9).floor() + 1.0;
    if n > MAX_POINTS as f64 {
        return Err(usage(format!(
            "--vary {vary}: {} runs; a sweep makes at most {MAX_POINTS}",
            number(n)
        )));
    }
    let written = |q: &Quantity| q.unit.as_ref().map(|(text, _)| text.clone());
    let same_unit = written(a) == written(h);
    let factor = a.unit.as_ref().map_or(1.0, |(_, u)| u.factor);
    let places = a.decimals.max(h.decimals);
    let numbers: Vec<f64> = (0..n as usize)
        .map(|k| {
            if same_unit && places <= 15 {
                let scale = 10f64.powi(places as i32);
                let x = a.number + k as f64 * h.number;
                (x * scale).round() / scale
            } else {
                (a.si + k as f64 * h.si) / factor
            }
        })
        .collect();
    Ok(Grid {
        si: numbers.iter().map(|x| x * factor).collect(),
        written: written(a).map(|unit| (unit, numbers)),
    })
}

/// How a sampled sweep draws its points within each `--vary PATH=START:STOP`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Design {
    /// Each value uniform in its range, independently.
    Random,
    /// A Latin hypercube: each range cut into as many strata as samples, each stratum drawn
    /// once, the strata of the axes paired at random.
    LatinHypercube,
}

/// `samples` values of `--vary PATH=START:STOP` drawn by `design` from `rng`.
fn sample(
    vary: &str,
    path: &str,
    range: &str,
    unit: &str,
    samples: usize,
    design: Design,
    rng: &mut SplitMix,
) -> Result<Grid, CliError> {
    let parts = range_parts(vary, path, range, unit)?;
    let [a, b] = &parts[..] else {
        return Err(usage(format!(
            "--vary {vary}: with --samples, write PATH=START:STOP (the range to draw from), \
             as road.f_r=0.008:0.012"
        )));
    };
    if !(b.si >= a.si && a.si.is_finite() && b.si.is_finite()) {
        return Err(usage(format!("--vary {vary}: STOP must be at least START")));
    }
    let factor = a.unit.as_ref().map_or(1.0, |(_, u)| u.factor);
    let (lo, hi) = (a.si / factor, b.si / factor);
    let mut strata: Vec<usize> = (0..samples).collect();
    for k in (1..samples).rev() {
        strata.swap(k, rng.below(k + 1));
    }
    let numbers: Vec<f64> = (0..samples)
        .map(|k| {
            let u = rng.unit();
            let x = match design {
                Design::Random => u,
                Design::LatinHypercube => (strata[k] as f64 + u) / samples as f64,
            };
            lo + x * (hi - lo)
        })
        .collect();
    Ok(Grid {
        si: numbers.iter().map(|x| x * factor).collect(),
        written: a.unit.as_ref().map(|(unit, _)| (unit.clone(), numbers)),
    })
}

/// SplitMix64: a small, seeded generator, so that a sampled sweep is the same on every
/// machine for its seed.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `0..n`.
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
}

/// The values of a sweep.
struct Grid {
    /// In SI.
    si: Vec<f64>,
    /// In the unit written, if one was: the unit and the values.
    written: Option<(String, Vec<f64>)>,
}

/// The parameter `--vary` names, or why there is none (a variable named instead: its
/// start value, if that is a parameter).
fn varied_param(model: &Model, path: &str, vary: &str) -> Result<ParamId, Diagnostic> {
    let arg = format!("--vary {vary}");
    model.param_id(path).map_err(|e| {
        let Ok(var) = model.var_id(path) else {
            return Diagnostic::argument(&arg, e.to_string());
        };
        let start = match model.vars()[var.index()].start.as_ref().map(|s| s.node()) {
            Some(ExprNode::Param(p)) => {
                format!(
                    " (its start value is the parameter '{}')",
                    model.params()[p.index()].path
                )
            }
            _ => String::new(),
        };
        Diagnostic::argument(
            &arg,
            format!("'{path}' is a variable; --vary takes a parameter{start}"),
        )
    })
}

/// Runs `sweep` of the model built from `req.file`.
pub(crate) fn sweep(
    req: &Request,
    built: &Built,
    out: &mut dyn Write,
    terminal: Terminal,
) -> Result<(), CliError> {
    let plan = Plan::new(req, built)?;
    let model = built.system.model();
    plan.check_before_runs(req, built)?;
    check_dir(req.dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(built.limits.threads.unwrap_or(0))
        .build()
        .map_err(|e| usage(format!("--threads: {e}")))?;
    let names = plan.names();
    let bar = progress_bar(terminal, plan.points.len(), &names);
    let clock = Instant::now();
    let points = pool.install(|| plan.run(built, req, &bar));
    bar.finish_and_clear();
    let elapsed = clock.elapsed().as_secs_f64();
    let warned: Vec<&Point> = points.iter().filter(|p| !p.warnings.is_empty()).collect();
    if let Some(first) = warned.first() {
        let w = format!(
            "{} of the {} runs: the first, {}: {}",
            warned.len(),
            points.len(),
            plan.describe(&first.at),
            first.warnings.join("; ")
        );
        run_warnings(&[w], built, req.file);
    }
    let failed = points.iter().filter(|p| p.outcome.is_err()).count();
    if failed == points.len() {
        let why = points
            .first()
            .and_then(|p| p.outcome.as_ref().err())
            .cloned()
            .unwrap_or_default();
        return Err(Diagnostic::file(
            req.file,
            format!("every run of the sweep failed; the first: {why}"),
        )
        .into());
    }
    let threads: BTreeSet<usize> = points.iter().filter_map(|p| p.thread).collect();

    let mut staged = Staged::new(req.dir)?;
    staged.write("sweep.csv", sweep_csv(&plan, &points).as_bytes())?;
    let mut summary = sweep_json(&plan, &points, req.samples);
    let extra = serde_json::json!({
        "model": model.name(),
        "file": req.file.display().to_string(),
        "runs": points.len(),
        "failed": failed,
        "workers": pool.current_num_threads(),
        "threads": threads.len(),
        "elapsed_seconds": elapsed,
    });
    if let (Some(s), Some(e)) = (summary.as_object_mut(), extra.as_object()) {
        s.extend(e.clone());
    }
    staged.write("sweep.json", &json_bytes(&summary))?;
    staged.figure(&metrics_figure(model.name(), &plan, &points))?;
    let written = staged.commit()?;
    say!(
        out,
        "{}: swept {names} over {} values on {} thread{} in {elapsed:.2} s; {failed} run{} failed",
        req.file.display(),
        points.len(),
        threads.len(),
        if threads.len() == 1 { "" } else { "s" },
        if failed == 1 { "" } else { "s" },
    )?;
    for p in written {
        say!(out, "  wrote {}", p.display())?;
    }
    Ok(())
}

/// One axis of a sweep: a parameter and its values.
struct Axis<'r> {
    /// The parameter's path, as written.
    path: &'r str,
    /// The `--vary` argument.
    argument: String,
    varied: Varied,
    /// Its unit (SI).
    unit: String,
    /// Its values.
    grid: Grid,
}

impl Axis<'_> {
    /// The value at `k` in the unit written (SI if none was).
    fn written(&self, k: usize) -> f64 {
        self.grid
            .written
            .as_ref()
            .map_or(self.grid.si[k], |(_, w)| w[k])
    }

    /// Its name with the unit written, for a column or an axis: `w_idle (rpm)`.
    fn label(&self) -> String {
        let unit = self
            .grid
            .written
            .as_ref()
            .map_or(self.unit.as_str(), |(u, _)| u);
        match unit_of_measure(unit) {
            Some(u) => format!("{} ({u})", self.path),
            None => self.path.to_string(),
        }
    }
}

/// What a sweep runs, checked before any run: the axes, the points of their grid, the
/// metrics and the options (recording only what the metrics read).
struct Plan<'r> {
    axes: Vec<Axis<'r>>,
    /// Every point of the grid: the index of its value on each axis, the last axis fastest.
    points: Vec<Vec<usize>>,
    /// The metrics' texts, as written or the defaults (`final` of what the file records).
    texts: Vec<String>,
    metrics: Vec<Metric>,
    /// Each metric's SI unit, where its variables' units tell it and it is not a pure number.
    metric_units: Vec<Option<String>>,
    opts: SimOptions,
}

impl<'r> Plan<'r> {
    fn new(req: &'r Request, built: &Built) -> Result<Plan<'r>, CliError> {
        let model = built.system.model();
        let mut axes: Vec<Axis> = Vec::new();
        if let Some(s) = req.samples {
            if s.samples == 0 || s.samples > MAX_POINTS {
                return Err(usage(format!(
                    "--samples {}: a sampled sweep makes 1 to {MAX_POINTS} runs",
                    s.samples
                )));
            }
        }
        let mut rng = SplitMix(req.samples.map_or(0, |s| s.seed));
        for vary in req.vary {
            let axis = Axis::new(vary, built, req.samples, &mut rng)?;
            if axes.iter().any(|a| a.path == axis.path) {
                return Err(usage(format!(
                    "--vary {vary}: '{}' is varied twice",
                    axis.path
                )));
            }
            axes.push(axis);
        }
        let runs = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.grid.si.len()))
            .map(|n| req.samples.map_or(n, |s| s.samples))
            .filter(|&n| n <= MAX_POINTS)
            .ok_or_else(|| {
                usage(format!(
                    "sweep: the grid of {} has more than {MAX_POINTS} points, the most a sweep \
                     runs",
                    req.vary.join(" by ")
                ))
            })?;
        let mut points = Vec::with_capacity(runs);
        if req.samples.is_some() {
            // Sample k of every axis.
            points.extend((0..runs).map(|k| vec![k; axes.len()]));
        } else {
            let mut at = vec![0; axes.len()];
            for _ in 0..runs {
                points.push(at.clone());
                for (k, a) in axes.iter().enumerate().rev() {
                    at[k] += 1;
                    if at[k] < a.grid.si.len() {
                        break;
                    }
                    at[k] = 0;
                }
            }
        }
        let mut opts = built.options.clone();
        let texts: Vec<String> = if req.metrics.is_empty() {
            opts.record.iter().map(|v| format!("final({v})")).collect()
        } else {
            req.metrics.to_vec()
        };
        if texts.is_empty() {
            return Err(usage(
                "sweep: give --metric EXPR (the file records no variables to default to)".into(),
            ));
        }
        let metrics = texts
            .iter()
            .map(|t| {
                Metric::parse(t)
                    .and_then(|m| m.check_times(opts.start, opts.stop).map(|()| m))
                    .map_err(|e| usage(format!("--metric {t}: {}", e.message)))
            })
            .collect::<Result<Vec<_>, CliError>>()?;
        opts.record.clear();
        for m in &metrics {
            for v in m.variables() {
                model
                    .var_id(&v)
                    .map_err(|e| Diagnostic::argument(format!("--metric {m}"), e.to_string()))?;
                if !opts.record.contains(&v) {
                    opts.record.push(v);
                }
            }
        }
        let dimension_of = |v: &str| {
            let id = model.var_id(v).ok()?;
            let unit = model.vars()[id.index()].unit;
            parse_unit(unit).ok().map(|u| u.dimension)
        };
        let metric_units = (metrics.iter())
            .map(|m| m.dimension(&dimension_of))
            .map(|d| d.filter(|d| *d != Dimension::NONE).map(Dimension::si_unit))
            .collect();
        if opts.record.is_empty() {
            // Metrics of constants only: record one variable so the run stays small.
            opts.record
                .extend(model.vars().first().map(|v| v.path.clone()));
        }
        Ok(Plan {
            axes,
            points,
            texts,
            metric_units,
            metrics,
            opts,
        })
    }

    /// Metric `k`'s column label: its text, and its unit where it has one.
    fn metric_label(&self, k: usize) -> String {
        let text = self.metrics[k].text.replace('"', "'");
        match &self.metric_units[k] {
            Some(unit) => format!("{text} ({unit})"),
            None => text,
        }
    }

    /// The varied parameters' paths, for messages: `w_idle, road.f_r`.
    fn names(&self) -> String {
        let paths: Vec<&str> = self.axes.iter().map(|a| a.path).collect();
        paths.join(", ")
    }

    /// A point, for messages: `w_idle = 30 rpm, M = 1200 kg`.
    fn describe(&self, at: &[usize]) -> String {
        let parts: Vec<String> = (self.axes.iter().zip(at))
            .map(|(a, &k)| {
                let unit = a.grid.written.as_ref().map_or(a.unit.as_str(), |(u, _)| u);
                match unit_of_measure(unit) {
                    Some(u) => format!("{} = {} {u}", a.path, number(a.written(k))),
                    None => format!("{} = {}", a.path, number(a.written(k))),
                }
            })
            .collect();
        parts.join(", ")
    }

    /// Whether any axis is one of the file's `[parameters]`, so that each run builds the file.
    fn rebuilds(&self) -> bool {
        self.axes.iter().any(|a| matches!(a.varied, Varied::File))
    }

    /// Refuses, before any run, a value the model rejects (every point against the
    /// relations between the built model's parameters; the file built at the first and the
    /// last point, where one of its `[parameters]` is varied) and a run over its output
    /// budget or with a signal above what its interval resolves (at the largest values, which
    /// a frequency is worst at).
    fn check_before_runs(&self, req: &Request, built: &Built) -> Result<(), CliError> {
        let model = built.system.model();
        if self.rebuilds() {
            let ends = [self.points.first(), self.points.last()];
            for at in ends.into_iter().flatten() {
                self.point(req, built, at).map_err(|e| {
                    let arguments: Vec<&str> =
                        self.axes.iter().map(|a| a.argument.as_str()).collect();
                    Diagnostic::argument(
                        arguments.join(" "),
                        format!("at {}: {e}", self.describe(at)),
                    )
                })?;
            }
        } else {
            let mut p = model.param_values();
            for at in &self.points {
                for (a, &k) in self.axes.iter().zip(at) {
                    if let Varied::Model(id) = a.varied {
                        p[id.index()] = a.grid.si[k];
                    }
                }
                model.check_params(&p).map_err(|e| {
                    let arguments: Vec<&str> =
                        self.axes.iter().map(|a| a.argument.as_str()).collect();
                    Diagnostic::argument(arguments.join(" "), e.to_string())
                })?;
            }
        }
        // The largest value of every axis.
        let top: Vec<usize> = self.axes.iter().map(|a| top_index(&a.grid.si)).collect();
        let (at_top, params) = self
            .point(req, built, &top)
            .map_err(|e| Diagnostic::argument(&self.axes[0].argument, e))?;
        let at_top = at_top.as_ref().unwrap_or(built);
        let opts = self.options_of(at_top);
        at_top.output_budget(req.file, &opts)?;
        let varied = match (self.axes.as_slice(), self.rebuilds()) {
            ([a], false) => match a.varied {
                Varied::Model(id) => Some((id.index(), a.argument.as_str())),
                Varied::File => None,
            },
            _ => None,
        };
        warn(&at_top.signals(req.file, &opts, &params, varied)?);
        Ok(())
    }

    /// The model of a point and its parameter values: the file built anew with the point's
    /// values of its `[parameters]` (none if no axis is one of them), and the point's values
    /// of the built model's parameters set in its parameter vector.
    fn point(
        &self,
        req: &Request,
        built: &Built,
        at: &[usize],
    ) -> Result<(Option<Built>, Vec<f64>), String> {
        let rebuilt = if self.rebuilds() {
            let mut overrides = req.overrides.to_vec();
            for (a, &k) in self.axes.iter().zip(at) {
                if let Varied::File = a.varied {
                    let value = a.grid.si[k];
                    let text = match unit_of_measure(&a.unit) {
                        Some(unit) => format!("{value:?} {unit}"),
                        None => format!("{value:?}"),
                    };
                    let set = Override::from_argument(&format!("{}={text}", a.path));
                    overrides.push(set.map_err(|e| e.report())?);
                }
            }
            let mut loaded = load(req.file, overrides).map_err(|e| e.report())?;
            loaded
                .document
                .set_simulation(req.settings)
                .map_err(|e| e.report())?;
            Some(build(&loaded).map_err(|e| e.report())?)
        } else {
            None
        };
        let model = rebuilt.as_ref().unwrap_or(built).system.model();
        let mut p = model.param_values();
        for (a, &k) in self.axes.iter().zip(at) {
            if let Varied::Model(id) = a.varied {
                // A rebuilt model numbers its parameters anew: looked up by path there.
                let id = match &rebuilt {
                    Some(_) => model.param_id(a.path).map_err(|e| e.to_string())?,
                    None => id,
                };
                p[id.index()] = a.grid.si[k];
            }
        }
        if rebuilt.is_some() {
            model.check_params(&p).map_err(|e| e.to_string())?;
        }
        Ok((rebuilt, p))
    }

    /// The options of a run of `built`, recording what the metrics read.
    fn options_of(&self, built: &Built) -> SimOptions {
        let mut opts = built.options.clone();
        opts.record = self.opts.record.clone();
        opts
    }

    /// Runs every point on the current thread pool, in order, advancing `bar`.
    fn run(&self, built: &Built, req: &Request, bar: &ProgressBar) -> Vec<Point> {
        self.points
            .par_iter()
            .map(|at| {
                let mut warnings = Vec::new();
                let outcome = self.point(req, built, at).and_then(|(rebuilt, p)| {
                    let model = rebuilt.as_ref().unwrap_or(built);
                    let result = simulate_with(&model.system, &p, &self.options_of(model))
                        .map_err(|e| model.run_failed(&e, req.file).message)?;
                    warnings = result.warnings.clone();
                    (self.metrics.iter())
                        .map(|m| m.evaluate(&result).map_err(|e| e.to_string()))
                        .collect()
                });
                bar.inc(1);
                Point {
                    at: at.clone(),
                    outcome,
                    thread: rayon::current_thread_index(),
                    warnings,
                }
            })
            .collect()
    }
}

impl<'r> Axis<'r> {
    /// The axis of one `--vary PATH=START:STOP:STEP` (`PATH=START:STOP` when `samples`
    /// are drawn, from `rng`): one of the file's `[parameters]`, or else a parameter of the
    /// built model.
    fn new(
        vary: &'r str,
        built: &Built,
        samples: Option<Sampling>,
        rng: &mut SplitMix,
    ) -> Result<Axis<'r>, CliError> {
        let model = built.system.model();
        let (path, range) = vary
            .split_once('=')
            .ok_or_else(|| usage(format!("--vary {vary}: write PATH=START:STOP:STEP")))?;
        let path = path.trim();
        let (varied, unit) = match built.parameters.get(path) {
            Some(m) => (Varied::File, m.dimension.map_or(String::new(), unit_text)),
            None => {
                let id = varied_param(model, path, vary).map_err(|mut e| {
                    // Perhaps one of the file's parameters, mistyped.
                    let near = did_you_mean(path, built.parameters.names());
                    if let (Some(hint), false) = (near, e.message.contains("did you mean")) {
                        e.message = format!("{} nor in the file's [parameters]{hint}", e.message);
                    }
                    e
                })?;
                (
                    Varied::Model(id),
                    model.params()[id.index()].unit.to_string(),
                )
            }
        };
        let grid = match samples {
            Some(s) => sample(vary, path, range, &unit, s.samples, s.design, rng)?,
            None => grid(vary, path, range, &unit)?,
        };
        Ok(Axis {
            path,
            argument: format!("--vary {vary}"),
            varied,
            unit,
            grid,
        })
    }
}

/// The index of the largest of `values` (the first, for an empty list).
fn top_index(values: &[f64]) -> usize {
    (0..values.len())
        .max_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0)
}

/// What a sweep varies.
#[derive(Clone, Copy)]
enum Varied {
    /// A parameter of the built model.
    Model(ParamId),
    /// One of the file's `[parameters]`.
    File,
}

/// The SI unit of a dimension as `--vary`'s values are checked against it: `1` for a pure
/// number (`""` would accept any unit).
fn unit_text(d: Dimension) -> String {
    match d.si_unit() {
        u if u.is_empty() => "1".into(),
        u => u,
    }
}

/// The unit to write a value of a parameter in `unit` with, if any.
fn unit_of_measure(unit: &str) -> Option<&str> {
    (!unit.is_empty() && unit != "1").then_some(unit)
}

/// A progress bar on a terminal, none when piped.
fn progress_bar(terminal: Terminal, runs: usize, path: &str) -> ProgressBar {
    if !terminal.progress {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(runs as u64);
    if let Ok(style) =
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} runs, {eta} left")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(format!("sweeping {path}"));
    bar
}

/// `sweep.csv`: each varied parameter in the unit written, each metric and the error of
/// every run.
fn sweep_csv(plan: &Plan, points: &[Point]) -> String {
    let mut columns: Vec<String> = plan.axes.iter().map(Axis::label).collect();
    columns.extend((0..plan.metrics.len()).map(|k| plan.metric_label(k)));
    columns.push("error".into());
    let quoted: Vec<String> = columns.iter().map(|c| format!("\"{c}\"")).collect();
    let mut csv = quoted.join(",");
    csv.push('\n');
    for p in points {
        let values: Vec<String> = (plan.axes.iter().zip(&p.at))
            .map(|(a, &k)| a.written(k).to_string())
            .collect();
        csv.push_str(&values.join(","));
        match &p.outcome {
            Ok(ms) => {
                for x in ms {
                    csv.push(',');
                    csv.push_str(&x.to_string());
                }
                csv.push_str(",\n");
            }
            Err(e) => {
                csv.push_str(&",".repeat(plan.metrics.len()));
                csv.push_str(&format!(",\"{}\"\n", e.replace('"', "'")));
            }
        }
    }
    csv
}

/// `sweep.json`'s parameters and points: in SI (`value`, `unit`: the first parameter's, as
/// for a sweep of one; `values`, `units`: every parameter's), with the values as written.
fn sweep_json(plan: &Plan, points: &[Point], samples: Option<Sampling>) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = points
        .iter()
        .map(|p| {
            let si: Vec<f64> = (plan.axes.iter().zip(&p.at))
                .map(|(a, &k)| a.grid.si[k])
                .collect();
            let written: Vec<f64> = (plan.axes.iter().zip(&p.at))
                .map(|(a, &k)| a.written(k))
                .collect();
            let mut row =
                serde_json::json!({ "value": si[0], "values": si, "values_written": written });
            match &p.outcome {
                Ok(ms) => row["metrics"] = serde_json::json!(ms),
                Err(e) => row["error"] = serde_json::json!(e),
            }
            row
        })
        .collect();
    let written_unit = |a: &Axis| a.grid.written.as_ref().map(|(u, _)| u.clone());
    serde_json::json!({
        "parameter": plan.axes[0].path,
        "unit": plan.axes[0].unit,
        "parameters": plan.axes.iter().map(|a| a.path).collect::<Vec<_>>(),
        "units": plan.axes.iter().map(|a| a.unit.clone()).collect::<Vec<_>>(),
        "units_written": plan.axes.iter().map(written_unit).collect::<Vec<_>>(),
        "design": match samples.map(|s| s.design) {
            None => "grid",
            Some(Design::Random) => "random",
            Some(Design::LatinHypercube) => "lhs",
        },
        "seed": samples.map(|s| s.seed),
        "metrics": plan.texts,
        "metric_units": plan.metric_units,
        "points": rows,
    })
}

/// The most lines a panel of `sweep_metrics` draws, one for each value of the other
/// parameters; a larger grid is drawn as one line.
const MAX_LINES: usize = 12;

/// `sweep_metrics`: one panel per metric over the first parameter, a line for each value of
/// the others (the runs that failed left out).
fn metrics_figure(model: &str, plan: &Plan, points: &[Point]) -> Figure {
    let first = &plan.axes[0];
    let others = &plan.axes[1..];
    let lines = others.iter().map(|a| a.grid.si.len()).product::<usize>();
    let by_line = |p: &Point| {
        if lines <= MAX_LINES {
            p.at[1..].to_vec()
        } else {
            Vec::new()
        }
    };
    let mut keys: Vec<Vec<usize>> = points.iter().map(by_line).collect();
    keys.sort();
    keys.dedup();
    let panels = (plan.metrics.iter())
        .enumerate()
        .map(|(k, m)| {
            let series = keys
                .iter()
                .map(|key| {
                    let mut line: Vec<(f64, f64)> = points
                        .iter()
                        .filter(|p| by_line(p) == *key)
                        .filter_map(|p| {
                            let x = first.written(p.at[0]);
                            p.outcome.as_ref().ok().map(|ms| (x, ms[k]))
                        })
                        .collect();
                    // A sampled design's points come in no order.
                    line.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let (xs, ys): (Vec<f64>, Vec<f64>) = line.into_iter().unzip();
                    let name = if key.is_empty() {
                        m.text.clone()
                    } else {
                        let mut at = vec![0];
                        at.extend(key);
                        let all = plan.describe(&at);
                        all.split_once(", ")
                            .map_or(all.clone(), |(_, rest)| rest.to_string())
                    };
                    Series::new(name, &xs, &ys)
                })
                .collect();
            Panel {
                title: m.text.clone(),
                x_label: first.label(),
                y_label: plan.metric_label(k),
                series,
                markers: Vec::new(),
            }
        })
        .collect::<Vec<_>>();
    Figure {
        name: "sweep_metrics".into(),
        title: format!("{model}: sweep of {}", plan.names()),
        columns: if panels.len() > 1 { 2 } else { 1 },
        panels,
    }
}
