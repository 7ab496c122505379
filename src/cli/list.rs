//! `list`: every component type, generated from the library itself: a default instance is
//! built into a scratch model and its connectors, parameters and variables read back.
//! `list TYPE` prints one type in full: besides, each parameter's valid range, the relations
//! between them, the keys that name its parts' parameters, and its modes.

use std::io::Write;

use clutchwork_components::friction::FrictionLaw;
use clutchwork_core::model::connector::Causality;
use clutchwork_core::model::expr::Names;
use clutchwork_core::model::{DiscreteKind, Order};
use clutchwork_core::{Check, Condition, Direction, DiscreteId, Model, ParamId, VarId};

use super::{say, CliError};
use crate::file::de::enum_variants;
use crate::file::docs::type_docs;
use crate::file::error::did_you_mean;
use crate::file::library::{find, library, ComponentType, RENAMED_TYPES};
use crate::file::Diagnostic;

/// A default value as a model file writes it.
fn toml(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => "(none)".into(),
        serde_json::Value::Bool(b) => b.to_string(),
        serde_json::Value::Number(n) => n.to_string(),
        serde_json::Value::String(s) => format!("{s:?}"),
        serde_json::Value::Array(a) => {
            format!("[{}]", a.iter().map(toml).collect::<Vec<_>>().join(", "))
        }
        serde_json::Value::Object(o) => format!(
            "{{ {} }}",
            o.iter()
                .map(|(k, v)| format!("{k} = {}", toml(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn unit(u: Option<&str>) -> String {
    match u {
        Some("") => "  (any unit)".into(),
        Some(u) => format!("  [{u}]"),
        None => String::new(),
    }
}

/// The values a parameter's check lets through.
fn range(check: Check) -> String {
    match check {
        Check::Finite => "any finite number".into(),
        Check::Positive => "> 0".into(),
        Check::NonNegative => ">= 0".into(),
        Check::Negative => "< 0".into(),
        Check::NonZero => "not 0".into(),
        Check::AtLeast(b) => format!(">= {b}"),
        Check::AtMost(b) => format!("<= {b}"),
        Check::Within(lo, hi) => format!("within [{lo}, {hi}]"),
    }
}

/// The instance name types are built under.
const NAME: &str = "x";

/// Runs `list`, or `list TYPE`.
pub(crate) fn list(ty: Option<&str>, out: &mut dyn Write) -> Result<(), CliError> {
    if let Some(name) = ty {
        let ty = find(name).ok_or_else(|| {
            let hint = did_you_mean(name, library().iter().map(|t| t.name)).unwrap_or_default();
            Diagnostic::argument(
                format!("list {name}"),
                format!("no component type '{name}'{hint} (`clutchwork list` prints them)"),
            )
        })?;
        return describe(ty, true, out);
    }
    for ty in library() {
        describe(ty, false, out)?;
    }
    let kinds: Vec<String> = enum_variants::<FrictionLaw>()
        .iter()
        .map(|(name, fields)| format!("{name} = {{ {} }}", fields.join(", ")))
        .collect();
    say!(out, "")?;
    say!(out, "friction laws (the key 'law'): {}", kinds.join("; "))?;
    say!(out, "units: SI numbers, or strings such as \"30 rpm\", \"5 mH\", \"0.5 kg.m2\", \"36 km/h\", \"50 mOhm\", \"15 %\"")
}

/// Prints a type: its connectors, keys and defaults, other parameters and variables, and
/// with `full` the checks, relations, key aliases and modes.
fn describe(ty: &ComponentType, full: bool, out: &mut dyn Write) -> Result<(), CliError> {
    {
        let instance = ty.default_instance();
        let mut scratch = Model::new("list");
        if let Err(e) = instance.add_to(&mut scratch.root(), NAME) {
            say!(
                out,
                "{} ({}): its default does not build: {e}",
                ty.name,
                ty.module
            )?;
            return Ok(());
        }
        say!(out, "{} ({})", ty.name, ty.module)?;
        let docs = type_docs(ty.name);
        if full {
            if let Some(d) = docs {
                say!(out, "  {}", d.summary)?;
            }
            for (before, _) in RENAMED_TYPES.iter().filter(|(_, now)| *now == ty.name) {
                say!(out, "  formerly {before} (files naming it still read)")?;
            }
        }
        let local = |path: &str| -> Option<String> { path.strip_prefix("x.").map(String::from) };
        let connectors: Vec<String> = scratch
            .connectors()
            .iter()
            .filter_map(|c| {
                let name = local(&c.path).filter(|n| !n.contains('.'))?;
                let dir = match c.causality {
                    Causality::Input => " input",
                    Causality::Output => " output",
                    Causality::Acausal => "",
                };
                Some(format!("{name} ({}{dir})", c.domain))
            })
            .collect();
        say!(
            out,
            "  connectors: {}",
            if connectors.is_empty() {
                "none".into()
            } else {
                connectors.join(", ")
            }
        )?;
        let settings = instance.settings();
        if ty.keys.is_empty() {
            say!(out, "  keys: none")?;
        } else {
            say!(out, "  keys (default):")?;
        }
        let aliases = docs.map(|d| &d.aliases);
        for key in ty.keys {
            if aliases.is_some_and(|a| a.contains_key(*key)) {
                continue;
            }
            let default = settings.get(key).map(toml).unwrap_or_default();
            let mut detail = String::new();
            if full {
                if let Ok(id) = scratch.param_id(&format!("{NAME}.{key}")) {
                    let p = &scratch.params()[id.index()];
                    detail = format!("; {}", range(p.check));
                    if let Some(part) = local(&p.path).filter(|part| part != key) {
                        detail.push_str(&format!("; sets {part}"));
                    }
                }
            }
            say!(
                out,
                "    {key} = {default}{}{detail}",
                unit(ty.unit_of(&scratch, NAME, key))
            )?;
            if let Some(meaning) = docs.filter(|_| full).and_then(|d| d.keys.get(*key)) {
                say!(out, "        {meaning}")?;
            }
        }
        if let Some(aliases) = aliases.filter(|a| full && !a.is_empty()) {
            let mut old: Vec<String> = aliases.iter().map(|(a, k)| format!("{a} ({k})")).collect();
            old.sort();
            say!(out, "  old names, still read: {}", old.join(", "))?;
        }
        let others: Vec<String> = scratch
            .params()
            .iter()
            .filter_map(|p| {
                let name = local(&p.path)?;
                (!ty.keys.contains(&name.as_str()))
                    .then(|| format!("{name} = {}{}", p.value, unit(Some(p.unit))))
            })
            .collect();
        if !others.is_empty() {
            say!(
                out,
                "  other parameters (for --set and --vary): {}",
                others.join(", ")
            )?;
        }
        let vars: Vec<String> = scratch
            .vars()
            .iter()
            .filter_map(|v| local(&v.path))
            .collect();
        say!(out, "  variables: {}", vars.join(", "))?;
        if full {
            full_details(&scratch, out)?;
        }
    }
    Ok(())
}

/// The relations between a type's parameters and its modes.
fn full_details(scratch: &Model, out: &mut dyn Write) -> Result<(), CliError> {
    let name = |id: clutchwork_core::ParamId| {
        let path = &scratch.params()[id.index()].path;
        path.strip_prefix("x.").unwrap_or(path).to_string()
    };
    for r in scratch.relations() {
        let order = match r.order {
            Order::AtLeast => ">=",
            Order::AtMost => "<=",
            Order::Below => "<",
        };
        say!(
            out,
            "  relation (checked on every change): {} {order} {}",
            name(r.param),
            name(r.other)
        )?;
    }
    for d in scratch.discretes() {
        if let DiscreteKind::Mode { names, initial } = &d.kind {
            let path = d.path.strip_prefix("x.").unwrap_or(&d.path);
            say!(
                out,
                "  modes (the variable '{path}'): {}; at the start: {}",
                names.join(", "),
                names.get(*initial as usize).map_or("?", String::as_str)
            )?;
        }
    }
    let local = Local(scratch);
    for (_, t) in scratch.transitions() {
        say!(out, "    {}: when {}", t.label, condition(&t.when, &local))?;
    }
    Ok(())
}

/// A scratch model's names without the instance's prefix (`u`, not `x.u`).
struct Local<'m>(&'m Model);

impl Names for Local<'_> {
    fn var_name(&self, v: VarId) -> String {
        strip(self.0.var_name(v))
    }
    fn param_name(&self, p: ParamId) -> String {
        strip(self.0.param_name(p))
    }
    fn discrete_name(&self, d: DiscreteId) -> String {
        strip(self.0.discrete_name(d))
    }
}

fn strip(path: String) -> String {
    path.strip_prefix("x.").map_or(path.clone(), String::from)
}

/// A transition's guard, as `list` prints it: `u - threshold > 0`, `w_rel crosses 0
/// downwards`, joined by `and` / `or`.
fn condition(c: &Condition, names: &dyn Names) -> String {
    let join = |cs: &[Condition], word: &str| {
        let parts: Vec<String> = cs.iter().map(|c| condition(c, names)).collect();
        format!("({})", parts.join(word))
    };
    match c {
        Condition::Holds(e, r) => format!("{} {} 0", e.display(names), r.symbol()),
        Condition::Now(e, r) => format!("{} {} 0 at the instant", e.display(names), r.symbol()),
        Condition::Crosses(e, d) => {
            let way = match d {
                Direction::Rising => "upwards",
                Direction::Falling => "downwards",
            };
            format!("{} crosses 0 {way}", e.display(names))
        }
        Condition::All(cs) => join(cs, " and "),
        Condition::Any(cs) => join(cs, " or "),
    }
}
