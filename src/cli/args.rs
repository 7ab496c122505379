//! The command line's arguments, parsed by hand (a handful of commands and options).

use std::path::PathBuf;

use super::sweep::{Design, Sampling};

/// Each command: its name, its synopsis, what it does and its options.
const COMMANDS: [(&str, &str, &str, &str); 6] = [
    (
        "list",
        "clutchwork list [TYPE]",
        "every component type with its connectors, keys, units and defaults; or one in full:
                       valid ranges, relations, modes",
        "",
    ),
    (
        "check",
        "clutchwork check FILE [--equations] [--until T] [--set PATH=VALUE]...",
        "read, build and check the structure of every mode a run reaches",
        "  --equations        print each mode's flattened equations and block order
  --until T          find the modes by a run to T s (default: the file's stop time)
  --set PATH=VALUE   change a key or a parameter first (see `clutchwork help simulate`)
",
    ),
    (
        "simulate",
        "clutchwork simulate FILE [--set PATH=VALUE]... [--out DIR] [--format csv|json]
                          [--plot VAR,VAR;VAR...] [--units]",
        "run the file's [simulation]; write results, a JSON summary and plots",
        "  --set PATH=VALUE   one of the file's [parameters] (w_idle=45rpm), a component's key
                     (motor.J=0.6, clutch.capacity=\"150 N.m\") or a parameter of the
                     built model (motor.ra.R=0.06); repeatable
  --out DIR          the output directory (default: out)
  --format csv|json  results.csv (Modelica-style, the default) or results.json
  --units            each variable's unit in results.csv's header (\"motor.rotor.w (rpm)\")
  --plot A,B;C       plot against time (plot.svg, plot.png, plot.csv): variables joined
                     by ',' share a panel, ';' or another --plot starts the next
",
    ),
    (
        "sweep",
        "clutchwork sweep FILE --vary PATH=START:STOP:STEP... [--metric EXPR]... [--set PATH=VALUE]...
                       [--out DIR] [--threads N]",
        "run once per value of a parameter (or point of a grid), in parallel; write the metrics",
        "  --vary PATH=START:STOP:STEP
                     one of the file's [parameters] (everything computed from it follows),
                     e.g. w_idle=0:60:0.5rpm, or a parameter of the built model (built once),
                     e.g. motor.rotor.w0=0:12:0.1 or clutch.capacity=\"50:150:10 N.m\";
                     several --vary run every point of their grid
  --samples N        N runs drawn within each --vary PATH=START:STOP instead of a grid
  --design lhs|random  a Latin hypercube (the default) or independent uniform draws
  --seed S           the seed of the draws (default 1): the same seed, the same runs
  --metric EXPR      e.g. max(abs(motor.la.i)), final(wheel.flange_a.w), time_above(x, 1);
                     repeatable (default: final() of each recorded variable)
  --set PATH=VALUE   change a key or a parameter first (see `clutchwork help simulate`)
  --out DIR          the output directory (default: out)
",
    ),
    (
        "fmu",
        "clutchwork fmu FILE [--out NAME.fmu] [--fmi 2|3] [--set PATH=VALUE]... [--library PATH]",
        "export the model as an FMU for Co-Simulation (FMI 2.0 or 3.0) that runs clutchwork inside",
        "  --out NAME.fmu     the FMU to write (default: the model's name, .fmu)
  --fmi 2|3          the FMI version (default 2)
  --set PATH=VALUE   change a key or a parameter first (see `clutchwork help simulate`)
  --library PATH     the FMU library to package (default: $CLUTCHWORK_FMI_LIBRARY, else
                     libclutchwork_fmi.so beside this program; build it with
                     `cargo build --release -p clutchwork-fmi`)
",
    ),
    (
        "figures",
        "clutchwork figures [--out DIR]",
        "the paper's figures (the in_wheel_clutch_start example's study)",
        "  --out DIR          the output directory (default: out)
",
    ),
];

/// The options that set the tolerances or a limit of the run, each the `[simulation]` key of
/// its name over the file's: (option, key, what it sets). `--threads` is `sweep`'s only.
pub const LIMIT_OPTIONS: [(&str, &str, &str); 9] = [
    ("--rtol", "rtol", "the relative tolerance of the integrator"),
    ("--atol", "atol", "its absolute tolerance"),
    (
        "--max-values",
        "max_values",
        "the output budget: the most values (samples x variables) a run records",
    ),
    (
        "--max-steps",
        "max_steps",
        "the most integration steps of a run",
    ),
    ("--max-events", "max_events", "the most events of a run"),
    (
        "--max-event-iterations",
        "max_event_iterations",
        "the most event-iteration passes at one instant",
    ),
    (
        "--zeno-events",
        "zeno_events",
        "more events than this within the Zeno window stop a run",
    ),
    ("--zeno-window", "zeno_window", "that window (s)"),
    (
        "--threads",
        "threads",
        "worker threads (default: one per core)",
    ),
];

/// The help of the limit options, with their defaults.
fn limits_help(command: &str) -> String {
    let defaults = crate::file::read::Simulation::default();
    let mut text = String::new();
    for (option, key, what) in LIMIT_OPTIONS {
        if !takes_limit(command, option) {
            continue;
        }
        let default = match key {
            "max_values" => Some(defaults.max_values),
            "max_steps" => Some(defaults.max_steps),
            "max_events" => Some(defaults.max_events),
            "max_event_iterations" => Some(defaults.max_event_iterations),
            "zeno_events" => Some(defaults.zeno_events),
            "zeno_window" => Some(defaults.zeno_window),
            _ => None,
        };
        let default = default.map_or(String::new(), |d| {
            format!(" (default {})", clutchwork_core::model::error::number(d))
        });
        let value = match key {
            "zeno_window" => "T",
            "rtol" | "atol" => "TOL",
            _ => "N",
        };
        text.push_str(&format!(
            "  {option} {value}\n                     {what}{default}\n"
        ));
    }
    text.push_str(
        "each sets the [simulation] key of its name (--max-values: max_values), over the file's\n",
    );
    text
}

/// The limits' help if `command` takes them.
fn limits_help_of(command: &str) -> String {
    if takes_limit(command, "--max-steps") {
        limits_help(command)
    } else {
        String::new()
    }
}

/// Whether `command` takes the limit option `option`.
fn takes_limit(command: &str, option: &str) -> bool {
    matches!(command, "check" | "simulate" | "sweep")
        && LIMIT_OPTIONS.iter().any(|(o, ..)| *o == option)
        && (option != "--threads" || command == "sweep")
}

/// The usage text of every command.
pub fn usage() -> String {
    let mut text =
        String::from("clutchwork: simulate drivetrains described in model files\n\nusage:\n");
    for (_, synopsis, what, _) in COMMANDS {
        text.push_str(&format!("  {synopsis}\n      {what}\n"));
    }
    text.push_str(
        "\n`clutchwork help COMMAND` (or COMMAND --help) prints a command's options;
`clutchwork --version` the version.
exit status: 0 done, 1 the model file is wrong or its run failed, 2 the command line is
wrong (also an argument that names nothing in the model, or a value the model rejects)
",
    );
    text
}

/// The help of one command (`None`: not a command).
pub fn command_help(command: &str) -> Option<String> {
    let (_, synopsis, what, options) = COMMANDS.iter().find(|(n, ..)| *n == command)?;
    let options = format!("{options}{}", limits_help_of(command));
    let options = if options.is_empty() {
        String::new()
    } else {
        format!("\noptions:\n{options}")
    };
    Some(format!("usage: {synopsis}\n{what}\n{options}"))
}

/// The version line.
pub const VERSION: &str = concat!("clutchwork ", env!("CARGO_PKG_VERSION"), "\n");

/// A parsed command.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Print the usage: of every command, or of one.
    Help(Option<String>),
    /// Print the version.
    Version,
    /// List the component types, or one in full.
    List {
        /// The type to describe in full, if one is named.
        ty: Option<String>,
    },
    /// Check a file.
    Check {
        /// The model file.
        file: PathBuf,
        /// Print each mode's flattened equations.
        equations: bool,
        /// Run only to this time to find the modes (default: the file's stop time).
        until: Option<f64>,
        /// Overrides.
        set: Vec<String>,
        /// Limits of the run: (option, value).
        limits: Vec<(String, String)>,
    },
    /// Simulate a file.
    Simulate {
        /// The model file.
        file: PathBuf,
        /// Overrides.
        set: Vec<String>,
        /// The output directory.
        out: PathBuf,
        /// The results' format.
        format: ResultFormat,
        /// Variables to plot, by panel.
        plot: Vec<Vec<String>>,
        /// Units in the CSV header (`"motor.rotor.w (rpm)"`).
        units: bool,
        /// Limits of the run: (option, value).
        limits: Vec<(String, String)>,
    },
    /// Sweep a parameter.
    Sweep {
        /// The model file.
        file: PathBuf,
        /// Each `PATH=START:STOP:STEP`: the axes of a grid (`PATH=START:STOP` when sampled).
        vary: Vec<String>,
        /// A sampled design instead of the grid.
        samples: Option<Sampling>,
        /// The metrics.
        metrics: Vec<String>,
        /// Overrides.
        set: Vec<String>,
        /// The output directory.
        out: PathBuf,
        /// Limits of the runs, `--threads` among them: (option, value).
        limits: Vec<(String, String)>,
    },
    /// Export an FMU.
    Fmu {
        /// The model file.
        file: PathBuf,
        /// The FMU to write (default: the model's name).
        out: Option<PathBuf>,
        /// The FMI version.
        fmi: crate::fmu::FmiVersion,
        /// Overrides.
        set: Vec<String>,
        /// The library to package.
        library: Option<PathBuf>,
    },
    /// The paper's figures.
    Figures {
        /// The output directory.
        out: PathBuf,
    },
}

/// The format of the sampled results.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResultFormat {
    /// `results.csv`.
    Csv,
    /// `results.json`.
    Json,
}

/// Parses the arguments after the program name.
pub fn parse(args: &[String]) -> Result<Command, String> {
    let Some((command, rest)) = args.split_first() else {
        return Ok(Command::Help(None));
    };
    let known = COMMANDS.iter().any(|(n, ..)| n == command);
    if known && rest.iter().any(|a| a == "--help" || a == "-h") {
        return Ok(Command::Help(Some(command.clone())));
    }
    let mut it = Options {
        rest,
        pos: 0,
        command: command.as_str(),
    };
    let out_default = || PathBuf::from("out");
    let cmd = match command.as_str() {
        "help" | "--help" | "-h" => {
            return match rest {
                [] => Ok(Command::Help(None)),
                [c] if COMMANDS.iter().any(|(n, ..)| n == c) => Ok(Command::Help(Some(c.clone()))),
                [c, ..] => Err(format!("help: no command '{c}'{}", did_you_mean(c))),
            }
        }
        "version" | "--version" | "-V" => {
            it.no_more()?;
            Command::Version
        }
        "list" => {
            let ty = it
                .rest
                .get(it.pos)
                .filter(|a| !a.starts_with("--"))
                .cloned();
            it.pos += usize::from(ty.is_some());
            it.no_more()?;
            Command::List { ty }
        }
        "check" => {
            let file = it.file()?;
            let (mut equations, mut until, mut set, mut limits) =
                (false, None, Vec::new(), Vec::new());
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--equations" => equations = true,
                    "--until" => until = Some(it.number(opt)?),
                    "--set" => set.push(it.value(opt)?),
                    _ if takes_limit("check", opt) => limits.push((opt.into(), it.value(opt)?)),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Check {
                file,
                equations,
                until,
                set,
                limits,
            }
        }
        "simulate" => {
            let file = it.file()?;
            let (mut set, mut out, mut format, mut plot, mut limits) = (
                Vec::new(),
                out_default(),
                ResultFormat::Csv,
                Vec::new(),
                Vec::new(),
            );
            let mut units = false;
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--set" => set.push(it.value(opt)?),
                    "--out" => out = it.directory(opt)?,
                    "--units" => units = true,
                    "--format" => {
                        format = match it.value(opt)?.as_str() {
                            "csv" => ResultFormat::Csv,
                            "json" => ResultFormat::Json,
                            f => return Err(format!("--format {f}: use csv or json")),
                        }
                    }
                    "--plot" => plot.extend(it.value(opt)?.split(';').filter_map(|panel| {
                        let vars: Vec<String> = (panel.split(','))
                            .map(str::trim)
                            .filter(|s| !s.is_empty())
                            .map(String::from)
                            .collect();
                        (!vars.is_empty()).then_some(vars)
                    })),
                    _ if takes_limit("simulate", opt) => limits.push((opt.into(), it.value(opt)?)),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Simulate {
                file,
                set,
                out,
                format,
                plot,
                units,
                limits,
            }
        }
        "sweep" => {
            let file = it.file()?;
            let (mut vary, mut metrics, mut set, mut out, mut limits) = (
                Vec::new(),
                Vec::new(),
                Vec::new(),
                out_default(),
                Vec::new(),
            );
            let (mut samples, mut design, mut seed) = (None, Design::LatinHypercube, None);
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--vary" => vary.push(it.value(opt)?),
                    "--samples" => {
                        let n = it.value(opt)?;
                        samples = Some(n.parse::<usize>().map_err(|_| {
                            format!("--samples {n}: give the number of runs, as --samples 200")
                        })?);
                    }
                    "--design" => {
                        design = match it.value(opt)?.as_str() {
                            "lhs" => Design::LatinHypercube,
                            "random" => Design::Random,
                            other => return Err(format!("--design {other}: lhs or random")),
                        }
                    }
                    "--seed" => {
                        let s = it.value(opt)?;
                        seed = Some(s.parse::<u64>().map_err(|_| {
                            format!("--seed {s}: a whole number from 0 to 2^64 - 1")
                        })?);
                    }
                    "--metric" => metrics.push(it.value(opt)?),
                    "--set" => set.push(it.value(opt)?),
                    "--out" => out = it.directory(opt)?,
                    _ if takes_limit("sweep", opt) => limits.push((opt.into(), it.value(opt)?)),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Sweep {
                file,
                vary: if vary.is_empty() {
                    return Err("sweep: --vary PATH=START:STOP:STEP is required".into());
                } else {
                    vary
                },
                samples: match samples {
                    Some(samples) => Some(Sampling {
                        samples,
                        design,
                        seed: seed.unwrap_or(1),
                    }),
                    None if seed.is_some() => {
                        return Err("sweep: --seed draws a sampled design: give --samples N".into())
                    }
                    None => None,
                },
                metrics,
                set,
                out,
                limits,
            }
        }
        "fmu" => {
            let file = it.file()?;
            let (mut out, mut fmi, mut set, mut library) =
                (None, crate::fmu::FmiVersion::V2, Vec::new(), None);
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--out" => out = Some(PathBuf::from(it.value(opt)?)),
                    "--fmi" => {
                        fmi = match it.value(opt)?.as_str() {
                            "2" | "2.0" => crate::fmu::FmiVersion::V2,
                            "3" | "3.0" => crate::fmu::FmiVersion::V3,
                            v => return Err(format!("--fmi {v}: use 2 or 3")),
                        }
                    }
                    "--set" => set.push(it.value(opt)?),
                    "--library" => library = Some(PathBuf::from(it.value(opt)?)),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Fmu {
                file,
                out,
                fmi,
                set,
                library,
            }
        }
        "figures" => {
            let mut out = out_default();
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--out" => out = it.directory(opt)?,
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Figures { out }
        }
        other => return Err(format!("unknown command '{other}'{}", did_you_mean(other))),
    };
    Ok(cmd)
}

/// ` (did you mean 'simulate'?)` for a command name, if one is near.
fn did_you_mean(name: &str) -> String {
    crate::file::error::did_you_mean(name, COMMANDS.iter().map(|(n, ..)| *n)).unwrap_or_default()
}

struct Options<'a> {
    rest: &'a [String],
    pos: usize,
    command: &'a str,
}

impl<'a> Options<'a> {
    fn file(&mut self) -> Result<PathBuf, String> {
        match self.rest.get(self.pos) {
            Some(f) if !f.starts_with("--") => {
                self.pos += 1;
                Ok(PathBuf::from(f))
            }
            _ => Err(format!(
                "{}: which model file? (clutchwork {} FILE …)",
                self.command, self.command
            )),
        }
    }

    fn next_option(&mut self) -> Result<Option<&'a str>, String> {
        let Some(a) = self.rest.get(self.pos) else {
            return Ok(None);
        };
        self.pos += 1;
        if a.starts_with("--") {
            Ok(Some(a.as_str()))
        } else {
            Err(format!("{}: unexpected argument '{a}'", self.command))
        }
    }

    fn value(&mut self, opt: &str) -> Result<String, String> {
        let v = self
            .rest
            .get(self.pos)
            .ok_or_else(|| format!("{opt} needs a value"))?;
        self.pos += 1;
        Ok(v.clone())
    }

    /// A directory's name: not empty (which would write into the current directory).
    fn directory(&mut self, opt: &str) -> Result<PathBuf, String> {
        let v = self.value(opt)?;
        if v.trim().is_empty() {
            return Err(format!(
                "{opt} '{v}': give a directory's name (`--out .` for the current directory)"
            ));
        }
        Ok(PathBuf::from(v))
    }

    fn number(&mut self, opt: &str) -> Result<f64, String> {
        let v = self.value(opt)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{opt} {v}: not a number"))
    }

    fn unknown(&self, opt: &str) -> String {
        format!("{}: unknown option '{opt}'", self.command)
    }

    fn no_more(&mut self) -> Result<(), String> {
        match self.rest.get(self.pos) {
            None => Ok(()),
            Some(a) => Err(format!("{}: unexpected argument '{a}'", self.command)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn a_sampled_sweep() {
        let sweep = |line: &str| match parse(&args(line)) {
            Ok(Command::Sweep { vary, samples, .. }) => Ok((vary, samples)),
            Ok(other) => panic!("{other:?}"),
            Err(e) => Err(e),
        };
        let (vary, samples) =
            sweep("sweep m.toml --vary a=1:2 --vary b=3:4 --samples 5 --design random --seed 3")
                .unwrap();
        assert_eq!(vary, ["a=1:2", "b=3:4"]);
        let design = Design::Random;
        assert_eq!(
            samples,
            Some(Sampling {
                samples: 5,
                design,
                seed: 3
            })
        );
        let (_, samples) = sweep("sweep m.toml --vary a=1:2 --samples 5").unwrap();
        let design = Design::LatinHypercube;
        assert_eq!(
            samples,
            Some(Sampling {
                samples: 5,
                design,
                seed: 1
            })
        );
        for (line, message) in [
            (
                "sweep m.toml --vary a=1:2 --samples many",
                "--samples many: give the number",
            ),
            (
                "sweep m.toml --vary a=1:2 --samples 5 --design sobol",
                "--design sobol: lhs or random",
            ),
            (
                "sweep m.toml --vary a=1:2 --seed 5",
                "--seed draws a sampled design",
            ),
        ] {
            let e = sweep(line).unwrap_err();
            assert!(e.to_string().contains(message), "{line}: {e}");
        }
    }

    #[test]
    fn commands_and_options() {
        assert_eq!(
            parse(&args(
                "simulate m.toml --set a.J=2 --plot a.w,b.w;a.tau --plot c.w --format json"
            ))
            .unwrap(),
            Command::Simulate {
                file: "m.toml".into(),
                set: vec!["a.J=2".into()],
                out: "out".into(),
                format: ResultFormat::Json,
                plot: vec![
                    vec!["a.w".into(), "b.w".into()],
                    vec!["a.tau".into()],
                    vec!["c.w".into()]
                ],
                units: false,
                limits: Vec::new(),
            }
        );
        assert_eq!(
            parse(&args(
                "sweep m.toml --vary a.J=1:2:1 --threads 3 --max-steps 1e7"
            ))
            .unwrap(),
            Command::Sweep {
                file: "m.toml".into(),
                vary: vec!["a.J=1:2:1".into()],
                samples: None,
                metrics: Vec::new(),
                set: Vec::new(),
                out: "out".into(),
                limits: vec![
                    ("--threads".into(), "3".into()),
                    ("--max-steps".into(), "1e7".into())
                ],
            }
        );
        assert_eq!(
            parse(&args("simulate m.toml --threads 3")).unwrap_err(),
            "simulate: unknown option '--threads'"
        );
        assert_eq!(
            parse(&[
                "simulate".into(),
                "m.toml".into(),
                "--out".into(),
                String::new()
            ])
            .unwrap_err(),
            "--out '': give a directory's name (`--out .` for the current directory)"
        );
        assert_eq!(parse(&[]).unwrap(), Command::Help(None));
        assert_eq!(
            parse(&args("simulate --help")).unwrap(),
            Command::Help(Some("simulate".into()))
        );
        assert_eq!(
            parse(&args("sweep m.toml --vary x=1:2:1 -h")).unwrap(),
            Command::Help(Some("sweep".into()))
        );
        assert_eq!(
            parse(&args("help check")).unwrap(),
            Command::Help(Some("check".into()))
        );
        assert_eq!(
            parse(&args("help chekc")).unwrap_err(),
            "help: no command 'chekc' (did you mean 'check'?)"
        );
        assert_eq!(parse(&args("--version")).unwrap(), Command::Version);
        assert_eq!(
            parse(&args("simulat x")).unwrap_err(),
            "unknown command 'simulat' (did you mean 'simulate'?)"
        );
        assert_eq!(
            parse(&args("sweep m.toml")).unwrap_err(),
            "sweep: --vary PATH=START:STOP:STEP is required"
        );
        assert_eq!(
            parse(&args("check m.toml --equationz")).unwrap_err(),
            "check: unknown option '--equationz'"
        );
        assert_eq!(
            parse(&args("simulate --out x")).unwrap_err(),
            "simulate: which model file? (clutchwork simulate FILE …)"
        );
    }
}
