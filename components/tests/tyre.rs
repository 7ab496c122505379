//! The slipping tyre against closed forms: a wheel spinning on a standing body pushes it
//! at the saturated coefficient until the slip falls below saturation; a torque straight
//! onto a massless wheel gives the slip the curve needs for it (a nonlinear equation solved
//! at every step, for both curves); standing still is no singularity; the slip's heat
//! closes the ledger.

use std::error::Error;

use clutchwork_components::rotational::{SpeedSource, TorqueSource};
use clutchwork_components::signals::Constant;
use clutchwork_components::translational::Mass;
use clutchwork_components::tyre::{SlipCurve, SlipTyre};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

const LINEAR: SlipCurve = SlipCurve::Linear {
    stiffness: 10.0,
    mu_max: 1.0,
};

/// A tyre of radius 0.3 m under 4000 N pushing a 1000 kg body moving at `v0`, its axle
/// driven by `driver` (a speed or torque source) from the constant `input`.
fn pushed(
    curve: SlipCurve,
    driver: impl Component,
    input: f64,
    v0: f64,
) -> Result<Model, ModelError> {
    let mut m = Model::new("pushed");
    m.add(
        "tyre",
        SlipTyre {
            radius: 0.3,
            f_n: 4000.0,
            v_min: 0.1,
            curve,
        },
    )?;
    m.add("body", Mass::moving(1000.0, v0))?;
    m.add("input", Constant { k: input })?;
    m.add("driver", driver)?;
    m.connect("driver.flange", "tyre.flange_r")?;
    m.connect("tyre.flange_t", "body.flange_a")?;
    Ok(m)
}

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let options = SimOptions::until(stop).every(0.05).tolerances(1e-10, 1e-12);
    Ok(simulate(&HybridSystem::new(m)?, &options)?)
}

#[test]
fn a_spinning_wheel_pushes_at_the_saturated_coefficient_until_the_slip_falls() -> TestResult {
    // The wheel turns at 100 rad/s (30 m/s at the rim) under a body at rest: the slip is
    // far above saturation (κ ≥ 0.1), so f = 4000 N, a = 4 m/s², until v·1.1 = 30 (t =
    // 6.82 s); then the slip falls and the body creeps up towards 30 m/s.
    let mut m = pushed(LINEAR, SpeedSource, 100.0, 0.0)?;
    m.connect("input.y", "driver.w_ref")?;
    let r = run(m, 12.0)?;
    let v = r.column("body.v").ok_or("no v")?;
    for (t, v) in r.time.iter().zip(v).filter(|(t, _)| **t < 6.8) {
        assert!((v - 4.0 * t).abs() < 1e-7, "t = {t}: {v}");
    }
    let end = v[v.len() - 1];
    assert!(end > 30.0 / 1.1 && end < 30.0, "{end}");
    let slip = r.value_at("tyre.slip", 12.0).ok_or("no slip")?;
    assert!((slip - (30.0 - end) / end).abs() < 1e-9, "{slip}");
    // The energy the speed source put in is the body's and the slip's heat.
    assert!(r.energy.relative_residual() < 1e-8);
    let heat = r.energy.component("tyre").ok_or("no tyre")?.dissipated;
    assert!(heat > 0.0, "{heat}");
    Ok(())
}

#[test]
fn a_torque_on_a_massless_wheel_gives_the_slip_its_curve_needs() -> TestResult {
    // 600 N·m at r = 0.3 m under 4000 N: μ(slip) = 0.5, the body accelerates at 2 m/s².
    // The wheel has no inertia, so the slip solves μ(slip) = 0.5 at every step.
    let magic = SlipCurve::default();
    let (b, c, d, e) = (10.0f64, 1.9f64, 1.0, 0.97);
    let mu = |k: f64| d * (c * (b * k - e * (b * k - (b * k).atan())).atan()).sin();
    let (mut lo, mut hi) = (0.0, 0.05);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mu(mid) < 0.5 {
            lo = mid
        } else {
            hi = mid
        }
    }
    for (curve, want) in [(LINEAR, 0.05), (magic, lo)] {
        let mut m = pushed(curve.clone(), TorqueSource, 600.0, 10.0)?;
        m.connect("input.y", "driver.tau")?;
        let r = run(m, 3.0)?;
        let slip = r.column("tyre.slip").ok_or("no slip")?;
        for (t, (k, v)) in r
            .time
            .iter()
            .zip(slip.iter().zip(r.column("body.v").unwrap()))
        {
            assert!(
                (k - want).abs() < 1e-9,
                "{curve:?} t = {t}: slip {k} vs {want}"
            );
            assert!((v - (10.0 + 2.0 * t)).abs() < 1e-8, "t = {t}: {v}");
        }
        // The wheel turns faster than the body rolls by the slip: w·r = v·(1 + slip).
        let w = r.value_at("tyre.flange_r.w", 3.0).ok_or("no w")?;
        assert!((w * 0.3 - 16.0 * (1.0 + want)).abs() < 1e-7, "{w}");
        assert!(r.energy.relative_residual() < 1e-8);
    }
    Ok(())
}

#[test]
fn a_standing_tyre_is_no_singularity() -> TestResult {
    // Nothing turns and nothing moves: no slip, no force, no NaN.
    let mut m = pushed(SlipCurve::default(), SpeedSource, 0.0, 0.0)?;
    m.connect("input.y", "driver.w_ref")?;
    let r = run(m, 1.0)?;
    for name in ["tyre.slip", "tyre.f", "body.v"] {
        assert!(
            r.column(name).ok_or("missing")?.iter().all(|&x| x == 0.0),
            "{name}"
        );
    }
    Ok(())
}

#[test]
fn bad_tyre_keys_are_named() {
    let bad = [
        (
            SlipTyre {
                radius: 0.0,
                ..SlipTyre::default()
            },
            "radius",
        ),
        (
            SlipTyre {
                f_n: -1.0,
                ..SlipTyre::default()
            },
            "f_n",
        ),
        (
            SlipTyre {
                v_min: 0.0,
                ..SlipTyre::default()
            },
            "v_min",
        ),
        (
            SlipTyre {
                curve: SlipCurve::Linear {
                    stiffness: 10.0,
                    mu_max: 0.0,
                },
                ..SlipTyre::default()
            },
            "mu_max",
        ),
        (
            SlipTyre {
                curve: SlipCurve::Magic {
                    b: 10.0,
                    c: 1.9,
                    d: 1.0,
                    e: 1.5,
                },
                ..SlipTyre::default()
            },
            "E",
        ),
    ];
    for (tyre, key) in bad {
        let e = Model::new("bad").add("tyre", tyre).unwrap_err();
        assert!(e.to_string().contains(&format!("'{key}'")), "{key}: {e}");
    }
}

#[test]
fn a_torque_beyond_the_curves_peak_stops_the_run_with_a_message() -> TestResult {
    // 1500 N·m at r = 0.3 m under 4000 N asks for μ = 1.25, above either curve's peak of 1.
    for curve in [LINEAR, SlipCurve::default()] {
        let mut m = pushed(curve, TorqueSource, 1500.0, 10.0)?;
        m.connect("input.y", "driver.tau")?;
        let e = run(m, 1.0).unwrap_err().to_string();
        println!("{e}");
        assert!(e.contains("tyre"), "{e}");
    }
    Ok(())
}
