//! Running one block fed by sources, and checking its output against a closed form.

use std::error::Error;

use clutchwork_components::signals::Sine;
use clutchwork_core::{Component, HybridSystem, Model};
use clutchwork_solvers::{simulate, SimError, SimOptions, SimResult};

pub type TestResult = Result<(), Box<dyn Error>>;

/// `block` fed by `inputs` (each a source and the block's input it drives), run for `stop`
/// seconds with output every millisecond.
pub fn run(
    block: impl Component,
    inputs: Vec<(Box<dyn Component>, &str)>,
    stop: f64,
) -> Result<Result<SimResult, SimError>, Box<dyn Error>> {
    let mut m = Model::new("block");
    m.add("b", block)?;
    for (k, (source, input)) in inputs.into_iter().enumerate() {
        let name = format!("s{k}");
        m.add(&name, source)?;
        m.connect(&format!("{name}.y"), &format!("b.{input}"))?;
    }
    let sys = HybridSystem::new(m)?;
    let opts = SimOptions::until(stop).every(1e-3).tolerances(1e-10, 1e-12);
    Ok(simulate(&sys, &opts))
}

pub fn sine(amplitude: f64, hz: f64, offset: f64) -> Box<dyn Component> {
    Box::new(Sine {
        amplitude,
        frequency: hz,
        phase: 0.0,
        offset,
        start: 0.0,
    })
}

/// Every sample of `b.y` against `f` of the inputs' samples.
pub fn check_samples(r: &SimResult, inputs: &[&str], f: &dyn Fn(&[f64]) -> f64) -> TestResult {
    let y = r.column("b.y").ok_or("no b.y")?;
    let us: Vec<&[f64]> = inputs
        .iter()
        .map(|u| r.column(&format!("b.{u}")).ok_or("no input"))
        .collect::<Result<_, _>>()?;
    for k in 0..r.time.len() {
        let args: Vec<f64> = us.iter().map(|u| u[k]).collect();
        let want = f(&args);
        assert!(
            (y[k] - want).abs() <= 1e-12 * want.abs().max(1.0),
            "t = {}: {} vs {want}",
            r.time[k],
            y[k]
        );
    }
    Ok(())
}
