//! `clutchwork fmu`: the model file exported as an FMU.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::{say, warn, CliError};
use crate::fmu::{model_identifier, Causality, ExportOptions, FmiVersion};

/// Exports `file` to `fmu` (default: the model's name with `.fmu`, in the current
/// directory) and says what it holds.
pub fn export(
    file: &Path,
    fmu: Option<PathBuf>,
    fmi: FmiVersion,
    set: Vec<String>,
    library: Option<PathBuf>,
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let fmu = match fmu {
        Some(p) => p,
        None => {
            let loaded = crate::file::load(file, Vec::new())?;
            PathBuf::from(format!("{}.fmu", model_identifier(&loaded.document.name)))
        }
    };
    let options = ExportOptions { fmi, set, library };
    let (layout, warnings) = crate::fmu::export(file, &fmu, &options)?;
    warn(&warnings);
    let count = |c: Causality| layout.entries.iter().filter(|e| e.causality == c).count();
    say!(
        out,
        "wrote {} (FMI {}, Co-Simulation): {} parameters, {} inputs, {} outputs, {} more variables readable",
        fmu.display(),
        match fmi {
            FmiVersion::V2 => "2.0",
            FmiVersion::V3 => "3.0",
        },
        count(Causality::Parameter),
        count(Causality::Input),
        count(Causality::Output),
        count(Causality::Local)
    )
}
