//! The variables an FMU offers and their value references, from a built model alone: the
//! exporter and the FMU compute the same layout from the same file.

use std::collections::HashSet;

use clutchwork_core::{DiscreteId, ParamId, VarId};

use super::inputs::OpenInput;
use crate::file::Built;

/// What a value reference reads or sets.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    /// The independent variable (FMI 3 only).
    Time,
    /// A parameter of the model file's `[parameters]`, in SI: setting it rebuilds the model.
    FileParameter(String),
    /// A parameter of a component.
    Parameter(ParamId),
    /// An undriven signal input, the parameter of the [`super::inputs::ExternalInput`] that
    /// drives it.
    Input(ParamId),
    /// A variable (an output, if the file records it).
    Variable(VarId),
    /// A component's mode, as the index of its name.
    Mode(DiscreteId),
}

/// The FMI causality of an entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set before initialisation; a component's also between steps (tunable), a file's not.
    Parameter,
    /// Set by the importer at any time: a change is an event at the current time.
    Input,
    /// Recorded by the model file: what the importer reads.
    Output,
    /// Readable, not offered as an output.
    Local,
    /// Time.
    Independent,
}

/// The type of an entry's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ValueType {
    /// `fmi2Real`, `fmi3Float64`.
    Real,
    /// `fmi2Integer`, `fmi3Int32`.
    Integer,
    /// `fmi2Boolean`, `fmi3Boolean` (a Boolean input).
    Boolean,
}

/// One variable of the FMU.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Its name.
    pub name: String,
    /// What it reads or sets.
    pub kind: Kind,
    /// Its causality.
    pub causality: Causality,
    /// Its type.
    pub value_type: ValueType,
    /// Its unit, if it has one.
    pub unit: Option<String>,
    /// Its start value (parameters and inputs only).
    pub start: Option<f64>,
    /// What it is, in words.
    pub description: String,
}

/// The FMU's variables: entry `k` has value reference `k`. Value reference 0 is time, which
/// an FMI 2 description leaves out.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The entries, by value reference.
    pub entries: Vec<Entry>,
}

impl Layout {
    /// The layout of `built` with the `inputs` that drive its undriven signal inputs: time,
    /// the file's parameters, the components' parameters, the inputs, every variable (the
    /// recorded ones as outputs), every mode; not the inputs' own parameters and variables.
    /// A name met twice (an input and its connector's signal, a mode and an observed
    /// variable of one name) is offered once, the first time.
    pub fn of(built: &Built, inputs: &[OpenInput]) -> Layout {
        let model = built.system.model();
        let plumbing = |owner| {
            let path = model.instance_path(owner);
            inputs.iter().any(|i| i.instance == path)
        };
        let mut entries = vec![Entry {
            name: "time".into(),
            kind: Kind::Time,
            causality: Causality::Independent,
            value_type: ValueType::Real,
            unit: Some("s".into()),
            start: None,
            description: "time".into(),
        }];
        for name in built.parameters.names() {
            let Some(measure) = built.parameters.get(name) else {
                continue;
            };
            entries.push(Entry {
                name: name.to_string(),
                kind: Kind::FileParameter(name.to_string()),
                causality: Causality::Parameter,
                value_type: ValueType::Real,
                unit: measure.dimension.map(|d| d.si_unit()).and_then(unit),
                start: Some(measure.si),
                description: "a parameter of the model file (setting it rebuilds the model)".into(),
            });
        }
        for (k, p) in model.params().iter().enumerate() {
            if plumbing(p.owner) {
                continue;
            }
            entries.push(Entry {
                name: p.path.clone(),
                kind: Kind::Parameter(ParamId(k as u32)),
                causality: Causality::Parameter,
                value_type: ValueType::Real,
                unit: unit(p.unit.to_string()),
                start: Some(p.value),
                description: format!("a parameter of {}", model.instance_path(p.owner)),
            });
        }
        for input in inputs {
            entries.push(Entry {
                name: input.connector.clone(),
                kind: Kind::Input(input.param),
                causality: Causality::Input,
                value_type: if input.boolean {
                    ValueType::Boolean
                } else {
                    ValueType::Real
                },
                unit: None,
                start: Some(0.0),
                description: "a signal input of the model that nothing in it drives".into(),
            });
        }
        let recorded: HashSet<&str> = built.options.record.iter().map(String::as_str).collect();
        for (k, v) in model.vars().iter().enumerate() {
            if plumbing(v.owner) {
                continue;
            }
            let output = recorded.is_empty() || recorded.contains(v.path.as_str());
            entries.push(Entry {
                name: v.path.clone(),
                kind: Kind::Variable(VarId(k as u32)),
                causality: if output {
                    Causality::Output
                } else {
                    Causality::Local
                },
                value_type: ValueType::Real,
                unit: unit(v.unit.to_string()),
                start: None,
                description: format!("{:?} variable of {}", v.kind, model.instance_path(v.owner))
                    .to_lowercase(),
            });
        }
        for (k, d) in model.discretes().iter().enumerate() {
            let clutchwork_core::model::DiscreteKind::Mode { names, .. } = &d.kind else {
                continue;
            };
            let values: Vec<String> = (names.iter().enumerate())
                .map(|(i, n)| format!("{i} {n}"))
                .collect();
            entries.push(Entry {
                name: d.path.clone(),
                kind: Kind::Mode(DiscreteId(k as u32)),
                causality: Causality::Local,
                value_type: ValueType::Integer,
                unit: None,
                start: None,
                description: format!(
                    "the mode of {}: {}",
                    model.instance_path(d.owner),
                    values.join(", ")
                ),
            });
        }
        let mut seen = HashSet::new();
        entries.retain(|e| seen.insert(e.name.clone()));
        Layout { entries }
    }

    /// The entry of value reference `vr`.
    pub fn get(&self, vr: u32) -> Option<&Entry> {
        self.entries.get(vr as usize)
    }

    /// The entries with their value references, time first.
    pub fn iter(&self) -> impl Iterator<Item = (u32, &Entry)> {
        self.entries.iter().enumerate().map(|(k, e)| (k as u32, e))
    }

    /// A token that identifies this layout (FMI's `guid`, `instantiationToken`): a 128-bit
    /// FNV-1a hash of clutchwork's version and every entry's name, kind and causality,
    /// written as a GUID. An FMU refuses a description whose token is not its model's.
    pub fn token(&self) -> String {
        let mut text = format!("clutchwork {}\n", env!("CARGO_PKG_VERSION"));
        for (vr, e) in self.iter() {
            text.push_str(&format!(
                "{vr} {} {:?} {:?} {:?}\n",
                e.name, e.kind, e.causality, e.value_type
            ));
        }
        let h = fnv1a_128(text.as_bytes());
        let hex = format!("{h:032x}");
        format!(
            "{{{}-{}-{}-{}-{}}}",
            &hex[0..8],
            &hex[8..12],
            &hex[12..16],
            &hex[16..20],
            &hex[20..32]
        )
    }
}

/// A unit worth declaring: not a pure number.
fn unit(u: String) -> Option<String> {
    (!u.is_empty() && u != "1").then_some(u)
}

fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013b;
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ b as u128).wrapping_mul(PRIME))
}
