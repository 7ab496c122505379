//! The command line's arguments, parsed by hand (a handful of commands and options).

use std::path::PathBuf;

/// The usage text.
pub const USAGE: &str = "\
clutchwork: simulate drivetrains described in model files

usage:
  clutchwork list
      every component type with its connectors, keys, units and defaults
  clutchwork check FILE [--equations] [--until T] [--set PATH=VALUE]...
      read, build and check the structure of every mode a run reaches
  clutchwork simulate FILE [--set PATH=VALUE]... [--out DIR] [--format csv|json]
                          [--plot VAR,VAR...]
      run the file's [simulation]; write results, a JSON summary and plots
  clutchwork sweep FILE --vary PATH=START:STOP:STEP [--metric EXPR]... [--set PATH=VALUE]...
                       [--out DIR] [--threads N]
      run once per value of a parameter, in parallel; write the metrics and their plots
  clutchwork figures [--out DIR]
      the paper's figures (the in_wheel_clutch_start example's study)

--set PATH=VALUE   a component's key (motor.J=0.6, clutch.capacity=\"150 N.m\") or a
                   parameter of the built model (motor.ra.R=0.06)
--vary             a parameter of the built model; the structure is built once
--metric           e.g. max(abs(motor.la.i)), final(wheel.flange_a.w), time_above(x, 1)
--out              the output directory (default: out)
";

/// A parsed command.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    /// Print the usage.
    Help,
    /// List the component types.
    List,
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
        /// Variables to plot.
        plot: Vec<String>,
    },
    /// Sweep a parameter.
    Sweep {
        /// The model file.
        file: PathBuf,
        /// `PATH=START:STOP:STEP`.
        vary: String,
        /// The metrics.
        metrics: Vec<String>,
        /// Overrides.
        set: Vec<String>,
        /// The output directory.
        out: PathBuf,
        /// Worker threads (default: every core).
        threads: Option<usize>,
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
        return Ok(Command::Help);
    };
    let mut it = Options {
        rest,
        pos: 0,
        command: command.as_str(),
    };
    let out_default = || PathBuf::from("out");
    let cmd = match command.as_str() {
        "help" | "--help" | "-h" => return Ok(Command::Help),
        "list" => {
            it.no_more()?;
            Command::List
        }
        "check" => {
            let file = it.file()?;
            let (mut equations, mut until, mut set) = (false, None, Vec::new());
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--equations" => equations = true,
                    "--until" => until = Some(it.number(opt)?),
                    "--set" => set.push(it.value(opt)?),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Check {
                file,
                equations,
                until,
                set,
            }
        }
        "simulate" => {
            let file = it.file()?;
            let (mut set, mut out, mut format, mut plot) =
                (Vec::new(), out_default(), ResultFormat::Csv, Vec::new());
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--set" => set.push(it.value(opt)?),
                    "--out" => out = PathBuf::from(it.value(opt)?),
                    "--format" => {
                        format = match it.value(opt)?.as_str() {
                            "csv" => ResultFormat::Csv,
                            "json" => ResultFormat::Json,
                            f => return Err(format!("--format {f}: use csv or json")),
                        }
                    }
                    "--plot" => plot.extend(
                        it.value(opt)?
                            .split(',')
                            .map(str::trim)
                            .filter(|s| !s.is_empty())
                            .map(String::from),
                    ),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Simulate {
                file,
                set,
                out,
                format,
                plot,
            }
        }
        "sweep" => {
            let file = it.file()?;
            let (mut vary, mut metrics, mut set, mut out, mut threads) =
                (None, Vec::new(), Vec::new(), out_default(), None);
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--vary" if vary.is_some() => {
                        return Err("sweep: give --vary once (one parameter per sweep)".into())
                    }
                    "--vary" => vary = Some(it.value(opt)?),
                    "--metric" => metrics.push(it.value(opt)?),
                    "--set" => set.push(it.value(opt)?),
                    "--out" => out = PathBuf::from(it.value(opt)?),
                    "--threads" => {
                        let n = it.number(opt)?;
                        if !(n >= 1.0 && n.fract() == 0.0 && n <= 1024.0) {
                            return Err(format!("--threads {n}: give a whole number from 1"));
                        }
                        threads = Some(n as usize);
                    }
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Sweep {
                file,
                vary: vary.ok_or("sweep: --vary PATH=START:STOP:STEP is required")?,
                metrics,
                set,
                out,
                threads,
            }
        }
        "figures" => {
            let mut out = out_default();
            while let Some(opt) = it.next_option()? {
                match opt {
                    "--out" => out = PathBuf::from(it.value(opt)?),
                    _ => return Err(it.unknown(opt)),
                }
            }
            Command::Figures { out }
        }
        other => {
            const COMMANDS: [&str; 5] = ["list", "check", "simulate", "sweep", "figures"];
            let hint = clutchwork_core::error::nearest(other, COMMANDS)
                .map(|n| format!(" (did you mean '{n}'?)"))
                .unwrap_or_default();
            return Err(format!("unknown command '{other}'{hint}"));
        }
    };
    Ok(cmd)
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

    fn number(&mut self, opt: &str) -> Result<f64, String> {
        let v = self.value(opt)?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{opt} {v}: not a number"))
    }

    fn unknown(&self, opt: &str) -> String {
        format!("{}: unknown option '{opt}' (clutchwork help)", self.command)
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
    fn commands_and_options() {
        assert_eq!(
            parse(&args(
                "simulate m.toml --set a.J=2 --plot a.w,b.w --format json"
            ))
            .unwrap(),
            Command::Simulate {
                file: "m.toml".into(),
                set: vec!["a.J=2".into()],
                out: "out".into(),
                format: ResultFormat::Json,
                plot: vec!["a.w".into(), "b.w".into()],
            }
        );
        assert_eq!(parse(&[]).unwrap(), Command::Help);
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
            "check: unknown option '--equationz' (clutchwork help)"
        );
        assert_eq!(
            parse(&args("simulate --out x")).unwrap_err(),
            "simulate: which model file? (clutchwork simulate FILE …)"
        );
    }
}
