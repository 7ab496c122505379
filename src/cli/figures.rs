//! `figures`: the paper's study and every figure, as the `in_wheel_clutch_start` example.

use std::io::Write;
use std::path::{Path, PathBuf};

use clutchwork_models::paper::{figures as paper, study::Study};

use super::{create_dir, say, CliError};

/// Runs `figures`: the study, then each figure as CSV, SVG and PNG into `dir`.
pub(crate) fn figures(dir: &Path, out: &mut dyn Write) -> Result<(), CliError> {
    let study = Study::run().map_err(|e| CliError::Study(e.to_string()))?;
    create_dir(dir)?;
    for fig in paper::all(&study) {
        let written = fig.write(dir).map_err(|e| CliError::Write {
            path: PathBuf::from(&e.path),
            message: e.message,
        })?;
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        say!(out, "{}: {}", fig.title, names.join(", "))?;
    }
    Ok(())
}
