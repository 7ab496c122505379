//! `sweep`: one run per value of a parameter, in parallel on every core, and the metrics
//! of each run.
//!
//! A parameter of the built model (`motor.rotor.w0`): the model is built once; each run
//! sets the parameter in its own copy of the parameter vector (`simulate_with`), so the
//! structure, the compiled modes and their caches are shared by every run and thread. A
//! parameter of the file's `[parameters]` (`w_idle`): each run reads and builds the file
//! with it set, so that every key, initial value and `[simulation]` setting computed from it
//! follows; the file is built at the first and last values before any run. Into the output directory: `sweep.csv` (the parameter,
//! then one column per metric, then the error of a run that failed), `sweep.json` (the
//! same with the run statistics: the pool's `workers`, one per core unless `--threads`, and
//! the `threads` that took runs) and `sweep_metrics.{svg,png,csv}` (each metric against the
//! parameter). A progress bar is drawn on stderr when stdout and stderr are terminals.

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
use crate::file::units::{parse_quantity, Dimension, Quantity};
use crate::file::{build, Built, Diagnostic, Override};
use crate::metric::Metric;

/// What `sweep` was asked to do.
pub(crate) struct Request<'a> {
    /// The model file.
    pub file: &'a Path,
    /// `PATH=START:STOP:STEP`.
    pub vary: &'a str,
    /// The metrics' texts.
    pub metrics: &'a [String],
    /// The output directory.
    pub dir: &'a Path,
    /// The command line's `--set`s.
    pub overrides: &'a [Override],
    /// The command line's `[simulation]` settings (`--max-steps`, …).
    pub settings: &'a [Setting],
}

/// The largest number of runs in one sweep.
const MAX_POINTS: usize = 100_000;

/// One run's outcome: its metrics, or why it failed.
struct Point {
    value: f64,
    outcome: Result<Vec<f64>, String>,
    thread: Option<usize>,
    /// What the run did that its options did not ask for.
    warnings: Vec<String>,
}

fn usage(message: String) -> CliError {
    CliError::Usage(message)
}

/// The values of `--vary PATH=START:STOP:STEP` (`range` is what follows the `=`) for the
/// parameter `path` in `unit`. Each value is START + k·STEP computed in the unit written and
/// rounded to the decimals written, so that `0:12:0.1` gives 0.3, not 0.30000000000000004.
fn grid(vary: &str, path: &str, range: &str, unit: &str) -> Result<Grid, CliError> {
    let parts: Vec<&str> = range.split(':').collect();
    let [start, stop, step] = parts[..] else {
        return Err(usage(format!(
            "--vary {vary}: write PATH=START:STOP:STEP, as clutch.capacity=50:150:10"
        )));
    };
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
    let at = [0, start.len() + 1, start.len() + stop.len() + 2];
    let parts = [start, stop, step];
    let (a, b, h) = (read(start, at[0])?, read(stop, at[1])?, read(step, at[2])?);
    // A bare number takes the unit written elsewhere in the range (`0:60:0.5rpm` is in
    // r/min throughout), read once that unit is known to fit.
    let unit_written = [&h, &b, &a]
        .into_iter()
        .find_map(|q| q.unit.as_ref().map(|(u, _)| u.clone()));
    let with_unit = |q: Quantity, k: usize| -> Result<Quantity, CliError> {
        match (&unit_written, &q.unit) {
            (Some(u), None) => read(&format!("{} {u}", parts[k].trim()), at[k]),
            _ => Ok(q),
        }
    };
    let (a, b, h) = (with_unit(a, 0)?, with_unit(b, 1)?, with_unit(h, 2)?);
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
    let same_unit = written(&a) == written(&h);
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
        written: written(&a).map(|unit| (unit, numbers)),
    })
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
    // Checked with the largest value of the parameter, which a frequency is worst at.
    let top = plan.values.iter().copied().fold(f64::MIN, f64::max);
    let argument = format!("--vary {}", req.vary);
    match plan.varied {
        Varied::Model(id) => {
            let mut largest = model.param_values();
            largest[id.index()] = top;
            built.output_budget(req.file, &plan.opts)?;
            let varied = Some((id.index(), argument.as_str()));
            warn(&built.signals(req.file, &plan.opts, &largest, varied)?);
        }
        Varied::File => {
            let at_top = plan.rebuild(req, top)?;
            let opts = plan.options_of(&at_top);
            at_top.output_budget(req.file, &opts)?;
            let params = at_top.system.model().param_values();
            warn(&at_top.signals(req.file, &opts, &params, None)?);
        }
    }
    check_dir(req.dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(built.limits.threads.unwrap_or(0))
        .build()
        .map_err(|e| usage(format!("--threads: {e}")))?;
    let bar = progress_bar(terminal, plan.values.len(), plan.path);
    let clock = Instant::now();
    let points = pool.install(|| plan.run(built, req, &bar));
    bar.finish_and_clear();
    let elapsed = clock.elapsed().as_secs_f64();
    let warned: Vec<&Point> = points.iter().filter(|p| !p.warnings.is_empty()).collect();
    if let Some(first) = warned.first() {
        let w = format!(
            "{} of the {} runs: the first, {} = {}: {}",
            warned.len(),
            points.len(),
            plan.path,
            number(first.value),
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
    let rows: Vec<serde_json::Value> = (points.iter().enumerate())
        .map(|(k, p)| {
            let mut row = match &p.outcome {
                Ok(ms) => serde_json::json!({ "value": p.value, "metrics": ms }),
                Err(e) => serde_json::json!({ "value": p.value, "error": e }),
            };
            if let Some((_, w)) = &plan.written {
                row["value_written"] = w[k].into();
            }
            row
        })
        .collect();
    let summary = serde_json::json!({
        "model": model.name(),
        "file": req.file.display().to_string(),
        "parameter": plan.path,
        "unit": plan.unit,
        "unit_written": plan.written.as_ref().map(|(u, _)| u),
        "metrics": plan.texts,
        "runs": points.len(),
        "failed": failed,
        "workers": pool.current_num_threads(),
        "threads": threads.len(),
        "elapsed_seconds": elapsed,
        "points": rows,
    });
    staged.write("sweep.json", &json_bytes(&summary))?;
    staged.figure(&metrics_figure(model.name(), &plan, &plan.unit, &points))?;
    let written = staged.commit()?;
    say!(
        out,
        "{}: swept {} over {} values on {} thread{} in {elapsed:.2} s; {failed} run{} failed",
        req.file.display(),
        plan.path,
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

/// What a sweep runs, checked before any run: the parameter, its values, the metrics and
/// the options (recording only what the metrics read).
struct Plan<'r> {
    /// The varied parameter's path, as written.
    path: &'r str,
    varied: Varied,
    /// Its unit (SI).
    unit: String,
    values: Vec<f64>,
    /// The values in the unit written, if one was.
    written: Option<(String, Vec<f64>)>,
    /// The metrics' texts, as written or the defaults (`final` of what the file records).
    texts: Vec<String>,
    metrics: Vec<Metric>,
    opts: SimOptions,
}

impl<'r> Plan<'r> {
    fn new(req: &'r Request, built: &Built) -> Result<Plan<'r>, CliError> {
        let model = built.system.model();
        let (path, range) = req
            .vary
            .split_once('=')
            .ok_or_else(|| usage(format!("--vary {}: write PATH=START:STOP:STEP", req.vary)))?;
        let path = path.trim();
        let (varied, unit) = match built.parameters.get(path) {
            Some(m) => (Varied::File, m.dimension.map_or(String::new(), unit_text)),
            None => {
                let id = varied_param(model, path, req.vary).map_err(|mut e| {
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
        let Grid {
            si: values,
            written,
        } = grid(req.vary, path, range, &unit)?;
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
        if opts.record.is_empty() {
            // Metrics of constants only: record one variable so the run stays small.
            opts.record
                .extend(model.vars().first().map(|v| v.path.clone()));
        }
        let plan = Plan {
            path,
            varied,
            unit,
            values,
            written,
            texts,
            metrics,
            opts,
        };
        plan.check_values(req, model)?;
        Ok(plan)
    }

    /// Refuses a value the model rejects, before any run: every value of a parameter of
    /// the built model against the relations of its component, or the file built at the
    /// first and last values of one of its `[parameters]`.
    fn check_values(&self, req: &Request, model: &Model) -> Result<(), CliError> {
        let argument = format!("--vary {}", req.vary);
        match self.varied {
            Varied::Model(id) => {
                let mut p = model.param_values();
                for &v in &self.values {
                    p[id.index()] = v;
                    model
                        .check_params(&p)
                        .map_err(|e| Diagnostic::argument(&argument, e.to_string()))?;
                }
            }
            Varied::File => {
                let ends = [self.values.first(), self.values.last()];
                for &v in ends.into_iter().flatten() {
                    self.rebuild(req, v).map_err(|e| {
                        let at = format!("{} = {}", self.path, number(v));
                        Diagnostic::argument(&argument, format!("at {at}: {}", e.report()))
                    })?;
                }
            }
        }
        Ok(())
    }

    /// The file built with the varied parameter of its `[parameters]` at `value` (SI), and
    /// the command line's other settings.
    fn rebuild(&self, req: &Request, value: f64) -> Result<Built, Diagnostic> {
        let text = match unit_of_measure(&self.unit) {
            Some(unit) => format!("{value:?} {unit}"),
            None => format!("{value:?}"),
        };
        let mut overrides = req.overrides.to_vec();
        overrides.push(Override::from_argument(&format!("{}={text}", self.path))?);
        let mut loaded = load(req.file, overrides)?;
        loaded.document.set_simulation(req.settings)?;
        build(&loaded)
    }

    /// The options of a run of `built`, recording what the metrics read.
    fn options_of(&self, built: &Built) -> SimOptions {
        let mut opts = built.options.clone();
        opts.record = self.opts.record.clone();
        opts
    }

    /// Runs every value on the current thread pool, in order, advancing `bar`.
    fn run(&self, built: &Built, req: &Request, bar: &ProgressBar) -> Vec<Point> {
        let base = built.system.model().param_values();
        self.values
            .par_iter()
            .map(|&value| {
                let mut warnings = Vec::new();
                let run = |built: &Built, p: &[f64], opts: &SimOptions| match simulate_with(
                    &built.system,
                    p,
                    opts,
                ) {
                    Ok(result) => Ok(result),
                    Err(e) => Err(built.run_failed(&e, req.file).message),
                };
                let result = match self.varied {
                    Varied::Model(id) => {
                        let mut p = base.clone();
                        p[id.index()] = value;
                        run(built, &p, &self.opts)
                    }
                    Varied::File => {
                        self.rebuild(req, value)
                            .map_err(|e| e.report())
                            .and_then(|b| {
                                let p = b.system.model().param_values();
                                run(&b, &p, &self.options_of(&b))
                            })
                    }
                };
                let outcome = result.and_then(|result| {
                    warnings = result.warnings.clone();
                    (self.metrics.iter())
                        .map(|m| m.evaluate(&result).map_err(|e| e.to_string()))
                        .collect()
                });
                bar.inc(1);
                Point {
                    value,
                    outcome,
                    thread: rayon::current_thread_index(),
                    warnings,
                }
            })
            .collect()
    }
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

/// `sweep.csv`: the value, each metric and the error of every run.
fn sweep_csv(plan: &Plan, points: &[Point]) -> String {
    let mut csv = match &plan.written {
        Some((unit, _)) => format!("\"{} ({unit})\"", plan.path),
        None => format!("\"{}\"", plan.path),
    };
    for m in &plan.metrics {
        csv.push_str(&format!(",\"{}\"", m.text.replace('"', "'")));
    }
    csv.push_str(",\"error\"\n");
    for (k, p) in points.iter().enumerate() {
        let value = plan.written.as_ref().map_or(p.value, |(_, w)| w[k]);
        csv.push_str(&value.to_string());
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

/// `sweep_metrics`: one panel per metric over the varied parameter (the runs that failed
/// left out).
fn metrics_figure(model: &str, plan: &Plan, unit: &str, points: &[Point]) -> Figure {
    let unit = plan.written.as_ref().map_or(unit, |(u, _)| u.as_str());
    let x_label = if unit.is_empty() {
        plan.path.to_string()
    } else {
        format!("{} ({unit})", plan.path)
    };
    let x = |k: usize| plan.written.as_ref().map_or(points[k].value, |(_, w)| w[k]);
    let panels = (plan.metrics.iter())
        .enumerate()
        .map(|(k, m)| {
            let (xs, ys): (Vec<f64>, Vec<f64>) = (points.iter().enumerate())
                .filter_map(|(i, p)| p.outcome.as_ref().ok().map(|ms| (x(i), ms[k])))
                .unzip();
            Panel {
                title: m.text.clone(),
                x_label: x_label.clone(),
                y_label: m.text.clone(),
                series: vec![Series::new(m.text.clone(), &xs, &ys)],
                markers: Vec::new(),
            }
        })
        .collect::<Vec<_>>();
    Figure {
        name: "sweep_metrics".into(),
        title: format!("{model}: sweep of {}", plan.path),
        columns: if panels.len() > 1 { 2 } else { 1 },
        panels,
    }
}
