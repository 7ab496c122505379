//! `modelDescription.xml` for FMI 2.0 and 3.0 Co-Simulation, from a [`Layout`].

use std::collections::BTreeSet;
use std::io;

use quick_xml::events::{BytesDecl, Event};
use quick_xml::Writer;

use super::layout::{Causality, Entry, Kind, Layout, ValueType};
use super::FmiVersion;

/// What the description says beyond the variables.
pub struct About<'a> {
    /// The model's name.
    pub model_name: &'a str,
    /// The shared library's name, without its extension.
    pub model_identifier: &'a str,
    /// The layout's token.
    pub token: &'a str,
    /// The model file's start and stop times, tolerance and output interval.
    pub start: f64,
    pub stop: f64,
    pub tolerance: f64,
    pub step: Option<f64>,
}

/// The log categories an FMU of clutchwork logs under.
pub const LOG_CATEGORIES: [(&str, &str); 2] = [
    (
        "logEvents",
        "each event: its time, kind, mode changes and the energy it lost",
    ),
    ("logStatusError", "errors"),
];

/// The description of `layout` for `fmi`.
pub fn model_description(layout: &Layout, about: &About, fmi: FmiVersion) -> String {
    write(layout, about, fmi).expect("writing XML into memory cannot fail")
}

fn write(layout: &Layout, about: &About, fmi: FmiVersion) -> io::Result<String> {
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let tool = format!("clutchwork {}", env!("CARGO_PKG_VERSION"));
    let convention = if layout.entries.iter().all(|e| structured(&e.name)) {
        "structured"
    } else {
        "flat"
    };
    let (version, token_key) = match fmi {
        FmiVersion::V2 => ("2.0", "guid"),
        FmiVersion::V3 => ("3.0", "instantiationToken"),
    };
    let mut root = vec![
        ("fmiVersion", version),
        ("modelName", about.model_name),
        (token_key, about.token),
        ("generationTool", tool.as_str()),
        ("variableNamingConvention", convention),
    ];
    if fmi == FmiVersion::V2 {
        root.push(("numberOfEventIndicators", "0"));
    }
    let entries: Vec<(u32, &Entry)> = layout
        .iter()
        .filter(|(_, e)| fmi == FmiVersion::V3 || e.causality != Causality::Independent)
        .collect();
    w.create_element("fmiModelDescription")
        .with_attributes(root)
        .write_inner_content(|w| -> io::Result<()> {
            let mut cs = vec![
                ("modelIdentifier", about.model_identifier),
                ("canHandleVariableCommunicationStepSize", "true"),
            ];
            cs.extend(match fmi {
                FmiVersion::V2 => [
                    ("canGetAndSetFMUstate", "false"),
                    ("canSerializeFMUstate", "false"),
                ],
                FmiVersion::V3 => [
                    ("canGetAndSetFMUState", "false"),
                    ("canSerializeFMUState", "false"),
                ],
            });
            if fmi == FmiVersion::V3 {
                cs.extend([
                    ("hasEventMode", "false"),
                    ("providesIntermediateUpdate", "false"),
                    ("mightReturnEarlyFromDoStep", "false"),
                ]);
            }
            w.create_element("CoSimulation")
                .with_attributes(cs)
                .write_empty()?;
            let units: BTreeSet<&str> = entries
                .iter()
                .filter_map(|(_, e)| e.unit.as_deref())
                .collect();
            if !units.is_empty() {
                w.create_element("UnitDefinitions")
                    .write_inner_content(|w| -> io::Result<()> {
                        for u in &units {
                            w.create_element("Unit")
                                .with_attribute(("name", *u))
                                .write_empty()?;
                        }
                        Ok(())
                    })?;
            }
            w.create_element("LogCategories")
                .write_inner_content(|w| -> io::Result<()> {
                    for (name, description) in LOG_CATEGORIES {
                        w.create_element("Category")
                            .with_attributes([("name", name), ("description", description)])
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            let (start, stop, tolerance) = (
                number(about.start),
                number(about.stop),
                number(about.tolerance),
            );
            let mut experiment = vec![
                ("startTime", start.as_str()),
                ("stopTime", stop.as_str()),
                ("tolerance", tolerance.as_str()),
            ];
            let step = about.step.map(number);
            if let Some(step) = &step {
                experiment.push(("stepSize", step.as_str()));
            }
            w.create_element("DefaultExperiment")
                .with_attributes(experiment)
                .write_empty()?;
            w.create_element("ModelVariables")
                .write_inner_content(|w| -> io::Result<()> {
                    for (vr, e) in &entries {
                        match fmi {
                            FmiVersion::V2 => variable_2(w, *vr, e)?,
                            FmiVersion::V3 => variable_3(w, *vr, e)?,
                        }
                    }
                    Ok(())
                })?;
            let outputs: Vec<(usize, u32)> = (entries.iter().enumerate())
                .filter(|(_, (_, e))| e.causality == Causality::Output)
                .map(|(index, (vr, _))| (index + 1, *vr))
                .collect();
            w.create_element("ModelStructure")
                .write_inner_content(|w| -> io::Result<()> {
                    match fmi {
                        FmiVersion::V2 => {
                            for list in ["Outputs", "InitialUnknowns"] {
                                if outputs.is_empty() {
                                    continue;
                                }
                                w.create_element(list).write_inner_content(
                                    |w| -> io::Result<()> {
                                        for (index, _) in &outputs {
                                            w.create_element("Unknown")
                                                .with_attribute((
                                                    "index",
                                                    index.to_string().as_str(),
                                                ))
                                                .write_empty()?;
                                        }
                                        Ok(())
                                    },
                                )?;
                            }
                        }
                        FmiVersion::V3 => {
                            for element in ["Output", "InitialUnknown"] {
                                for (_, vr) in &outputs {
                                    w.create_element(element)
                                        .with_attribute(("valueReference", vr.to_string().as_str()))
                                        .write_empty()?;
                                }
                            }
                        }
                    }
                    Ok(())
                })?;
            Ok(())
        })?;
    Ok(String::from_utf8(w.into_inner()).expect("the writer wrote UTF-8"))
}

/// The attributes every variable has, in FMI 2's words.
fn attributes(vr: u32, e: &Entry) -> Vec<(&'static str, String)> {
    let (causality, variability) = match (e.causality, e.value_type) {
        // A component parameter changes during a run as an input does; a file parameter's
        // change builds the model again.
        (Causality::Parameter, _) if matches!(e.kind, Kind::Parameter(_)) => {
            ("parameter", "tunable")
        }
        (Causality::Parameter, _) => ("parameter", "fixed"),
        (Causality::Input, ValueType::Real) => ("input", "continuous"),
        (Causality::Input, _) => ("input", "discrete"),
        (Causality::Independent, _) => ("independent", "continuous"),
        (Causality::Output, ValueType::Real) => ("output", "continuous"),
        (Causality::Local, ValueType::Real) => ("local", "continuous"),
        (Causality::Output, _) => ("output", "discrete"),
        (Causality::Local, _) => ("local", "discrete"),
    };
    let mut a = vec![
        ("name", e.name.clone()),
        ("valueReference", vr.to_string()),
        ("causality", causality.to_string()),
        ("variability", variability.to_string()),
    ];
    match e.causality {
        Causality::Parameter => a.push(("initial", "exact".into())),
        Causality::Output | Causality::Local => a.push(("initial", "calculated".into())),
        Causality::Independent | Causality::Input => {}
    }
    a.push(("description", e.description.clone()));
    a
}

fn variable_2(w: &mut Writer<Vec<u8>>, vr: u32, e: &Entry) -> io::Result<()> {
    let attributes = attributes(vr, e);
    w.create_element("ScalarVariable")
        .with_attributes(attributes.iter().map(|(k, v)| (*k, v.as_str())))
        .write_inner_content(|w| -> io::Result<()> {
            let element = match e.value_type {
                ValueType::Real => "Real",
                ValueType::Integer => "Integer",
                ValueType::Boolean => "Boolean",
            };
            let mut typed = Vec::new();
            if let Some(s) = e.start {
                typed.push(("start", start(e, s)));
            }
            if let Some(u) = &e.unit {
                typed.push(("unit", u.clone()));
            }
            w.create_element(element)
                .with_attributes(typed.iter().map(|(k, v)| (*k, v.as_str())))
                .write_empty()?;
            Ok(())
        })?;
    Ok(())
}

fn variable_3(w: &mut Writer<Vec<u8>>, vr: u32, e: &Entry) -> io::Result<()> {
    let mut attributes = attributes(vr, e);
    if let Some(s) = e.start {
        attributes.push(("start", start(e, s)));
    }
    if let Some(u) = &e.unit {
        attributes.push(("unit", u.clone()));
    }
    let element = match e.value_type {
        ValueType::Real => "Float64",
        ValueType::Integer => "Int32",
        ValueType::Boolean => "Boolean",
    };
    w.create_element(element)
        .with_attributes(attributes.iter().map(|(k, v)| (*k, v.as_str())))
        .write_empty()?;
    Ok(())
}

/// A start value as the description writes it: a Boolean's as `true` or `false`.
fn start(e: &Entry, value: f64) -> String {
    match e.value_type {
        ValueType::Boolean => (value != 0.0).to_string(),
        _ => number(value),
    }
}

/// A number as the description writes it: the shortest text that reads back the same.
fn number(x: f64) -> String {
    format!("{x:?}")
}

/// Whether `name` follows FMI's structured naming convention as clutchwork's paths do:
/// identifiers joined by dots.
fn structured(name: &str) -> bool {
    name.split('.').all(|part| {
        let mut chars = part.chars();
        chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
    })
}
