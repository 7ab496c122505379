//! No panic on any wiring of the library: random instances of every type a model file can
//! name (the registry, so that a type added to the library is tried here without a line of
//! this test), with random and invalid settings (NaN, ±∞, negative, 0, extreme, arrays of any
//! length, every friction law), read as a model file reads them and wired at random
//! connectors (or as random drivetrains, so that more of them are complete), either fail with
//! a typed error or build; every model that builds is simulated for a short time (sometimes
//! with a parameter set anew, or another output grid) and either runs or stops with a typed
//! error. Every error has a message. Deterministic (a fixed xorshift seed); should a model
//! panic, the test prints how it was built.

mod support;

use std::fmt::Write as _;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::{Arc, OnceLock};

use clutchwork::components::friction::FrictionLaw;
use clutchwork::components::signals::{BooleanSchedule, Constant, Step};
use clutchwork::file::de::{enum_variants, Numbers};
use clutchwork::file::library::{library, ComponentType};
use clutchwork::file::node::{parse_toml_value, Origin, Source};
use clutchwork::modeling::{Causality, Domain, HybridSystem, Model};
use clutchwork::solvers::{simulate_with, Method, OutputGrid, SimOptions};
use serde_json::Value;
use support::law_base;

/// xorshift64.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next_f64() * n as f64) as usize).min(n - 1)
    }
    fn chance(&mut self, p: f64) -> bool {
        self.next_f64() < p
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
    /// A parameter value: mostly an ordinary positive one; one in eight is invalid for most
    /// parameters (NaN, ±∞, negative, 0), one in twenty extreme.
    fn value(&mut self) -> f64 {
        match self.below(40) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => -self.range(0.1, 10.0),
            4 => 0.0,
            5 => 1e-9,
            6 => 1e9,
            _ => self.range(0.1, 10.0),
        }
    }
    /// A value whose sign is free (speeds, offsets, times): mostly finite of either sign.
    fn signed(&mut self) -> f64 {
        if self.chance(0.1) {
            self.value()
        } else {
            self.range(-5.0, 5.0)
        }
    }
    fn values(&mut self, max_len: usize) -> Vec<f64> {
        let n = self.below(max_len + 1);
        let mut v: Vec<f64> = (0..n).map(|_| self.signed()).collect();
        if self.chance(0.7) {
            v.sort_by(f64::total_cmp);
        }
        v
    }
}

/// A number for a setting whose meaning the test does not know, drawn after its default: a
/// positive default (a mass, a stiffness) gives a parameter-like value (mostly positive,
/// sometimes invalid), any other (a speed, an offset, a start time) one of either sign,
/// sometimes a short time.
fn number(default: f64, rng: &mut Rng) -> f64 {
    if default > 0.0 && rng.chance(0.9) {
        rng.value()
    } else if rng.chance(0.5) {
        rng.signed()
    } else {
        rng.signed() * 0.01
    }
}

/// `v` as a model file writes it (TOML has `nan` and `inf`).
fn toml_number(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

fn toml_numbers(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| toml_number(*v)).collect();
    format!("[{}]", items.join(", "))
}

/// A friction law of any kind: its valid values, each drawn anew one time in three.
fn random_law(rng: &mut Rng) -> String {
    let kinds = enum_variants::<FrictionLaw>();
    let (kind, _) = rng.pick(&kinds);
    let fields: Vec<String> = law_base(kind)
        .into_iter()
        .map(|(key, valid)| {
            let value = match (rng.chance(1.0 / 3.0), valid.starts_with('[')) {
                (false, _) => valid,
                (true, true) => toml_numbers(&rng.values(3)),
                (true, false) => toml_number(rng.value()),
            };
            format!("{key} = {value}")
        })
        .collect();
    format!("{{ {kind} = {{ {} }} }}", fields.join(", "))
}

/// A setting of the shape of `default` (a component's default settings), drawn at random;
/// `None` leaves the key out (its default).
fn random_setting(default: &Value, rng: &mut Rng) -> Option<String> {
    Some(match default {
        // A count (a number of periods, −1 for no end): a small whole number of either sign.
        Value::Number(n) if n.is_i64() => format!("{}", rng.below(6) as i64 - 2),
        Value::Number(n) => toml_number(number(n.as_f64().unwrap_or(0.0), rng)),
        Value::Bool(_) => rng.chance(0.5).to_string(),
        // An optional value (an ideal clutch's capacity).
        Value::Null => return rng.chance(0.5).then(|| toml_number(number(1.0, rng))),
        Value::Array(items) if items.iter().all(Value::is_number) => {
            let values = rng.values(4);
            let scale = if rng.chance(0.5) { 0.01 } else { 1.0 };
            toml_numbers(&values.iter().map(|v| v * scale).collect::<Vec<_>>())
        }
        // A friction law, the one enumeration of the library's settings.
        Value::Object(o) if o.len() == 1 => random_law(rng),
        _ => return None,
    })
}

/// The inline table a model file would write for a random instance of `ty`: every key drawn,
/// or one time in five a few of them, the rest left at their defaults (as a modeller writes
/// the keys that differ; a type whose keys must agree, a battery's table and limits, is then
/// built too).
fn random_table(ty: &ComponentType, rng: &mut Rng) -> String {
    let defaults = ty.default_instance().settings();
    let sparse = rng.chance(0.2);
    let keys: Vec<String> = ty
        .keys
        .iter()
        .filter_map(|key| {
            let default = defaults.get(key)?;
            if sparse && !rng.chance(0.3) {
                return None;
            }
            random_setting(default, rng).map(|v| format!("{key} = {v}"))
        })
        .collect();
    format!("{{ {} }}", keys.join(", "))
}

/// The connectors of the instance `name` itself (not of its parts).
fn own_connectors(m: &Model, name: &str) -> Vec<String> {
    let prefix = format!("{name}.");
    m.connectors()
        .iter()
        .filter_map(|c| c.path.strip_prefix(&prefix))
        .filter(|rest| !rest.contains('.'))
        .map(String::from)
        .collect()
}

/// A type and its own connectors with their domains.
type Shape = (&'static ComponentType, Vec<(String, Domain)>);

/// Each type's shape, from an instance at its defaults.
fn shapes() -> &'static [Shape] {
    static SHAPES: OnceLock<Vec<Shape>> = OnceLock::new();
    SHAPES.get_or_init(|| {
        library()
            .iter()
            .map(|ty| {
                let mut m = Model::new("shape");
                ty.default_instance()
                    .add_to(&mut m.root(), "x")
                    .unwrap_or_else(|e| panic!("{} at its defaults: {e}", ty.name));
                let connectors = own_connectors(&m, "x")
                    .into_iter()
                    .map(|c| {
                        let domain = m.connector(&format!("x.{c}")).unwrap().domain;
                        (c, domain)
                    })
                    .collect();
                (ty, connectors)
            })
            .collect()
    })
}

/// Whether the type has a rotational connector `name`.
fn rotational(connectors: &[(String, Domain)], name: &str) -> bool {
    connectors
        .iter()
        .any(|(c, d)| c == name && *d == Domain::Rotational)
}

/// The types with a rotational `flange_a` and `flange_b`: what a drivetrain chains.
fn two_flange() -> Vec<&'static ComponentType> {
    shapes()
        .iter()
        .filter(|(_, c)| rotational(c, "flange_a") && rotational(c, "flange_b"))
        .map(|(ty, _)| *ty)
        .collect()
}

/// The types that can drive a drivetrain at a rotational `flange` (or `flange_b`): sources,
/// machines, inertias, and what else has one.
fn drivers() -> Vec<&'static ComponentType> {
    shapes()
        .iter()
        .filter(|(_, c)| rotational(c, "flange") || rotational(c, "flange_b"))
        .map(|(ty, _)| *ty)
        .collect()
}

fn find(name: &str) -> &'static ComponentType {
    library()
        .iter()
        .find(|t| t.name == name)
        .unwrap_or_else(|| panic!("no type {name} in the library"))
}

/// Connector names no component has, or that are malformed.
const WRONG_CONNECTORS: &[&str] = &["flange_c", "pin", "x", "", "y.z", "flange_a "];

fn check_message(what: &str, message: &str, model: &str) {
    assert!(
        !message.trim().is_empty(),
        "{what} with an empty message; model:\n{model}"
    );
}

#[derive(Default, Debug)]
struct Tally {
    add_errors: usize,
    connect_errors: usize,
    build_errors: usize,
    run_errors: usize,
    runs: usize,
    events: usize,
    /// The types added without an error at least once.
    added: std::collections::BTreeSet<&'static str>,
}

/// A random model being built, with the log that describes it should anything panic.
struct Builder<'a> {
    m: Model,
    rng: &'a mut Rng,
    tally: &'a mut Tally,
    desc: &'a mut String,
    /// The parts added.
    parts: Vec<String>,
    /// Connectors joined so far.
    connected: Vec<String>,
}

impl Builder<'_> {
    /// Adds a random instance of `ty` as `name`, read from its table as a model file reads
    /// it; whether it was added.
    fn add(&mut self, name: &str, ty: &'static ComponentType) -> bool {
        let table = random_table(ty, self.rng);
        let source = Arc::new(Source {
            origin: Origin::Argument(name.to_string()),
            text: table.clone(),
        });
        let r = parse_toml_value(&source)
            .map_err(|e| e.message)
            .and_then(|node| ty.read(&node, &Numbers::plain()).map_err(|e| e.to_string()))
            .and_then(|c| {
                c.add_to(&mut self.m.root(), name)
                    .map_err(|e| e.to_string())
            });
        let _ = writeln!(self.desc, "add {name:?} {} {table} -> {r:?}", ty.name);
        match r {
            Ok(_) => {
                self.tally.added.insert(ty.name);
                self.parts.push(name.to_string());
                true
            }
            Err(e) => {
                check_message("an add error", &e, self.desc);
                self.tally.add_errors += 1;
                false
            }
        }
    }

    fn connect(&mut self, a: &str, b: &str) {
        let r = self.m.connect(a, b).map_err(|e| e.to_string());
        let _ = writeln!(self.desc, "connect {a:?} {b:?} -> {r:?}");
        match r {
            Ok(()) => self.connected.extend([a.to_string(), b.to_string()]),
            Err(e) => {
                check_message("a connect error", &e, self.desc);
                self.tally.connect_errors += 1;
            }
        }
    }

    /// Every connector of the parts, with its domain and causality.
    fn connectors(&self) -> Vec<(String, Domain, Causality)> {
        let mut all = Vec::new();
        for name in &self.parts {
            for c in own_connectors(&self.m, name) {
                let path = format!("{name}.{c}");
                let info = self
                    .m
                    .connector(&path)
                    .expect("a connector the model lists");
                all.push((path, info.domain, info.causality));
            }
        }
        all
    }

    /// Random parts of any kind, joined at random: half the time as a chain (each part to
    /// the next at a pair of physical connectors of one domain), then at random connectors,
    /// mostly of one domain (signals from an output to an input), sometimes anything,
    /// across domains or to a connector that does not exist.
    fn random(&mut self) {
        let n = 1 + self.rng.below(7);
        for k in 0..n {
            let name = match self.rng.below(40) {
                0 => "bad name".to_string(),
                1 => String::new(),
                2 => "c0".to_string(), // possibly a duplicate
                _ => format!("c{k}"),
            };
            let ty = *self.rng.pick(&library().iter().collect::<Vec<_>>());
            self.add(&name, ty);
        }
        let all = self.connectors();
        if all.is_empty() {
            return;
        }
        if self.rng.chance(0.5) {
            let names = self.parts.clone();
            for w in names.windows(2) {
                let side = |name: &str| {
                    all.iter()
                        .filter(|(p, _, c)| {
                            *c == Causality::Acausal && p.split('.').next() == Some(name)
                        })
                        .collect::<Vec<_>>()
                };
                let (left, right) = (side(&w[0]), side(&w[1]));
                let pairs: Vec<(String, String)> = left
                    .iter()
                    .flat_map(|(a, da, _)| {
                        right
                            .iter()
                            .filter(move |(_, db, _)| db == da)
                            .map(move |(b, _, _)| (a.clone(), b.clone()))
                    })
                    .collect();
                if !pairs.is_empty() {
                    let (a, b) = self.rng.pick(&pairs).clone();
                    self.connect(&a, &b);
                }
            }
        }
        for _ in 0..self.rng.below(2 * n + 2) {
            let (a, domain, causality) = self.rng.pick(&all).clone();
            let b = if self.rng.chance(0.8) {
                let wanted = match causality {
                    Causality::Acausal => Causality::Acausal,
                    Causality::Input => Causality::Output,
                    Causality::Output => Causality::Input,
                };
                let same: Vec<&String> = all
                    .iter()
                    .filter(|(p, d, c)| *d == domain && *p != a && *c == wanted)
                    .map(|(p, _, _)| p)
                    .collect();
                if same.is_empty() {
                    continue;
                }
                self.rng.pick(&same).to_string()
            } else if self.rng.chance(0.7) {
                self.rng.pick(&all).0.clone()
            } else {
                let name = self.rng.pick(&self.parts).clone();
                format!("{name}.{}", self.rng.pick(WRONG_CONNECTORS))
            };
            self.connect(&a, &b);
        }
    }

    /// A drivetrain: a driver (any type with a rotational `flange` or `flange_b`; one with
    /// electrical pins on a voltage source), up to four two-flange elements in series (each
    /// support held by a fixed flange of its own), and an inertia, a fixed flange or nothing at
    /// the end. Settings stay random, so many are still invalid or ill-posed.
    fn drivetrain(&mut self) {
        let driver = *self.rng.pick(&drivers());
        let mut end = None;
        if self.add("driver", driver) {
            let own = own_connectors(&self.m, "driver");
            let has = |c: &str| own.iter().any(|o| o == c);
            end = Some(
                if has("flange_b") {
                    "driver.flange_b"
                } else {
                    "driver.flange"
                }
                .to_string(),
            );
            if has("p") && has("n") {
                self.add("supply", find("VoltageSource"));
                self.add("ground", find("Ground"));
                self.connect("supply.p", "driver.p");
                self.connect("driver.n", "ground.p");
                self.connect("supply.n", "ground.p");
            }
        }
        let chain = two_flange();
        for k in 0..self.rng.below(5) {
            let ty = *self.rng.pick(&chain);
            let name = format!("e{k}");
            if !self.add(&name, ty) {
                continue;
            }
            if let Some(prev) = &end {
                let prev = prev.clone();
                self.connect(&prev, &format!("{name}.flange_a"));
            }
            if own_connectors(&self.m, &name)
                .iter()
                .any(|c| c == "support")
            {
                let support = format!("support{k}");
                if self.add(&support, find("Fixed")) {
                    self.connect(&format!("{name}.support"), &format!("{support}.flange"));
                }
            }
            end = Some(format!("{name}.flange_b"));
        }
        let load = match self.rng.below(3) {
            0 => Some(("Inertia", "load.flange_a")),
            1 => Some(("Fixed", "load.flange")),
            _ => None,
        };
        if let (Some((ty, at)), Some(prev)) = (load, end) {
            if self.add("load", find(ty)) {
                self.connect(&prev, at);
            }
        }
    }

    /// Feeds most open inputs from a source of their own, and a few connected ones (which
    /// makes a signal with two sources).
    fn feed(&mut self) {
        let inputs: Vec<(String, bool)> = self
            .connectors()
            .into_iter()
            .filter(|(_, _, c)| *c == Causality::Input)
            .map(|(p, d, _)| (p, d == Domain::Boolean))
            .collect();
        for (k, (input, boolean)) in inputs.into_iter().enumerate() {
            let open = !self.connected.contains(&input);
            if !self.rng.chance(if open { 0.95 } else { 0.1 }) {
                continue;
            }
            let rng = &mut *self.rng;
            let source = format!("src{k}");
            let added = if boolean {
                let times = vec![rng.range(0.0, 0.05)];
                self.m.add(
                    &source,
                    BooleanSchedule {
                        initial: rng.chance(0.5),
                        times,
                    },
                )
            } else if rng.chance(0.5) {
                self.m.add(
                    &source,
                    Constant {
                        k: rng.range(-2.0, 2.0),
                    },
                )
            } else {
                self.m.add(
                    &source,
                    Step {
                        height: rng.range(-2.0, 2.0),
                        offset: rng.range(-2.0, 2.0),
                        start: rng.range(0.0, 0.05),
                    },
                )
            };
            let r = added
                .and_then(|_| self.m.connect(&format!("{source}.y"), &input))
                .map_err(|e| e.to_string());
            let _ = writeln!(self.desc, "feed {input} from {source} -> {r:?}");
            if let Err(e) = r {
                check_message("a feed error", &e, self.desc);
            }
        }
    }
}

/// Builds, and if it builds simulates, one random model, logging it to `desc`.
fn one_model(rng: &mut Rng, tally: &mut Tally, desc: &mut String) {
    let mut b = Builder {
        m: Model::new("random"),
        rng,
        tally,
        desc,
        parts: Vec::new(),
        connected: Vec::new(),
    };
    if b.rng.chance(0.4) {
        b.drivetrain();
    } else {
        b.random();
    }
    b.feed();
    let Builder {
        m,
        rng,
        tally,
        desc,
        ..
    } = b;
    finish(m, rng, tally, desc)
}

/// Builds the model and, if it builds, simulates it.
fn finish(m: Model, rng: &mut Rng, tally: &mut Tally, desc: &mut String) {
    let sys = match HybridSystem::new(m) {
        Ok(sys) => sys,
        Err(e) => {
            let _ = writeln!(desc, "build: {e}");
            check_message("a build error", &e.to_string(), desc);
            tally.build_errors += 1;
            return;
        }
    };
    let method = *rng.pick(&[Method::Bdf, Method::Esdirk34, Method::TrBdf2]);
    let mut opts = SimOptions::until(0.05).every(0.01).method(method);
    // A budget keeps the stiff random models (1e9 stiffness against 1e-9 inertia) fast.
    opts.max_steps = 3000;
    opts.max_events = 200;
    // Sometimes other output grids, possibly invalid.
    match rng.below(10) {
        0 => opts.output = OutputGrid::EventsOnly,
        1 => opts.output = OutputGrid::Times(rng.values(4).iter().map(|t| t * 0.01).collect()),
        _ => {}
    }
    // Sometimes a parameter set anew for the run, possibly to an invalid value.
    let mut p = sys.model().param_values();
    if !p.is_empty() && rng.chance(0.25) {
        let i = rng.below(p.len());
        p[i] = rng.value();
        let _ = writeln!(desc, "set {} = {}", sys.model().params()[i].path, p[i]);
    }
    let _ = writeln!(desc, "simulate with {method:?}, output {:?}", opts.output);
    match simulate_with(&sys, &p, &opts) {
        Ok(res) => {
            tally.runs += 1;
            tally.events += res.events.len();
            assert!(
                res.time.windows(2).all(|w| w[0] <= w[1]),
                "unordered output times; model:\n{desc}"
            );
            assert!(
                res.columns.iter().all(|c| c.len() == res.time.len()),
                "ragged columns; model:\n{desc}"
            );
        }
        Err(e) => {
            let _ = writeln!(desc, "run: {e}");
            check_message("a simulation error", &e.to_string(), desc);
            tally.run_errors += 1;
        }
    }
}

/// How many random models (about 0.1 ms each with the dev profile).
const MODELS: usize = 3000;

#[test]
fn random_library_models_never_panic() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let mut tally = Tally::default();
    for k in 0..MODELS {
        let mut desc = String::new();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            one_model(&mut rng, &mut tally, &mut desc)
        }));
        if let Err(panic) = outcome {
            eprintln!("model {k} panicked:\n{desc}");
            resume_unwind(panic);
        }
    }
    // Every type of the library was built at least once, so none is only ever rejected.
    let added = std::mem::take(&mut tally.added);
    let missing: Vec<&str> = library()
        .iter()
        .map(|t| t.name)
        .filter(|n| !added.contains(n))
        .collect();
    assert!(missing.is_empty(), "never added: {missing:?}");
    eprintln!("{tally:?}");
    // Every outcome occurs, so neither the errors nor the runs are vacuous.
    assert!(
        tally.add_errors > 0
            && tally.connect_errors > 0
            && tally.build_errors > 0
            && tally.run_errors > 0
            && tally.runs > 0
            && tally.events > 0,
        "{tally:?}"
    );
}

#[test]
fn the_drivetrains_draw_from_the_registry() {
    // What the drivetrains are made of is found from the types' connectors, not listed: the
    // chain has the two-flange elements (friction elements, gears, compliances, sensors), the
    // drivers the machines and sources, and every type of the library is reachable.
    let names = |tys: Vec<&ComponentType>| tys.iter().map(|t| t.name).collect::<Vec<_>>();
    let chain = names(two_flange());
    for ty in [
        "Inertia",
        "Clutch",
        "Brake",
        "IdealGear",
        "SpringDamper",
        "TorqueSensor",
    ] {
        assert!(chain.contains(&ty), "{ty} not in the chain: {chain:?}");
    }
    let drivers = names(drivers());
    for ty in ["DcPmMachine", "TorqueSource", "SpeedSource", "Inertia"] {
        assert!(drivers.contains(&ty), "{ty} not a driver: {drivers:?}");
    }
    assert_eq!(shapes().len(), library().len());
}
