//! `figures`: the paper's study and every figure, as the `in_wheel_clutch_start` example.

use std::io::Write;
use std::path::Path;

use clutchwork_models::paper::{figures as paper, study::Study};

use super::output::{check_dir, Staged};
use super::{say, CliError};

/// Runs `figures`: the study, then each figure as CSV, SVG and PNG into `dir`.
pub(crate) fn figures(dir: &Path, out: &mut dyn Write) -> Result<(), CliError> {
    check_dir(dir)?;
    let study = Study::run().map_err(|e| CliError::Study(e.to_string()))?;
    let mut staged = Staged::new(dir)?;
    let mut lines = Vec::new();
    for fig in paper::all(&study) {
        let paths = staged.figure(&fig)?;
        let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
        lines.push(format!("{}: {}", fig.title, names.join(", ")));
    }
    staged.commit()?;
    for line in lines {
        say!(out, "{line}")?;
    }
    Ok(())
}
