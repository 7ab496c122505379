//! Run options and parameter values given from Python, over a model file's own.

use clutchwork::file::error::did_you_mean;
use clutchwork::modeling::Model;
use clutchwork::solvers::{Method, OutputGrid, SimOptions};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::argument;

/// The options Python may set: the keys of a model file's `[simulation]` table.
pub const KEYS: [&str; 10] = [
    "start",
    "stop",
    "rtol",
    "atol",
    "solver",
    "interval",
    "times",
    "events_only",
    "max_step",
    "record",
];

/// The integration methods by the names a model file gives them.
const SOLVERS: [(&str, Method); 3] = [
    ("bdf", Method::Bdf),
    ("esdirk34", Method::Esdirk34),
    ("tr_bdf2", Method::TrBdf2),
];

/// `base` (a file's options) with the `overrides` given from Python (SI numbers; `None`
/// values are not given). The engine checks the values themselves when it runs.
pub fn apply(base: &SimOptions, overrides: &Bound<'_, PyDict>) -> PyResult<SimOptions> {
    let py = overrides.py();
    let mut opts = base.clone();
    let mut output: Option<(String, OutputGrid)> = None;
    for (k, v) in overrides.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        let wrong = |what: &str| argument(py, format!("option '{key}' must be {what}, not {v}"));
        let number = || {
            v.extract::<f64>()
                .map_err(|_| wrong("a number (seconds or SI)"))
        };
        let grid = match key.as_str() {
            "start" => {
                opts.start = number()?;
                None
            }
            "stop" => {
                opts.stop = number()?;
                None
            }
            "rtol" => {
                opts.rtol = number()?;
                None
            }
            "atol" => {
                opts.atol = number()?;
                None
            }
            "max_step" => {
                opts.max_step = Some(number()?);
                None
            }
            "solver" => {
                let name: String = v.extract().map_err(|_| wrong("a string"))?;
                opts.method = SOLVERS
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, m)| *m)
                    .ok_or_else(|| {
                        let names: Vec<&str> = SOLVERS.iter().map(|(n, _)| *n).collect();
                        argument(
                            py,
                            format!(
                                "unknown solver '{name}'{}: one of {}",
                                did_you_mean(&name, names.iter().copied()).unwrap_or_default(),
                                names.join(", ")
                            ),
                        )
                    })?;
                None
            }
            "record" => {
                opts.record = v
                    .extract::<Vec<String>>()
                    .map_err(|_| wrong("a list of variable names"))?;
                None
            }
            "interval" => Some(OutputGrid::Interval(number()?)),
            "times" => Some(OutputGrid::Times(
                v.extract::<Vec<f64>>()
                    .map_err(|_| wrong("a list of times"))?,
            )),
            "events_only" => match v.extract::<bool>().map_err(|_| wrong("True or False"))? {
                true => Some(OutputGrid::EventsOnly),
                false => None,
            },
            _ => {
                return Err(argument(
                    py,
                    format!(
                        "unknown option '{key}'{}: the options are {}",
                        did_you_mean(&key, KEYS).unwrap_or_default(),
                        KEYS.join(", ")
                    ),
                ))
            }
        };
        if let Some(grid) = grid {
            if let Some((first, _)) = &output {
                return Err(argument(
                    py,
                    format!("give at most one of 'interval', 'times' and 'events_only' (got '{first}' and '{key}')"),
                ));
            }
            output = Some((key, grid));
        }
    }
    if let Some((_, grid)) = output {
        opts.output = grid;
    }
    Ok(opts)
}

/// `opts` in the words of a model file's `[simulation]` table (the keys [`apply`] takes).
pub fn describe<'py>(py: Python<'py>, opts: &SimOptions) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("start", opts.start)?;
    d.set_item("stop", opts.stop)?;
    d.set_item("rtol", opts.rtol)?;
    d.set_item("atol", opts.atol)?;
    let solver = SOLVERS.iter().find(|(_, m)| *m == opts.method);
    d.set_item("solver", solver.map(|(n, _)| *n))?;
    match &opts.output {
        OutputGrid::Interval(dt) => d.set_item("interval", dt)?,
        OutputGrid::Times(times) => d.set_item("times", times)?,
        OutputGrid::EventsOnly => d.set_item("events_only", true)?,
    }
    d.set_item("max_step", opts.max_step)?;
    d.set_item("record", &opts.record)?;
    Ok(d)
}

/// The parameter values of `model` with those named in `params` (paths of parameters of
/// the built model, SI values) changed, each checked against its range.
pub fn param_values(model: &Model, params: &Bound<'_, PyDict>) -> PyResult<Vec<f64>> {
    let py = params.py();
    let mut p = model.param_values();
    for (k, v) in params.iter() {
        let path: String = k.extract()?;
        let at = |message: String| argument(py, format!("params['{path}']: {message}"));
        let id = model.param_id(&path).map_err(|e| at(e.to_string()))?;
        let value: f64 = v
            .extract()
            .map_err(|_| at(format!("must be a number, not {v}")))?;
        model
            .check_param(id, value)
            .map_err(|e| at(e.to_string()))?;
        p[id.index()] = value;
    }
    model
        .check_params(&p)
        .map_err(|e| argument(py, format!("params: {e}")))?;
    Ok(p)
}
