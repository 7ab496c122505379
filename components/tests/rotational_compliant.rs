//! Springs, dampers and gears against closed-form results.

use std::error::Error;
use std::f64::consts::PI;

use clutchwork_components::rotational::{
    Damper, ElastoBacklash, Fixed, IdealGear, Inertia, Spring, SpringDamper, TorqueSource,
};
use clutchwork_components::signals::Constant;
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

mod support;
use support::LockingClutch;

type TestResult = Result<(), Box<dyn Error>>;

/// `element` between a fixed support (its `flange_a`) and an inertia `body` spinning at `w0`.
fn grounded(element: impl Component, j: f64, w0: f64) -> Result<Model, ModelError> {
    let mut m = Model::new("grounded");
    m.add("support", Fixed)?;
    m.add("element", element)?;
    m.add("body", Inertia::spinning(j, w0))?;
    m.connect("support.flange", "element.flange_a")?;
    m.connect("element.flange_b", "body.flange_a")?;
    Ok(m)
}

fn run(m: Model, stop: f64, every: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop)
            .every(every)
            .tolerances(1e-10, 1e-12),
    )?)
}

fn col<'a>(res: &'a SimResult, name: &str) -> Result<&'a [f64], Box<dyn Error>> {
    res.column(name)
        .ok_or_else(|| format!("no column {name}").into())
}

#[test]
fn spring_and_inertia_oscillate_with_period_two_pi_sqrt_j_over_c() -> TestResult {
    let (j, c, w0): (f64, f64, f64) = (0.5, 200.0, 3.0);
    let omega = (c / j).sqrt();
    let period = 2.0 * PI / omega;
    let spring = Spring {
        c,
        ..Spring::default()
    };
    let res = run(grounded(spring, j, w0)?, 3.0 * period, period / 50.0)?;
    let (w, phi_rel, tau) = (
        col(&res, "body.w")?,
        col(&res, "element.phi_rel")?,
        col(&res, "element.tau")?,
    );
    let energy0 = 0.5 * j * w0 * w0;
    for (k, &t) in res.time.iter().enumerate() {
        assert!(
            (w[k] - w0 * (omega * t).cos()).abs() < 1e-7 * w0,
            "w({t}) = {}",
            w[k]
        );
        let phi = w0 / omega * (omega * t).sin();
        assert!((phi_rel[k] - phi).abs() < 1e-7 * w0 / omega);
        assert!((tau[k] - c * phi_rel[k]).abs() < 1e-9);
        let energy = 0.5 * j * w[k] * w[k] + 0.5 * c * phi_rel[k] * phi_rel[k];
        assert!(
            (energy - energy0).abs() < 1e-6 * energy0,
            "E({t}) = {energy}"
        );
    }
    // The period from the downward zero crossings of w (linear interpolation).
    let crossings: Vec<f64> = (1..w.len())
        .filter(|&k| w[k - 1] > 0.0 && w[k] <= 0.0)
        .map(|k| res.time[k - 1] + w[k - 1] / (w[k - 1] - w[k]) * (res.time[k] - res.time[k - 1]))
        .collect();
    assert_eq!(crossings.len(), 3);
    let measured = (crossings[2] - crossings[0]) / 2.0;
    // Interpolating a cosine linearly over 1/50 of its period errs by < 1e-4 of the period.
    assert!(
        (measured - period).abs() < 1e-4 * period,
        "{measured} vs {period}"
    );
    Ok(())
}

#[test]
fn a_relaxed_spring_offset_is_its_start() -> TestResult {
    // phi_rel starts at phi_rel0: no torque, the body stays at rest.
    let spring = Spring {
        c: 10.0,
        phi_rel0: 0.3,
        phi_rel_start: None,
    };
    let res = run(grounded(spring, 1.0, 0.0)?, 1.0, 0.25)?;
    for (&phi, &w) in col(&res, "element.phi_rel")?
        .iter()
        .zip(col(&res, "body.w")?)
    {
        assert_eq!((phi, w), (0.3, 0.0));
    }
    Ok(())
}

#[test]
fn damper_decays_the_speed_exponentially() -> TestResult {
    let (j, d, w0) = (2.0, 0.8, 5.0);
    let res = run(
        grounded(
            Damper {
                d,
                use_heat_port: false,
            },
            j,
            w0,
        )?,
        10.0,
        0.5,
    )?;
    for (k, &t) in res.time.iter().enumerate() {
        let exact = w0 * (-d * t / j).exp();
        assert!(
            (col(&res, "body.w")?[k] - exact).abs() < 1e-8 * w0,
            "t = {t}"
        );
        // w_rel = w_b − w_a = w; the damper's torque at flange_b is d·w, on the body −d·w.
        assert!((col(&res, "element.tau")?[k] - d * col(&res, "element.w_rel")?[k]).abs() < 1e-12);
        assert!((col(&res, "body.flange_a.tau")?[k] + d * exact).abs() < 1e-7 * d * w0);
    }
    Ok(())
}

#[test]
fn spring_damper_rings_down_as_the_damped_oscillator() -> TestResult {
    let (j, c, d, w0): (f64, f64, f64, f64) = (1.0, 100.0, 2.0, 4.0);
    let wn = (c / j).sqrt();
    let zeta = d / (2.0 * (c * j).sqrt());
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let sd = SpringDamper {
        c,
        d,
        phi_rel0: 0.0,
        phi_rel_start: None,
        use_heat_port: false,
    };
    let res = run(grounded(sd, j, w0)?, 3.0, 0.01)?;
    for (k, &t) in res.time.iter().enumerate() {
        // phi = w0/wd·e^(−ζ wn t)·sin(wd t); w = dphi/dt.
        let decay = (-zeta * wn * t).exp();
        let phi = w0 / wd * decay * (wd * t).sin();
        let w = w0 * decay * ((wd * t).cos() - zeta * wn / wd * (wd * t).sin());
        assert!((col(&res, "element.phi_rel")?[k] - phi).abs() < 1e-7 * w0 / wd);
        assert!((col(&res, "body.w")?[k] - w).abs() < 1e-7 * w0, "w({t})");
    }
    Ok(())
}

/// A torque `tau` on `input` (J1), geared by `ratio` to `output` (J2).
fn geared(ratio: f64, tau: f64, j1: f64, j2: f64) -> Result<Model, ModelError> {
    let mut m = Model::new("geared");
    m.add("torque", Constant { k: tau })?;
    m.add("drive", TorqueSource)?;
    m.add("input", Inertia::new(j1))?;
    m.add("gear", IdealGear { ratio })?;
    m.add("output", Inertia::new(j2))?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "input.flange_a")?;
    m.connect("input.flange_b", "gear.flange_a")?;
    m.connect("gear.flange_b", "output.flange_a")?;
    Ok(m)
}

#[test]
fn gear_scales_speed_by_the_ratio_and_torque_by_its_inverse() -> TestResult {
    let (tau, j1, j2) = (6.0, 0.2, 1.8);
    for ratio in [4.0, -3.0, 0.5] {
        let res = run(geared(ratio, tau, j1, j2)?, 1.0, 0.1)?;
        // Reflected to the input: (J1 + J2/ratio²)·a1 = tau.
        let a1 = tau / (j1 + j2 / (ratio * ratio));
        for (k, &t) in res.time.iter().enumerate() {
            let (w1, w2) = (col(&res, "input.w")?[k], col(&res, "output.w")?[k]);
            assert!(
                (w1 - a1 * t).abs() < 1e-9 * a1,
                "ratio {ratio}: w1({t}) = {w1}"
            );
            assert!(
                (w1 - ratio * w2).abs() < 1e-12 * a1,
                "ratio {ratio}: w1 = {w1}, w2 = {w2}"
            );
            let (ta, tb) = (
                col(&res, "gear.flange_a.tau")?[k],
                col(&res, "gear.flange_b.tau")?[k],
            );
            assert!((ratio * ta + tb).abs() < 1e-12 * tau);
            // The output body is driven by −flange_b.tau = J2·a2.
            assert!(
                (-tb - j2 * a1 / ratio).abs() < 1e-9 * tau,
                "ratio {ratio}: tau_b = {tb}"
            );
        }
    }
    Ok(())
}

#[test]
fn an_undamped_backlash_returns_the_body_at_its_speed_after_half_a_period_of_contact() -> TestResult
{
    // From the gap's centre at w0: free flight to the edge (b/2 at w0), an elastic contact of
    // half a period π·√(J/c) (without damping the spring alone pushes), back at −w0; no
    // torque in the gap, and the kinetic energy is the start's whenever apart.
    let (j, c, b, w0) = (0.5, 2e3, 0.2, 4.0);
    let backlash = ElastoBacklash {
        c,
        b,
        ..ElastoBacklash::default()
    };
    let res = run(grounded(backlash, j, w0)?, 0.2, 1e-3)?;
    // Into contact and out of it (at its end the damper's torque, 0, meets the spring's on
    // the way: forward_impact for no time before the gap).
    let contacts: Vec<(f64, &str)> = (res.events.iter())
        .flat_map(|e| e.transitions.iter().map(move |t| (e.time, t)))
        .filter(|(_, t)| t.from == "gap" || t.to == "gap")
        .map(|(time, t)| (time, t.to.as_str()))
        .collect();
    let t_hit = b / 2.0 / w0;
    let t_back = t_hit + PI * (j / c).sqrt();
    let t_other = t_back + b / w0;
    let expected = [
        (t_hit, "forward_impact"),
        (t_back, "gap"),
        (t_other, "backward_impact"),
    ];
    for ((t, to), (want_t, want_to)) in contacts.iter().zip(expected) {
        assert!(*to == want_to && (t - want_t).abs() < 1e-9, "{contacts:?}");
    }
    let w = res
        .value_at("body.w", 0.5 * (t_back + t_other))
        .ok_or("no w")?;
    assert!((w + w0).abs() < 1e-8, "{w}");
    assert_eq!(
        res.value_at("element.tau", 0.5 * (t_back + t_other)),
        Some(0.0)
    );
    assert!(res.energy.relative_residual() < 1e-8);
    assert!(
        res.energy.dissipated().abs() < 1e-8,
        "{}",
        res.energy.dissipated()
    );
    Ok(())
}

#[test]
fn a_backlash_of_nothing_is_a_spring_damper() -> TestResult {
    // b below MSL's 1e-10 rad: the plain characteristic, pulling included.
    let (c, d) = (400.0, 3.0);
    let elastic = ElastoBacklash {
        c,
        d,
        b: 1e-11,
        ..ElastoBacklash::default()
    };
    let plain = SpringDamper {
        c,
        d,
        phi_rel0: 0.0,
        phi_rel_start: None,
        use_heat_port: false,
    };
    let a = run(grounded(elastic, 1.0, 2.0)?, 1.0, 0.05)?;
    let b = run(grounded(plain, 1.0, 2.0)?, 1.0, 0.05)?;
    assert_eq!(col(&a, "body.w")?, col(&b, "body.w")?);
    // The backlash keeps the side of 1e-10 it was built on.
    let mut m = grounded(ElastoBacklash::default(), 1.0, 0.0)?;
    let e = m.set_param("element.b", 0.1).unwrap_err();
    assert!(e.to_string().contains("'b'"), "{e}");
    Ok(())
}

fn expect_invalid(c: impl Component, parameter: &str) {
    let mut m = Model::new("bad");
    match m.add("x", c) {
        Err(ModelError::InvalidParameter {
            component,
            parameter: p,
            ..
        }) => assert_eq!((component.as_str(), p.as_str()), ("x", parameter)),
        other => panic!("expected an invalid '{parameter}', got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    expect_invalid(
        Spring {
            c: 0.0,
            phi_rel0: 0.0,
            phi_rel_start: None,
        },
        "c",
    );
    expect_invalid(
        Spring {
            c: 1.0,
            phi_rel0: f64::NAN,
            phi_rel_start: None,
        },
        "phi_rel0",
    );
    expect_invalid(
        Damper {
            d: -1.0,
            use_heat_port: false,
        },
        "d",
    );
    expect_invalid(
        SpringDamper {
            c: 1.0,
            d: 0.0,
            phi_rel0: 0.0,
            phi_rel_start: None,
            use_heat_port: false,
        },
        "d",
    );
    expect_invalid(IdealGear { ratio: 0.0 }, "ratio");
    for (b, d, name) in [(-0.1, 0.0, "b"), (f64::NAN, 0.0, "b"), (0.1, -1.0, "d")] {
        expect_invalid(
            ElastoBacklash {
                b,
                d,
                ..ElastoBacklash::default()
            },
            name,
        );
    }
    expect_invalid(
        IdealGear {
            ratio: f64::INFINITY,
        },
        "ratio",
    );
}

#[test]
fn locking_onto_a_gear_conserves_the_reflected_momentum() -> TestResult {
    // J1 spins at w10; a clutch locks it onto the gear's input at t = 0.05, J2 resting behind
    // the gear: a plastic collision of J1 with J2 reflected, J2/ratio², through the impulse
    // balance ratio·P_a + P_b = 0 of the gear equation.
    let (j1, j2, ratio, w10, t_lock) = (0.5, 2.0, 2.0, 12.0, 0.05);
    let mut m = Model::new("meshing");
    m.add("input", Inertia::spinning(j1, w10))?;
    m.add("clutch", LockingClutch { t_lock })?;
    m.add("gear", IdealGear { ratio })?;
    m.add("output", Inertia::new(j2))?;
    m.connect("input.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "gear.flange_a")?;
    m.connect("gear.flange_b", "output.flange_a")?;
    let res = run(m, 0.1, 0.05)?;
    let w1 = j1 * w10 / (j1 + j2 / (ratio * ratio));
    assert!((res.value_at("input.w", 0.1).ok_or("no w")? - w1).abs() < 1e-12 * w10);
    assert!((res.value_at("output.w", 0.1).ok_or("no w")? - w1 / ratio).abs() < 1e-12 * w10);
    let lock = res
        .events
        .iter()
        .find(|e| e.time == t_lock)
        .ok_or("no lock event")?;
    let expected = 0.5 * j1 * w10 * w10 - 0.5 * (j1 + j2 / (ratio * ratio)) * w1 * w1;
    assert!(
        (lock.energy_lost - expected).abs() < 1e-9 * expected,
        "lost {}, expected {expected}",
        lock.energy_lost
    );
    Ok(())
}
