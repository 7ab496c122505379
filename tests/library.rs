//! The file keys and the library cannot drift apart: every parameter a registered type
//! declares can be set by its name from a file, every numeric key has a unit, and every
//! unit is one the reader understands.

mod support;

use std::path::Path;

use clutchwork::components::friction::FrictionLaw;
use clutchwork::components::tyre::SlipCurve;
use clutchwork::file::build::build_model;
use clutchwork::file::de::enum_variants;
use clutchwork::file::docs::type_docs;
use clutchwork::file::library::{library, ComponentType};
use clutchwork::file::read::load_str;
use clutchwork::file::units::parse_unit;
use clutchwork::modeling::{Check, Model};
use support::choice_base;

/// `k = v, …` with `name = value` set (replaced or added).
fn keys_with(pairs: &[(String, String)], name: &str, value: f64) -> String {
    pairs
        .iter()
        .filter(|(k, _)| k != name)
        .map(|(k, v)| format!("{k} = {v}"))
        .chain([format!("{name} = {value}")])
        .collect::<Vec<_>>()
        .join(", ")
}

/// The model of a file with the single component `x = { type = T, <keys> }`, or its error
/// as reported.
fn try_build(ty: &ComponentType, keys: &str) -> Result<Model, String> {
    let keys = if keys.is_empty() {
        String::new()
    } else {
        format!(", {keys}")
    };
    let text = format!("[components]\nx = {{ type = \"{}\"{keys} }}\n", ty.name);
    let loaded = load_str(Path::new("drift.toml"), text.clone(), Vec::new())
        .map_err(|e| format!("{text}: {}", e.report()))?;
    build_model(&loaded)
        .map(|built| built.0)
        .map_err(|e| format!("{text}: {}", e.report()))
}

/// [`try_build`]'s model, which must build.
fn build_one(ty: &ComponentType, keys: &str) -> Model {
    try_build(ty, keys).unwrap_or_else(|e| panic!("{e}"))
}

/// The parameters an instance declares itself (not its parts'), with their values.
fn own_params(model: &Model) -> Vec<(String, f64)> {
    model
        .params()
        .iter()
        .filter_map(|p| {
            let name = p.path.strip_prefix("x.")?;
            (!name.contains('.')).then(|| (name.to_string(), p.value))
        })
        .collect()
}

/// A value different from `v` that every check accepts: a quarter more (0.25 for 0), or a
/// fifth less where the parameter's range ends at `v` (a state of charge's 1).
fn other(v: f64, check: Check) -> f64 {
    let more = if v == 0.0 { 0.25 } else { v * 1.25 };
    if check.violation(more).is_none() {
        more
    } else {
        v * 0.8
    }
}

/// A choice key (a friction element's `law`, a tyre's `curve`), one of its kinds and the
/// kind's keys' values.
type Law = (&'static str, String, Vec<(String, String)>);

/// Each way to build the type: its defaults, or for a type with a choice key each kind.
fn variants(ty: &ComponentType) -> Vec<Option<Law>> {
    let kinds = if ty.keys.contains(&"law") {
        ("law", enum_variants::<FrictionLaw>())
    } else if ty.keys.contains(&"curve") {
        ("curve", enum_variants::<SlipCurve>())
    } else {
        return vec![None];
    };
    (kinds.1.iter())
        .map(|(kind, _)| Some((kinds.0, kind.to_string(), choice_base(kinds.0, kind))))
        .collect()
}

fn law_text(key: &str, kind: &str, fields: &str) -> String {
    format!("{key} = {{ {kind} = {{ {fields} }} }}")
}

#[test]
fn every_declared_parameter_is_settable_by_its_name() {
    let mut checked = 0;
    for ty in library() {
        for variant in variants(ty) {
            let base = match &variant {
                None => String::new(),
                Some((key, kind, pairs)) => {
                    let fields: Vec<String> =
                        pairs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                    law_text(key, kind, &fields.join(", "))
                }
            };
            let model = build_one(ty, &base);
            for (name, value) in own_params(&model) {
                let id = model.param_id(&format!("x.{name}")).unwrap();
                let v = other(value, model.params()[id.index()].check);
                let keys = if ty.keys.contains(&name.as_str()) {
                    let own = format!("{name} = {v}");
                    if base.is_empty() {
                        own
                    } else {
                        format!("{base}, {own}")
                    }
                } else if let Some((key, kind, pairs)) = &variant {
                    // A parameter of the friction law or curve: set inside its table.
                    law_text(key, kind, &keys_with(pairs, &name, v))
                } else {
                    panic!("{}: the parameter '{name}' is no key of the file", ty.name)
                };
                let set = own_params(&build_one(ty, &keys))
                    .into_iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, x)| x);
                assert_eq!(set, Some(v), "{}: {keys}", ty.name);
                checked += 1;
            }
        }
    }
    assert!(checked > 80, "{checked} parameters checked");
}

#[test]
fn every_numeric_key_has_a_unit_and_every_unit_parses() {
    for ty in library() {
        let instance = ty.default_instance();
        let mut scratch = Model::new("scratch");
        instance.add_to(&mut scratch.root(), "x").unwrap();
        let settings = instance.settings();
        for key in ty.keys {
            let numeric = match settings.get(key) {
                Some(serde_json::Value::Number(_)) => true,
                Some(serde_json::Value::Array(a)) => a.iter().all(|v| v.is_number()),
                Some(serde_json::Value::Null) => true,
                _ => false,
            };
            if numeric {
                assert!(
                    ty.unit_of(&scratch, "x", key).is_some(),
                    "{}: the key '{key}' has no unit",
                    ty.name
                );
            }
        }
        for (key, unit) in ty.key_units {
            let law_key = ty.keys.contains(&"law") && ["speeds", "values"].contains(key);
            assert!(
                ty.keys.contains(key) || law_key,
                "{}: no key '{key}'",
                ty.name
            );
            assert!(
                scratch.param_id(&format!("x.{key}")).is_err(),
                "{}: '{key}' is a built parameter; its unit comes from the build",
                ty.name
            );
            let u = parse_unit(unit).unwrap_or_else(|e| panic!("{}: {e}", ty.name));
            assert_eq!(u.factor, 1.0, "{}: '{unit}' is not coherent SI", ty.name);
        }
        for p in scratch.params() {
            let u = parse_unit(p.unit).unwrap_or_else(|e| panic!("{}: {e}", p.path));
            assert_eq!(u.factor, 1.0, "{}: '{}' is not coherent SI", p.path, p.unit);
        }
    }
}

#[test]
fn an_optional_key_sets_the_parameter_it_declares_in_its_unit() {
    // IdealClutch's capacity is a parameter only when given: the registered unit is the one
    // the build then declares.
    let ty = library().iter().find(|t| t.name == "IdealClutch").unwrap();
    let model = build_one(ty, "capacity = \"150 N.m\"");
    let p = &model.params()[model.param_id("x.capacity").unwrap().index()];
    assert_eq!((p.value, p.unit), (150.0, "N.m"));
    assert_eq!(ty.key_units, [("capacity", "N.m")]);
}

/// The identifier `text` starts with.
fn first_word(text: &str) -> String {
    text.split(|c: char| !c.is_alphanumeric() && c != '_')
        .next()
        .unwrap_or_default()
        .to_string()
}

/// The names of the types `impl Component for …` in the component library's sources.
fn component_impls() -> Vec<String> {
    let mut names = Vec::new();
    let mut dirs = vec![std::path::PathBuf::from("components/src")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                // (`impl Component for $name` inside a macro's definition names no type.)
                names.extend(
                    text.split("impl Component for ")
                        .skip(1)
                        .map(first_word)
                        .filter(|n| !n.is_empty()),
                );
                // Types a macro declares (`…_block!(/// doc, Name, …)`): the first line of
                // each invocation that is not its doc comment.
                for invocation in text.split("_block!(\n").skip(1) {
                    let line = invocation
                        .lines()
                        .map(str::trim)
                        .find(|l| !l.starts_with("///"))
                        .unwrap_or_default();
                    names.push(first_word(line));
                }
            }
        }
    }
    names.sort();
    names
}

#[test]
fn every_component_of_the_library_is_registered_once_and_reads_back_as_itself() {
    // Every type the library implements is registered (a new one forgotten in
    // src/file/library.rs fails here), under one name each.
    let mut registered: Vec<&str> = library().iter().map(|t| t.name).collect();
    registered.sort();
    assert_eq!(
        registered,
        component_impls(),
        "the registry and the library differ"
    );
    // A file's `type = "…"` with no keys reads the registered type's default (its reader
    // and its default are of one type, which `list` describes).
    for ty in library() {
        let read = build_one(ty, "");
        let mut default = Model::new("m");
        ty.default_instance()
            .add_to(&mut default.root(), "x")
            .unwrap();
        assert_eq!(read.instances()[1].type_name, ty.name);
        assert_eq!(
            format!("{:?}", read.params()),
            format!("{:?}", default.params()),
            "{}",
            ty.name
        );
    }
}

#[test]
fn a_friction_tables_speeds_and_values_are_read_in_their_units() {
    // The table law's speeds and values set no parameter of their own name, so their units
    // are the type's: speeds in rad/s (here written in rpm), a sliding element's in m/s
    // (written in km/h), values the law's (a friction coefficient, a bearing's torque, a
    // support's force).
    let mut checked = 0;
    for ty in library().iter().filter(|t| t.keys.contains(&"law")) {
        let torque = ty.name == "BearingFriction";
        let force = ty.name == "SupportFriction" || ty.name == "MassWithStopAndFriction";
        let sliding = ty.name == "TranslationalBrake" || force;
        let (speeds, speed_unit) = if sliding {
            ("[\"0 km/h\", \"36 km/h\"]", "m/s")
        } else {
            ("[\"0 rpm\", \"60 rpm\"]", "rad/s")
        };
        let values = if torque {
            "[\"2 N.m\", \"1 N.m\"]"
        } else if force {
            "[\"20 N\", \"10 N\"]"
        } else {
            "[0.5, 0.4]"
        };
        let table = |speeds: &str, values: &str| {
            format!("law = {{ table = {{ speeds = {speeds}, values = {values} }} }}")
        };
        try_build(ty, &table(speeds, values)).unwrap_or_else(|e| panic!("{}: {e}", ty.name));
        let e = try_build(ty, &table("[\"0 kg\", \"1 kg\"]", values)).unwrap_err();
        assert!(
            e.contains("'speeds'") && e.contains(speed_unit),
            "{}: {e}",
            ty.name
        );
        let wrong = if torque || force {
            "[0.5, \"1 m\"]"
        } else {
            "[\"0.5 N.m\", 0.4]"
        };
        let e = try_build(ty, &table("[0, 1]", wrong)).unwrap_err();
        assert!(e.contains("'values'"), "{}: {e}", ty.name);
        checked += 1;
    }
    assert_eq!(checked, 7, "the friction elements with a law");
}

#[test]
fn a_renamed_key_still_reads_under_its_old_name() {
    // Limiter's `min`/`max` became MSL's `u_min`/`u_max`: old files and paths keep working.
    let ty = library().iter().find(|t| t.name == "Limiter").unwrap();
    let mut model = build_one(ty, "min = -2, max = 3");
    let value = |m: &Model, path: &str| m.params()[m.param_id(path).unwrap().index()].value;
    assert_eq!(
        (value(&model, "x.u_min"), value(&model, "x.u_max")),
        (-2.0, 3.0)
    );
    model.set_param("x.max", 4.0).unwrap();
    assert_eq!(value(&model, "x.u_max"), 4.0);
}

#[test]
fn a_renamed_type_still_reads_under_its_old_name() {
    // DcSeMachine became DcEeMachine (MSL's DC_ElectricalExcited; "Se" read as series).
    let text = r#"
name = "old"
[components]
motor = { type = "DcSeMachine", r_f = 50 }
ground = { type = "Ground" }
[connections]
"ground.p" = ["motor.p", "motor.n", "motor.fp", "motor.fn"]
"#;
    let built = clutchwork::file::check_text(std::path::Path::new("old.toml"), text.into())
        .unwrap_or_else(|e| panic!("{}", e.report()));
    let model = built.system.model();
    let r_f = model.params()[model.param_id("motor.r_f").unwrap().index()].value;
    assert_eq!(r_f, 50.0);
}

#[test]
fn every_type_and_key_says_what_it_means() {
    // `list TYPE` prints each type's summary and each key's meaning from the doc comments
    // of the library's sources (src/file/docs.rs compiles them in): a type in a new source
    // file, or a key without a doc comment, fails here.
    for ty in library() {
        let docs = type_docs(ty.name).unwrap_or_else(|| panic!("{}: no documentation", ty.name));
        assert!(!docs.summary.is_empty(), "{}: no summary", ty.name);
        for key in ty.keys.iter().filter(|k| !docs.aliases.contains_key(**k)) {
            assert!(
                docs.keys.get(*key).is_some_and(|m| !m.is_empty()),
                "{}: the key '{key}' says nothing",
                ty.name
            );
        }
    }
}
