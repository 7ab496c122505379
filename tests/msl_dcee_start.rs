//! MSL's DCEE_Start against the Modelica Standard Library's reference result: every compared
//! signal inside csv-compare's tube of relative width 2e-3 (run with `--nocapture` to see the
//! largest deviation of each), the events, and the machine's closed forms.

mod support;

use std::error::Error;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::dcee_start::{compare, dcee_start, FIELD_CURRENT, LE, RE, TUBE, VE};
use clutchwork::models::msl::dcpm_start::{JR, J_LOAD, T_LOAD, T_RAMP, VA};
use clutchwork::solvers::{simulate, SimResult};

fn run() -> Result<SimResult, Box<dyn Error>> {
    let (model, options) = dcee_start()?;
    let sys = HybridSystem::new(model)?;
    Ok(simulate(&sys, &options)?)
}

#[test]
fn dcee_start_matches_the_msl_reference() -> Result<(), Box<dyn Error>> {
    let res = run()?;
    let comparison = compare(&res, TUBE)?;
    assert_eq!(comparison.signals.len(), 4);
    for r in &comparison.signals {
        println!(
            "{:<20} largest deviation {:.3e} of its range at t = {:.5} s",
            r.signal, r.max_deviation, r.max_deviation_time
        );
        assert!(r.passed(), "{} leaves the tube: {r:?}", r.signal);
        // As DCPM_Start's: far inside, the reference's own error and ours.
        assert!(r.max_deviation < 1e-5, "{} deviates by {r:?}", r.signal);
    }
    // The reference's one event is the load step (its ramp's corners are no events); ours
    // are the ramp's start and end and the step, time events hit exactly.
    assert_eq!(comparison.reference_events, [1.5]);
    assert_eq!(comparison.events, [0.2, 1.0, 1.5]);
    Ok(())
}

#[test]
fn dcee_start_follows_the_machine_equations() -> Result<(), Box<dyn Error>> {
    let res = run()?;
    // The field circuit is its own: ie = Ve/Re·(1 − e^(−t·Re/Le)) whatever the armature does.
    let i_f = res.column(FIELD_CURRENT).ok_or("no field current")?;
    for (&t, &i) in res.time.iter().zip(i_f).step_by(97) {
        let closed = VE / RE * (1.0 - (-t * RE / LE).exp());
        assert!(
            (i - closed).abs() < 1e-6,
            "ie({t}) = {i}, closed form {closed}"
        );
    }
    // Fully excited, the flux constant is the rated one, 2/π V·s/rad: no-load speed va/K
    // before the load step, the current that carries the load at the end (e^−8 left).
    let k = 2.0 / std::f64::consts::PI;
    let w = support::before(&res, "loadInertia.w", 1.5);
    assert!((w - VA / k).abs() < 1e-4 * VA / k, "w(1.5) = {w}");
    let i_end = res.value_at("dcee.la.i", 2.0).ok_or("no current")?;
    assert!(
        (i_end - T_LOAD / k).abs() < 1e-3 * T_LOAD / k,
        "ia(2) = {i_end}"
    );
    // At the ramp's end the armature current accelerates J at the ramp's rate, J·(dva/dt)/K².
    let i_ramp = (JR + J_LOAD) * (VA / T_RAMP) / (k * k);
    let i = support::before(&res, "dcee.la.i", 1.0);
    assert!(
        (i - i_ramp).abs() < 1e-4 * i_ramp,
        "ia(1.0) = {i}, J·a/K² = {i_ramp}"
    );
    // Energy: the two sources' work is the windings' heat, the load's work and what the
    // inductances and inertias hold.
    let residual = res.energy.relative_residual();
    assert!(residual < 1e-6, "ledger residual {residual:e}");
    Ok(())
}

#[test]
fn compared_signals_are_the_references_list() {
    let list = clutchwork::models::reference::signal_list(
        &clutchwork::models::reference::reference_dir().join("DCEE_Start.signals.txt"),
    )
    .unwrap();
    assert_eq!(
        list,
        [
            "dcee.airGapDC.psi_e",
            "dcee.la.i",
            "loadInertia.phi",
            "loadInertia.w"
        ]
    );
}

#[test]
fn the_model_file_of_the_example_reproduces_the_reference_too() {
    let res = support::run_file("models/data/models/msl_dcee_start.toml");
    let cmp = compare(&res, TUBE).unwrap();
    assert_eq!(cmp.signals.len(), 4);
    for r in &cmp.signals {
        assert!(r.passed() && r.max_deviation < 1e-5, "{r:?}");
    }
    // The Rust model's run, to round-off.
    support::assert_same_samples(
        &res,
        &run().unwrap(),
        &["dcee.la.i", "loadInertia.w", FIELD_CURRENT],
    );
}
