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

use super::args::ResultFormat;
use super::{create_dir, json_bytes, open_model, run_failed, say, write_file, CliError};
use crate::file::{Diagnostic, Override};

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

/// Runs `simulate`.
pub(crate) fn simulate(
    file: &Path,
    overrides: &[Override],
    dir: &Path,
    format: ResultFormat,
    plot_vars: &[String],
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let built = open_model(file, overrides)?;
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
    let clock = Instant::now();
    let result = simulate_with(sys, &model.param_values(), &opts)
        .map_err(|e| run_failed(&e, &built.places, file))?;
    let elapsed = clock.elapsed().as_secs_f64();

    create_dir(dir)?;
    let mut written = Vec::new();
    match format {
        ResultFormat::Csv => {
            let mut csv = Vec::new();
            result.write_csv(&mut csv).map_err(|e| CliError::Write {
                path: dir.join("results.csv"),
                message: e.to_string(),
            })?;
            let path = dir.join("results.csv");
            write_file(&path, &csv)?;
            written.push(path);
        }
        ResultFormat::Json => {
            let path = dir.join("results.json");
            write_file(&path, &json_bytes(&result))?;
            written.push(path);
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
        "energy": result.energy,
        "final": finals,
        "elapsed_seconds": elapsed,
    });
    let path = dir.join("summary.json");
    write_file(&path, &json_bytes(&summary))?;
    written.push(path);
    if !plot_vars.is_empty() {
        let fig = plot("plot", model.name(), &result, plot_vars, &units);
        let paths = fig.write(dir).map_err(|e| CliError::Write {
            path: e.path.into(),
            message: e.message,
        })?;
        written.extend(paths);
    }
    say!(
        out,
        "{}: simulated '{}' from t = {} s to {} s in {:.3} s: {} samples of {} variables, {} events, {} steps",
        file.display(),
        model.name(),
        opts.start,
        opts.stop,
        elapsed,
        result.time.len(),
        result.variables.len(),
        result.events.len(),
        result.stats.steps
    )?;
    say!(
        out,
        "  energy: {:.4e} J flowed through the model; its balance closes to {:.1e} of it",
        result.energy.throughput,
        result.energy.relative_residual()
    )?;
    for p in written {
        say!(out, "  wrote {}", p.display())?;
    }
    Ok(())
}
