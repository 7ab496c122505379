//! `sweep`: one run per value of a parameter, in parallel on every core, and the metrics
//! of each run.
//!
//! The model is built once; each run sets the parameter in its own copy of the parameter
//! vector (`simulate_with`), so the structure, the compiled modes and their caches are
//! shared by every run and thread. Into the output directory: `sweep.csv` (the parameter,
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
use crate::file::node::{Origin, Source, Span};
use crate::file::read::check_unit;
use crate::file::units::{parse_quantity, Quantity};
use crate::file::{Built, Diagnostic};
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
fn grid(vary: &str, path: &str, range: &str, unit: &str) -> Result<Vec<f64>, CliError> {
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
    let mut offset = 0;
    let mut read = |text: &str| -> Result<Quantity, CliError> {
        let span = Span {
            source: source.clone(),
            start: offset,
            end: offset + text.len(),
        };
        offset += text.len() + 1;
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
    let (a, b, h) = (read(start)?, read(stop)?, read(step)?);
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
    Ok((0..n as usize)
        .map(|k| {
            if same_unit && places <= 15 {
                let scale = 10f64.powi(places as i32);
                let x = a.number + k as f64 * h.number;
                (x * scale).round() / scale * factor
            } else {
                a.si + k as f64 * h.si
            }
        })
        .collect())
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
    let param = &model.params()[plan.id.index()];
    // Checked with the largest value of the parameter, which a frequency is worst at.
    let mut largest = model.param_values();
    largest[plan.id.index()] = plan.values.iter().copied().fold(f64::MIN, f64::max);
    built.output_budget(req.file, &plan.opts)?;
    let argument = format!("--vary {}", req.vary);
    let varied = Some((plan.id.index(), argument.as_str()));
    warn(&built.signals(req.file, &plan.opts, &largest, varied)?);
    check_dir(req.dir)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(built.limits.threads.unwrap_or(0))
        .build()
        .map_err(|e| usage(format!("--threads: {e}")))?;
    let bar = progress_bar(terminal, plan.values.len(), plan.path);
    let clock = Instant::now();
    let points = pool.install(|| plan.run(built, req.file, &bar));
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
    let rows: Vec<serde_json::Value> = points
        .iter()
        .map(|p| match &p.outcome {
            Ok(ms) => serde_json::json!({ "value": p.value, "metrics": ms }),
            Err(e) => serde_json::json!({ "value": p.value, "error": e }),
        })
        .collect();
    let summary = serde_json::json!({
        "model": model.name(),
        "file": req.file.display().to_string(),
        "parameter": plan.path,
        "unit": param.unit,
        "metrics": plan.texts,
        "runs": points.len(),
        "failed": failed,
        "workers": pool.current_num_threads(),
        "threads": threads.len(),
        "elapsed_seconds": elapsed,
        "points": rows,
    });
    staged.write("sweep.json", &json_bytes(&summary))?;
    staged.figure(&metrics_figure(model.name(), &plan, param.unit, &points))?;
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
    id: ParamId,
    values: Vec<f64>,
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
        let id = varied_param(model, path, req.vary)?;
        let values = grid(req.vary, path, range, model.params()[id.index()].unit)?;
        let mut p = model.param_values();
        for &v in &values {
            p[id.index()] = v;
            model
                .check_params(&p)
                .map_err(|e| Diagnostic::argument(format!("--vary {}", req.vary), e.to_string()))?;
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
        if opts.record.is_empty() {
            // Metrics of constants only: record one variable so the run stays small.
            opts.record
                .extend(model.vars().first().map(|v| v.path.clone()));
        }
        Ok(Plan {
            path,
            id,
            values,
            texts,
            metrics,
            opts,
        })
    }

    /// Runs every value on the current thread pool, in order, advancing `bar`.
    fn run(&self, built: &Built, file: &Path, bar: &ProgressBar) -> Vec<Point> {
        let sys = &built.system;
        let base = sys.model().param_values();
        self.values
            .par_iter()
            .map(|&value| {
                let mut p = base.clone();
                p[self.id.index()] = value;
                let mut warnings = Vec::new();
                let outcome = match simulate_with(sys, &p, &self.opts) {
                    Ok(result) => {
                        warnings = result.warnings.clone();
                        (self.metrics.iter())
                            .map(|m| m.evaluate(&result).map_err(|e| e.to_string()))
                            .collect()
                    }
                    Err(e) => Err(built.run_failed(&e, file).message),
                };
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
    let mut csv = format!("\"{}\"", plan.path);
    for m in &plan.metrics {
        csv.push_str(&format!(",\"{}\"", m.text.replace('"', "'")));
    }
    csv.push_str(",\"error\"\n");
    for p in points {
        csv.push_str(&p.value.to_string());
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
    let x_label = if unit.is_empty() {
        plan.path.to_string()
    } else {
        format!("{} ({unit})", plan.path)
    };
    let panels = (plan.metrics.iter())
        .enumerate()
        .map(|(k, m)| {
            let (xs, ys): (Vec<f64>, Vec<f64>) = points
                .iter()
                .filter_map(|p| p.outcome.as_ref().ok().map(|ms| (p.value, ms[k])))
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
