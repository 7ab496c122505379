//! `LinearSpeedDependentTorque` (the worked example of CONTRIBUTING.md) against its closed
//! form: a viscous load on a spinning inertia, `w = w0·exp(tau_nominal·t/(J·w_nominal))`,
//! and the energy the load took out equal to the kinetic energy lost.

use clutchwork_components::rotational::{Inertia, LinearSpeedDependentTorque};
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions};

#[test]
fn a_viscous_load_slows_an_inertia_exponentially() -> Result<(), Box<dyn std::error::Error>> {
    let (j, w0, tau_nominal, w_nominal) = (2.0, 5.0, -3.0, 10.0);
    let mut m = Model::new("coast");
    m.add("body", Inertia::spinning(j, w0))?;
    m.add(
        "load",
        LinearSpeedDependentTorque {
            tau_nominal,
            w_nominal,
            same_direction: false,
        },
    )?;
    m.connect("body.flange_b", "load.flange")?;
    let sys = HybridSystem::new(m)?;
    let opts = SimOptions::until(4.0).every(0.5).tolerances(1e-10, 1e-12);
    let r = simulate(&sys, &opts)?;
    let w = r.column("body.w").ok_or("no body.w")?;
    for (&t, &w) in r.time.iter().zip(w) {
        let exact = w0 * (tau_nominal * t / (j * w_nominal)).exp();
        assert!((w - exact).abs() < 1e-8 * w0, "w({t}) = {w}, not {exact}");
    }
    // What the load supplied (negative: it took energy out) is the kinetic energy lost.
    let w_end = *w.last().ok_or("no samples")?;
    let lost = 0.5 * j * (w0 * w0 - w_end * w_end);
    let load = r
        .energy
        .component("load")
        .ok_or("no ledger entry for the load")?;
    assert!(
        (load.supplied + lost).abs() < 1e-7 * lost,
        "{load:?} vs {lost}"
    );
    Ok(())
}

#[test]
fn with_the_same_direction_the_torque_keeps_its_sign_when_the_speed_reverses(
) -> Result<(), Box<dyn std::error::Error>> {
    let mut m = Model::new("reverse");
    m.add("body", Inertia::spinning(1.0, -2.0))?;
    m.add("load", LinearSpeedDependentTorque::default())?; // tau = −|w|
    m.connect("body.flange_b", "load.flange")?;
    let r = simulate(&HybridSystem::new(m)?, &SimOptions::until(0.1).every(0.1))?;
    let tau = r.value_at("load.tau", 0.0).ok_or("no load.tau")?;
    assert!((tau + 2.0).abs() < 1e-12, "tau = {tau}");
    Ok(())
}
