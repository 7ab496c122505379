//! The lossy gear against closed forms: rolling forward with `flange_a` driving it loses
//! `(1 − eta_mf1)` of the power it takes in plus its bearing friction's; driven from
//! `flange_b` it passes on `eta_mf2` of it; at rest it holds until the drive exceeds what
//! its losses can carry; lossless, it is the ideal gear. Its parameter checks name the entry.

use std::error::Error;

use clutchwork_components::friction::LossyGear;
use clutchwork_components::rotational::{IdealGear, Inertia, TorqueSource};
use clutchwork_components::signals::{Constant, Ramp, Sine};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, EventKind, EventRecord, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

/// The gear's ratio, loss table `[eta_mf1, eta_mf2, tau_bf1, tau_bf2]` and the inertias on
/// its flanges: different efficiencies and frictions, so that each shows which one acts.
const RATIO: f64 = 3.0;
const LOSSES: [f64; 4] = [0.8, 0.7, 0.4, 0.3];
const J_A: f64 = 0.5;
const J_B: f64 = 2.0;
/// The outer flanges of the inertias on `flange_a` and on `flange_b`.
const A: &str = "inertia_a.flange_a";
const B: &str = "inertia_b.flange_b";

/// `inertia_a — gear — inertia_b`, the signal `source` driving the flange `driven` (the
/// outer flange of either inertia) through a torque source.
fn drivetrain(
    gear: impl Component + 'static,
    source: impl Component + 'static,
    driven: &str,
) -> Result<Model, ModelError> {
    let mut m = Model::new("gearbox");
    m.add("source", source)?;
    m.add("drive", TorqueSource)?;
    m.add("inertia_a", Inertia::new(J_A))?;
    m.add("gear", gear)?;
    m.add("inertia_b", Inertia::new(J_B))?;
    m.connect("source.y", "drive.tau")?;
    m.connect("inertia_a.flange_b", "gear.flange_a")?;
    m.connect("gear.flange_b", "inertia_b.flange_a")?;
    m.connect("drive.flange", driven)?;
    Ok(m)
}

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )?)
}

/// The `(from, to)` mode pairs of an event's transitions.
fn steps(e: &EventRecord) -> Vec<(&str, &str)> {
    (e.transitions.iter())
        .map(|t| (t.from.as_str(), t.to.as_str()))
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// A constant torque `T` on `flange_a`'s inertia: the gear breaks away at once and rolls
/// forward with `flange_a` driving, so `flange_b` gets `eta_mf1·tau_a − tau_bf1` (times the
/// ratio) and both accelerate uniformly,
/// `der(w_a) = ratio²·(eta_mf1·T − tau_bf1)/(J_b + ratio²·eta_mf1·J_a)`. The ledger: the gear
/// dissipates `(1 − eta_mf1)` of the work `W_a` it takes in at `flange_a` plus
/// `tau_bf1·phi_a`; `flange_b`'s inertia keeps the rest; every balance closes. `−T` gives
/// the mirror image, rolling backward: the bearing friction opposes the speed either way.
#[test]
fn rolling_forward_loses_the_mesh_share_and_the_bearing_friction() -> TestResult {
    for (direction, mode, name) in [(1.0, 1.0, "forward"), (-1.0, -1.0, "backward")] {
        rolling_with_flange_a_driving(direction, mode, name)?;
    }
    Ok(())
}

fn rolling_with_flange_a_driving(direction: f64, mode: f64, name: &str) -> TestResult {
    let torque = 5.0;
    let m = drivetrain(
        LossyGear::constant(RATIO, LOSSES),
        Constant {
            k: direction * torque,
        },
        A,
    )?;
    let (stop, [eta1, _, bf1, _]) = (2.0, LOSSES);
    let res = run(m, stop)?;
    let a_a = RATIO * RATIO * (eta1 * torque - bf1) / (J_B + RATIO * RATIO * eta1 * J_A);
    let tau_a = torque - J_A * a_a;
    let w_a = res.value_at("gear.w_a", stop).ok_or("no gear.w_a")?;
    let w_end = direction * a_a * stop;
    assert!(close(w_a, w_end, 1e-8), "{name}: {w_a} vs {w_end}");
    let w_b = res.value_at("inertia_b.w", stop).ok_or("no inertia_b.w")?;
    assert!(close(w_b * RATIO, w_a, 1e-12), "{name}: {w_b}");
    assert_eq!(res.value_at("gear.mode", stop), Some(mode), "{name}");
    assert_eq!(steps(&res.events[0]), [("free", "stuck"), ("stuck", name)]);

    let phi_a = 0.5 * a_a * stop * stop;
    let work_a = tau_a * phi_a;
    let e = &res.energy;
    let gear = e.component("gear").ok_or("no gear entry")?;
    let loss = (1.0 - eta1) * work_a + bf1 * phi_a;
    assert!(
        close(gear.dissipated, loss, 1e-8),
        "{name}: {gear:?} vs {loss}"
    );
    assert!(close(gear.port_work, gear.dissipated, 1e-8), "{gear:?}");
    let b = e.component("inertia_b").ok_or("no inertia_b entry")?;
    let kept = eta1 * work_a - bf1 * phi_a;
    assert!(
        close(b.stored_end - b.stored_start, kept, 1e-8),
        "{name}: {b:?} vs {kept}"
    );
    assert!(e.relative_residual() <= 1e-9, "{e:#?}");
    Ok(())
}

/// A constant torque `T` on `flange_b`'s inertia: the power flows backward through the gear,
/// so `flange_a` gets `eta_mf2` of what `flange_b` brings less its bearing friction:
/// `der(w_b) = (T − ratio·tau_bf2)/(J_b + ratio²·J_a/eta_mf2)`; `eta_mf1` would give another
/// speed. The inertia on `flange_a` keeps `eta_mf2·(W_b − tau_bf2·phi_a)`.
#[test]
fn driven_from_flange_b_the_gear_uses_the_other_efficiency() -> TestResult {
    let torque = 5.0;
    let m = drivetrain(
        LossyGear::constant(RATIO, LOSSES),
        Constant { k: torque },
        B,
    )?;
    let (stop, [eta1, eta2, _, bf2]) = (2.0, LOSSES);
    let res = run(m, stop)?;
    let a_b = (torque - RATIO * bf2) / (J_B + RATIO * RATIO * J_A / eta2);
    let with_eta1 = (torque - RATIO * bf2) / (J_B + RATIO * RATIO * J_A / eta1);
    let w_b = res.value_at("inertia_b.w", stop).ok_or("no inertia_b.w")?;
    assert!(close(w_b, a_b * stop, 1e-8), "{w_b} vs {}", a_b * stop);
    assert!(!close(w_b, with_eta1 * stop, 1e-3));
    assert_eq!(res.value_at("gear.mode", stop), Some(1.0));

    // tau_b = −ratio·(tau_a/eta_mf2 − tau_bf2) with tau_a = −J_a·ratio·der(w_b).
    let tau_a = -J_A * RATIO * a_b;
    let tau_b = -RATIO * (tau_a / eta2 - bf2);
    let (phi_b, phi_a) = (0.5 * a_b * stop * stop, 0.5 * RATIO * a_b * stop * stop);
    let brought = tau_b * phi_b - bf2 * phi_a;
    let e = &res.energy;
    let a = e.component("inertia_a").ok_or("no inertia_a entry")?;
    assert!(
        close(a.stored_end - a.stored_start, eta2 * brought, 1e-8),
        "{a:?} vs {}",
        eta2 * brought
    );
    let gear = e.component("gear").ok_or("no gear entry")?;
    let loss = (1.0 - eta2) * brought + bf2 * phi_a;
    assert!(close(gear.dissipated, loss, 1e-8), "{gear:?} vs {loss}");
    assert!(e.relative_residual() <= 1e-9, "{e:#?}");
    Ok(())
}

/// A drive torque ramping up as `k·t` on `flange_a`'s inertia, nothing on `flange_b`'s: at
/// rest the gear must hold `tauLoss = tau_a = k·t`, and it can hold up to the forward loss
/// at rest `(1 − eta_mf1)·tau_a + tau_bf1`: it breaks away when `eta_mf1·k·t = tau_bf1`, at
/// `t = tau_bf1/(eta_mf1·k)`, and stands exactly still before.
#[test]
fn at_rest_it_holds_until_the_drive_exceeds_what_its_losses_carry() -> TestResult {
    let k = 1.0;
    let ramp = Ramp {
        height: 10.0 * k,
        duration: 10.0,
        offset: 0.0,
        start: 0.0,
    };
    let m = drivetrain(LossyGear::constant(RATIO, LOSSES), ramp, A)?;
    let [eta1, _, bf1, _] = LOSSES;
    let t_break = bf1 / (eta1 * k);
    let res = run(m, 1.0)?;
    let breakaway: Vec<_> = res
        .events_of("gear")
        .filter(|e| e.kind != EventKind::Initial)
        .collect();
    assert_eq!(breakaway.len(), 1, "{:#?}", res.events);
    assert!(
        (breakaway[0].time - t_break).abs() < 1e-9,
        "{}",
        breakaway[0].time
    );
    assert_eq!(steps(breakaway[0]), [("stuck", "forward")]);
    let (w, loss) = (
        res.column("inertia_a.w").ok_or("no inertia_a.w")?,
        res.column("gear.tauLoss").ok_or("no gear.tauLoss")?,
    );
    for (i, &t) in res.time.iter().enumerate() {
        if t < t_break {
            assert_eq!(w[i], 0.0, "w({t})");
            assert!(
                (loss[i] - k * t).abs() < 1e-12,
                "tauLoss({t}) = {}",
                loss[i]
            );
        } else if t > t_break + 0.01 {
            assert!(w[i] > 0.0, "w({t})");
        }
    }
    Ok(())
}

/// The lossless table is the ideal gear: the same speeds as [`IdealGear`] under a sine drive,
/// nothing dissipated, `mode` always 2. A negative ratio reverses `flange_b`.
#[test]
fn a_lossless_gear_is_the_ideal_gear() -> TestResult {
    let ratio = -2.5;
    let drive = || Sine::new(3.0, 0.5, 0.0);
    let lossy = run(
        drivetrain(
            LossyGear {
                ratio,
                ..LossyGear::default()
            },
            drive(),
            A,
        )?,
        3.0,
    )?;
    let ideal = run(drivetrain(IdealGear { ratio }, drive(), A)?, 3.0)?;
    let (a, b) = (
        lossy.column("inertia_b.w").ok_or("no inertia_b.w")?,
        ideal.column("inertia_b.w").ok_or("no inertia_b.w")?,
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{x} vs {y}");
    }
    assert!(b.iter().any(|w| w.abs() > 0.5));
    assert!(lossy
        .column("gear.mode")
        .ok_or("no gear.mode")?
        .iter()
        .all(|&m| m == 2.0));
    let gear = lossy.energy.component("gear").ok_or("no gear entry")?;
    assert_eq!(gear.dissipated, 0.0);
    Ok(())
}

/// The error a gear with these settings gives when added to a model, as
/// `(parameter, value)`.
fn refused(gear: LossyGear) -> Option<(String, f64)> {
    match Model::new("m").add("gear", gear) {
        Err(ModelError::InvalidParameter {
            component,
            parameter,
            value,
            ..
        }) if component == "gear" => Some((parameter, value)),
        _ => None,
    }
}

#[test]
fn bad_settings_are_errors_naming_the_entry() {
    let good = LossyGear {
        ratio: 2.0,
        speeds: vec![0.0, 100.0],
        eta_mf1: vec![0.9, 0.8],
        eta_mf2: vec![0.85, 0.75],
        tau_bf1: vec![0.1, 0.3],
        tau_bf2: vec![0.1, 0.2],
        use_heat_port: false,
    };
    assert!(Model::new("m").add("gear", good.clone()).is_ok());
    let cases = [
        (
            LossyGear {
                ratio: 0.0,
                ..good.clone()
            },
            ("ratio", 0.0),
        ),
        (
            LossyGear {
                speeds: vec![],
                ..good.clone()
            },
            ("speeds", 0.0),
        ),
        (
            LossyGear {
                speeds: vec![1.0, 100.0],
                ..good.clone()
            },
            ("speeds[0]", 1.0),
        ),
        (
            LossyGear {
                speeds: vec![0.0, 0.0],
                ..good.clone()
            },
            ("speeds[1]", 0.0),
        ),
        (
            LossyGear {
                eta_mf1: vec![0.9],
                ..good.clone()
            },
            ("eta_mf1", 1.0),
        ),
        (
            LossyGear {
                eta_mf2: vec![0.85, 1.2],
                ..good.clone()
            },
            ("eta_mf2[1]", 1.2),
        ),
        (
            LossyGear {
                eta_mf1: vec![0.0, 0.8],
                ..good.clone()
            },
            ("eta_mf1[0]", 0.0),
        ),
        (
            LossyGear {
                tau_bf2: vec![0.1, -0.2],
                ..good.clone()
            },
            ("tau_bf2[1]", -0.2),
        ),
        (
            LossyGear {
                tau_bf1: vec![f64::NAN, 0.3],
                ..good.clone()
            },
            ("tau_bf1[0]", f64::NAN),
        ),
    ];
    for (gear, (parameter, value)) in cases {
        let (p, v) = refused(gear.clone()).unwrap_or_else(|| panic!("{gear:?} accepted"));
        assert_eq!(p, parameter);
        assert!(v == value || (v.is_nan() && value.is_nan()), "{p}: {v}");
    }
}
