//! The math and continuous blocks against their closed forms: each algebraic block sample by
//! sample on sines of different frequencies, each dynamic block's response to a step or a
//! ramp.

use std::f64::consts::PI;

use clutchwork_components::continuous::{Derivative, FirstOrder, Integrator};
use clutchwork_components::math::{Abs, DeadZone, Division, Max, Min, Product, Sign};
use clutchwork_components::signals::{Constant, Ramp};
use clutchwork_core::{Component, Model, ModelError};

mod block_run;

use block_run::{check_samples, run, sine, TestResult};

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
        Integrator {
            k,
            y_start: y0,
            ..Integrator::default()
        },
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
