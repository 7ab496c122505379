//! Building a [`Document`] into a model and a [`HybridSystem`], with every error of the core
//! traced back to the place in the file that caused it.
//!
//! An included file becomes a subsystem component ([`Subsystem`]) built from its document,
//! so its parts have hierarchical names (`front.motor.la.i`).

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::Path;
use std::rc::Rc;

use clutchwork_core::model::error::number;
use clutchwork_core::model::expr::Node as ExprNode;
use clutchwork_core::{Component, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{Method, OutputGrid, SimOptions};

use super::de::{from_node, Numbers, Reading};
use super::error::Diagnostic;
use super::node::Span;
use super::node::{Node, Origin};
use super::params::Parameters;
use super::read::{check_unit, Connection, Document, ItemKind, Loaded, Named, Simulation, Solver};
use super::units::parse_unit;

/// A model built from a file: the system, the run options of its `[simulation]` table, and
/// the places of its parts.
pub struct Built {
    /// The system.
    pub system: HybridSystem,
    /// The options of the file's `[simulation]` table (defaults if it has none).
    pub options: SimOptions,
    /// The limits of its `[simulation]` table that the command line enforces.
    pub limits: RunLimits,
    /// The `[simulation]` table, if the file has one (for the places of its keys).
    pub simulation: Option<Node>,
    /// Where each instance (by hierarchical path) is defined.
    pub places: Places,
    /// What the file gives but the model does not use ([`Loaded::warnings`]).
    pub warnings: Vec<Diagnostic>,
    /// The `[parameters]` of the file (not of the files it includes).
    pub parameters: Parameters,
    /// The recorded variables shown in a unit of the file's choosing.
    pub display: Vec<DisplayUnit>,
}

/// Where each instance is defined.
#[derive(Default)]
pub struct Places {
    items: HashMap<String, Place>,
}

/// Where an instance is defined, and what it was given.
struct Place {
    /// Its name's place.
    span: Span,
    /// Its keys' places.
    keys: Vec<Named>,
    /// A component's settings (its keys' values, as JSON); `Null` for an include.
    settings: serde_json::Value,
}

impl Places {
    /// The place of the innermost instance that `path` (an instance, connector or
    /// variable path) lies in.
    pub fn of(&self, path: &str) -> Option<&Span> {
        self.owner(path).map(|(_, place)| &place.span)
    }

    /// The innermost instance that `path` lies in: its path and place.
    fn owner<'p>(&self, path: &'p str) -> Option<(&'p str, &Place)> {
        let mut p = path;
        loop {
            if let Some(place) = self.items.get(p) {
                return Some((p, place));
            }
            p = &p[..p.rfind('.')?];
        }
    }

    /// The place of key `key` of instance `component` (an element `times[2]` is at its key
    /// `times`), else of the instance.
    pub fn key(&self, component: &str, key: &str) -> Option<&Span> {
        let (_, place) = self.owner(component)?;
        let key = key.split_once('[').map_or(key, |(k, _)| k);
        Some(
            place
                .keys
                .iter()
                .find(|k| k.name == key || k.name.ends_with(&format!(".{key}")))
                .map_or(&place.span, |k| &k.span),
        )
    }

    /// An error of the core as a diagnostic at the place it names, else at `site` (what was
    /// being built), else about `file`.
    pub fn diagnose(&self, e: &ModelError, file: &Path, site: Option<&Span>) -> Diagnostic {
        if let ModelError::InvalidTable { table, .. } = e {
            if let Some((span, message)) = self.table_fault(table) {
                return Diagnostic::at(span, message);
            }
        }
        Diagnostic::at_or_file(self.locate(e).or(site), file, e.to_string())
    }

    /// What is wrong with the `times` (and `values`) keys that made the table `table`, in
    /// the file's words and at the key at fault; `None` if it is none of the checks of
    /// [`clutchwork_core::model::table::Table1d::new`] as the keys give them.
    fn table_fault(&self, table: &str) -> Option<(&Span, String)> {
        let (component, place) = self.owner(table)?;
        let times: Vec<Option<f64>> = place
            .settings
            .get("times")?
            .as_array()?
            .iter()
            .map(|v| v.as_f64())
            .collect();
        let values: Option<Vec<Option<f64>>> = place
            .settings
            .get("values")
            .and_then(|v| v.as_array())
            .map(|a| a.iter().map(|v| v.as_f64()).collect());
        let at = |key: &str, message: String| {
            self.key(component, key)
                .map(|span| (span, format!("{component}: {message}")))
        };
        if times.is_empty() {
            return at(
                "times",
                "'times' is empty: a table needs at least one time".into(),
            );
        }
        if let Some(values) = &values {
            if values.len() != times.len() {
                return at(
                    "values",
                    format!(
                        "{} values for {} times: give one value per time",
                        values.len(),
                        times.len()
                    ),
                );
            }
            if let Some(k) = values.iter().position(Option::is_none) {
                return at("values", format!("values[{k}] is not finite"));
            }
        }
        if let Some(k) = times.iter().position(Option::is_none) {
            return at("times", format!("times[{k}] is not finite"));
        }
        let times: Vec<f64> = times.into_iter().flatten().collect();
        for k in 1..times.len() {
            let (t, before) = (times[k], times[k - 1]);
            // A schedule switches once at a time; a table may jump (one time twice).
            let schedule = values.is_none();
            if t < before || (schedule && t == before) {
                let rule = if schedule { "increase" } else { "not decrease" };
                let how = if t == before {
                    format!("repeats times[{}]", k - 1)
                } else {
                    format!("is before times[{}] = {} s", k - 1, number(before))
                };
                return at(
                    "times",
                    format!("times must {rule}: times[{k}] = {} s {how}", number(t)),
                );
            }
            if k >= 2 && t == times[k - 2] {
                return at(
                    "times",
                    format!(
                        "the time {} s is given three times (twice makes a jump)",
                        number(t)
                    ),
                );
            }
        }
        None
    }

    /// The place an error of the core points at, if it names a part of the model.
    pub fn locate(&self, e: &ModelError) -> Option<&Span> {
        match e {
            ModelError::InvalidParameter {
                component,
                parameter,
                ..
            } => self.key(component, parameter),
            // At the one of the two that the command line set, if it set one: the change
            // that broke the relation.
            ModelError::RelationBroken {
                component,
                parameter,
                other,
                ..
            } => {
                let (a, b) = (self.key(component, parameter), self.key(component, other));
                let set = |s: &Option<&Span>| {
                    s.is_some_and(|s| matches!(s.source.origin, Origin::Argument(_)))
                };
                if set(&b) && !set(&a) {
                    b
                } else {
                    a
                }
            }
            ModelError::DuplicateName { path } => self.of(path),
            ModelError::UnconnectedInput { connector } => self.of(connector),
            ModelError::OutputsConnected { a, .. } => self.of(a),
            ModelError::UnderDetermined { components, .. }
            | ModelError::OverDetermined { components, .. }
            | ModelError::SingularLoop {
                parts: components, ..
            } => components.iter().find_map(|c| self.of(c)),
            ModelError::InvalidEquation { component, .. }
            | ModelError::InvalidMode { component, .. } => self.of(component),
            ModelError::InvalidTable { table, .. } => self.of(table),
            ModelError::SingularImpulse { unknowns, .. } => {
                unknowns.iter().find_map(|u| self.of(u))
            }
            _ => None,
        }
    }
}

/// What the build records while the core builds: the item being built (so that an error
/// of `add` points at it unless the error names a place itself), the place of a failed
/// connection or exposure (which is where the fault is), and the place of every instance.
#[derive(Default)]
struct Trace {
    site: RefCell<Option<Span>>,
    fault: RefCell<Option<Span>>,
    places: RefCell<Places>,
}

impl Trace {
    fn at(&self, span: &Span) {
        *self.site.borrow_mut() = Some(span.clone());
    }

    fn fault(&self, span: Span) {
        *self.fault.borrow_mut() = Some(span);
    }
}

/// An included model file as a component: its parts, connections and exposed connectors.
pub struct Subsystem {
    document: Rc<Document>,
    prefix: String,
    trace: Rc<Trace>,
}

impl Component for Subsystem {
    fn type_name(&self) -> &'static str {
        "ModelFile"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        add_document(s, &self.document, &self.prefix, &self.trace)
    }
}

fn add_document(
    s: &mut Scope,
    doc: &Document,
    prefix: &str,
    trace: &Rc<Trace>,
) -> Result<(), ModelError> {
    for item in &doc.items {
        let path = format!("{prefix}{}", item.name.name);
        trace.places.borrow_mut().items.insert(
            path.clone(),
            Place {
                span: item.name.span.clone(),
                keys: item.keys.clone(),
                settings: match &item.kind {
                    ItemKind::Component(value) => value.settings(),
                    ItemKind::Include(_) => serde_json::Value::Null,
                },
            },
        );
        trace.at(&item.name.span);
        match &item.kind {
            ItemKind::Component(value) => {
                value.add_to(s, &item.name.name)?;
            }
            ItemKind::Include(inner) => {
                s.add(
                    &item.name.name,
                    Subsystem {
                        document: inner.clone(),
                        prefix: format!("{path}."),
                        trace: trace.clone(),
                    },
                )?;
            }
        }
    }
    for c in &doc.connections {
        if let Err(e) = s.connect(&c.a.name, &c.b.name) {
            trace.fault(connection_fault(&e, c, prefix));
            return Err(e);
        }
    }
    for (name, inner) in &doc.exposes {
        if let Err(e) = s.expose(&name.name, &inner.name) {
            // The inner connector, if it is none; else the name offered.
            let at = match e {
                ModelError::UnknownConnector { .. } => &inner.span,
                _ => &name.span,
            };
            trace.fault(at.clone());
            return Err(e);
        }
    }
    Ok(())
}

/// The place of what is wrong with a connection: the side that names no connector, or the
/// whole connection when the two sides do not fit together.
fn connection_fault(e: &ModelError, c: &Connection, prefix: &str) -> Span {
    match e {
        ModelError::UnknownConnector { connector, .. }
            if *connector == format!("{prefix}{}", c.a.name) =>
        {
            c.a.span.clone()
        }
        ModelError::UnknownConnector { .. } => c.b.span.clone(),
        _ => c.a.span.to(&c.b.span),
    }
}

/// Builds a loaded file into a system ready to simulate.
pub fn build(loaded: &Loaded) -> Result<Built, Diagnostic> {
    let (model, options, places) = build_model(loaded)?;
    build_system(loaded, model, options, places)
}

/// Builds the model of a loaded file ([`build_model`], perhaps changed since) into a system
/// ready to simulate.
pub fn build_system(
    loaded: &Loaded,
    model: Model,
    options: SimOptions,
    places: Places,
) -> Result<Built, Diagnostic> {
    let limits = limits(&loaded.document)?;
    let (_, display) = recorded(&model, &loaded.document)?;
    let system =
        HybridSystem::new(model).map_err(|e| places.diagnose(&e, &loaded.document.path, None))?;
    Ok(Built {
        system,
        options,
        limits,
        simulation: loaded.document.simulation.as_ref().map(|(_, n)| n.clone()),
        places,
        warnings: loaded.warnings.clone(),
        parameters: loaded.document.parameters.clone(),
        display,
    })
}

/// Builds a loaded file into its model (not yet checked as a whole: its signal inputs may
/// be undriven), the run options and the places of its parts.
pub fn build_model(loaded: &Loaded) -> Result<(Model, SimOptions, Places), Diagnostic> {
    let doc = &loaded.document;
    let trace = Rc::new(Trace::default());
    let mut model = Model::new(doc.name.clone());
    let built = add_document(&mut model.root(), doc, "", &trace);
    let places = std::mem::take(&mut *trace.places.borrow_mut());
    if let Err(e) = built {
        if let Some(fault) = trace.fault.borrow().as_ref() {
            return Err(Diagnostic::at(fault, e.to_string()));
        }
        let site = trace.site.borrow().clone();
        return Err(places.diagnose(&e, &doc.path, site.as_ref()));
    }
    apply_initial(&mut model, doc, "")?;
    for o in &loaded.parameter_overrides {
        let path = o.path.join(".");
        // Written on the command line: in the terms of the file a run starts from.
        let numbers = Numbers::new(&doc.parameters);
        let value: f64 =
            from_node(&o.value, &numbers).map_err(|e| Diagnostic::at(&o.span, e.message))?;
        let what = format!("parameter '{path}'");
        set_param(
            &mut model,
            &path,
            value,
            numbers.into_readings().pop(),
            (&o.span, &what),
        )?;
    }
    let options = options(&model, doc)?;
    Ok((model, options, places))
}

/// Sets a parameter of the built model, checking the unit it was written in; `at` is the
/// place that sets it and what that is, for messages.
fn set_param(
    model: &mut Model,
    path: &str,
    value: f64,
    reading: Option<Reading>,
    at: (&Span, &str),
) -> Result<(), Diagnostic> {
    let (span, what) = at;
    let id = model
        .param_id(path)
        .map_err(|e| Diagnostic::at(span, e.to_string()))?;
    if let Some(r) = reading {
        let unit = model.params()[id.index()].unit;
        check_unit(&r, Some(unit), what)?;
    }
    model
        .set_param(path, value)
        .map_err(|e| Diagnostic::at(span, e.to_string()))
}

/// Applies `[initial]` values: each names a variable whose start value is a parameter.
fn apply_initial(model: &mut Model, doc: &Document, prefix: &str) -> Result<(), Diagnostic> {
    for init in &doc.initial {
        let path = format!("{prefix}{}", init.var.name);
        let var = model
            .var_id(&path)
            .map_err(|e| Diagnostic::at(&init.var.span, e.to_string()))?;
        let start = model.vars()[var.index()].start.clone();
        let param = match start.as_ref().map(|s| s.node()) {
            Some(ExprNode::Param(p)) => model.params()[p.index()].path.clone(),
            _ => {
                return Err(Diagnostic::at(
                    &init.var.span,
                    format!(
                        "the start value of '{path}' is not a parameter of its component, so it cannot be set"
                    ),
                ))
            }
        };
        let what = format!("the start value of '{path}' (parameter '{param}')");
        set_param(
            model,
            &param,
            init.value,
            init.reading.clone(),
            (&init.var.span, &what),
        )?;
    }
    for item in &doc.items {
        if let ItemKind::Include(inner) = &item.kind {
            apply_initial(model, inner, &format!("{prefix}{}.", item.name.name))?;
        }
    }
    Ok(())
}

/// The most samples a run records on its interval (the engine's limit).
const MAX_SAMPLES: f64 = 1e8;

/// The most worker threads of a sweep.
pub const MAX_THREADS: usize = 1024;

/// The limits of a run that the command line enforces, beyond its [`SimOptions`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunLimits {
    /// The output budget: the most values (samples times recorded variables) a run records.
    pub max_values: usize,
    /// The worker threads of a sweep (default: one per core).
    pub threads: Option<usize>,
}

/// A file's `[simulation]` table (its defaults if it has none), for finding its keys.
struct SimulationTable<'d> {
    simulation: std::borrow::Cow<'d, Simulation>,
    node: Option<&'d Node>,
    path: &'d Path,
}

impl<'d> SimulationTable<'d> {
    fn of(doc: &'d Document) -> SimulationTable<'d> {
        let (simulation, node) = match &doc.simulation {
            Some((sim, node)) => (std::borrow::Cow::Borrowed(sim), Some(node)),
            None => (std::borrow::Cow::Owned(Simulation::default()), None),
        };
        SimulationTable {
            simulation,
            node,
            path: &doc.path,
        }
    }

    /// Where `key` is written, if it is.
    fn at(&self, key: &str) -> Option<&'d Span> {
        self.node.and_then(|n| n.key(key)).map(|k| &k.span)
    }

    /// An error of `key`: at its place, else at the table's, else about the file.
    fn fault(&self, key: &str, message: String) -> Diagnostic {
        let span = self.at(key).or(self.node.map(|n| &n.span));
        Diagnostic::at_or_file(span, self.path, message)
    }

    /// The whole number `value` of `key`, from 1 to `most`.
    fn count(&self, key: &str, value: f64, most: usize) -> Result<usize, Diagnostic> {
        if value >= 1.0 && value.fract() == 0.0 && value <= most as f64 {
            return Ok(value as usize);
        }
        let range = if most == usize::MAX {
            String::new()
        } else {
            format!(" to {most}")
        };
        Err(self.fault(
            key,
            format!(
                "'{key}' = {} must be a whole number from 1{range}",
                number(value)
            ),
        ))
    }
}

/// The limits of a file's `[simulation]` table that the command line enforces.
fn limits(doc: &Document) -> Result<RunLimits, Diagnostic> {
    let table = SimulationTable::of(doc);
    let sim = &table.simulation;
    Ok(RunLimits {
        max_values: table.count("max_values", sim.max_values, usize::MAX)?,
        threads: sim
            .threads
            .map(|n| table.count("threads", n, MAX_THREADS))
            .transpose()?,
    })
}

/// A recorded variable shown in a unit of the file's choosing
/// (`record = ["motor.rotor.w in rpm"]`).
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayUnit {
    /// The variable.
    pub var: String,
    /// The unit, as written.
    pub unit: String,
    /// One of it in the variable's SI unit.
    pub factor: f64,
}

/// The variables `[simulation]`'s `record` names, and the units it shows some in (`"VAR in
/// UNIT"`), each checked against the variable's unit at its place.
pub(crate) fn recorded(
    model: &Model,
    doc: &Document,
) -> Result<(Vec<String>, Vec<DisplayUnit>), Diagnostic> {
    let table = SimulationTable::of(doc);
    let (sim, node) = (&table.simulation, table.node);
    let (mut names, mut display) = (Vec::new(), Vec::new());
    for (k, entry) in sim.record.iter().enumerate() {
        let span = node
            .and_then(|n| n.get("record"))
            .and_then(|r| match &r.value {
                super::node::Value::Array(items) => items.get(k),
                _ => None,
            })
            .map(|n| &n.span);
        let fault = |message: String| Diagnostic::at_or_file(span, &doc.path, message);
        let (name, shown) = match entry.split_once(" in ") {
            Some((name, unit)) => (name.trim(), Some(unit.trim())),
            None => (entry.trim(), None),
        };
        let id = model.var_id(name).map_err(|e| fault(e.to_string()))?;
        if let Some(unit) = shown {
            let own = model.vars()[id.index()].unit;
            if own.is_empty() {
                return Err(fault(format!(
                    "'{name}' has no unit (a signal is in whatever it carries), so it cannot \
                     be shown in {unit}"
                )));
            }
            let want = parse_unit(unit).map_err(|e| fault(e.to_string()))?;
            let have = parse_unit(own).map_err(|e| fault(e.to_string()))?;
            if want.dimension != have.dimension {
                return Err(fault(format!(
                    "'{name}' is in {own} ({}), so it cannot be shown in {unit} ({})",
                    have.dimension.describe(),
                    want.dimension.describe()
                )));
            }
            display.push(DisplayUnit {
                var: name.to_string(),
                unit: unit.to_string(),
                factor: want.factor / have.factor,
            });
        }
        names.push(name.to_string());
    }
    Ok((names, display))
}

/// The run options of a file's `[simulation]` table, each key at fault named at its place.
fn options(model: &Model, doc: &Document) -> Result<SimOptions, Diagnostic> {
    let table = SimulationTable::of(doc);
    let sim = &table.simulation;
    let at = |key: &str| table.at(key);
    let fault = |key: &str, message: String| table.fault(key, message);
    let (record, _) = recorded(model, doc)?;
    let positive = [
        ("rtol", Some(sim.rtol)),
        ("atol", Some(sim.atol)),
        ("interval", sim.interval),
        ("max_step", sim.max_step),
        ("zeno_window", Some(sim.zeno_window)),
    ];
    for (key, value) in positive {
        if let Some(v) = value {
            if !(v > 0.0 && v.is_finite()) || (key == "rtol" && v >= 1.0) {
                let range = if key == "rtol" {
                    "within (0, 1)"
                } else {
                    "positive"
                };
                return Err(fault(
                    key,
                    format!("'{key}' = {} must be {range}", number(v)),
                ));
            }
        }
    }
    for (key, t) in [("start", sim.start), ("stop", sim.stop)] {
        if !t.is_finite() {
            return Err(fault(
                key,
                format!("'{key}' = {} s must be finite", number(t)),
            ));
        }
    }
    if sim.stop <= sim.start {
        // At the stop time, unless only the start is written.
        let key = if at("stop").is_none() && at("start").is_some() {
            "start"
        } else {
            "stop"
        };
        return Err(fault(
            key,
            format!(
                "the stop time {} s must come after the start time {} s",
                number(sim.stop),
                number(sim.start)
            ),
        ));
    }
    if let Some(times) = &sim.times {
        check_times(times, sim.start, sim.stop).map_err(|m| fault("times", m))?;
    }
    if let Some(dt) = sim.interval {
        let samples = (sim.stop - sim.start) / dt;
        if samples > MAX_SAMPLES {
            return Err(fault(
                "interval",
                format!(
                    "an interval of {} s gives {} samples; at most {} are recorded",
                    number(dt),
                    number(samples.floor()),
                    number(MAX_SAMPLES)
                ),
            ));
        }
    }
    let output = match (&sim.times, sim.interval, sim.events_only) {
        (Some(t), None, false) => OutputGrid::Times(t.clone()),
        (None, i, false) => OutputGrid::Interval(i.unwrap_or(0.01)),
        (None, None, true) => OutputGrid::EventsOnly,
        _ => {
            // At the second of the keys written.
            let mut written: Vec<&Span> = ["interval", "times", "events_only"]
                .iter()
                .filter_map(|k| at(k))
                .collect();
            written.sort_by_key(|s| (s.source.origin != Origin::File(doc.path.clone()), s.start));
            return Err(Diagnostic::at_or_file(
                written.get(1).copied(),
                &doc.path,
                "give at most one of 'interval', 'times' and 'events_only'",
            ));
        }
    };
    let count = |key: &str, value: f64| table.count(key, value, usize::MAX);
    let max_steps = count("max_steps", sim.max_steps)?;
    if let Some(h) = sim.max_step {
        let steps = (sim.stop - sim.start) / h;
        if steps > max_steps as f64 {
            return Err(fault(
                "max_step",
                format!(
                    "'max_step' = {} s takes {} steps to the stop time, more than the run's \
                     {max_steps} (max_steps): allow a larger step, or raise max_steps (the \
                     [simulation] key, or --max-steps)",
                    number(h),
                    if steps.is_finite() {
                        format!("at least {}", number(steps.ceil()))
                    } else {
                        "more than 1e308".into()
                    }
                ),
            ));
        }
    }
    Ok(SimOptions {
        start: sim.start,
        stop: sim.stop,
        rtol: sim.rtol,
        atol: sim.atol,
        max_step: sim.max_step,
        output,
        method: match sim.solver {
            Solver::Bdf => Method::Bdf,
            Solver::Esdirk34 => Method::Esdirk34,
            Solver::TrBdf2 => Method::TrBdf2,
        },
        record,
        max_events: count("max_events", sim.max_events)?,
        max_event_iterations: count("max_event_iterations", sim.max_event_iterations)?,
        zeno_events: count("zeno_events", sim.zeno_events)?,
        zeno_window: sim.zeno_window,
        max_steps,
        ..SimOptions::default()
    })
}

/// Output times must be finite, ascending and within the run.
fn check_times(times: &[f64], start: f64, stop: f64) -> Result<(), String> {
    if times.is_empty() {
        return Err("'times' is empty: give at least one output time, or leave it out".into());
    }
    for (k, &t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(format!(
                "times[{k}] = {}: an output time must be finite",
                number(t)
            ));
        }
        if !(start..=stop).contains(&t) {
            return Err(format!(
                "times[{k}] = {} s is outside the run, from {} s to {} s",
                number(t),
                number(start),
                number(stop)
            ));
        }
        if k > 0 && t <= times[k - 1] {
            return Err(format!(
                "times must increase: times[{k}] = {} s does not come after times[{}] = {} s",
                number(t),
                k - 1,
                number(times[k - 1])
            ));
        }
    }
    Ok(())
}
