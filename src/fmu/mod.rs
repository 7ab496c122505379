//! Functional Mock-up Units: a model file exported for FMI 2.0 or 3.0 Co-Simulation, run by
//! clutchwork's own engine inside the importer (the `clutchwork-fmi` library).
//!
//! An FMU holds `modelDescription.xml`, the shared library (`binaries/linux64/` for FMI 2,
//! `binaries/x86_64-linux/` for FMI 3) and, under `resources/`, the model file with the files
//! it includes and a manifest (`clutchwork.json`) naming it. The FMU reads the model when it
//! is instantiated and builds the same [`Layout`] the description was written from; the
//! layout's token, the description's `guid` or `instantiationToken`, says that they agree.

pub mod describe;
pub mod inputs;
pub mod layout;
mod package;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use inputs::{build_with_inputs, OpenInput};
pub use layout::{Causality, Entry, Kind, Layout, ValueType};
pub use package::export;

/// The FMI version of an FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum FmiVersion {
    /// FMI 2.0.
    #[default]
    V2,
    /// FMI 3.0.
    V3,
}

impl FmiVersion {
    /// The directory under `binaries/` that holds the library for this platform.
    pub fn platform_directory(self) -> &'static str {
        match self {
            FmiVersion::V2 => "linux64",
            FmiVersion::V3 => "x86_64-linux",
        }
    }
}

/// How a model file is exported.
#[derive(Clone, Debug, Default)]
pub struct ExportOptions {
    /// The FMI version.
    pub fmi: FmiVersion,
    /// Settings applied to the model, as `--set` arguments (`motor.J=0.6`).
    pub set: Vec<String>,
    /// The FMU library to package (`libclutchwork_fmi.so`); otherwise
    /// `$CLUTCHWORK_FMI_LIBRARY`, else the one beside the running program.
    pub library: Option<PathBuf>,
}

/// The name of the manifest under `resources/`.
pub const MANIFEST: &str = "clutchwork.json";

/// What an FMU's library needs to know to build its model, in `resources/clutchwork.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The version of clutchwork that exported it.
    pub clutchwork: String,
    /// The FMI version.
    pub fmi: FmiVersion,
    /// The layout's token.
    pub token: String,
    /// The model file, relative to `resources/`.
    pub model: String,
    /// The settings it was exported with, as `--set` arguments.
    pub set: Vec<String>,
}

impl Manifest {
    /// The model file's path under the resources directory `resources`.
    pub fn model_path(&self, resources: &Path) -> PathBuf {
        resources.join(&self.model)
    }
}

/// The name of the FMU's shared library (its `modelIdentifier`): the model's name with every
/// character but ASCII letters, digits and `_` replaced by `_`, and `_` before a leading digit.
pub fn model_identifier(model_name: &str) -> String {
    let mut id: String = model_name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if !id.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        id.insert(0, '_');
    }
    id
}
