//! The thermal domain against closed forms: a resistor heating its winding, which loses heat
//! to the surroundings through a conductance (the first-order rise to `R·I²/G`, and with a
//! temperature-dependent resistance the steady state of the quadratic), a prescribed heat
//! flow's linear rise, a sensor's reading; and the energy balance that follows the heat from
//! the resistor into the winding and out to the surroundings.

use std::error::Error;

use clutchwork_components::electrical::{CurrentSource, Ground, HeatingResistor, VoltageSource};
use clutchwork_components::signals::Constant;
use clutchwork_components::thermal::{
    Convection, FixedTemperature, HeatCapacitor, PrescribedHeatFlow, TemperatureSensor,
    ThermalConductor,
};
use clutchwork_core::{Component, HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

const AMBIENT: f64 = 293.15;

/// A heating resistor driven by `source` (a current or voltage source fed `value`), its heat
/// port on a winding of `C = 500 J/K` from ambient, lost through `G = 2 W/K` to ambient.
fn heated(
    resistor: HeatingResistor,
    source: Box<dyn Component>,
    input: &str,
    value: f64,
    stop: f64,
) -> Result<SimResult, Box<dyn Error>> {
    let mut m = Model::new("heated");
    m.add("u", Constant { k: value })?;
    m.add("source", source)?;
    m.add("r", resistor)?;
    m.add("ground", Ground)?;
    m.add(
        "winding",
        HeatCapacitor {
            c: 500.0,
            t0: AMBIENT,
        },
    )?;
    m.add("loss", ThermalConductor { g: 2.0 })?;
    m.add("ambient", FixedTemperature { t: AMBIENT })?;
    m.add("thermometer", TemperatureSensor)?;
    m.connect("u.y", &format!("source.{input}"))?;
    m.connect("source.p", "r.p")?;
    m.connect("r.n", "source.n")?;
    m.connect("source.n", "ground.p")?;
    m.connect("r.heat_port", "winding.port")?;
    m.connect("winding.port", "loss.port_a")?;
    m.connect("loss.port_b", "ambient.port")?;
    m.connect("thermometer.port", "winding.port")?;
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop)
            .every(stop / 200.0)
            .tolerances(1e-10, 1e-12),
    )?)
}

#[test]
fn a_resistor_heats_its_winding_to_where_the_loss_carries_its_power_away() -> TestResult {
    // Constant R (alpha = 0), a current of 3 A: P = R·I² = 18 W, the winding rises as
    // T = T_a + (P/G)·(1 − exp(−G·t/C)), time constant C/G = 250 s.
    let resistor = HeatingResistor {
        r_ref: 2.0,
        t_ref: AMBIENT,
        alpha: 0.0,
    };
    let r = heated(resistor, Box::new(CurrentSource), "i", -3.0, 1000.0)?;
    let t = r.column("winding.port.T").ok_or("no T")?;
    let sensed = r.column("thermometer.T").ok_or("no sensor")?;
    for k in 0..r.time.len() {
        let want = AMBIENT + 9.0 * (1.0 - (-2.0 * r.time[k] / 500.0).exp());
        assert!(
            (t[k] - want).abs() < 1e-6,
            "t = {}: {} vs {want}",
            r.time[k],
            t[k]
        );
        assert_eq!(sensed[k], t[k]);
    }
    // The heat follows the energy ledger: the source supplied P·t, the winding stored
    // C·ΔT, the surroundings took the rest, and the resistor kept nothing.
    let ledger = &r.energy;
    assert!(
        ledger.relative_residual() < 1e-8,
        "{:e}",
        ledger.relative_residual()
    );
    let supplied = ledger.component("source").ok_or("no source")?.supplied;
    assert!((supplied - 18.0 * 1000.0).abs() < 1e-6 * 18e3, "{supplied}");
    let winding = ledger.component("winding").ok_or("no winding")?;
    let stored = winding.stored_end - winding.stored_start;
    assert!((stored - 500.0 * (t[t.len() - 1] - AMBIENT)).abs() < 1e-6 * stored);
    let ambient = ledger.component("ambient").ok_or("no ambient")?;
    assert!(
        (ambient.supplied + (supplied - stored)).abs() < 1e-6 * supplied,
        "{ambient:?}"
    );
    let resistor = ledger.component("r").ok_or("no resistor")?;
    assert!(resistor.port_work.abs() < 1e-6 * supplied, "{resistor:?}");
    Ok(())
}

#[test]
fn a_resistance_that_grows_with_its_temperature_settles_where_the_quadratic_says() -> TestResult {
    // 12 V across R = R_ref·(1 + a·ΔT): steady when V²/R = G·ΔT, that is
    // a·G·ΔT² + G·ΔT − V²/R_ref = 0.
    let (v, r_ref, a, g) = (12.0, 2.0, 4e-3, 2.0);
    let resistor = HeatingResistor {
        r_ref,
        t_ref: AMBIENT,
        alpha: a,
    };
    let r = heated(resistor, Box::new(VoltageSource), "v", v, 5000.0)?;
    let rise = (-g + (g * g + 4.0 * a * g * v * v / r_ref).sqrt()) / (2.0 * a * g);
    let t_end = r.value_at("winding.port.T", 5000.0).ok_or("no T")?;
    // Twenty time constants: settled to round-off.
    assert!(
        (t_end - AMBIENT - rise).abs() < 1e-6 * rise,
        "{} vs {rise}",
        t_end - AMBIENT
    );
    let r_end = r.value_at("r.R", 5000.0).ok_or("no R")?;
    assert!((r_end - r_ref * (1.0 + a * rise)).abs() < 1e-9, "{r_end}");
    assert!(r.energy.relative_residual() < 1e-8);
    Ok(())
}

#[test]
fn a_prescribed_heat_flow_raises_a_capacity_linearly() -> TestResult {
    let mut m = Model::new("heater");
    m.add("q", Constant { k: 50.0 })?;
    m.add("heater", PrescribedHeatFlow)?;
    m.add(
        "block",
        HeatCapacitor {
            c: 200.0,
            t0: 300.0,
        },
    )?;
    m.connect("q.y", "heater.Q_flow")?;
    m.connect("heater.port", "block.port")?;
    let r = simulate(&HybridSystem::new(m)?, &SimOptions::until(10.0))?;
    let t = r.value_at("block.port.T", 10.0).ok_or("no T")?;
    assert!((t - (300.0 + 50.0 * 10.0 / 200.0)).abs() < 1e-9, "{t}");
    assert!(r.energy.relative_residual() < 1e-9);
    let e = Model::new("m")
        .add("c", HeatCapacitor { c: 0.0, t0: 300.0 })
        .unwrap_err();
    assert!(e.to_string().contains("'C'"), "{e}");
    Ok(())
}

#[test]
fn a_stalled_motor_heats_its_winding_through_its_heat_port() -> TestResult {
    use clutchwork_components::electrical::DcPmMachine;
    use clutchwork_components::rotational::Fixed;
    // 3 V on a locked rotor of R_a = 50 mΩ: 60 A, 180 W into a winding of 900 J/K that
    // loses 1.5 W/K: a rise to 120 K with a time constant of 600 s (alpha = 0).
    let mut m = Model::new("stalled");
    m.add("u", Constant { k: 3.0 })?;
    m.add("source", VoltageSource)?;
    m.add("ground", Ground)?;
    m.add(
        "motor",
        DcPmMachine {
            use_heat_port: true,
            alpha: 0.0,
            ..DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5)
        },
    )?;
    m.add("lock", Fixed)?;
    m.add(
        "winding",
        HeatCapacitor {
            c: 900.0,
            t0: AMBIENT,
        },
    )?;
    m.add("loss", ThermalConductor { g: 1.5 })?;
    m.add("ambient", FixedTemperature { t: AMBIENT })?;
    m.connect("u.y", "source.v")?;
    m.connect("source.p", "motor.p")?;
    m.connect("source.n", "motor.n")?;
    m.connect("source.n", "ground.p")?;
    m.connect("motor.flange", "lock.flange")?;
    m.connect("motor.heat_port", "winding.port")?;
    m.connect("winding.port", "loss.port_a")?;
    m.connect("loss.port_b", "ambient.port")?;
    let sys = HybridSystem::new(m)?;
    let r = simulate(
        &sys,
        &SimOptions::until(1200.0)
            .every(60.0)
            .tolerances(1e-10, 1e-12),
    )?;
    for (t, temp) in r.time.iter().zip(r.column("winding.port.T").ok_or("no T")?) {
        let want = AMBIENT + 120.0 * (1.0 - (-t / 600.0).exp());
        // The armature current's rise (L/R = 20 ms) delays the heating by that much.
        assert!((temp - want).abs() < 1e-2, "t = {t}: {temp} vs {want}");
    }
    assert!(
        r.energy.relative_residual() < 1e-8,
        "{:e}",
        r.energy.relative_residual()
    );
    Ok(())
}

#[test]
fn an_excited_machine_heats_each_winding_through_its_own_port() -> TestResult {
    use clutchwork_components::electrical::DcEeMachine;
    use clutchwork_components::rotational::Fixed;
    // Locked rotor: 3 V on R_a = 50 mΩ (alpha = 0) is 180 W into the armature's winding;
    // 100 V on the field's R_f = 100 Ω at 20 °C growing with alpha_f = 3.9e-3 /K into its
    // own: at steady state G·ΔT = V²/(R_f·(1 + alpha_f·ΔT)), a quadratic in ΔT. Each winding
    // holds 10 J/K and loses G = 2 W/K to the ambient at 20 °C (time constant 5 s).
    let (g, alpha_f) = (2.0, 3.9e-3);
    let mut m = Model::new("excited");
    m.add("ua", Constant { k: 3.0 })?;
    m.add("armature_source", VoltageSource)?;
    m.add("uf", Constant { k: 100.0 })?;
    m.add("field_source", VoltageSource)?;
    m.add("ground", Ground)?;
    m.add(
        "motor",
        DcEeMachine {
            use_heat_port: true,
            alpha: 0.0,
            alpha_f,
            ..DcEeMachine::default()
        },
    )?;
    m.add("lock", Fixed)?;
    m.add("ambient", FixedTemperature { t: AMBIENT })?;
    m.connect("motor.flange", "lock.flange")?;
    for (side, u, port) in [
        ("armature", "ua", "heat_port"),
        ("field", "uf", "field_heat_port"),
    ] {
        m.add(
            &format!("{side}_winding"),
            HeatCapacitor {
                c: 10.0,
                t0: AMBIENT,
            },
        )?;
        m.add(&format!("{side}_loss"), ThermalConductor { g })?;
        m.connect(&format!("{u}.y"), &format!("{side}_source.v"))?;
        m.connect(&format!("{side}_source.n"), "ground.p")?;
        m.connect(&format!("motor.{port}"), &format!("{side}_winding.port"))?;
        m.connect(
            &format!("{side}_winding.port"),
            &format!("{side}_loss.port_a"),
        )?;
        m.connect(&format!("{side}_loss.port_b"), "ambient.port")?;
    }
    m.connect("armature_source.p", "motor.p")?;
    m.connect("armature_source.n", "motor.n")?;
    m.connect("field_source.p", "motor.fp")?;
    m.connect("field_source.n", "motor.fn")?;
    let r = simulate(
        &HybridSystem::new(m)?,
        &SimOptions::until(150.0).tolerances(1e-10, 1e-12),
    )?;
    let rise = |winding: &str| -> Result<f64, String> {
        let t = r.value_at(&format!("{winding}.port.T"), 150.0);
        Ok(t.ok_or(format!("no {winding} temperature"))? - AMBIENT)
    };
    let armature = rise("armature_winding")?;
    assert!(
        (armature - 180.0 / g).abs() < 1e-6,
        "armature: {armature} K"
    );
    let p0 = 100.0 * 100.0 / 100.0 / g;
    let field = (-1.0 + (1.0 + 4.0 * alpha_f * p0).sqrt()) / (2.0 * alpha_f);
    assert!(
        (rise("field_winding")? - field).abs() < 1e-6,
        "field: {field} K"
    );
    assert!(r.energy.relative_residual() < 1e-8);
    Ok(())
}

#[test]
fn convection_cools_a_block_towards_its_fluid_exponentially() -> TestResult {
    // A block of 400 J/K at 350 K in a fluid at 300 K, Gc = 8 W/K: time constant 50 s.
    let mut m = Model::new("cooling");
    m.add(
        "block",
        HeatCapacitor {
            c: 400.0,
            t0: 350.0,
        },
    )?;
    m.add("gc", Constant { k: 8.0 })?;
    m.add("film", Convection)?;
    m.add("fluid", FixedTemperature { t: 300.0 })?;
    m.connect("gc.y", "film.Gc")?;
    m.connect("block.port", "film.solid")?;
    m.connect("film.fluid", "fluid.port")?;
    let r = simulate(
        &HybridSystem::new(m)?,
        &SimOptions::until(200.0)
            .every(10.0)
            .tolerances(1e-10, 1e-12),
    )?;
    for (t, temp) in r.time.iter().zip(r.column("block.port.T").ok_or("no T")?) {
        let want = 300.0 + 50.0 * (-t / 50.0).exp();
        assert!((temp - want).abs() < 1e-6, "t = {t}: {temp} vs {want}");
    }
    // The quadrature of the heat flow over the run's steps: 6.5e-9 of the 19.6 kJ the
    // block gave off (its heat above the start is what it stores, so that is the flow).
    let given = 400.0 * 50.0 * (1.0 - (-4.0f64).exp());
    assert!((r.energy.throughput - given).abs() < 1e-3, "{:?}", r.energy);
    let residual = r.energy.relative_residual();
    assert!(residual < 1e-8, "{residual:e}: {:?}", r.energy);
    Ok(())
}

#[test]
fn friction_and_damping_heat_what_their_heat_ports_are_connected_to() -> TestResult {
    use clutchwork_components::friction::{
        BearingFriction, Brake, FrictionLaw, SupportFriction, TranslationalBrake,
    };
    use clutchwork_components::rotational::{Damper, Fixed, Inertia, SpringDamper};
    use clutchwork_components::translational::{FixedTranslational, Mass};
    // Each element stops a body holding 100 J (J = 2 kg·m² at 10 rad/s, m = 8 kg at 5 m/s)
    // and its heat port takes all of it into a capacity of 50 J/K: a rise of 2 K, and
    // nothing dissipated in the ledger (the heat is the capacity's).
    let coulomb = |mu: f64| FrictionLaw::Coulomb { mu };
    let elements: Vec<(&str, Box<dyn Component>, bool)> = vec![
        (
            "brake",
            Box::new(Brake {
                use_heat_port: true,
                ..Brake::new(20.0, coulomb(0.5))
            }),
            true,
        ),
        (
            "bearing",
            Box::new(BearingFriction {
                peak: 1.0,
                law: coulomb(5.0),
                use_heat_port: true,
            }),
            true,
        ),
        (
            "damper",
            Box::new(Damper {
                d: 4.0,
                use_heat_port: true,
            }),
            true,
        ),
        (
            "spring_damper",
            Box::new(SpringDamper {
                c: 50.0,
                d: 4.0,
                phi_rel0: 0.0,
                phi_rel_start: None,
                use_heat_port: true,
            }),
            true,
        ),
        (
            "sliding_brake",
            Box::new(TranslationalBrake {
                fn_max: 100.0,
                peak: 1.0,
                law: coulomb(0.4),
                use_heat_port: true,
            }),
            false,
        ),
        (
            "support",
            Box::new(SupportFriction {
                peak: 1.0,
                law: coulomb(40.0),
                use_heat_port: true,
            }),
            false,
        ),
    ];
    for (name, element, rotational) in elements {
        let mut m = Model::new(name);
        m.add("element", element)?;
        m.add(
            "store",
            HeatCapacitor {
                c: 50.0,
                t0: AMBIENT,
            },
        )?;
        m.connect("element.heat_port", "store.port")?;
        let support = if rotational {
            m.add("body", Inertia::spinning(2.0, 10.0))?;
            m.add("ground", Fixed)?;
            if name == "damper" || name == "spring_damper" {
                "element.flange_a"
            } else {
                "element.support"
            }
        } else {
            m.add("body", Mass::moving(8.0, 5.0))?;
            m.add("ground", FixedTranslational)?;
            "element.support"
        };
        m.connect("ground.flange", support)?;
        let body_side = if support == "element.flange_a" {
            "element.flange_b"
        } else {
            "element.flange_a"
        };
        m.connect("body.flange_a", body_side)?;
        if name.ends_with("brake") {
            m.add("pressure", Constant { k: 1.0 })?;
            m.connect("pressure.y", "element.f_normalized")?;
        }
        let r = simulate(
            &HybridSystem::new(m)?,
            &SimOptions::until(30.0).tolerances(1e-10, 1e-12),
        )?;
        let rise = r.value_at("store.port.T", 30.0).ok_or("no T")? - AMBIENT;
        assert!((rise - 2.0).abs() < 1e-6, "{name}: {rise} K");
        assert!(r.energy.relative_residual() < 1e-8, "{name}");
        assert!(
            r.energy.dissipated().abs() < 1e-9,
            "{name}: {}",
            r.energy.dissipated()
        );
    }
    Ok(())
}
