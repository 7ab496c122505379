//! `simulate`: run a file's `[simulation]` and write its results.
//!
//! Into the output directory: `results.csv` (Modelica-style, an event instant as two rows;
//! written as the run goes, so that a long run holds one sample at a time) or
//! `results.json` (the whole result), `summary.json` (solver statistics, the event log,
//! the options and each recorded variable's final value) and, with `--plot`, `plot.svg`,
//! `plot.png` and `plot.csv` (one panel per variable against time). Nothing is written
//! unless the model builds and the run succeeds.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use clutchwork_models::plot::{Figure, Panel, Series};
use clutchwork_solvers::{
    simulate_streaming, simulate_with, write_csv_header, write_csv_row, Samples, SimError,
    SimOptions, SimResult,
};

use clutchwork_core::model::error::number;

use super::args::ResultFormat;
use super::output::{check_dir, Output, Staged};
use super::{json_bytes, preflight, run_warnings, say, CliError};
use crate::file::{Built, Diagnostic};

/// A figure of variables against time, a panel for each group of `panels`; `unit_of` gives
/// each variable's unit, shown on the axis (and in the legend where a panel's differ).
pub(crate) fn plot(
    name: &str,
    title: &str,
    result: &SimResult,
    panels: &[Vec<String>],
    unit_of: &dyn Fn(&str) -> String,
) -> Figure {
    let with_unit = |v: &str, unit: &str| {
        if unit.is_empty() || unit == "1" {
            v.to_string()
        } else {
            format!("{v} ({unit})")
        }
    };
    let panels = panels
        .iter()
        .map(|vars| {
            let units: Vec<String> = vars.iter().map(|v| unit_of(v)).collect();
            let shared = units.iter().all(|u| *u == units[0]);
            let series = vars
                .iter()
                .zip(&units)
                .map(|(v, unit)| {
                    let label = if shared {
                        v.clone()
                    } else {
                        with_unit(v, unit)
                    };
                    Series::new(label, &result.time, result.column(v).unwrap_or(&[]))
                })
                .collect();
            let joined = vars.join(", ");
            Panel {
                // Curves of different units: the axis lists the units, the legend pairs them
                // with the curves.
                y_label: if shared {
                    with_unit(&joined, &units[0])
                } else {
                    (units.iter())
                        .map(|u| if u.is_empty() { "1" } else { u.as_str() })
                        .collect::<Vec<_>>()
                        .join(", ")
                },
                title: joined,
                x_label: "time (s)".into(),
                series,
                markers: Vec::new(),
            }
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
    plot_panels: &[Vec<String>],
    units_in_header: bool,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let sys = &built.system;
    let model = sys.model();
    let mut opts = built.options.clone();
    let mut plot_vars: Vec<String> = Vec::new();
    for v in plot_panels.iter().flatten() {
        if !plot_vars.contains(v) {
            plot_vars.push(v.clone());
        }
    }
    let plot_vars = &plot_vars[..];
    for v in plot_vars {
        model
            .var_id(v)
            .map_err(|e| Diagnostic::argument(format!("--plot {v}"), e.to_string()))?;
        if !opts.record.is_empty() && !opts.record.contains(v) {
            opts.record.push(v.clone());
        }
    }
    let params = model.param_values();
    preflight(built, file, &opts, &params)?;
    check_dir(dir)?;
    let mut staged = Staged::new(dir)?;
    let recorded = recorded_names(built, &opts);
    let shown = Shown::of(built, &recorded);
    let header: Vec<String> = if units_in_header {
        (recorded.iter().zip(&shown.units))
            .map(|(v, u)| {
                if u.is_empty() {
                    v.clone()
                } else {
                    format!("{v} ({u})")
                }
            })
            .collect()
    } else {
        recorded.clone()
    };
    let clock = Instant::now();
    let (result, elapsed, samples, finals) = match format {
        // Streamed: the run holds one sample at a time, and the plotted series.
        ResultFormat::Csv => {
            let mut csv = staged.create("results.csv")?;
            write_csv_header(csv.writer(), &header).map_err(|e| csv.error(e))?;
            let mut sink = CsvSink::new(&mut csv, header.clone(), &recorded, plot_vars);
            sink.factors = shown.factors.clone();
            let outcome = simulate_streaming(sys, &params, &opts, &mut sink);
            let elapsed = clock.elapsed().as_secs_f64();
            let (count, last, plotted) = (sink.count, sink.last, sink.plotted);
            let mut result = match outcome {
                Ok(r) => r,
                Err(SimError::Output { message, .. }) => return Err(csv.error(message)),
                Err(e) => return Err(built.run_failed(&e, file).into()),
            };
            csv.finish()?;
            let finals: Vec<Option<f64>> = last.into_iter().map(Some).collect();
            // What the plot reads: the plotted variables' series.
            result.time = plotted.time;
            result.columns = plotted.columns;
            result.variables = plotted.names;
            (result, elapsed, count, finals)
        }
        ResultFormat::Json => {
            let mut result =
                simulate_with(sys, &params, &opts).map_err(|e| built.run_failed(&e, file))?;
            let elapsed = clock.elapsed().as_secs_f64();
            for (column, factor) in result.columns.iter_mut().zip(&shown.factors) {
                column.iter_mut().for_each(|x| *x /= factor);
            }
            let mut json = staged.create("results.json")?;
            let mut value = serde_json::to_value(&result).map_err(|e| json.error(e))?;
            value["units"] = shown.map(&recorded);
            serde_json::to_writer_pretty(json.writer(), &value).map_err(|e| json.error(e))?;
            json.write_all(b"\n")?;
            json.finish()?;
            let finals = result.columns.iter().map(|c| c.last().copied()).collect();
            let samples = result.time.len();
            (result, elapsed, samples, finals)
        }
    };
    run_warnings(&result.warnings, built, file);
    let finals: serde_json::Map<String, serde_json::Value> = recorded
        .iter()
        .zip(finals)
        .map(|(v, last)| (v.clone(), serde_json::json!(last)))
        .collect();
    let summary = serde_json::json!({
        "model": model.name(),
        "file": file.display().to_string(),
        "options": opts,
        "samples": samples,
        "stats": result.stats,
        "events": result.events,
        "energy": result.energy,
        "final": finals,
        "units": shown.map(&recorded),
        "warnings": result.warnings,
        "elapsed_seconds": elapsed,
    });
    staged.write("summary.json", &json_bytes(&summary))?;
    if !plot_vars.is_empty() {
        let unit_of = |v: &str| {
            let k = recorded.iter().position(|r| r == v);
            k.map_or(String::new(), |k| shown.units[k].clone())
        };
        let figure = plot("plot", model.name(), &result, plot_panels, &unit_of);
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
        samples,
        recorded.len(),
        result.events.len(),
        result.stats.steps
    )?;
    say!(
        out,
        "  energy: {} J flowed through the model; its balance closes to {:.1e} of it",
        four_digits(result.energy.throughput),
        result.energy.relative_residual()
    )?;
    for p in written {
        say!(out, "  wrote {}", p.display())?;
    }
    Ok(())
}

/// `x` to four significant digits, as messages print numbers (`2232`, not `2232.3629…`).
fn four_digits(x: f64) -> String {
    let rounded: f64 = format!("{x:.3e}").parse().unwrap_or(x);
    clutchwork_core::model::error::number(rounded)
}

/// The names of the variables a run of `opts` records, in its order.
fn recorded_names(built: &Built, opts: &SimOptions) -> Vec<String> {
    if opts.record.is_empty() {
        let vars = built.system.model().vars();
        vars.iter().map(|v| v.path.clone()).collect()
    } else {
        opts.record.clone()
    }
}

/// The unit each recorded variable is written in, and one of it in SI: the one `record`
/// asks for (`"motor.rotor.w in rpm"`), else the variable's own.
struct Shown {
    units: Vec<String>,
    factors: Vec<f64>,
}

impl Shown {
    fn of(built: &Built, recorded: &[String]) -> Shown {
        let model = built.system.model();
        let (units, factors) = recorded
            .iter()
            .map(|v| match built.display.iter().find(|d| d.var == *v) {
                Some(d) => (d.unit.clone(), d.factor),
                None => {
                    let id = model.var_id(v).ok();
                    let unit = id.map_or("", |id| model.vars()[id.index()].unit);
                    (unit.to_string(), 1.0)
                }
            })
            .unzip();
        Shown { units, factors }
    }

    /// `{variable: unit}`.
    fn map(&self, recorded: &[String]) -> serde_json::Value {
        let units: serde_json::Map<String, serde_json::Value> = (recorded.iter().zip(&self.units))
            .map(|(v, u)| (v.clone(), u.clone().into()))
            .collect();
        units.into()
    }
}

/// Series of a few variables.
#[derive(Default)]
struct Plotted {
    names: Vec<String>,
    time: Vec<f64>,
    columns: Vec<Vec<f64>>,
}

/// The samples of a run, written to `results.csv` as they are taken; kept: their number,
/// the last one (for the summary) and the series of the plotted variables.
struct CsvSink<'o> {
    out: &'o mut Output,
    /// The CSV header's names.
    header: Vec<String>,
    /// One of each recorded variable's unit written, in SI.
    factors: Vec<f64>,
    /// A sample in the units written.
    row: Vec<f64>,
    /// Where each plotted variable is among the recorded ones.
    plot_at: Vec<usize>,
    count: usize,
    last: Vec<f64>,
    plotted: Plotted,
}

impl<'o> CsvSink<'o> {
    fn new(
        out: &'o mut Output,
        header: Vec<String>,
        recorded: &[String],
        plot_vars: &[String],
    ) -> CsvSink<'o> {
        let plot_at: Vec<usize> = plot_vars
            .iter()
            .filter_map(|v| recorded.iter().position(|r| r == v))
            .collect();
        let plotted = Plotted {
            names: plot_at.iter().map(|&k| recorded[k].clone()).collect(),
            time: Vec::new(),
            columns: vec![Vec::new(); plot_at.len()],
        };
        CsvSink {
            out,
            factors: vec![1.0; header.len()],
            header,
            row: Vec::new(),
            plot_at,
            count: 0,
            last: Vec::new(),
            plotted,
        }
    }
}

impl Samples for CsvSink<'_> {
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        self.row.clear();
        self.row
            .extend(values.iter().zip(&self.factors).map(|(v, f)| v / f));
        let values = &self.row;
        write_csv_row(self.out.writer(), t, values)?;
        self.count += 1;
        self.last.clear();
        self.last.extend_from_slice(values);
        if !self.plot_at.is_empty() {
            self.plotted.time.push(t);
            for (column, &k) in self.plotted.columns.iter_mut().zip(&self.plot_at) {
                column.push(values[k]);
            }
        }
        Ok(())
    }

    fn restart(&mut self) -> std::io::Result<()> {
        use std::io::{Seek, SeekFrom};
        let w = self.out.writer();
        w.seek(SeekFrom::Start(0))?;
        w.get_ref().set_len(0)?;
        write_csv_header(w, &self.header)?;
        self.count = 0;
        self.last.clear();
        self.plotted.time.clear();
        self.plotted.columns.iter_mut().for_each(Vec::clear);
        Ok(())
    }
}
