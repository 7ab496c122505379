//! MSL's DCPM_Start against the Modelica Standard Library's reference result: every compared
//! signal inside csv-compare's tube of relative width 2e-3 (run with `--nocapture` to see the
//! largest deviation of each), plus the physics the reference shows.

mod support;

use std::error::Error;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::dcpm_start::{
    compare, dcpm_start, COMPARED, JR, J_LOAD, TUBE, T_LOAD, T_RAMP, VA,
};
use clutchwork::solvers::{simulate, SimResult};

fn run() -> Result<SimResult, Box<dyn Error>> {
    let (model, options) = dcpm_start()?;
    let sys = HybridSystem::new(model)?;
    Ok(simulate(&sys, &options)?)
}

#[test]
fn dcpm_start_matches_the_msl_reference() -> Result<(), Box<dyn Error>> {
    let res = run()?;
    let reports = compare(&res, TUBE)?;
    assert_eq!(reports.len(), COMPARED.len());
    for r in &reports {
        println!(
            "{:<16} largest deviation {:.3e} of its range at t = {:.5} s",
            r.signal, r.max_deviation, r.max_deviation_time
        );
    }
    for r in &reports {
        assert!(r.passed(), "{} leaves the tube: {r:?}", r.signal);
        // Far inside: at tolerance 1e-11 the deviation converges to 1.1e-6 (the current),
        // the reference's own error; at 1e-7 ours adds about as much.
        assert!(r.max_deviation < 1e-5, "{} deviates by {r:?}", r.signal);
    }
    Ok(())
}

#[test]
fn dcpm_start_follows_the_machine_equations() -> Result<(), Box<dyn Error>> {
    let res = run()?;
    let k = 2.0 / std::f64::consts::PI;
    let j = JR + J_LOAD;
    // The ramp's start and end and the load step are time events, hit exactly.
    assert_eq!(res.stats.time_events, 3);
    // Poles −16.7 ± 24.9j /s: transients decay by e^(−16.7·Δt).
    // End of the ramp: the current that accelerates J at the ramp's rate, J·(dva/dt)/k².
    let i_ramp = j * (VA / T_RAMP) / (k * k);
    let i = support::before(&res, "dcpm.la.i", 1.0);
    assert!(
        (i - i_ramp).abs() < 1e-4 * i_ramp,
        "ia(1.0) = {i}, J·a/k² = {i_ramp}"
    );
    // Before the load step: the no-load speed va/k.
    let w = support::before(&res, "loadInertia.w", 1.5);
    assert!((w - VA / k).abs() < 1e-4 * VA / k, "w(1.5) = {w}");
    // Loaded: the current carrying the load, T_load/k (0.5 s after the step: e^−8 left).
    let i_end = res.value_at("dcpm.la.i", 2.0).ok_or("no current")?;
    assert!(
        (i_end - T_LOAD / k).abs() < 1e-3 * T_LOAD / k,
        "ia(2) = {i_end}"
    );
    Ok(())
}

#[test]
fn compared_signals_are_the_references_list() {
    let list = clutchwork::models::reference::signal_list(
        &clutchwork::models::reference::reference_dir().join("DCPM_Start.signals.txt"),
    )
    .unwrap();
    assert_eq!(list, COMPARED);
}

#[test]
fn the_model_file_of_the_example_is_the_rust_model() -> Result<(), Box<dyn Error>> {
    let file = support::run_file("models/data/models/msl_dcpm_start.toml");
    support::assert_same_samples(&file, &run()?, &COMPARED);
    Ok(())
}
