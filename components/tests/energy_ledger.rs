//! The energy ledger against closed forms: what an impulsive lock-up loses and where, what a
//! damper dissipates, what a motor's supply becomes, what a charging battery takes, what a
//! speed step delivers or absorbs, and the throughput each makes (also of a store that
//! starts below zero); and a component whose declarations break its balance shows a
//! residual.

use std::error::Error;

use clutchwork_components::electrical::{Battery, DcPmMachine, Ground, VoltageSource};
use clutchwork_components::friction::{Clutch, FrictionLaw, IdealClutch};
use clutchwork_components::rotational::{
    Damper, Fixed, Inertia, SpeedSource, SpringDamper, TorqueSource,
};
use clutchwork_components::signals::{BooleanSchedule, Constant, Ramp, Step};
use clutchwork_core::{der, Component, Domain, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EnergyLedger, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

fn run(m: Model, stop: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )?)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// Every component's balance and the whole's close to `tol` of the throughput.
fn assert_closes(ledger: &EnergyLedger, tol: f64) {
    // The whole's residual is the components' together, summed in their order.
    let sum = (ledger.components.iter()).fold(0.0, |total, c| total + c.residual);
    assert_eq!(ledger.residual, sum);
    assert!(
        ledger.relative_residual() <= tol,
        "residual {:e} of {} J: {:#?}",
        ledger.relative_residual(),
        ledger.throughput,
        ledger.components
    );
}

/// The ledger's throughput is `expected`, to `tol` of it.
fn assert_throughput(ledger: &EnergyLedger, expected: f64, tol: f64) {
    assert!(
        close(ledger.throughput, expected, tol),
        "throughput {} J, not {expected} J",
        ledger.throughput
    );
}

/// Two inertias locked by an ideal clutch at t = 1: the clutch absorbs
/// `½·J1·J2/(J1 + J2)·Δω²`, the inertias' stored energy changes by exactly what their
/// flanges' impulses did, and the loss equals the event's `energy_lost`.
#[test]
fn an_ideal_lock_up_loses_its_energy_in_the_clutch() -> TestResult {
    let (j1, j2, w1, w2) = (0.5, 2.0, 30.0, 5.0);
    let mut m = Model::new("lockup");
    m.add("motor", Inertia::spinning(j1, w1))?;
    m.add("clutch", IdealClutch::default())?;
    m.add("command", BooleanSchedule::on_at(1.0))?;
    m.add("wheel", Inertia::spinning(j2, w2))?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("command.y", "clutch.engaged")?;
    let res = run(m, 2.0)?;
    let ledger = &res.energy;
    let loss = 0.5 * j1 * j2 / (j1 + j2) * (w1 - w2).powi(2);
    let clutch = ledger.component("clutch").ok_or("no clutch entry")?;
    assert!(close(clutch.lost_at_events, loss, 1e-12), "{clutch:?}");
    assert!(clutch.dissipated.abs() < 1e-12, "{clutch:?}");
    for name in ["motor", "wheel"] {
        let inertia = ledger.component(name).ok_or("no inertia entry")?;
        assert!(inertia.lost_at_events.abs() < 1e-9, "{inertia:?}");
    }
    let event_loss: f64 = res.events.iter().map(|e| e.energy_lost).sum();
    assert!(close(ledger.lost_at_events(), event_loss, 1e-12));
    let start = 0.5 * j1 * w1 * w1 + 0.5 * j2 * w2 * w2;
    assert_throughput(ledger, start, 1e-12);
    assert_closes(ledger, 1e-9);
    Ok(())
}

/// An inertia spinning down through a damper to a fixed flange dissipates
/// `½·J·ω0²·(1 − e^{−2·d·t/J})` in the damper.
#[test]
fn a_damper_dissipates_what_the_inertia_loses() -> TestResult {
    let (j, w0, d, stop) = (2.0, 10.0, 0.5, 3.0);
    let mut m = Model::new("spin_down");
    m.add("rotor", Inertia::spinning(j, w0))?;
    m.add(
        "damper",
        Damper {
            d,
            use_heat_port: false,
        },
    )?;
    m.add("ground", Fixed)?;
    m.connect("rotor.flange_b", "damper.flange_a")?;
    m.connect("damper.flange_b", "ground.flange")?;
    let res = run(m, stop)?;
    let damper = res.energy.component("damper").ok_or("no damper entry")?;
    let expected = 0.5 * j * w0 * w0 * (1.0 - (-2.0 * d * stop / j).exp());
    assert!(close(damper.dissipated, expected, 1e-8), "{damper:?}");
    assert!(close(damper.port_work, expected, 1e-8), "{damper:?}");
    let ground = res.energy.component("ground").ok_or("no ground entry")?;
    assert!(ground.port_work.abs() < 1e-12, "{ground:?}");
    // What came in was the rotor's start; it went out as what the rotor kept and the heat.
    let start = 0.5 * j * w0 * w0;
    assert_throughput(&res.energy, start, 1e-9);
    assert_closes(&res.energy, 1e-9);
    Ok(())
}

/// A 1 kg·m² rotor at 10 rad/s rings on a grounded spring-damper (100 N·m/rad,
/// 1 N·m·s/rad): its angle is `(ω0/ωd)·e^(−σ·t)·sin(ωd·t)`, `σ = d/2J`, `ωd = √(c/J − σ²)`.
/// At 1.1 s the rotor keeps `½·J·ω²`, the spring `½·c·φ²` (most of it, near a turning
/// point), and the damper has dissipated the rest; the throughput is the rotor's start. The
/// shaft, added last, both stores and dissipates.
#[test]
fn a_ringing_shaft_keeps_part_and_dissipates_the_rest() -> TestResult {
    let (j, w0, c, d, stop) = (1.0, 10.0, 100.0, 1.0, 1.1);
    let mut m = Model::new("ringing");
    m.add("rotor", Inertia::spinning(j, w0))?;
    m.add("ground", Fixed)?;
    m.add(
        "shaft",
        SpringDamper {
            c,
            d,
            phi_rel0: 0.0,
            phi_rel_start: None,
            use_heat_port: false,
        },
    )?;
    m.connect("rotor.flange_b", "shaft.flange_a")?;
    m.connect("shaft.flange_b", "ground.flange")?;
    let res = run(m, stop)?;
    let e = &res.energy;
    let (sigma, wd) = (d / (2.0 * j), (c / j - (d / (2.0 * j)).powi(2)).sqrt());
    let decay = (w0 / wd) * (-sigma * stop).exp();
    let phi = decay * (wd * stop).sin();
    let w = decay * (wd * (wd * stop).cos() - sigma * (wd * stop).sin());
    let (kinetic, elastic) = (0.5 * j * w * w, 0.5 * c * phi * phi);
    let start = 0.5 * j * w0 * w0;
    let rotor = e.component("rotor").ok_or("no rotor entry")?;
    assert!(close(rotor.stored_end, kinetic, 1e-7), "{rotor:?}");
    let shaft = e.component("shaft").ok_or("no shaft entry")?;
    assert!(
        elastic > 5.0 && close(shaft.stored_end, elastic, 1e-7),
        "{shaft:?}"
    );
    let heat = start - kinetic - elastic;
    assert!(
        heat > 5.0 && close(shaft.dissipated, heat, 1e-7),
        "{shaft:?}"
    );
    assert_throughput(e, start, 1e-9);
    // The ledger's two-point quadrature over each 0.01 s output step of a 10 rad/s
    // oscillation closes to about 1e-8 of what it integrates.
    assert_closes(e, 1e-8);
    Ok(())
}

/// A speed source whose speed steps from 0 to 4 rad/s at 1 s drives a 0.5 kg·m² rotor and
/// a damper of 0.5 N·m·s/rad: it delivers the rotor's 4 J at the event (lost at events,
/// negative) and supplies the damper's 0.5·4²·2 = 16 J after it. What came in, 20 J, is the
/// throughput: both of the source's contributions, added.
#[test]
fn a_speed_step_delivers_at_its_event_and_supplies_after_it() -> TestResult {
    let (j, w, d, stop) = (0.5, 4.0, 0.5, 3.0);
    let mut m = Model::new("speed_step");
    m.add(
        "step",
        Step {
            height: w,
            offset: 0.0,
            start: 1.0,
        },
    )?;
    m.add("speed", SpeedSource)?;
    m.add("rotor", Inertia::new(j))?;
    m.add(
        "damper",
        Damper {
            d,
            use_heat_port: false,
        },
    )?;
    m.add("ground", Fixed)?;
    m.connect("step.y", "speed.w_ref")?;
    m.connect("speed.flange", "rotor.flange_a")?;
    m.connect("rotor.flange_b", "damper.flange_a")?;
    m.connect("damper.flange_b", "ground.flange")?;
    let res = run(m, stop)?;
    let (kinetic, heat) = (0.5 * j * w * w, d * w * w * (stop - 1.0));
    let speed = res.energy.component("speed").ok_or("no speed entry")?;
    assert!(close(speed.lost_at_events, -kinetic, 1e-9), "{speed:?}");
    assert!(close(speed.supplied, heat, 1e-8), "{speed:?}");
    let damper = res.energy.component("damper").ok_or("no damper entry")?;
    assert!(close(damper.dissipated, heat, 1e-8), "{damper:?}");
    assert_throughput(&res.energy, kinetic + heat, 1e-8);
    assert_closes(&res.energy, 1e-9);
    Ok(())
}

/// A DC motor on a voltage step spins up an inertia through a spring-damper: the source's
/// supply is what the armature resistance and the damper dissipated plus what the rotor,
/// the load, the spring and the inductance store at the end.
#[test]
fn a_motors_supply_is_stored_and_dissipated() -> TestResult {
    let mut m = Model::new("motor");
    m.add("supply", VoltageSource)?;
    m.add("voltage", Constant { k: 100.0 })?;
    m.add("ground", Ground)?;
    m.add("motor", DcPmMachine::default())?;
    m.add(
        "shaft",
        SpringDamper {
            c: 1e3,
            d: 5.0,
            phi_rel0: 0.0,
            phi_rel_start: None,
            use_heat_port: false,
        },
    )?;
    m.add("load", Inertia::new(1.0))?;
    m.connect("voltage.y", "supply.v")?;
    m.connect("supply.p", "motor.p")?;
    m.connect("supply.n", "motor.n")?;
    m.connect("supply.n", "ground.p")?;
    m.connect("motor.flange", "shaft.flange_a")?;
    m.connect("shaft.flange_b", "load.flange_a")?;
    let res = run(m, 1.0)?;
    let e = &res.energy;
    let supplied = e.component("supply").ok_or("no supply entry")?.supplied;
    assert!(supplied > 100.0, "the source delivered {supplied} J");
    let stored: f64 = e.components.iter().map(|c| c.stored_end).sum();
    let lost = e.dissipated();
    assert!(close(supplied, stored + lost, 1e-8), "{e:#?}");
    // All that came in was supplied, and went out stored or dissipated.
    assert_throughput(e, supplied, 1e-8);
    for (name, lossless) in [("motor.emf", true), ("motor.ra", false), ("shaft", false)] {
        let c = e.component(name).ok_or("missing entry")?;
        assert_eq!(c.dissipated == 0.0, lossless, "{c:?}");
    }
    assert_closes(e, 1e-8);
    Ok(())
}

/// A friction clutch pressed by a ramp from zero, a torque source driving one side: the
/// source's work is what the clutch's slip dissipated plus the gain in kinetic energy.
#[test]
fn a_slipping_clutch_dissipates_the_difference() -> TestResult {
    let mut m = Model::new("engage");
    m.add("drive", TorqueSource)?;
    m.add("torque", Constant { k: 20.0 })?;
    m.add("motor", Inertia::spinning(1.0, 50.0))?;
    m.add(
        "clutch",
        Clutch::new(100.0, FrictionLaw::Coulomb { mu: 0.5 }),
    )?;
    m.add("wheel", Inertia::new(4.0))?;
    m.add(
        "press",
        Ramp {
            height: 1.0,
            duration: 0.5,
            offset: 0.0,
            start: 0.2,
        },
    )?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "motor.flange_a")?;
    m.connect("motor.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "wheel.flange_a")?;
    m.connect("press.y", "clutch.f_normalized")?;
    let res = run(m, 4.0)?;
    let e = &res.energy;
    let clutch = e.component("clutch").ok_or("no clutch entry")?;
    assert!(clutch.dissipated > 100.0, "{clutch:?}");
    let drive = e.component("drive").ok_or("no drive entry")?;
    let gained: f64 = e
        .components
        .iter()
        .map(|c| c.stored_end - c.stored_start)
        .sum();
    assert!(
        close(drive.supplied, gained + clutch.dissipated, 1e-8),
        "{e:#?}"
    );
    assert_closes(e, 1e-8);
    Ok(())
}

/// A battery of 100 A·s (open-circuit voltage `84 + 16.8·soc` V, 50 mΩ, at 80 %) charged by
/// 100 V: the current decays as `i0·e^(−t/τ)`, `i0 = (100 − 97.44)/R`, `τ = R·C/16.8`. The
/// source supplies `V·i0·τ·(1 − e^(−t/τ))`; the battery's resistance dissipates
/// `R·i0²·τ/2·(1 − e^(−2t/τ))` and its cells take the rest (a negative supply). What came
/// in is the source's supply, the throughput. (The charger holds the terminal voltage, which
/// the pack only guesses at its open-circuit voltage.)
#[test]
fn a_charging_battery_takes_what_its_resistance_does_not_dissipate() -> TestResult {
    let (v, stop) = (100.0, 1.0);
    let battery = Battery {
        capacity: 100.0,
        ..Battery::default()
    };
    let (r, c) = (battery.r, battery.capacity);
    let mut m = Model::new("charge");
    m.add("charger", VoltageSource)?;
    m.add("voltage", Constant { k: v })?;
    m.add("ground", Ground)?;
    m.add("battery", battery)?;
    m.connect("voltage.y", "charger.v")?;
    m.connect("charger.p", "battery.p")?;
    m.connect("charger.n", "battery.n")?;
    m.connect("charger.n", "ground.p")?;
    let res = run(m, stop)?;
    let e = &res.energy;
    let (i0, tau) = ((v - (84.0 + 16.8 * 0.8)) / r, r * c / 16.8);
    let supplied = v * i0 * tau * (1.0 - (-stop / tau).exp());
    let heat = r * i0 * i0 * tau / 2.0 * (1.0 - (-2.0 * stop / tau).exp());
    let charger = e.component("charger").ok_or("no charger entry")?;
    assert!(close(charger.supplied, supplied, 1e-8), "{charger:?}");
    let cells = e.component("battery").ok_or("no battery entry")?;
    assert!(close(cells.dissipated, heat, 1e-8), "{cells:?}");
    assert!(close(cells.supplied, heat - supplied, 1e-8), "{cells:?}");
    assert_throughput(e, supplied, 1e-8);
    assert_closes(e, 1e-8);
    Ok(())
}

/// A speed source holds a 0.5 kg·m² rotor at 4 rad/s against a drive of 2 N·m, then steps
/// to 0 at 1 s: it absorbs the drive's 8 J before the step (a negative supply) and takes the
/// rotor's 4 J at it (lost at events). What came in, the rotor's 4 J and the drive's 8 J, is
/// the throughput, and the same went out into the source.
#[test]
fn a_speed_step_down_absorbs_the_rotor_and_the_drive() -> TestResult {
    let (j, w, tau, step_at) = (0.5, 4.0, 2.0, 1.0);
    let mut m = Model::new("speed_step_down");
    m.add(
        "step",
        Step {
            height: -w,
            offset: w,
            start: step_at,
        },
    )?;
    m.add("speed", SpeedSource)?;
    m.add("rotor", Inertia::spinning(j, w))?;
    m.add("drive", TorqueSource)?;
    m.add("torque", Constant { k: tau })?;
    m.connect("step.y", "speed.w_ref")?;
    m.connect("speed.flange", "rotor.flange_a")?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "rotor.flange_b")?;
    let res = run(m, 2.0)?;
    let e = &res.energy;
    let (kinetic, work) = (0.5 * j * w * w, tau * w * step_at);
    let speed = e.component("speed").ok_or("no speed entry")?;
    assert!(close(speed.supplied, -work, 1e-9), "{speed:?}");
    assert!(close(speed.lost_at_events, kinetic, 1e-9), "{speed:?}");
    let drive = e.component("drive").ok_or("no drive entry")?;
    assert!(close(drive.supplied, work, 1e-9), "{drive:?}");
    assert_throughput(e, kinetic + work, 1e-9);
    assert_closes(e, 1e-9);
    Ok(())
}

/// A drum of radius `r` hoisting a load `m` against gravity: it stores the load's kinetic
/// energy and its potential `m·g·r·φ` above the datum `φ = 0`, negative below it.
struct Hoist {
    m: f64,
    r: f64,
    phi0: f64,
}

const G: f64 = 9.81;

impl Component for Hoist {
    fn type_name(&self) -> &'static str {
        "Hoist"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (m, r) = (self.m, self.r);
        let w = s.var_start("w", "rad/s", 0.0)?;
        let phi = s.var_start("phi", "rad", self.phi0)?;
        let drum = s.port_on("drum", Domain::Rotational, &w)?;
        s.eq(der(&phi), &w)?;
        s.eq(m * r * r * der(&w), drum.tau() - m * G * r)?;
        s.energy(0.5 * m * r * r * &w * &w + m * G * r * &phi);
        Ok(())
    }
}

/// A drive of twice the load's weight lifts it from 1 m below the datum for 1 s, at `g`:
/// it rises `g/2`, to 3.905 m above, and the drive supplies `2·m·g·g/2`. The load's store
/// started below zero (−m·g J) and ended above it, so what came in is the drive's supply and
/// what went out the load's end plus what it held below zero at the start: the same, the
/// throughput.
#[test]
fn a_store_that_starts_below_zero_gives_what_it_held_below_it() -> TestResult {
    let (mass, stop) = (1.0, 1.0);
    let mut m = Model::new("hoist");
    m.add("drive", TorqueSource)?;
    m.add("torque", Constant { k: 2.0 * mass * G })?;
    m.add(
        "hoist",
        Hoist {
            m: mass,
            r: 1.0,
            phi0: -1.0,
        },
    )?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "hoist.drum")?;
    let res = run(m, stop)?;
    let e = &res.energy;
    let rise = G * stop * stop / 2.0;
    let (start, end) = (
        -mass * G,
        0.5 * mass * (G * stop).powi(2) + mass * G * (rise - 1.0),
    );
    let hoist = e.component("hoist").ok_or("no hoist entry")?;
    assert!(close(hoist.stored_start, start, 1e-12), "{hoist:?}");
    assert!(close(hoist.stored_end, end, 1e-8), "{hoist:?}");
    let supplied = 2.0 * mass * G * rise;
    let drive = e.component("drive").ok_or("no drive entry")?;
    assert!(close(drive.supplied, supplied, 1e-8), "{drive:?}");
    assert_throughput(e, supplied, 1e-8);
    assert_closes(e, 1e-8);
    Ok(())
}

/// A damper that forgets to declare what it dissipates.
struct SilentDamper;

impl Component for SilentDamper {
    fn type_name(&self) -> &'static str {
        "SilentDamper"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.port("flange_a", Domain::Rotational)?;
        let b = s.port("flange_b", Domain::Rotational)?;
        s.eq(b.tau(), b.w() - a.w())?;
        s.eq(a.tau() + b.tau(), 0.0)
    }
}

/// The ledger finds a component whose declarations do not match its equations: the damper
/// that does not declare its dissipation shows what it took in as its residual, and the
/// rest balance.
#[test]
fn an_undeclared_dissipation_shows_as_its_residual() -> TestResult {
    let mut m = Model::new("silent");
    m.add("rotor", Inertia::spinning(1.0, 10.0))?;
    m.add("damper", SilentDamper)?;
    m.add("ground", Fixed)?;
    m.connect("rotor.flange_b", "damper.flange_a")?;
    m.connect("damper.flange_b", "ground.flange")?;
    let res = run(m, 2.0)?;
    let e = &res.energy;
    let damper = e.component("damper").ok_or("no damper entry")?;
    let rotor = e.component("rotor").ok_or("no rotor entry")?;
    let lost = rotor.stored_start - rotor.stored_end;
    assert!(lost > 40.0, "{rotor:?}");
    assert!(close(damper.residual, -lost, 1e-8), "{damper:?}");
    assert!(rotor.residual.abs() < 1e-8 * lost, "{rotor:?}");
    // Nothing came in but the rotor's start, so the throughput is that, and the relative
    // residual the fraction of it the damper hid: 1 − e^(−4) here.
    assert_eq!(e.throughput, rotor.stored_start);
    let hidden = lost / rotor.stored_start;
    assert!(hidden > 0.98, "{hidden}");
    assert!(close(e.relative_residual(), hidden, 1e-8), "{e:#?}");
    Ok(())
}

/// A torque source and a signal with nothing to store: signal components have no entry.
#[test]
fn signal_components_have_no_entry() -> TestResult {
    let mut m = Model::new("spin_up");
    m.add("drive", TorqueSource)?;
    m.add("torque", Constant { k: 2.0 })?;
    m.add("rotor", Inertia::new(1.0))?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "rotor.flange_a")?;
    let res = run(m, 1.0)?;
    let names: Vec<&str> = res
        .energy
        .components
        .iter()
        .map(|c| c.component.as_str())
        .collect();
    assert_eq!(names, ["drive", "rotor"]);
    // ½·J·(τ·t/J)² = 2 J.
    let drive = res.energy.component("drive").ok_or("no drive entry")?;
    assert!(close(drive.supplied, 2.0, 1e-10), "{drive:?}");
    // The run's total supply is the drive's: nothing else delivers energy.
    let total = res.energy.supplied();
    assert!(close(total, 2.0, 1e-10), "{total}");
    assert_closes(&res.energy, 1e-10);
    Ok(())
}
