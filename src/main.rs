//! The `clutchwork` command: model files in, simulations, sweeps and figures out.

use std::io::IsTerminal;
use std::process::ExitCode;

use clutchwork::cli::{run, Terminal};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let terminal = Terminal {
        progress: std::io::stdout().is_terminal() && std::io::stderr().is_terminal(),
    };
    let mut stdout = std::io::stdout().lock();
    match run(&args, &mut stdout, terminal) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is_closed_output() => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(1))
        }
    }
}
