//! The `clutchwork` command: model files in, simulations, sweeps and figures out.

use std::io::IsTerminal;
use std::process::ExitCode;

use clutchwork::cli::{run, CliError, Terminal};

/// The stack of the thread that runs the command. Building and compiling a model recurse
/// over its structure; the reader caps a model at 50,000 components and includes
/// (`clutchwork::file::read::MAX_PARTS`), and a chain that large needs more than the main
/// thread's usual 8 MiB. The memory is reserved, and used only as deep as a model needs.
const STACK_BYTES: usize = 512 << 20;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let terminal = Terminal {
        progress: std::io::stdout().is_terminal() && std::io::stderr().is_terminal(),
    };
    let command = move || {
        let mut stdout = std::io::stdout().lock();
        run(&args, &mut stdout, terminal)
    };
    // On a thread of its own, with a larger stack; where one cannot be made, on this one.
    let outcome = match std::thread::Builder::new()
        .name("clutchwork".into())
        .stack_size(STACK_BYTES)
        .spawn(command.clone())
    {
        Ok(thread) => thread
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
        Err(_) => command(),
    };
    exit(outcome)
}

fn exit(outcome: Result<(), CliError>) -> ExitCode {
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is_closed_output() => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(1))
        }
    }
}
