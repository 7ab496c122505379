//! Whole runs: a session advanced from the start to the stop time at once, repeated with
//! ESDIRK34 if BDF fails.

use clutchwork_core::HybridSystem;

use crate::error::SimError;
use crate::options::{Method, SimOptions};
use crate::recorder::output_error;
use crate::results::{Samples, SimResult};
use crate::session::Session;

/// Simulates `sys` with its parameters' default values.
pub fn simulate(sys: &HybridSystem, opts: &SimOptions) -> Result<SimResult, SimError> {
    simulate_with(sys, &sys.model().param_values(), opts)
}

/// Simulates `sys` with parameter values `p` (indexed by parameter id; see
/// [`clutchwork_core::Model::param_values`]). A run that BDF fails (its integrator, not a
/// limit) is repeated once with ESDIRK34, which needs no history of steps; if that completes
/// it, its result says so in [`SimResult::warnings`], otherwise the error is BDF's.
pub fn simulate_with(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
) -> Result<SimResult, SimError> {
    run(sys, p, opts, None)
}

/// [`simulate_with`], handing each sample to `samples` as it is taken: the result has no
/// samples (`time` and `columns` are empty), and the run holds one at a time.
pub fn simulate_streaming(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
    samples: &mut dyn Samples,
) -> Result<SimResult, SimError> {
    run(sys, p, opts, Some(samples))
}

fn run(
    sys: &HybridSystem,
    p: &[f64],
    opts: &SimOptions,
    mut samples: Option<&mut dyn Samples>,
) -> Result<SimResult, SimError> {
    match whole_run(sys, p, opts, reborrow(&mut samples)) {
        Err(e) if opts.method == Method::Bdf && e.diagnosis().is_some() && e.limit().is_none() => {
            let one_step = SimOptions {
                method: Method::Esdirk34,
                ..opts.clone()
            };
            if let Some(s) = reborrow(&mut samples) {
                s.restart().map_err(|e| output_error(opts.start, e))?;
            }
            match whole_run(sys, p, &one_step, reborrow(&mut samples)) {
                Ok(mut r) => {
                    r.warnings.push(e.completed_by_esdirk34());
                    Ok(r)
                }
                Err(_) => Err(e.also_failed(Method::Esdirk34)),
            }
        }
        result => result,
    }
}

/// A session advanced to the stop time at once.
fn whole_run<'s>(
    sys: &'s HybridSystem,
    p: &[f64],
    opts: &SimOptions,
    samples: Option<&'s mut dyn Samples>,
) -> Result<SimResult, SimError> {
    let mut session = Session::with_sink(sys, p.to_vec(), opts.clone(), samples)?;
    session.advance_to(opts.stop)?;
    session.finish()
}

/// The sink for one run of several.
fn reborrow<'b>(samples: &'b mut Option<&mut dyn Samples>) -> Option<&'b mut dyn Samples> {
    match samples {
        Some(s) => Some(&mut **s),
        None => None,
    }
}
