//! The inputs of an FMU: each signal input of the model that nothing drives is driven by an
//! [`ExternalInput`], whose value the importer sets.

use clutchwork_core::model::Check;
use clutchwork_core::{Component, Domain, ModelError, ParamId, Scope};

use crate::file::build::{build_model, build_system};
use crate::file::{Built, Diagnostic, Loaded};

/// A signal input the importer drives.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenInput {
    /// The input connector it drives (`clutch.engaged`), the FMU variable's name.
    pub connector: String,
    /// The parameter that holds its value (the driving component's `u`).
    pub param: ParamId,
    /// Whether it is a Boolean signal (0 or 1).
    pub boolean: bool,
    /// The driving component's instance name.
    pub instance: String,
}

/// A signal whose value is set from outside the model: `y = u`, `u` a parameter that a
/// session changes as an input ([`clutchwork_solvers::Session::set_input`]). A Boolean one
/// is 0 or 1.
pub struct ExternalInput {
    /// Whether its output is a Boolean signal.
    pub boolean: bool,
}

impl Component for ExternalInput {
    fn type_name(&self) -> &'static str {
        "ExternalInput"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (domain, check) = match self.boolean {
            true => (Domain::Boolean, Check::Within(0.0, 1.0)),
            false => (Domain::Real, Check::Finite),
        };
        let u = s.param("u", 0.0, "1", check)?;
        let y = s.output("y", domain)?;
        s.eq(y, u)
    }
}

/// Builds a loaded file with an [`ExternalInput`] driving each of its undriven signal
/// inputs (the instances named `fmu_input_1`, … or the next free names), in the order of the
/// model's connectors.
pub fn build_with_inputs(loaded: &Loaded) -> Result<(Built, Vec<OpenInput>), Diagnostic> {
    let (mut model, options, places) = build_model(loaded)?;
    let mut inputs = Vec::new();
    let mut k = 0;
    for id in model.undriven_inputs() {
        let connector = model.connectors()[id.0 as usize].clone();
        let boolean = connector.domain == Domain::Boolean;
        let instance = loop {
            k += 1;
            let name = format!("fmu_input_{k}");
            if !model.instances().iter().any(|i| i.path == name) {
                break name;
            }
        };
        let fail = |e: ModelError| {
            Diagnostic::plain(format!(
                "cannot offer '{}' as an input of the FMU: {e}",
                connector.path
            ))
        };
        model
            .add(&instance, ExternalInput { boolean })
            .map_err(fail)?;
        model
            .connect(&format!("{instance}.y"), &connector.path)
            .map_err(fail)?;
        let param = model.param_id(&format!("{instance}.u")).map_err(fail)?;
        inputs.push(OpenInput {
            connector: connector.path,
            param,
            boolean,
            instance,
        });
    }
    Ok((build_system(loaded, model, options, places)?, inputs))
}
