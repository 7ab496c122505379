//! `check`: read and build a file, then check every mode a run reaches.
//!
//! What is checked: the file's syntax, types, keys and units; the model's names and
//! connections; that every signal input is driven by one output; then, for the initial mode
//! and every mode a run reaches (replaying its event log): that the mode's equations and
//! unknowns match one to one (structurally square and non-singular), that its algebraic
//! loops are linear, and that the impulse equations of entering it are solvable (the run
//! solves them at each event).

use std::io::Write;
use std::path::Path;

use clutchwork_core::HybridSystem;
use clutchwork_solvers::{simulate, OutputGrid, SimResult};

use clutchwork_core::model::error::number;

use super::{preflight, say, CliError};
use crate::file::Built;

/// The modes a run passed through: the initial one, then each mode the events led to, with
/// the time first reached.
pub(crate) fn reached_modes(
    sys: &HybridSystem,
    start: f64,
    result: &SimResult,
) -> Vec<(Vec<u32>, f64)> {
    let model = sys.model();
    let key = |d: &[u32]| -> Vec<u32> {
        model
            .discretes()
            .iter()
            .zip(d)
            .map(|(info, v)| if info.is_mode() { *v } else { 0 })
            .collect()
    };
    let mut d = sys.initial_discretes(start);
    let mut seen = vec![(key(&d), start)];
    for event in &result.events {
        for tr in &event.transitions {
            let target =
                model
                    .discretes()
                    .iter()
                    .enumerate()
                    .find_map(|(i, info)| match &info.kind {
                        clutchwork_core::model::DiscreteKind::Mode { names, .. }
                            if model.instance_path(info.owner) == tr.component =>
                        {
                            names
                                .iter()
                                .position(|n| *n == tr.to)
                                .map(|v| (i, v as u32))
                        }
                        _ => None,
                    });
            if let Some((i, v)) = target {
                d[i] = v;
            }
        }
        let k = key(&d);
        if !seen.iter().any(|(s, _)| *s == k) {
            seen.push((k, event.time));
        }
    }
    seen
}

/// Runs `check` of the model built from `file`.
pub(crate) fn check(
    file: &Path,
    built: &Built,
    equations: bool,
    until: Option<f64>,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    // What a run of the file's [simulation] would meet before it starts.
    preflight(
        built,
        file,
        &built.options,
        &built.system.model().param_values(),
    )?;
    let sys = &built.system;
    let model = sys.model();
    // Printed only once everything is checked, so that a failure prints only its error.
    let mut report = Vec::new();
    report.push(format!(
        "{}: model '{}': {} components, {} connections, {} parameters, {} variables",
        file.display(),
        model.name(),
        model.instances().len() - 1,
        model.connections().len(),
        model.params().len(),
        model.vars().len()
    ));
    let mut opts = built.options.clone();
    opts.output = OutputGrid::EventsOnly;
    if let Some(t) = until {
        if t <= opts.start {
            return Err(CliError::Usage(format!(
                "--until {}: the run starts at {} s; give a later time",
                number(t),
                number(opts.start)
            )));
        }
        opts.stop = t;
    }
    let locate = |e: &clutchwork_core::ModelError| built.places.diagnose(e, file, None);
    let result = simulate(sys, &opts).map_err(|e| built.run_failed(&e, file))?;
    let modes = reached_modes(sys, opts.start, &result);
    for (k, (d, t)) in modes.iter().enumerate() {
        let mode = sys.mode(d).map_err(|e| locate(&e))?;
        let when = if k == 0 {
            "initial".to_string()
        } else {
            format!("from t = {} s", number(*t))
        };
        report.push(format!(
            "  mode [{}] ({when}): {} states, {} algebraic variables, {} equations: ok",
            model.describe_mode(d),
            mode.states.len(),
            mode.n_algebraics(),
            mode.n_equations()
        ));
        if equations {
            let text = sys.dump_mode(d).map_err(|e| locate(&e))?;
            report.extend(text.lines().map(|line| format!("    {line}")));
        }
    }
    report.push(format!(
        "ok: {} mode{} checked, each structurally square and non-singular, with linear algebraic \
         loops and solvable impulses (the initial mode and every mode a run to t = {} s reaches \
         through its {} event{})",
        modes.len(),
        if modes.len() == 1 { "" } else { "s" },
        number(opts.stop),
        result.events.len(),
        if result.events.len() == 1 { "" } else { "s" },
    ));
    for line in report {
        say!(out, "{line}")?;
    }
    Ok(())
}
