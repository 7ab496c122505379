//! `list`: every component type, generated from the library itself: a default instance is
//! built into a scratch model and its connectors, parameters and variables read back.

use std::io::Write;

use clutchwork_components::friction::FrictionLaw;
use clutchwork_core::model::connector::Causality;
use clutchwork_core::Model;

use super::{say, CliError};
use crate::file::de::enum_variants;
use crate::file::library::library;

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

/// Runs `list`.
pub(crate) fn list(out: &mut dyn Write) -> Result<(), CliError> {
    const NAME: &str = "x";
    for ty in library() {
        let instance = ty.default_instance();
        let mut scratch = Model::new("list");
        if let Err(e) = instance.add_to(&mut scratch.root(), NAME) {
            say!(
                out,
                "{} ({}): its default does not build: {e}",
                ty.name,
                ty.module
            )?;
            continue;
        }
        say!(out, "{} ({})", ty.name, ty.module)?;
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
        for key in ty.keys {
            let default = settings.get(key).map(toml).unwrap_or_default();
            say!(
                out,
                "    {key} = {default}{}",
                unit(ty.unit_of(&scratch, NAME, key))
            )?;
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
    }
    let kinds: Vec<String> = enum_variants::<FrictionLaw>()
        .iter()
        .map(|(name, fields)| format!("{name} = {{ {} }}", fields.join(", ")))
        .collect();
    say!(out, "")?;
    say!(out, "friction laws (the key 'law'): {}", kinds.join("; "))?;
    say!(out, "units: SI numbers, or strings such as \"30 rpm\", \"5 mH\", \"0.5 kg.m2\", \"36 km/h\", \"50 mOhm\", \"15 %\"")
}
