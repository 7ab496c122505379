//! The `clutchwork` command line: `list`, `check`, `simulate`, `sweep`, `fmu` and `figures`.
//!
//! The binary only parses its arguments and prints what [`run`] returns, so every command
//! can be run (and tested) from here.

pub(crate) mod args;
mod check;
mod figures;
mod fmu;
mod list;
mod output;
mod simulate;
mod sweep;

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::file::error::printable;
use crate::file::read::{load, Setting};
use crate::file::{build, compile_initial, Built, Diagnostic, Override};
use args::{Command, LIMIT_OPTIONS};

/// What stopped a command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The arguments are wrong.
    #[error("{}\n(`clutchwork help` prints the usage)", printable(.0))]
    Usage(String),
    /// The model file is wrong, or its run failed.
    #[error("{}", .0.report())]
    Model(#[from] Diagnostic),
    /// An output could not be written.
    #[error("cannot write '{}': {}", printable(&.path.display().to_string()), printable(.message))]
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
        Command::List { ty } => list::list(ty.as_deref(), out),
        Command::Check {
            file,
            equations,
            until,
            set,
            limits,
        } => {
            let built = open_model(&file, &overrides(&set)?, &settings(&limits))?;
            check::check(&file, &built, equations, until, out)
        }
        Command::Simulate {
            file,
            set,
            out: dir,
            format,
            plot,
            units,
            limits,
        } => {
            let built = open_model(&file, &overrides(&set)?, &settings(&limits))?;
            simulate::simulate(&file, &built, &dir, format, &plot, units, out)
        }
        Command::Sweep {
            file,
            vary,
            samples,
            metrics,
            set,
            out: dir,
            limits,
        } => {
            let (overrides, settings) = (overrides(&set)?, settings(&limits));
            let built = open_model(&file, &overrides, &settings)?;
            let request = sweep::Request {
                file: &file,
                vary: &vary,
                metrics: &metrics,
                dir: &dir,
                overrides: &overrides,
                settings: &settings,
                samples,
            };
            sweep::sweep(&request, &built, out, terminal)
        }
        Command::Fmu {
            file,
            out: fmu,
            fmi,
            set,
            library,
        } => fmu::export(&file, fmu, fmi, set, library, out),
        Command::Figures { out: dir } => figures::figures(&dir, out),
    }
}

fn print(out: &mut dyn Write, text: &str) -> Result<(), CliError> {
    out.write_all(text.as_bytes()).map_err(CliError::Output)
}

/// `writeln!` to the command's output, as a [`CliError`], with unprintable characters (of a
/// model's name, a file's) escaped.
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {
        writeln!($out, "{}", $crate::file::error::printable(&format!($($arg)*)))
            .map_err($crate::cli::CliError::Output)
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

/// The limit options as `[simulation]` settings.
fn settings(limits: &[(String, String)]) -> Vec<Setting> {
    limits
        .iter()
        .filter_map(|(option, value)| {
            let (_, key, _) = LIMIT_OPTIONS.iter().find(|(o, ..)| o == option)?;
            Some(Setting::from_option(option, key, value))
        })
        .collect()
}

/// Reads and builds a model file with the command line's overrides and settings, and
/// compiles its initial mode (so that a fault of the file is reported before one of the
/// other arguments), printing its warnings on stderr.
fn open_model(
    file: &Path,
    overrides: &[Override],
    settings: &[Setting],
) -> Result<Built, CliError> {
    let mut loaded = load(file, overrides.to_vec())?;
    loaded.document.set_simulation(settings)?;
    let built = build(&loaded)?;
    warn(&built.warnings);
    compile_initial(&built, file)?;
    Ok(built)
}

/// Prints warnings on stderr.
fn warn(warnings: &[Diagnostic]) {
    for w in warnings {
        eprintln!("warning: {}", w.report());
    }
}

/// Checks a run with `opts` and the parameter values `params` before it starts
/// ([`Built::preflight`]), printing its warnings.
fn preflight(
    built: &Built,
    file: &Path,
    opts: &clutchwork_solvers::SimOptions,
    params: &[f64],
) -> Result<(), CliError> {
    warn(&built.preflight(file, opts, params)?);
    Ok(())
}

/// Prints what a run did that its options did not ask for, at the file's `solver` key if
/// it has one.
fn run_warnings(warnings: &[String], built: &Built, file: &Path) {
    for w in warnings {
        eprintln!("warning: {}", built.run_warning(w, file).report());
    }
}
