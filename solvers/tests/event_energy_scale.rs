//! The energy an event dissipates (`EventRecord::energy_lost`) is judged against the energy
//! stored at the event, not against an absolute amount: a lock-up of tiny inertias reports
//! its loss, nanojoules, as the closed form gives it, just as a lock-up of large ones
//! reports its kilojoules. Only a relative round-off (below 1e-12 of the stored energy) is
//! not reported.

use clutchwork_core::{der, Component, Condition, Domain, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventKind, EventRecord, SimOptions};

/// An inertia `J` spinning from `w0`, with two flanges.
struct Inertia(f64, f64);

impl Component for Inertia {
    fn type_name(&self) -> &'static str {
        "Inertia"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "rad/s", self.1)?;
        let a = s.port_on("flange_a", Domain::Rotational, &w)?;
        let b = s.port_on("flange_b", Domain::Rotational, &w)?;
        s.eq(self.0 * der(&w), a.tau() + b.tau())?;
        s.energy(0.5 * self.0 * &w * &w);
        Ok(())
    }
}

/// A clutch that is open until 1 s and then locked (`w_a = w_b`).
struct LockingClutch;

impl Component for LockingClutch {
    fn type_name(&self) -> &'static str {
        "LockingClutch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let mode = s.modes("mode", &["open", "locked"], 0)?;
        s.eq(a.tau() + b.tau(), 0.0)?;
        s.eq_in(mode.is(&[0]), b.tau().clone(), 0.0)?;
        s.constraint_in(mode.is(&[1]), b.w() - a.w())?;
        let cmd = s.time_table("command", vec![1.0, 1.0], vec![0.0, 1.0])?;
        s.transition(mode, &[0], 1, Condition::gt(cmd - 0.5), "lock")?;
        Ok(())
    }
}

/// The lock-up event of a motor `je` at `w0` onto a wheel `jv` at rest.
fn lock_up(je: f64, jv: f64, w0: f64) -> EventRecord {
    let mut m = Model::new("lockup");
    m.add("motor", Inertia(je, w0)).unwrap();
    m.add("clutch", LockingClutch).unwrap();
    m.add("wheel", Inertia(jv, 0.0)).unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "wheel.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.5)).unwrap();
    res.events
        .into_iter()
        .find(|e| e.kind == EventKind::Time && e.time == 1.0)
        .expect("a lock-up at 1 s")
}

/// The inelastic collision loses `½·je·jv/(je + jv)·w0²` at every scale of the inertias.
#[test]
fn a_lock_up_reports_its_loss_however_small_or_large_the_energies() {
    let w0 = 3.0;
    for (je, jv) in [(1e-9, 1e-7), (0.5, 90.0), (50.0, 9e3)] {
        let lock = lock_up(je, jv, w0);
        let lost = 0.5 * je * jv / (je + jv) * w0 * w0;
        assert!(
            ((lock.energy_lost - lost) / lost).abs() < 1e-12,
            "je = {je}, jv = {jv}: {} J lost, expected {lost} J ({lock:?})",
            lock.energy_lost
        );
    }
}

/// Locking onto a wheel already at the motor's speed changes nothing: no loss reported.
#[test]
fn a_lock_up_without_slip_reports_no_loss() {
    let mut m = Model::new("lockup");
    m.add("motor", Inertia(50.0, 3.0)).unwrap();
    m.add("clutch", LockingClutch).unwrap();
    m.add("wheel", Inertia(9e3, 3.0)).unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "wheel.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.5)).unwrap();
    let lock = res.events.iter().find(|e| e.time == 1.0).unwrap();
    assert_eq!(lock.transitions.len(), 1, "{lock:?}");
    assert_eq!(lock.energy_lost, 0.0, "{lock:?}");
}
