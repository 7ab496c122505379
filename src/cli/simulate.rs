//! `simulate`: run a file's `[simulation]` and write its results.
//!
//! Into the output directory: `results.csv` (Modelica-style, an event instant as two rows)
//! or `results.json` (the whole result), `summary.json` (solver statistics, the event log,
//! the options and each recorded variable's final value) and, with `--plot`, `plot.svg`,
//! `plot.png` and `plot.csv` (one panel per variable against time). Nothing is written
//! unless the model builds and the run succeeds.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use clutchwork_models::plot::{Figure, Panel, Series};
use clutchwork_solvers::{simulate_with, SimResult};

use clutchwork_core::error::number;

use super::args::ResultFormat;
use super::output::{check_dir, Staged};
use super::{json_bytes, preflight, run_failed, run_warnings, say, CliError};
use crate::file::{Built, Diagnostic};

/// A figure of `vars` against time, one panel each.
pub(crate) fn plot(
    name: &str,
    title: &str,
    result: &SimResult,
    vars: &[String],
    units: &[&str],
) -> Figure {
    let panels = vars
        .iter()
        .zip(units)
        .map(|(v, unit)| Panel {
            title: v.clone(),
            x_label: "time (s)".into(),
            y_label: if unit.is_empty() {
                v.clone()
            } else {
                format!("{v} ({unit})")
            },
            series: vec![Series::new(
                v.clone(),
                &result.time,
                result.column(v).unwrap_or(&[]),
            )],
            markers: Vec::new(),
        })
        .collect::<Vec<_>>();
    Figure {
        name: name.into(),
        title: title.into(),
        columns: if panels.len() > 1 { 2 } else { 1 },
        panels,
    }
}

/// Runs `simulate` of the model built from `file`.
pub(crate) fn simulate(
    file: &Path,
    built: &Built,
    dir: &Path,
    format: ResultFormat,
    plot_vars: &[String],
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let sys = &built.system;
    let model = sys.model();
    let mut opts = built.options.clone();
    let mut units = Vec::new();
    for v in plot_vars {
        let id = model
            .var_id(v)
            .map_err(|e| Diagnostic::argument(format!("--plot {v}"), e.to_string()))?;
        units.push(model.vars()[id.index()].unit);
        if !opts.record.is_empty() && !opts.record.contains(v) {
            opts.record.push(v.clone());
        }
    }
    let params = model.param_values();
    preflight(built, file, &opts, &params)?;
    check_dir(dir)?;
    let clock = Instant::now();
    let result = simulate_with(sys, &params, &opts).map_err(|e| run_failed(&e, built, file))?;
    let elapsed = clock.elapsed().as_secs_f64();
    run_warnings(&result.warnings, built, file);

    let mut staged = Staged::new(dir)?;
    match format {
        ResultFormat::Csv => {
            let mut csv = staged.create("results.csv")?;
            result.write_csv(csv.writer()).map_err(|e| csv.error(e))?;
            csv.finish()?;
        }
        ResultFormat::Json => {
            let mut json = staged.create("results.json")?;
            serde_json::to_writer_pretty(json.writer(), &result).map_err(|e| json.error(e))?;
            json.write_all(b"\n")?;
            json.finish()?;
        }
    }
    let finals: serde_json::Map<String, serde_json::Value> = result
        .variables
        .iter()
        .zip(&result.columns)
        .map(|(v, c)| (v.clone(), serde_json::json!(c.last().copied())))
        .collect();
    let summary = serde_json::json!({
        "model": model.name(),
        "file": file.display().to_string(),
        "options": opts,
        "samples": result.time.len(),
        "stats": result.stats,
        "events": result.events,
        "final": finals,
        "warnings": result.warnings,
        "elapsed_seconds": elapsed,
    });
    staged.write("summary.json", &json_bytes(&summary))?;
    if !plot_vars.is_empty() {
        let figure = plot("plot", model.name(), &result, plot_vars, &units);
        staged.figure(&figure)?;
    }
    let written = staged.commit()?;
    say!(
        out,
        "{}: simulated '{}' from t = {} s to {} s in {:.3} s: {} samples of {} variables, {} events, {} steps",
        file.display(),
        model.name(),
        number(opts.start),
        number(opts.stop),
        elapsed,
        result.time.len(),
        result.variables.len(),
        result.events.len(),
        result.stats.steps
    )?;
    for p in written {
        say!(out, "  wrote {}", p.display())?;
    }
    Ok(())
}
