//! `Modelica.Mechanics.Rotational.Examples.CoupledClutches`, built from our components, and
//! its comparison with the library's reference result (`data/reference/CoupledClutches.csv`).
//!
//! The chain: a sine torque `10·sin(2π·5·t)` drives `J1` (which starts at `w = 10`);
//! `J1 — clutch1 — J2 — clutch2 — J3 — clutch3 — J4`, all inertias 1 kg·m², `J4`'s far
//! flange open. Every clutch has `fn_max = 20 N`, `cgeo = 1`, `peak = 1.1` and the table
//! `mu_pos = [0, 0.5]` (a constant coefficient 0.5). Normal forces: clutch1
//! `sin(2π·0.2·t + π/2)` (released at 1.25 s, when it reaches zero), clutch2 a step 0 → 1
//! at 0.4 s, clutch3 at 0.9 s. The library's torque source reacts on a `Fixed` support;
//! ours reacts on the ground directly, which is the same.

use std::path::PathBuf;

use clutchwork_components::friction::{Clutch, FrictionLaw};
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::{Sine, Step};
use clutchwork_core::model::DiscreteKind;
use clutchwork_core::{Model, ModelError};
use clutchwork_solvers::{EventKind, SimOptions, SimResult};

use crate::reference::{
    compare_column, reference_dir, signal_list, CompareError, Table, TubeReport,
};

/// The clutches of the example.
pub const CLUTCHES: [&str; 3] = ["clutch1", "clutch2", "clutch3"];

/// The library's clutch parameters in the example.
fn clutch() -> Clutch {
    Clutch {
        fn_max: 20.0,
        cgeo: 1.0,
        peak: 1.1,
        // mu_pos = [0, 0.5]: a one-row table, the constant 0.5.
        law: FrictionLaw::Table {
            speeds: vec![0.0],
            values: vec![0.5],
        },
    }
}

/// The example's model and its run: 0 to 1.5 s, output every 5e-4 s as the reference, and
/// tolerances `rtol = 1e-7`, `atol = 1e-9`.
///
/// The reference was computed with tolerance 1e-6. Ours at 1e-6 passes the comparison too,
/// but our BDF then finds clutch1's first re-sticking 3e-5 s early (J1.w off by 5e-5 of its
/// range); at 1e-7 every event is within 3e-6 s of the reference and the signals within
/// 1.1e-5 of their range, as close as our converged solution (rtol 1e-10) gets: the rest is
/// the reference's own integration error. The cost is 620 steps instead of 460.
pub fn coupled_clutches() -> Result<(Model, SimOptions), ModelError> {
    let mut m = Model::new("CoupledClutches");
    m.add("sin1", Sine::new(10.0, 5.0, 0.0))?;
    m.add("torque", TorqueSource)?;
    m.add(
        "J1",
        Inertia {
            j: 1.0,
            w0: 10.0,
            phi0: 0.0,
        },
    )?;
    for j in ["J2", "J3", "J4"] {
        m.add(j, Inertia::new(1.0))?;
    }
    for c in CLUTCHES {
        m.add(c, clutch())?;
    }
    // The library writes the phase as 1.570796326794897, one ulp above π/2: no difference.
    m.add("sin2", Sine::new(1.0, 0.2, std::f64::consts::FRAC_PI_2))?;
    for (name, start) in [("step1", 0.4), ("step2", 0.9)] {
        m.add(
            name,
            Step {
                height: 1.0,
                offset: 0.0,
                start,
            },
        )?;
    }
    m.connect("sin1.y", "torque.tau")?;
    m.connect("torque.flange", "J1.flange_a")?;
    m.connect("J1.flange_b", "clutch1.flange_a")?;
    m.connect("clutch1.flange_b", "J2.flange_a")?;
    m.connect("J2.flange_b", "clutch2.flange_a")?;
    m.connect("clutch2.flange_b", "J3.flange_a")?;
    m.connect("J3.flange_b", "clutch3.flange_a")?;
    m.connect("clutch3.flange_b", "J4.flange_a")?;
    m.connect("sin2.y", "clutch1.f_normalized")?;
    m.connect("step1.y", "clutch2.f_normalized")?;
    m.connect("step2.y", "clutch3.f_normalized")?;
    let opts = SimOptions::until(1.5).every(5e-4).tolerances(1e-7, 1e-9);
    Ok((m, opts))
}

/// The library's integer code of a friction mode: −1 backward, 0 stuck, 1 forward, 2 free.
pub fn msl_mode(name: &str) -> Option<f64> {
    match name {
        "backward" => Some(-1.0),
        "stuck" => Some(0.0),
        "forward" => Some(1.0),
        "free" => Some(2.0),
        _ => None,
    }
}

/// The mode of `component` (its variable `mode`) at every sample of `res`, by name: its
/// initial mode, changed by each event's transitions. The result has a row before and a
/// row after every event after the start (in event order), and one row after the initial
/// event; grid samples never fall on an event instant.
pub fn mode_history(model: &Model, res: &SimResult, component: &str) -> Option<Vec<String>> {
    let path = format!("{component}.mode");
    let info = model.discretes().iter().find(|d| d.path == path)?;
    let DiscreteKind::Mode { names, initial } = &info.kind else {
        return None;
    };
    let mut mode = names.get(*initial as usize)?.clone();
    let apply = |mode: &mut String, e: &clutchwork_solvers::EventRecord| {
        for tr in e.transitions.iter().filter(|tr| tr.component == component) {
            mode.clone_from(&tr.to);
        }
    };
    let mut events = res.events.iter().peekable();
    if let Some(init) = events.next_if(|e| e.kind == EventKind::Initial) {
        apply(&mut mode, init);
    }
    let mut before_written = false;
    let history = res
        .time
        .iter()
        .map(|&t| {
            if let Some(e) = events.next_if(|e| e.time == t && before_written) {
                apply(&mut mode, e);
                before_written = false;
            } else if events.peek().is_some_and(|e| e.time == t) {
                before_written = true;
            }
            mode.clone()
        })
        .collect();
    Some(history)
}

/// The reference's event instants: the times of repeated rows (before and after), without
/// the final duplicate row; events closer than `merge` seconds count as one instant.
pub fn reference_events(reference: &Table, merge: f64) -> Vec<f64> {
    let t = reference.time();
    let end = t[t.len() - 1];
    let mut events: Vec<f64> = Vec::new();
    for k in 1..t.len() {
        if t[k] == t[k - 1] && t[k] < end && events.last().is_none_or(|&e| t[k] - e > merge) {
            events.push(t[k]);
        }
    }
    events
}

/// Our event instants after the start: the events at which some mode changed.
pub fn result_events(res: &SimResult) -> Vec<f64> {
    res.events
        .iter()
        .filter(|e| e.kind != EventKind::Initial && !e.transitions.is_empty())
        .map(|e| e.time)
        .collect()
}

/// A comparison of a run with the reference.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// One tube report per compared signal, in the order of the signal list.
    pub signals: Vec<TubeReport>,
    /// The signals of the list that are not compared (the library's internal flags).
    pub skipped: Vec<String>,
    /// The reference's event instants.
    pub reference_events: Vec<f64>,
    /// Ours.
    pub events: Vec<f64>,
}

/// The reference result and its signal list.
pub fn reference_files() -> (PathBuf, PathBuf) {
    let dir = reference_dir();
    (
        dir.join("CoupledClutches.csv"),
        dir.join("CoupledClutches.signals.txt"),
    )
}

/// Compares every signal of the reference's list with `res` (a run of
/// [`coupled_clutches`]) inside csv-compare's tube of relative width `tol`.
///
/// The mode columns are compared through [`msl_mode`] of our mode history. The library's
/// `startForward`/`startBackward` flags are not compared: they are internal to its
/// `PartialFriction` and mark the ~1e-10 s between a breakaway event and the event at
/// which sliding starts; our machine enters the sliding mode at the breakaway itself (see
/// the friction module), so it has no such flag. Their effect, the timing of the mode
/// changes, is checked through the mode columns and the event times.
pub fn compare(model: &Model, res: &SimResult, tol: f64) -> Result<Comparison, CompareError> {
    let (csv, list) = reference_files();
    let reference = Table::read(&csv)?;
    let missing = |name: &str, source_name| CompareError::Missing {
        signal: name.into(),
        source_name,
    };
    let mut signals = Vec::new();
    let mut skipped = Vec::new();
    for name in signal_list(&list)? {
        if name.ends_with(".startForward") || name.ends_with(".startBackward") {
            skipped.push(name);
            continue;
        }
        let ours: Vec<f64> = match name.strip_suffix(".mode") {
            Some(component) => mode_history(model, res, component)
                .ok_or_else(|| missing(&name, "model"))?
                .iter()
                .map(|m| msl_mode(m).ok_or_else(|| CompareError::UnknownMode(m.clone())))
                .collect::<Result<_, _>>()?,
            None => res
                .column(&name)
                .ok_or_else(|| missing(&name, "result"))?
                .to_vec(),
        };
        signals.push(compare_column(&reference, &name, &res.time, &ours, tol)?);
    }
    Ok(Comparison {
        signals,
        skipped,
        reference_events: reference_events(&reference, 1e-6),
        events: result_events(res),
    })
}
