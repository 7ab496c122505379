//! The checks of a run before it starts, with the options it will run with: that what it
//! records fits its output budget, and that it can follow the signals its model makes.

use std::path::Path;

use clutchwork_core::model::error::number;
use clutchwork_solvers::{OutputGrid, SimOptions};

use super::build::Built;
use super::error::Diagnostic;
use super::node::Span;

/// The fewest integration steps that follow one cycle of a periodic signal: fewer, and the
/// integrator steps over cycles, so that what it reports is an alias of the signal.
const STEPS_PER_CYCLE: f64 = 10.0;

impl Built {
    /// Checks a run with `opts` and the parameter values `params` before it starts: its
    /// output budget ([`Built::output_budget`]) and its signals ([`Built::signals`]). Returns
    /// what the run would do that may not be meant, as warnings.
    pub fn preflight(
        &self,
        file: &Path,
        opts: &SimOptions,
        params: &[f64],
    ) -> Result<Vec<Diagnostic>, Diagnostic> {
        self.output_budget(file, opts)?;
        self.signals(file, opts, params, None)
    }

    /// Where the first of `keys` that the `[simulation]` table writes is, if one is.
    fn simulation_key(&self, keys: &[&str]) -> Option<&Span> {
        let table = self.simulation.as_ref()?;
        keys.iter()
            .find_map(|k| table.key(k))
            .map(|k| &k.span)
            .or(Some(&table.span))
    }

    /// Refuses a run that would record more values (samples times recorded variables)
    /// than its output budget, `max_values`: the results are held in memory, then written.
    /// The samples are those of the output grid; an event adds two more, not counted here.
    pub fn output_budget(&self, file: &Path, opts: &SimOptions) -> Result<(), Diagnostic> {
        let duration = opts.stop - opts.start;
        let samples = match &opts.output {
            OutputGrid::Interval(dt) => {
                // As the engine's grid: every dt from the start, and the stop time.
                let n = (duration / dt + 1e-9).floor() + 1.0;
                let last = opts.start + (n - 1.0) * dt;
                n + f64::from(last < opts.stop - 1e-12 * opts.stop.abs().max(1.0))
            }
            OutputGrid::Times(times) => times.len() as f64,
            OutputGrid::EventsOnly => 2.0,
        };
        let variables = if opts.record.is_empty() {
            self.system.model().vars().len()
        } else {
            opts.record.len()
        };
        let values = samples * variables as f64;
        let budget = self.limits.max_values;
        if values <= budget as f64 {
            return Ok(());
        }
        let every = if opts.record.is_empty() {
            "every variable"
        } else {
            "the variables recorded"
        };
        Err(Diagnostic::at_or_file(
            self.simulation_key(&["interval", "stop", "times", "record"]),
            file,
            format!(
                "the run records {} samples of {variables} variables ({every}), {} values, more \
                 than its output budget of {budget}: record fewer variables ('record'), sample \
                 less often ('interval') or a shorter run, or raise the budget (max_values: \
                 the [simulation] key, or --max-values)",
                number(samples),
                number(values),
            ),
        ))
    }

    /// Checks each frequency (a parameter in Hz) against what the run can follow: an error
    /// when it makes more cycles than the run's integration steps can follow, a warning
    /// when it is above what the output grid resolves. What is found about the parameter
    /// `varied` (its index, and the argument that gives its values) is the argument's.
    ///
    /// The first is an error because the run cannot be right: an integrator that cannot
    /// take ten steps a cycle steps over cycles, and reports an alias of the
    /// signal (a Sine of 1e12 Hz over a second took 1.6 million steps and gave a value
    /// that means nothing), or runs out of steps after a long time. The second is a
    /// warning because the run itself is right: the recorded samples alias the signal, but
    /// what a model records may be slower (the speed of an inertia a fast torque drives).
    pub fn signals(
        &self,
        file: &Path,
        opts: &SimOptions,
        params: &[f64],
        varied: Option<(usize, &str)>,
    ) -> Result<Vec<Diagnostic>, Diagnostic> {
        let model = self.system.model();
        let mut warnings = Vec::new();
        for (index, (info, &frequency)) in model.params().iter().zip(params).enumerate() {
            if info.unit != "Hz" || frequency.is_nan() || frequency <= 0.0 {
                continue;
            }
            let owner = &model.instances()[info.owner.0 as usize];
            let key = info
                .path
                .strip_prefix(&format!("{}.", owner.path))
                .unwrap_or(&info.path);
            let what = format!(
                "'{key}' = {} Hz of {} '{}'",
                number(frequency),
                owner.type_name,
                owner.path
            );
            let span = self.places.key(&owner.path, key);
            let at = |message: String| match varied {
                Some((k, argument)) if k == index => Diagnostic::argument(argument, message),
                _ => Diagnostic::at_or_file(span, file, message),
            };
            let duration = opts.stop - opts.start;
            let cycles = frequency * duration;
            if cycles * STEPS_PER_CYCLE > opts.max_steps as f64 {
                return Err(at(format!(
                    "{what} makes {} cycles in the {} s run: following them takes at least \
                         {STEPS_PER_CYCLE} integration steps a cycle, more than the run's {} \
                         (max_steps); lower the frequency, shorten the run, or raise max_steps \
                         (the [simulation] key, or --max-steps)",
                    number(cycles),
                    number(duration),
                    opts.max_steps,
                )));
            }
            if let OutputGrid::Interval(dt) = opts.output {
                let resolved = 0.5 / dt;
                if frequency > resolved {
                    warnings.push(at(format!(
                        "{what} is above the {} Hz that samples every {} s resolve (half \
                             their rate): the recorded samples alias it; to see it, sample \
                             more often ('interval')",
                        number(resolved),
                        number(dt),
                    )));
                }
            }
        }
        Ok(warnings)
    }
}
