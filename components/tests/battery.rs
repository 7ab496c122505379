//! The battery against closed forms: its charge integrates its current, its terminal voltage
//! is the open-circuit voltage of that charge less the resistance's drop, its limits are
//! events at the times the charge reaches them, and its energy balance closes with what the
//! cells supplied equal to the integral of the open-circuit voltage over the charge. A
//! converter between the pack and a load sets the load's voltage and draws the same power
//! from the pack.

use std::error::Error;

use clutchwork_components::electrical::{Battery, CurrentSource, DcDcConverter, Ground, Resistor};
use clutchwork_components::signals::Constant;
use clutchwork_core::{HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, EventKind, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

/// A pack of 2 A·h between 10 V empty and 12 V full (linear) with 0.1 Ω, at 30 %.
fn pack() -> Battery {
    Battery {
        soc_points: vec![0.0, 1.0],
        ocv_values: vec![10.0, 12.0],
        r: 0.1,
        capacity: 2.0 * 3600.0,
        soc0: 0.3,
        soc_min: 0.1,
        soc_max: 0.9,
    }
}

/// `battery` charged by a constant current `current` (negative: discharged) for `stop` s.
fn charged(battery: Battery, current: f64, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let mut m = Model::new("charge");
    m.add("cell", battery)?;
    m.add("source", CurrentSource)?;
    m.add("current", Constant { k: current })?;
    m.add("ground", Ground)?;
    // The source drives its current out of its n into the cell's p.
    m.connect("source.n", "cell.p")?;
    m.connect("cell.n", "source.p")?;
    m.connect("cell.n", "ground.p")?;
    m.connect("current.y", "source.i")?;
    let sys = HybridSystem::new(m)?;
    let opts = SimOptions::until(stop).every(10.0).tolerances(1e-10, 1e-12);
    Ok(simulate(&sys, &opts)?)
}

/// The open-circuit voltage of `pack` at `soc`.
fn ocv(soc: f64) -> f64 {
    10.0 + 2.0 * soc.clamp(0.0, 1.0)
}

#[test]
fn a_charging_current_fills_the_pack_and_reports_it_full() -> TestResult {
    let (i, q) = (4.0, 7200.0);
    let stop = 1500.0;
    let r = charged(pack(), i, stop)?;
    let (soc, v) = (
        r.column("cell.soc").ok_or("no soc")?,
        r.column("cell.v").ok_or("no v")?,
    );
    for k in 0..r.time.len() {
        let want = 0.3 + i * r.time[k] / q;
        assert!(
            (soc[k] - want).abs() < 1e-9,
            "t = {}: soc {} vs {want}",
            r.time[k],
            soc[k]
        );
        let volts = ocv(soc[k]) + 0.1 * i;
        assert!(
            (v[k] - volts).abs() < 1e-9,
            "t = {}: v {} vs {volts}",
            r.time[k],
            v[k]
        );
    }
    // Full at soc_max = 0.9: 0.6 of the capacity after the start.
    let full: Vec<f64> = (r.events_of("cell"))
        .filter(|e| e.kind == EventKind::State)
        .map(|e| e.time)
        .collect();
    let t_full = 0.6 * q / i;
    assert_eq!(full.len(), 1, "{full:?}");
    assert!((full[0] - t_full).abs() < 1e-6, "{} vs {t_full}", full[0]);
    assert_eq!(
        r.value_at("cell.charge", stop),
        Some(2.0),
        "the mode `full`"
    );
    // Energy: the cells took ∫ocv·i dt = q·∫ocv dsoc (negative supply), the resistance
    // dissipated R·i²·t, and the source supplied both.
    let ledger = &r.energy;
    assert!(
        ledger.relative_residual() < 1e-8,
        "{:e}",
        ledger.relative_residual()
    );
    let cell = ledger.component("cell").ok_or("no cell entry")?;
    // Past soc = 1 the open-circuit voltage holds at 12 V (the limits only report).
    let soc_end = 0.3 + i * stop / q;
    let stored = q * (10.0 * 0.7 + (1.0 - 0.09)) + q * (soc_end - 1.0) * 12.0;
    assert!(
        (cell.supplied + stored).abs() < 1e-6 * stored,
        "{cell:?} vs {stored}"
    );
    let heat = 0.1 * i * i * stop;
    assert!(
        (cell.dissipated - heat).abs() < 1e-6 * heat,
        "{cell:?} vs {heat}"
    );
    Ok(())
}

#[test]
fn a_discharging_current_empties_the_pack_and_reports_it_empty() -> TestResult {
    let (i, q) = (-3.0, 7200.0);
    let r = charged(pack(), i, 1200.0)?;
    let t_empty = (0.3 - 0.1) * q / -i;
    let empty = (r.events_of("cell"))
        .find(|e| e.transitions.iter().any(|t| t.to == "empty"))
        .ok_or("no empty event")?;
    assert!(
        (empty.time - t_empty).abs() < 1e-6,
        "{} vs {t_empty}",
        empty.time
    );
    // The voltage sags by the resistance's drop below the open-circuit voltage.
    let soc = r.value_at("cell.soc", 100.0).ok_or("no soc")?;
    let v = r.value_at("cell.v", 100.0).ok_or("no v")?;
    assert!((v - (ocv(soc) - 0.1 * 3.0)).abs() < 1e-9, "{v}");
    // Past its last point the open-circuit voltage holds: at 1200 s the charge is below 0.
    assert!(r.value_at("cell.soc", 1200.0).ok_or("no soc")? < 0.0);
    assert_eq!(r.value_at("cell.ocv", 1200.0), Some(10.0));
    Ok(())
}

#[test]
fn a_battery_refuses_a_table_or_limits_it_cannot_hold() {
    let bad = |b: Battery| Model::new("m").add("cell", b).unwrap_err().to_string();
    let e = bad(Battery {
        soc_points: vec![0.0, 0.5, 0.4],
        ocv_values: vec![1.0, 2.0, 3.0],
        ..pack()
    });
    assert!(e.contains("'soc_points[2]'"), "{e}");
    let e = bad(Battery {
        ocv_values: vec![10.0],
        ..pack()
    });
    assert!(e.contains("'ocv_values'"), "{e}");
    let e = bad(Battery {
        ocv_values: vec![10.0, -1.0],
        ..pack()
    });
    assert!(e.contains("'ocv_values[1]'"), "{e}");
    let e = bad(Battery {
        capacity: 0.0,
        ..pack()
    });
    assert!(e.contains("'capacity'"), "{e}");
    let e = Model::new("m")
        .add(
            "cell",
            Battery {
                soc_min: 0.9,
                soc_max: 0.5,
                ..pack()
            },
        )
        .unwrap_err();
    assert!(matches!(e, ModelError::RelationBroken { .. }), "{e}");
}

#[test]
fn a_converter_sets_its_output_voltage_and_draws_the_same_power_from_the_pack() -> TestResult {
    // 6 V on 2 Ω from the 11-volt-ish pack: the load takes 3 A, 18 W; the pack delivers
    // 18 W plus its own loss, i1 solving (ocv − R·i1)·i1 = 18 (the smaller root).
    let mut m = Model::new("converted");
    m.add("cell", pack())?;
    m.add("converter", DcDcConverter)?;
    m.add("load", Resistor { r: 2.0 })?;
    m.add("command", Constant { k: 6.0 })?;
    m.add("ground", Ground)?;
    m.connect("cell.p", "converter.p1")?;
    m.connect("cell.n", "converter.n1")?;
    m.connect("converter.p2", "load.p")?;
    m.connect("load.n", "converter.n2")?;
    m.connect("cell.n", "ground.p")?;
    m.connect("converter.n2", "ground.p")?;
    m.connect("command.y", "converter.v_ref")?;
    let r = simulate(
        &HybridSystem::new(m)?,
        &SimOptions::until(600.0)
            .every(60.0)
            .tolerances(1e-10, 1e-12),
    )?;
    let at = |name: &str, t: f64| r.value_at(name, t).unwrap();
    assert!((at("load.i", 600.0) - 3.0).abs() < 1e-9);
    for t in [0.0, 300.0, 600.0] {
        let (v1, i1) = (at("converter.v1", t), at("converter.i1", t));
        assert!((v1 * i1 - 18.0).abs() < 1e-9, "t = {t}: {} W", v1 * i1);
        let e = ocv(at("cell.soc", t));
        let want = (e - (e * e - 4.0 * 0.1 * 18.0).sqrt()) / (2.0 * 0.1);
        assert!((i1 - want).abs() < 1e-9, "t = {t}: {i1} A vs {want}");
    }
    // The pack's charge fell by the current it delivered, which rose as its voltage fell.
    let drawn = (0.3 - at("cell.soc", 600.0)) * 2.0 * 3600.0;
    let (first, last) = (at("converter.i1", 0.0), at("converter.i1", 600.0));
    assert!(drawn > 600.0 * first && drawn < 600.0 * last, "{drawn} A.s");
    assert!(r.energy.relative_residual() < 1e-9);
    Ok(())
}
