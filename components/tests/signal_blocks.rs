//! The math and continuous blocks against their closed forms: each algebraic block sample by
//! sample on sines of different frequencies, each dynamic block's response to a step or a
//! ramp.

use std::error::Error;
use std::f64::consts::PI;

use clutchwork_components::continuous::{Derivative, FirstOrder, Integrator};
use clutchwork_components::math::{Abs, DeadZone, Division, Max, Min, Product, Sign};
use clutchwork_components::signals::{Constant, Ramp, Sine};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimError, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

/// `block` fed by `inputs` (each a source and the block's input it drives), run for `stop`
/// seconds with output every millisecond.
fn run(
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

fn sine(amplitude: f64, hz: f64, offset: f64) -> Box<dyn Component> {
    Box::new(Sine {
        amplitude,
        frequency: hz,
        phase: 0.0,
        offset,
        start: 0.0,
    })
}

/// Every sample of `b.y` against `f` of the inputs' samples.
fn check_samples(r: &SimResult, inputs: &[&str], f: &dyn Fn(&[f64]) -> f64) -> TestResult {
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

#[test]
fn the_algebraic_blocks_are_their_functions_at_every_sample() -> TestResult {
    let two = || vec![(sine(2.0, 1.0, 0.5), "u1"), (sine(1.5, 2.7, 0.2), "u2")];
    let r = run(Product, two(), 1.0)??;
    check_samples(&r, &["u1", "u2"], &|u| u[0] * u[1])?;
    let r = run(Min, two(), 1.0)??;
    check_samples(&r, &["u1", "u2"], &|u| u[0].min(u[1]))?;
    let r = run(Max, two(), 1.0)??;
    check_samples(&r, &["u1", "u2"], &|u| u[0].max(u[1]))?;
    // A divisor that stays away from zero.
    let r = run(
        Division,
        vec![(sine(2.0, 1.0, 0.5), "u1"), (sine(1.0, 2.7, 3.0), "u2")],
        1.0,
    )??;
    check_samples(&r, &["u1", "u2"], &|u| u[0] / u[1])?;
    let one = || vec![(sine(2.0, 1.3, 0.4), "u")];
    let r = run(Abs, one(), 1.0)??;
    check_samples(&r, &["u"], &|u| u[0].abs())?;
    let r = run(Sign, one(), 1.0)??;
    check_samples(&r, &["u"], &|u| u[0].signum() * f64::from(u[0] != 0.0))?;
    let band = DeadZone {
        u_max: 0.5,
        u_min: -1.0,
    };
    let r = run(band, one(), 1.0)??;
    check_samples(&r, &["u"], &|u| {
        if u[0] > 0.5 {
            u[0] - 0.5
        } else if u[0] < -1.0 {
            u[0] + 1.0
        } else {
            0.0
        }
    })
}

#[test]
fn a_dead_zone_keeps_its_band_the_right_way_round() -> TestResult {
    let mut m = Model::new("band");
    let e = m
        .add(
            "b",
            DeadZone {
                u_max: -1.0,
                u_min: 1.0,
            },
        )
        .unwrap_err();
    assert!(matches!(e, ModelError::RelationBroken { .. }), "{e}");
    m.add("b", DeadZone::default())?;
    assert!(m.set_param("b.u_min", 2.0).is_err());
    Ok(())
}

#[test]
fn a_division_by_a_signal_that_reaches_zero_stops_the_run_there() -> TestResult {
    let divisor: Box<dyn Component> = Box::new(Ramp {
        height: -2.0,
        duration: 1.0,
        offset: 1.0,
        start: 0.0,
    });
    let constant: Box<dyn Component> = Box::new(Constant { k: 1.0 });
    let e = run(Division, vec![(constant, "u1"), (divisor, "u2")], 1.0)?.unwrap_err();
    // u2 = 1 − 2t reaches zero at 0.5 s; the run cannot pass it.
    let text = e.to_string();
    assert!(
        text.starts_with("at t = 0.5: 'b.y' of b became inf, which is not a finite number"),
        "{text}"
    );
    Ok(())
}

#[test]
fn an_integrator_of_a_sine_is_its_cosine() -> TestResult {
    let (k, hz, y0) = (3.0, 2.0, 0.25);
    let r = run(
        Integrator { k, y_start: y0 },
        vec![(sine(1.0, hz, 0.0), "u")],
        1.0,
    )??;
    let w = 2.0 * PI * hz;
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        let want = y0 + k * (1.0 - (w * t).cos()) / w;
        assert!((y - want).abs() < 1e-7, "t = {t}: {y} vs {want}");
    }
    Ok(())
}

#[test]
fn a_first_order_lag_rises_exponentially_to_its_gain() -> TestResult {
    let (k, t_c, y0, u) = (2.0, 0.2, 0.5, 1.5);
    let step: Box<dyn Component> = Box::new(Constant { k: u });
    let r = run(
        FirstOrder {
            k,
            t: t_c,
            y_start: y0,
        },
        vec![(step, "u")],
        1.0,
    )??;
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        let want = k * u + (y0 - k * u) * (-t / t_c).exp();
        assert!((y - want).abs() < 1e-7, "t = {t}: {y} vs {want}");
    }
    let e = Model::new("lag")
        .add(
            "b",
            FirstOrder {
                t: 0.0,
                ..FirstOrder::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'t'"), "{e}");
    Ok(())
}

#[test]
fn a_filtered_derivative_of_a_ramp_settles_on_its_slope() -> TestResult {
    let (k, t_c, slope) = (2.0, 0.05, 3.0);
    let ramp: Box<dyn Component> = Box::new(Ramp {
        height: slope * 10.0,
        duration: 10.0,
        offset: 0.0,
        start: 0.0,
    });
    let r = run(
        Derivative {
            k,
            t: t_c,
            x_start: 0.0,
        },
        vec![(ramp, "u")],
        1.0,
    )??;
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        let want = k * slope * (1.0 - (-t / t_c).exp());
        assert!((y - want).abs() < 1e-6, "t = {t}: {y} vs {want}");
    }
    Ok(())
}
