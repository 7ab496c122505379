//! A run's result as the plain Python values `clutchwork.SimResult` wraps: numpy arrays
//! for the samples (moved, not copied), dicts for the events and statistics.

use clutchwork::modeling::Model;
use clutchwork::solvers::{ComponentEnergy, EnergyLedger, EventRecord, SimResult};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The result as a dict: `time`, `variables`, `columns` (one array per variable), `units`
/// (of each variable, from the model), `events`, `stats`, `energy` (the ledger) and
/// `warnings` (the checks' before the run and the run's, as the command line words them,
/// in place of the engine's own). Fields the engine adds later become further keys, which
/// `SimResult` takes as optional.
pub fn result<'py>(
    py: Python<'py>,
    model: &Model,
    r: SimResult,
    warnings: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let SimResult {
        variables,
        time,
        columns,
        events,
        stats,
        energy,
        warnings: _,
    } = r;
    let d = PyDict::new(py);
    let units: Vec<&str> = variables
        .iter()
        .map(|v| {
            model
                .var_id(v)
                .map_or("", |id| model.vars()[id.index()].unit)
        })
        .collect();
    d.set_item("time", time.into_pyarray(py))?;
    d.set_item(
        "columns",
        PyList::new(py, columns.into_iter().map(|c| c.into_pyarray(py)))?,
    )?;
    d.set_item("variables", variables)?;
    d.set_item("units", units)?;
    d.set_item(
        "events",
        PyList::new(
            py,
            events
                .iter()
                .map(|e| event(py, e))
                .collect::<PyResult<Vec<_>>>()?,
        )?,
    )?;
    let stats = serde_json::to_value(&stats).unwrap_or_default();
    let s = PyDict::new(py);
    if let Some(fields) = stats.as_object() {
        for (k, v) in fields {
            s.set_item(k, v.as_u64())?;
        }
    }
    d.set_item("stats", s)?;
    d.set_item("energy", ledger(py, &energy)?)?;
    d.set_item("warnings", warnings)?;
    Ok(d)
}

/// The energy ledger as a dict: `components` (one dict per component, with the engine's
/// field names), `throughput` and `residual`.
fn ledger<'py>(py: Python<'py>, e: &EnergyLedger) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let components = e
        .components
        .iter()
        .map(|c| {
            let ComponentEnergy {
                component,
                stored_start,
                stored_end,
                port_work,
                supplied,
                dissipated,
                lost_at_events,
                residual,
            } = c;
            let entry = PyDict::new(py);
            entry.set_item("component", component)?;
            entry.set_item("stored_start", stored_start)?;
            entry.set_item("stored_end", stored_end)?;
            entry.set_item("port_work", port_work)?;
            entry.set_item("supplied", supplied)?;
            entry.set_item("dissipated", dissipated)?;
            entry.set_item("lost_at_events", lost_at_events)?;
            entry.set_item("residual", residual)?;
            Ok(entry)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("components", PyList::new(py, components)?)?;
    d.set_item("throughput", e.throughput)?;
    d.set_item("residual", e.residual)?;
    Ok(d)
}

fn event<'py>(py: Python<'py>, e: &EventRecord) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time", e.time)?;
    d.set_item("kind", e.kind.as_str())?;
    d.set_item("causes", &e.causes)?;
    let transitions = e
        .transitions
        .iter()
        .map(|t| {
            let t_ = PyDict::new(py);
            t_.set_item("component", &t.component)?;
            t_.set_item("transition", &t.transition)?;
            t_.set_item("from_mode", &t.from)?;
            t_.set_item("to_mode", &t.to)?;
            Ok(t_)
        })
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("transitions", transitions)?;
    d.set_item("impulses", e.impulses.clone())?;
    d.set_item("energy_lost", e.energy_lost)?;
    Ok(d)
}
