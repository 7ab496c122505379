//! Reading a model file (and the files it includes) into a [`Document`]: every component
//! deserialized and its units checked, every connection and include resolved to names and
//! places. Building the model from it is [`super::build()`]'s job.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

use clutchwork_core::model::error::number;
use clutchwork_core::Model;
use clutchwork_solvers::SimOptions;
use serde::{Deserialize, Serialize};

use super::de::{from_node, unknown_key, DeError, Numbers, Reading};
use super::error::{did_you_mean, Diagnostic};
use super::library::{find, library, LibraryComponent};
use super::node::{parse, parse_toml_value, Format, Key, Node, Origin, Source, Span, Value};
use super::params::{Parameters, Written};
use super::source::{read_text, TextError, MAX_TEXT_BYTES};
use super::units::{angle_power, parse_quantity, parse_unit};

/// The keys a model file may have at its top level.
pub const TOP_KEYS: [&str; 8] = [
    "name",
    "parameters",
    "components",
    "connections",
    "include",
    "expose",
    "initial",
    "simulation",
];

/// The most components and includes a model may expand to, each included file's counted
/// every time it is included.
pub const MAX_PARTS: usize = 50_000;

/// The deepest chain of includes below the file a run starts from.
pub const MAX_INCLUDE_DEPTH: usize = 32;

/// The integration methods, as a file names them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// Variable-order BDF (the default).
    #[default]
    Bdf,
    /// ESDIRK3(4).
    Esdirk34,
    /// TR-BDF2.
    TrBdf2,
}

/// The `[simulation]` table: when, how accurately, what to record, and the run's limits.
/// The limits are numbers here (`max_events = 1e6` is a whole number written as a float);
/// [`super::build()`] checks that they are whole and in range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Simulation {
    /// Start time (s); 0 if not given.
    pub start: f64,
    /// Stop time (s); 1 if not given.
    pub stop: f64,
    /// Relative tolerance; 1e-6 if not given.
    pub rtol: f64,
    /// Absolute tolerance; 1e-8 if not given.
    pub atol: f64,
    /// The integration method.
    pub solver: Solver,
    /// The output interval (s); 0.01 (100 Hz) unless `times` or `events_only` is given.
    pub interval: Option<f64>,
    /// Output at these times (s) instead.
    pub times: Option<Vec<f64>>,
    /// Output only at the start, the events and the end.
    pub events_only: bool,
    /// The largest step (s), if limited.
    pub max_step: Option<f64>,
    /// The variables to record; every variable if empty.
    pub record: Vec<String>,
    /// The most events in a run.
    pub max_events: f64,
    /// The most event-iteration passes at one instant.
    pub max_event_iterations: f64,
    /// More than this many events within `zeno_window` stops a run (chattering, Zeno).
    pub zeno_events: f64,
    /// The window (s) of `zeno_events`.
    pub zeno_window: f64,
    /// The most integration steps in a run.
    pub max_steps: f64,
    /// The most values a run records (samples times recorded variables): its output budget.
    pub max_values: f64,
    /// The worker threads of a sweep; one per core if not given.
    pub threads: Option<f64>,
}

/// A run's output budget unless `max_values` says otherwise: 10 million values (80 MB
/// held in memory, some 200 MB of CSV).
pub const DEFAULT_MAX_VALUES: usize = 10_000_000;

impl Default for Simulation {
    fn default() -> Self {
        let engine = SimOptions::default();
        Simulation {
            start: 0.0,
            stop: 1.0,
            rtol: 1e-6,
            atol: 1e-8,
            solver: Solver::Bdf,
            interval: None,
            times: None,
            events_only: false,
            max_step: None,
            record: Vec::new(),
            max_events: engine.max_events as f64,
            max_event_iterations: engine.max_event_iterations as f64,
            zeno_events: engine.zeno_events as f64,
            zeno_window: engine.zeno_window,
            max_steps: engine.max_steps as f64,
            max_values: DEFAULT_MAX_VALUES as f64,
            threads: None,
        }
    }
}

/// The units of the `[simulation]` keys (`""`: any; a key not listed takes a plain number).
const SIMULATION_UNITS: [(&str, &str); 8] = [
    ("start", "s"),
    ("stop", "s"),
    ("interval", "s"),
    ("times", "s"),
    ("max_step", "s"),
    ("zeno_window", "s"),
    ("rtol", "1"),
    ("atol", ""),
];

/// Reads a `[simulation]` table, checking the units it is written in.
fn read_simulation(node: &Node, params: &Parameters) -> Result<Simulation, Diagnostic> {
    let numbers = Numbers::new(params);
    let simulation: Simulation = from_node(node, &numbers).map_err(|e| de_error(e, &node.span))?;
    for r in numbers.into_readings() {
        let unit = SIMULATION_UNITS
            .iter()
            .find(|(k, _)| *k == r.key)
            .map(|(_, u)| *u);
        check_unit(&r, unit, "[simulation]")?;
    }
    Ok(simulation)
}

/// A `[simulation]` key set from the command line (`--max-events 1e6` sets `max_events`).
#[derive(Clone, Debug)]
pub struct Setting {
    /// The key.
    pub key: String,
    /// The value, read as TOML (`1e6`, `"1 ms"`), or as a string if it is not TOML (`1 ms`).
    pub value: Node,
}

impl Setting {
    /// The option `option` with the text `value`, which sets the key `key`.
    pub fn from_option(option: &str, key: &str, value: &str) -> Setting {
        Setting {
            key: key.to_string(),
            value: argument_value(format!("{option} {value}"), value),
        }
    }
}

/// The value of a command-line argument named `argument`, read as TOML, or taken as a
/// string if it is not TOML.
fn argument_value(argument: String, text: &str) -> Node {
    let source = Arc::new(Source {
        origin: Origin::Argument(argument),
        text: text.trim().to_string(),
    });
    let span = Span {
        source: source.clone(),
        start: 0,
        end: source.text.len(),
    };
    parse_toml_value(&source).unwrap_or(Node {
        value: Value::String(source.text.clone()),
        span,
    })
}

/// A change to a component's key (`motor.J = 2`), from an include's `set` table or from
/// the command line.
#[derive(Clone, Debug)]
pub struct Override {
    /// The path: a component (through include prefixes), then the key within its table.
    pub path: Vec<String>,
    /// The value.
    pub value: Node,
    /// Where the path is written.
    pub span: Span,
    /// From the command line: a path that names no component key may name a parameter of
    /// the built model instead.
    pub may_be_parameter: bool,
}

impl Override {
    /// A `--set PATH=VALUE` argument (without `--set`): the value is read as TOML (`2`,
    /// `[1, 2]`, `"30 rpm"`), or taken as a string if it is not TOML (`30 rpm`).
    pub fn from_argument(arg: &str) -> Result<Override, Diagnostic> {
        let argument = format!("--set {arg}");
        let (path, value) = arg
            .split_once('=')
            .ok_or_else(|| Diagnostic::argument(&argument, "write PATH=VALUE, as motor.J=0.6"))?;
        let path: Vec<String> = path.trim().split('.').map(String::from).collect();
        if path.iter().any(|p| p.is_empty()) {
            return Err(Diagnostic::argument(
                &argument,
                "the path is not valid: name a component and its key, as motor.J",
            ));
        }
        let value = argument_value(argument, value);
        let span = value.span.clone();
        Ok(Override {
            path,
            value,
            span,
            may_be_parameter: true,
        })
    }
}

/// One side of a connection or exposure: a connector path and its place.
#[derive(Clone, Debug)]
pub struct Named {
    /// The name.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// A connection between two connectors.
#[derive(Clone, Debug)]
pub struct Connection {
    /// One connector.
    pub a: Named,
    /// The other.
    pub b: Named,
}

/// An initial value of a variable whose start value is a parameter.
#[derive(Clone, Debug)]
pub struct Initial {
    /// The variable.
    pub var: Named,
    /// The value (SI).
    pub value: f64,
    /// Its unit, if written with one.
    pub reading: Option<Reading>,
}

/// What an item of a file is.
pub enum ItemKind {
    /// A library component.
    Component(Box<dyn LibraryComponent>),
    /// Another model file, as a subsystem.
    Include(Rc<Document>),
}

/// A component or include of a file.
pub struct Item {
    /// Its name (the instance name in the model).
    pub name: Named,
    /// Its keys and their places (nested keys as `law.coulomb.mu`), for locating errors.
    pub keys: Vec<Named>,
    /// What it is.
    pub kind: ItemKind,
}

/// A model file, read.
pub struct Document {
    /// The model's name.
    pub name: String,
    /// The file.
    pub path: PathBuf,
    /// Components and includes, in the order written.
    pub items: Vec<Item>,
    /// The connections.
    pub connections: Vec<Connection>,
    /// Connectors offered to an including file: (outer name, inner connector).
    pub exposes: Vec<(Named, Named)>,
    /// Initial values.
    pub initial: Vec<Initial>,
    /// The `[simulation]` table and its place, if given.
    pub simulation: Option<(Simulation, Node)>,
    /// The file's `[parameters]`, evaluated.
    pub parameters: Parameters,
}

impl Document {
    /// Sets keys of the `[simulation]` table (from the command line: the outermost setting
    /// wins), each checked as if the file wrote it, at its argument.
    pub fn set_simulation(&mut self, settings: &[Setting]) -> Result<(), Diagnostic> {
        let Some(first) = settings.first() else {
            return Ok(());
        };
        let mut node = match self.simulation.take() {
            Some((_, node)) => node,
            None => Node {
                value: Value::Table(Vec::new()),
                span: first.value.span.clone(),
            },
        };
        for s in settings {
            set_key(
                &mut node,
                std::slice::from_ref(&s.key),
                &s.value,
                &s.value.span,
            )?;
        }
        self.simulation = Some((read_simulation(&node, &self.parameters)?, node));
        Ok(())
    }
}

/// A file read with its includes, and the command-line overrides that name parameters of
/// the built model rather than keys of the file.
pub struct Loaded {
    /// The document.
    pub document: Document,
    /// Overrides to apply to the built model's parameters (full paths).
    pub parameter_overrides: Vec<Override>,
    /// What was read but is not used (an included file's `[simulation]`), each once.
    pub warnings: Vec<Diagnostic>,
}

/// Reads `path` and everything it includes, applying `overrides`.
pub fn load(path: &Path, overrides: Vec<Override>) -> Result<Loaded, Diagnostic> {
    load_str(path, read_model_text(path)?, overrides)
}

/// The text of the model file `path`, read bounded (a regular file of at most
/// `MAX_TEXT_BYTES`, UTF-8), or the error naming the file and, for bad UTF-8, the place.
pub fn read_model_text(path: &Path) -> Result<String, Diagnostic> {
    read_text(path, MAX_TEXT_BYTES).map_err(|e| {
        let message = |why: String| format!("cannot read the model file: {why}");
        match e {
            TextError::TooLarge => Diagnostic::file(path, message(too_much_text())),
            // At the byte, which the message need not repeat.
            TextError::NotUtf8 { line, column } => {
                Diagnostic::file_at(path, (line, column), message("it is not UTF-8 text".into()))
            }
            e => Diagnostic::file(path, message(e.to_string())),
        }
    })
}

fn too_much_text() -> String {
    format!(
        "it is larger than {} MiB, the most text a model file and its includes may total",
        MAX_TEXT_BYTES >> 20
    )
}

/// Reads a model from text (as if from `path`, which names it in messages and anchors its
/// includes), applying `overrides`.
pub fn load_str(path: &Path, text: String, overrides: Vec<Override>) -> Result<Loaded, Diagnostic> {
    if let Some(o) = overrides
        .iter()
        .find(|o| o.path.is_empty() || o.path.iter().any(String::is_empty))
    {
        return Err(Diagnostic::at(
            &o.span,
            format!(
                "'{}' is not a path: name a component and its key, as 'motor.J'",
                o.path.join(".")
            ),
        ));
    }
    if text.len() as u64 > MAX_TEXT_BYTES {
        return Err(Diagnostic::file(
            path,
            format!("cannot read the model file: {}", too_much_text()),
        ));
    }
    let mut reader = Reader {
        stack: vec![std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())],
        text_read: text.len() as u64,
        parts: 0,
        parameter_overrides: Vec::new(),
        warnings: Vec::new(),
    };
    let document = reader.document(path, text, overrides, "")?;
    Ok(Loaded {
        document,
        parameter_overrides: reader.parameter_overrides,
        warnings: reader.warnings,
    })
}

struct Reader {
    /// The files being read, outermost first (for cyclic includes and the include chain of
    /// messages).
    stack: Vec<PathBuf>,
    /// The bytes of text read so far, an included file's every time it is included.
    text_read: u64,
    /// The components and includes read so far, an included file's every time.
    parts: usize,
    parameter_overrides: Vec<Override>,
    warnings: Vec<Diagnostic>,
}

fn de_error(e: DeError, fallback: &Span) -> Diagnostic {
    Diagnostic::at(e.span.as_ref().unwrap_or(fallback), e.message)
}

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn table<'n>(node: &'n Node, what: &str) -> Result<&'n [(Key, Node)], Diagnostic> {
    node.entries().ok_or_else(|| {
        Diagnostic::at(
            &node.span,
            format!("{what} must be a table, not {}", node.value.kind()),
        )
    })
}

fn string(node: &Node, what: &str) -> Result<Named, Diagnostic> {
    match &node.value {
        Value::String(s) => Ok(Named {
            name: s.clone(),
            span: node.span.clone(),
        }),
        v => Err(Diagnostic::at(
            &node.span,
            format!("{what} must be a string, not {}", v.kind()),
        )),
    }
}

/// Checks a number written with a unit against the unit `expected` (`""`: any). `what` owns
/// the key the number was written under (`Inertia 'motor'`), or is the number's subject
/// itself when it has no key (`parameter 'motor.ra.R'`).
pub(crate) fn check_unit(
    reading: &Reading,
    expected: Option<&str>,
    what: &str,
) -> Result<(), Diagnostic> {
    let (_, given) = &reading.unit;
    let text = &reading.text;
    let subject = if reading.key.is_empty() {
        what.to_string()
    } else {
        format!("'{}' of {what}", reading.key)
    };
    let expected = match expected {
        Some("") => return Ok(()),
        Some(u) => u,
        None => {
            return Err(Diagnostic::at(
                &reading.span,
                format!("{subject} takes a plain number: it has no unit to convert '{text}' to"),
            ))
        }
    };
    let want = parse_unit(expected).map_err(|e| Diagnostic::at(&reading.span, e.to_string()))?;
    if want.dimension != given.dimension {
        return Err(Diagnostic::at(
            &reading.span,
            format!(
                "{subject} is in {expected} ({}), but '{text}' is {}",
                want.dimension.describe(),
                given.dimension.describe()
            ),
        ));
    }
    // Angles are pure numbers too, but a percentage is a ratio (a grade's rise over run).
    if reading.unit.0.contains('%') && angle_power(expected) > 0 {
        let ratio = parse_quantity(text).map_or(f64::NAN, |q| q.si);
        let hint = if expected == "rad" {
            let angle = ratio.atan();
            format!(
                ": a {text} grade is atan({}) = {angle:.4} rad; write \"{angle:.4} rad\" or \"{:.3} deg\"",
                number(ratio),
                angle.to_degrees()
            )
        } else {
            String::new()
        };
        return Err(Diagnostic::at(
            &reading.span,
            format!("{subject} is an angle in {expected}, but '{text}' is a ratio{hint}"),
        ));
    }
    Ok(())
}

/// Every key of a table and its place, nested keys joined with dots.
fn key_places(prefix: &str, entries: &[(Key, Node)], out: &mut Vec<Named>) {
    for (k, v) in entries {
        let name = if prefix.is_empty() {
            k.name.clone()
        } else {
            format!("{prefix}.{}", k.name)
        };
        out.push(Named {
            name: name.clone(),
            span: k.span.clone(),
        });
        if let Some(inner) = v.entries() {
            key_places(&name, inner, out);
        }
    }
}

/// Sets `path` (nested keys) in the table `node` to `value`.
fn set_key(node: &mut Node, path: &[String], value: &Node, span: &Span) -> Result<(), Diagnostic> {
    let Value::Table(entries) = &mut node.value else {
        return Err(Diagnostic::at(
            span,
            format!(
                "cannot set '{}' inside {}",
                path.join("."),
                node.value.kind()
            ),
        ));
    };
    let Some((first, rest)) = path.split_first() else {
        return Err(Diagnostic::at(span, "an override needs a key"));
    };
    let at = entries.iter().position(|(k, _)| &k.name == first);
    if rest.is_empty() {
        let key = Key {
            name: first.clone(),
            span: span.clone(),
        };
        match at {
            Some(i) => entries[i] = (key, value.clone()),
            None => entries.push((key, value.clone())),
        }
        return Ok(());
    }
    let i = match at {
        Some(i) => i,
        None => {
            entries.push((
                Key {
                    name: first.clone(),
                    span: span.clone(),
                },
                Node {
                    value: Value::Table(Vec::new()),
                    span: span.clone(),
                },
            ));
            entries.len() - 1
        }
    };
    set_key(&mut entries[i].1, rest, value, span)
}

/// A file's `[expose]`: the connectors it offers an including file, each exposed once.
fn exposes(e: &Node) -> Result<Vec<(Named, Named)>, Diagnostic> {
    let mut exposes: Vec<(Named, Named)> = Vec::new();
    for (key, inner) in table(e, "'expose'")? {
        let name = Named {
            name: key.name.clone(),
            span: key.span.clone(),
        };
        let inner = string(inner, "an exposed connector")?;
        if let Some((first, _)) = exposes.iter().find(|(_, i)| i.name == inner.name) {
            return Err(Diagnostic::at(
                &inner.span,
                format!(
                    "'{}' is exposed twice, as '{}' and as '{}': expose it once and connect to that name",
                    inner.name, first.name, name.name
                ),
            ));
        }
        exposes.push((name, inner));
    }
    Ok(exposes)
}

/// A file's `[initial]`: start values of variables, by name.
fn initials(init: &Node, params: &Parameters) -> Result<Vec<Initial>, Diagnostic> {
    let mut initial = Vec::new();
    for (key, v) in table(init, "'initial'")? {
        let numbers = Numbers::new(params);
        let value: f64 = from_node(v, &numbers).map_err(|e| de_error(e, &v.span))?;
        initial.push(Initial {
            var: Named {
                name: key.name.clone(),
                span: key.span.clone(),
            },
            value,
            reading: numbers.into_readings().pop(),
        });
    }
    Ok(initial)
}

impl Reader {
    /// Counts components and includes, refusing more than [`MAX_PARTS`] at the first key
    /// past the limit.
    fn count_parts<'k>(&mut self, keys: impl Iterator<Item = &'k Key>) -> Result<(), Diagnostic> {
        for key in keys {
            self.parts += 1;
            if self.parts > MAX_PARTS {
                return Err(Diagnostic::at(
                    &key.span,
                    format!(
                        "the model expands to more than {MAX_PARTS} components and includes, the \
                         limit (each included file's parts counted every time it is included): {}",
                        include_chain(&self.stack)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// An override that names no key of a component: from the command line it may name a
    /// parameter of the built model (checked when built); from a file it is an error.
    fn unaddressed(&mut self, o: Override, prefix: &str) -> Result<(), Diagnostic> {
        if !o.may_be_parameter {
            return Err(Diagnostic::at(
                &o.span,
                format!(
                    "'{}' must name a component and its key, as 'motor.J'",
                    o.path.join(".")
                ),
            ));
        }
        self.parameter_overrides.push(Override {
            path: prefixed_path(prefix, &o.path),
            ..o
        });
        Ok(())
    }

    fn document(
        &mut self,
        path: &Path,
        text: String,
        overrides: Vec<Override>,
        prefix: &str,
    ) -> Result<Document, Diagnostic> {
        let source = Arc::new(Source {
            origin: Origin::File(path.to_path_buf()),
            text,
        });
        let root =
            parse(&source, Format::of(path)).map_err(|e| Diagnostic::at(&e.span, e.message))?;
        let entries = table(&root, "a model file")?;
        let mut doc = Document {
            name: path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("model")
                .to_string(),
            path: path.to_path_buf(),
            items: Vec::new(),
            connections: Vec::new(),
            exposes: Vec::new(),
            initial: Vec::new(),
            simulation: None,
            parameters: Parameters::default(),
        };
        if let Some((key, message)) = unknown_key(entries, &TOP_KEYS, "a model file") {
            return Err(Diagnostic::at(&key.span, message));
        }
        if let Some(n) = root.get("name") {
            doc.name = string(n, "'name'")?.name;
        }
        let mut overrides = overrides;
        if let Some(table) = root.get("parameters") {
            // An override of one name sets the parameter of that name (`--set M=1200kg`, an
            // including file's `set = { M = "1200 kg" }`).
            let declared: HashSet<&str> = table.entries().map_or_else(HashSet::new, |e| {
                e.iter().map(|(k, _)| k.name.as_str()).collect()
            });
            let (mine, rest): (Vec<Override>, Vec<Override>) = overrides
                .into_iter()
                .partition(|o| o.path.len() == 1 && declared.contains(o.path[0].as_str()));
            overrides = rest;
            let set: Vec<(String, Node)> = mine
                .into_iter()
                .map(|o| (o.path[0].clone(), o.value))
                .collect();
            doc.parameters = Parameters::read(table, &set)?;
        }
        let includes = match root.get("include") {
            Some(inc) => table(inc, "'include'")?,
            None => &[],
        };
        let components = match root.get("components") {
            Some(comps) => table(comps, "'components'")?,
            None => &[],
        };
        // All counted before any is read, so that a file of too many fails at once.
        self.count_parts(includes.iter().chain(components).map(|(k, _)| k))?;
        let params = &doc.parameters;
        doc.items = self.items(path, includes, components, &mut overrides, prefix, params)?;
        if doc.items.is_empty() {
            return Err(Diagnostic::at(
                &root.span,
                "the model has no components: name them under [components] (`clutchwork list` \
                 prints the types), or include another file",
            ));
        }
        self.unclaimed(path, &doc.items, overrides, prefix)?;
        if let Some(c) = root.get("connections") {
            doc.connections = connections(c)?;
        }
        if let Some(e) = root.get("expose") {
            doc.exposes = exposes(e)?;
        }
        if let Some(init) = root.get("initial") {
            doc.initial = initials(init, &doc.parameters)?;
        }
        if let Some(sim) = root.get("simulation") {
            table(sim, "'simulation'")?;
            doc.simulation = Some((read_simulation(sim, &doc.parameters)?, sim.clone()));
        }
        Ok(doc)
    }

    /// The includes, then the components of a file, each read with the overrides addressed
    /// to it (taken out of `overrides`).
    fn items(
        &mut self,
        path: &Path,
        includes: &[(Key, Node)],
        components: &[(Key, Node)],
        overrides: &mut Vec<Override>,
        prefix: &str,
        params: &Parameters,
    ) -> Result<Vec<Item>, Diagnostic> {
        let mut items = Vec::new();
        for (key, spec) in includes {
            // Addressed to the included file: drop the include's name from the path, and
            // evaluate the value here, where it is written.
            let mut mine = Vec::new();
            for o in take_overrides(overrides, &key.name) {
                match o.path.split_first() {
                    Some((_, rest)) if !rest.is_empty() => mine.push(Override {
                        path: rest.to_vec(),
                        value: resolved(&o.value, params)?,
                        ..o
                    }),
                    _ => self.unaddressed(o, prefix)?,
                }
            }
            items.push(self.include(path, key, spec, mine, prefix, params)?);
        }
        let included: HashSet<&str> = includes.iter().map(|(k, _)| k.name.as_str()).collect();
        for (key, spec) in components {
            if included.contains(key.name.as_str()) {
                return Err(Diagnostic::at(
                    &key.span,
                    format!(
                        "the name '{}' is used twice (by an include and a component)",
                        key.name
                    ),
                ));
            }
            let mine = take_overrides(overrides, &key.name);
            items.push(self.component(key, spec, mine, prefix, params)?);
        }
        Ok(items)
    }

    /// The overrides no item of the file took: a parameter of the built model if they may
    /// be one (checked when built), else an error naming the nearest item.
    fn unclaimed(
        &mut self,
        path: &Path,
        items: &[Item],
        overrides: Vec<Override>,
        prefix: &str,
    ) -> Result<(), Diagnostic> {
        for o in overrides {
            if o.may_be_parameter {
                self.parameter_overrides.push(Override {
                    path: prefixed_path(prefix, &o.path),
                    ..o
                });
                continue;
            }
            let first = &o.path[0];
            let names = items.iter().map(|i| i.name.name.as_str());
            let hint = did_you_mean(first, names).unwrap_or_default();
            let what = if o.path.len() == 1 {
                "parameter, component or include"
            } else {
                "component or include"
            };
            return Err(Diagnostic::at(
                &o.span,
                format!("'{first}' names no {what} of {}{hint}", path.display()),
            ));
        }
        Ok(())
    }

    fn include(
        &mut self,
        including: &Path,
        key: &Key,
        spec: &Node,
        outer: Vec<Override>,
        prefix: &str,
        params: &Parameters,
    ) -> Result<Item, Diagnostic> {
        if !valid_name(&key.name) {
            return Err(invalid_name(key));
        }
        let entries = table(spec, &format!("include '{}'", key.name))?;
        if let Some((k, message)) = unknown_key(entries, &["file", "set"], "an include") {
            return Err(Diagnostic::at(&k.span, message));
        }
        let file_node = spec.get("file").ok_or_else(|| {
            Diagnostic::at(&key.span, format!("include '{}' has no 'file'", key.name))
        })?;
        let file = string(file_node, "'file'")?;
        let dir = including.parent().unwrap_or(Path::new(""));
        let target = dir.join(&file.name);
        // The include's own `set` first, then what the including files and the command line
        // pass down (`outer`): the outermost is applied last, so it wins.
        let mut overrides = Vec::new();
        if let Some(set) = spec.get("set") {
            for (k, v) in table(set, "'set'")? {
                let path: Vec<String> = k.name.split('.').map(String::from).collect();
                if path.iter().any(|p| p.is_empty()) {
                    return Err(Diagnostic::at(
                        &k.span,
                        format!(
                            "'{}' must name a parameter, or a component and a key, as 'M' or \
                             'motor.J'",
                            k.name
                        ),
                    ));
                }
                overrides.push(Override {
                    path,
                    value: resolved(v, params)?,
                    span: k.span.clone(),
                    may_be_parameter: false,
                });
            }
        }
        overrides.extend(outer);
        let canonical = std::fs::canonicalize(&target).map_err(|e| {
            Diagnostic::at(
                &file.span,
                format!("cannot read the included file '{}': {e}", target.display()),
            )
        })?;
        if let Some(i) = self.stack.iter().position(|p| *p == canonical) {
            let mut chain = self.stack[i..].to_vec();
            chain.push(canonical);
            return Err(Diagnostic::at(
                &file.span,
                format!("cyclic include: {}", include_chain(&chain)),
            ));
        }
        let mut chain = self.stack.clone();
        chain.push(canonical.clone());
        if chain.len() > MAX_INCLUDE_DEPTH + 1 {
            return Err(Diagnostic::at(
                &file.span,
                format!(
                    "includes nest more than {MAX_INCLUDE_DEPTH} files deep, the limit: {}",
                    include_chain(&chain)
                ),
            ));
        }
        let text = read_text(&target, MAX_TEXT_BYTES - self.text_read).map_err(|e| {
            let why = match e {
                TextError::TooLarge => format!(
                    "the model's text would pass {} MiB, the most a model file and its includes \
                     may total (each included file counted every time it is included): {}",
                    MAX_TEXT_BYTES >> 20,
                    include_chain(&chain)
                ),
                e => e.to_string(),
            };
            Diagnostic::at(
                &file.span,
                format!(
                    "cannot read the included file '{}': {why}",
                    target.display()
                ),
            )
        })?;
        self.text_read += text.len() as u64;
        self.stack.push(canonical);
        let inner_prefix = prefixed_path(prefix, std::slice::from_ref(&key.name)).join(".");
        let doc = self.document(&target, text, overrides, &inner_prefix);
        self.stack.pop();
        if let Ok(Document {
            simulation: Some((_, node)),
            ..
        }) = &doc
        {
            let unused = Diagnostic::at(
                &node.span,
                format!(
                    "this [simulation] is not used where the file is included (by {}): a run \
                     follows the [simulation] of the file it starts from",
                    including.display()
                ),
            );
            if !self.warnings.contains(&unused) {
                self.warnings.push(unused);
            }
        }
        let mut keys = Vec::new();
        key_places("", entries, &mut keys);
        Ok(Item {
            name: Named {
                name: key.name.clone(),
                span: key.span.clone(),
            },
            keys,
            kind: ItemKind::Include(Rc::new(doc?)),
        })
    }

    fn component(
        &mut self,
        key: &Key,
        spec: &Node,
        overrides: Vec<Override>,
        prefix: &str,
        params: &Parameters,
    ) -> Result<Item, Diagnostic> {
        if !valid_name(&key.name) {
            return Err(invalid_name(key));
        }
        let what = format!("component '{}'", key.name);
        let entries = table(spec, &what)?;
        let type_node = spec.get("type").ok_or_else(|| {
            Diagnostic::at(
                &key.span,
                format!("{what} has no 'type' (`clutchwork list` prints the types)"),
            )
        })?;
        let type_name = string(type_node, "'type'")?;
        let ty = find(&type_name.name).ok_or_else(|| {
            let hint = did_you_mean(&type_name.name, library().iter().map(|t| t.name))
                .unwrap_or_else(|| " (`clutchwork list` prints the types)".into());
            Diagnostic::at(
                &type_name.span,
                format!("unknown component type '{}'{hint}", type_name.name),
            )
        })?;
        let mut rest = Node {
            value: Value::Table(
                entries
                    .iter()
                    .filter(|(k, _)| k.name != "type")
                    .cloned()
                    .collect(),
            ),
            span: spec.span.clone(),
        };
        for o in overrides {
            let inner = &o.path[1..];
            if inner.is_empty() || (o.may_be_parameter && !ty.keys.contains(&inner[0].as_str())) {
                self.unaddressed(o, prefix)?;
                continue;
            }
            set_key(&mut rest, inner, &o.value, &o.span)?;
        }
        let numbers = Numbers::new(params);
        let value = ty
            .read(&rest, &numbers)
            .map_err(|e| de_error(e, &spec.span))?;
        // The units of what it sets: those of the parameters an instance declares.
        let mut scratch = Model::new("scratch");
        let built = value.add_to(&mut scratch.root(), &key.name).is_ok();
        let what = format!("{} '{}'", ty.name, key.name);
        for r in numbers.into_readings() {
            let unit = if built {
                ty.unit_of(&scratch, &key.name, &r.key)
            } else {
                ty.key_unit(&r.key)
            };
            if built || unit.is_some() {
                check_unit(&r, unit, &what)?;
            }
        }
        let mut keys = Vec::new();
        if let Some(e) = rest.entries() {
            key_places("", e, &mut keys);
        }
        Ok(Item {
            name: Named {
                name: key.name.clone(),
                span: key.span.clone(),
            },
            keys,
            kind: ItemKind::Component(value),
        })
    }
}

/// A chain of files, each including the next, by their names (the middle left out of a
/// long one): `a.toml includes b.toml includes c.toml`.
fn include_chain(files: &[PathBuf]) -> String {
    const ENDS: usize = 3;
    let name = |p: &PathBuf| {
        p.file_name()
            .map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into())
    };
    let names: Vec<String> = if files.len() > 2 * ENDS + 1 {
        let skipped = format!("… ({} more)", files.len() - 2 * ENDS);
        files[..ENDS]
            .iter()
            .map(name)
            .chain([skipped])
            .chain(files[files.len() - ENDS..].iter().map(name))
            .collect()
    } else {
        files.iter().map(name).collect()
    };
    names.join(" includes ")
}

fn invalid_name(key: &Key) -> Diagnostic {
    Diagnostic::at(
        &key.span,
        format!(
            "'{}' is not a valid name (use letters, digits and '_', starting with a letter or '_')",
            key.name
        ),
    )
}

fn prefixed_path(prefix: &str, path: &[String]) -> Vec<String> {
    prefix
        .split('.')
        .filter(|p| !p.is_empty())
        .map(String::from)
        .chain(path.iter().cloned())
        .collect()
}

/// Removes the overrides addressed to `name`, returning them.
/// `value`, passed to an included file, with each expression in it evaluated with `params`
/// (those of the file that writes it) and written as a quantity in SI base units, which
/// the included file reads as it would any quantity.
fn resolved(value: &Node, params: &Parameters) -> Result<Node, Diagnostic> {
    let mut out = value.clone();
    let mut todo = vec![&mut out];
    while let Some(node) = todo.pop() {
        match &mut node.value {
            Value::String(text) => match params.evaluate(text) {
                Ok(Written::Expression(m)) => {
                    *text = match m.dimension {
                        Some(d) => format!("{:?} {}", m.si, d.si_unit()),
                        None => format!("{:?}", m.si),
                    };
                }
                Err(e) if e.starts_with("unknown name") => {
                    return Err(Diagnostic::at(&node.span, e));
                }
                // A quantity, or not a number: the included file says what it expected.
                _ => {}
            },
            Value::Array(items) => todo.extend(items.iter_mut()),
            Value::Table(entries) => todo.extend(entries.iter_mut().map(|(_, v)| v)),
            _ => {}
        }
    }
    Ok(out)
}

fn take_overrides(overrides: &mut Vec<Override>, name: &str) -> Vec<Override> {
    let (mine, others): (Vec<Override>, Vec<Override>) =
        overrides.drain(..).partition(|o| o.path[0] == name);
    *overrides = others;
    mine
}

/// `connections` as a table (`"a.x" = "b.y"` or `"a.x" = ["b.y", "c.z"]`) or as an array of
/// pairs (`[["a.x", "b.y"], …]`).
fn connections(node: &Node) -> Result<Vec<Connection>, Diagnostic> {
    let mut out = Vec::new();
    match &node.value {
        Value::Table(entries) => {
            for (k, v) in entries {
                let a = Named {
                    name: k.name.clone(),
                    span: k.span.clone(),
                };
                let others: Vec<&Node> = match &v.value {
                    Value::Array(items) => items.iter().collect(),
                    _ => vec![v],
                };
                if others.is_empty() {
                    return Err(Diagnostic::at(&v.span, "an empty list connects nothing"));
                }
                for b in others {
                    out.push(Connection {
                        a: a.clone(),
                        b: string(b, "a connector")?,
                    });
                }
            }
        }
        Value::Array(pairs) => {
            for p in pairs {
                match &p.value {
                    Value::Array(ends) if ends.len() == 2 => out.push(Connection {
                        a: string(&ends[0], "a connector")?,
                        b: string(&ends[1], "a connector")?,
                    }),
                    _ => {
                        return Err(Diagnostic::at(
                            &p.span,
                            "a connection must be a pair of connectors, as [\"motor.flange\", \"clutch.flange_a\"]",
                        ))
                    }
                }
            }
        }
        v => {
            return Err(Diagnostic::at(
                &node.span,
                format!(
                    "'connections' must be a table or a list of pairs, not {}",
                    v.kind()
                ),
            ))
        }
    }
    // Each pair of ends, in either order, with the first connection that joins them.
    let mut seen: HashMap<(&str, &str), &Connection> = HashMap::new();
    for c in &out {
        let (a, b) = (c.a.name.as_str(), c.b.name.as_str());
        let pair = if a <= b { (a, b) } else { (b, a) };
        if let Some(first) = seen.get(&pair) {
            return Err(Diagnostic::at(
                &c.b.span,
                format!(
                    "'{}' and '{}' are connected twice (first at line {})",
                    c.a.name,
                    c.b.name,
                    first.b.span.line_column().0
                ),
            ));
        }
        seen.insert(pair, c);
    }
    Ok(out)
}
