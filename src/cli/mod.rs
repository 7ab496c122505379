//! The `clutchwork` command line: `list`, `check`, `simulate`, `sweep` and `figures`.
//!
//! The binary only parses its arguments and prints what [`run`] returns, so every command
//! can be run (and tested) from here.

pub mod args;
mod check;
mod figures;
mod list;
pub mod metric;
mod simulate;
mod sweep;

use std::io::Write;
use std::path::{Path, PathBuf};

use clutchwork_solvers::SimError;

use crate::file::build::Places;
use crate::file::{compile_initial, open, Built, Diagnostic, Override};
use args::Command;

/// What stopped a command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The arguments are wrong.
    #[error("{0}\n(`clutchwork help` prints the usage)")]
    Usage(String),
    /// The model file is wrong, or its run failed.
    #[error("{}", .0.report())]
    Model(#[from] Diagnostic),
    /// An output could not be written.
    #[error("cannot write '{path}': {message}")]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The standard output could not be written (a closed pipe, a full disk).
    #[error("cannot print: {0}")]
    Output(std::io::Error),
    /// The paper's study failed.
    #[error("the paper's study failed: {0}")]
    Study(String),
}

impl CliError {
    /// Whether the reader of the output went away (`clutchwork list | head`): not a failure.
    pub fn is_closed_output(&self) -> bool {
        matches!(self, CliError::Output(e) if e.kind() == std::io::ErrorKind::BrokenPipe)
    }

    /// The process exit status for this error: 2 when the command line is wrong (as parsed,
    /// or an argument the model rejects: a name it does not have, a value out of range),
    /// else 1 (the model file is wrong, a run failed, an output could not be written).
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Model(d) if d.is_argument() => 2,
            _ => 1,
        }
    }
}

/// Whether the process may draw progress bars (stdout and stderr are terminals).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terminal {
    /// Draw progress on stderr.
    pub progress: bool,
}

/// Runs the command line `args` (without the program name), printing to `out`.
pub fn run(args: &[String], out: &mut dyn Write, terminal: Terminal) -> Result<(), CliError> {
    let command = args::parse(args).map_err(CliError::Usage)?;
    match command {
        Command::Help(None) => print(out, &args::usage()),
        Command::Help(Some(c)) => print(out, &args::command_help(&c).unwrap_or_else(args::usage)),
        Command::Version => print(out, args::VERSION),
        Command::List => list::list(out),
        Command::Check {
            file,
            equations,
            until,
            set,
        } => check::check(&file, equations, until, &overrides(&set)?, out),
        Command::Simulate {
            file,
            set,
            out: dir,
            format,
            plot,
        } => simulate::simulate(&file, &overrides(&set)?, &dir, format, &plot, out),
        Command::Sweep {
            file,
            vary,
            metrics,
            set,
            out: dir,
            threads,
        } => sweep::sweep(
            &sweep::Request {
                file: &file,
                vary: &vary,
                metrics: &metrics,
                overrides: overrides(&set)?,
                dir: &dir,
                threads,
            },
            out,
            terminal,
        ),
        Command::Figures { out: dir } => figures::figures(&dir, out),
    }
}

fn print(out: &mut dyn Write, text: &str) -> Result<(), CliError> {
    out.write_all(text.as_bytes()).map_err(CliError::Output)
}

/// `writeln!` to the command's output, as a [`CliError`].
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {
        writeln!($out, $($arg)*).map_err($crate::cli::CliError::Output)
    };
}
pub(crate) use say;

/// The `--set` arguments as overrides.
fn overrides(set: &[String]) -> Result<Vec<Override>, CliError> {
    Ok(set
        .iter()
        .map(|arg| Override::from_argument(arg))
        .collect::<Result<_, _>>()?)
}

/// A value as pretty JSON, with a final newline.
pub(crate) fn json_bytes(value: &impl serde::Serialize) -> Vec<u8> {
    let mut text = serde_json::to_vec_pretty(value).unwrap_or_default();
    text.push(b'\n');
    text
}

/// Reads and builds a model file and compiles its initial mode (so that a fault of the file
/// is reported before one of the other arguments), printing its warnings on stderr.
fn open_model(file: &Path, overrides: &[Override]) -> Result<Built, CliError> {
    let built = open(file, overrides.to_vec())?;
    for w in &built.warnings {
        eprintln!("warning: {}", w.report());
    }
    compile_initial(&built, file)?;
    Ok(built)
}

/// A failed run as a diagnostic: at the part of the file it names, if any.
pub fn run_failed(e: &SimError, places: &Places, file: &Path) -> Diagnostic {
    let span = match e {
        SimError::Model { source, .. } => places.locate(source),
        _ => None,
    };
    Diagnostic::at_or_file(span, file, format!("the simulation failed: {e}"))
}

/// Creates the output directory.
fn create_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes a file into the output directory.
fn write_file(path: &Path, contents: &[u8]) -> Result<(), CliError> {
    std::fs::write(path, contents).map_err(|e| CliError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
