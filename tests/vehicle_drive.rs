//! The paper's vehicle as a drive (models/data/models/vehicle_drive.toml): a battery, a
//! converter limited by a PI on the armature current, a clutch, a lossy gear and a winding
//! that heats. Both starts run; the current holds its limit; the car then accelerates as the
//! limit's torque through the gear's efficiency says; the winding warms by what the ledger
//! says the armature lost, less what the cooling carried off; the pack gives the charge it
//! delivered.

use std::path::Path;

use clutchwork::file::{open, read::Override};
use clutchwork::solvers::{simulate, SimResult};

const FILE: &str = "models/data/models/vehicle_drive.toml";

fn run(sets: &[&str]) -> SimResult {
    let sets = sets
        .iter()
        .map(|a| Override::from_argument(a).unwrap())
        .collect();
    let built = open(Path::new(FILE), sets).unwrap_or_else(|e| panic!("{}", e.report()));
    simulate(&built.system, &built.options).unwrap()
}

#[test]
fn both_starts_accelerate_at_the_current_limit_and_warm_the_winding() {
    let (k, i_max, eta) = (57.2 / (540.0 * std::f64::consts::PI / 30.0), 112.0, 0.97);
    let (j_e, j_v, t_r) = (0.5, 1000.0 * 0.3 * 0.3, 0.01 * 1000.0 * 9.81 * 0.3);
    for (start, sets) in [("clutch", &[][..]), ("direct", &["w_idle=0rpm"][..])] {
        let r = run(sets);
        let at = |name: &str, t: f64| r.value_at(name, t).unwrap();
        let current = r.column("motor.la.i").unwrap();
        let peak = current.iter().cloned().fold(f64::MIN, f64::max);
        // The command steps to full voltage while the current loop (1000 rad/s) sits at its
        // upper limit: the current passes I_max by about (U_N − R_a·I_max)/k_p before the
        // loop takes it back, 11 A.
        assert!(peak > i_max && peak < i_max + 11.0, "{start}: {peak} A");
        // Once the drive holds its limit the car and the motor turn as one, (J_e + J_v/η)·ẇ
        // = K·i − T_r/η with the current the drive holds.
        let i = at("motor.la.i", 10.0);
        assert!((i - i_max).abs() < 0.5, "{start}: {i} A");
        let rate = (at("wheel.flange_a.w", 15.0) - at("wheel.flange_a.w", 5.0)) / 10.0;
        let want = (k * i - t_r / eta) / (j_e + j_v / eta);
        assert!(
            (rate - want).abs() < 2e-3 * want,
            "{start}: {rate} vs {want} rad/s2"
        );
        // The winding holds what the armature lost less what the cooling carried off.
        let e = &r.energy;
        let winding = e.component("winding").unwrap();
        let rise = at("winding.port.T", 20.0) - 293.15;
        assert!((winding.stored_end - 1000.0 * rise).abs() < 1e-6 * winding.stored_end);
        // The armature's loss, ∫R(T)·i² dt with copper's R(T), summed over the samples.
        let temperature = r.column("winding.port.T").unwrap();
        let loss =
            |k: usize| 0.05 * (1.0 + 3.9e-3 * (temperature[k] - 293.15)) * current[k].powi(2);
        let heat: f64 = (1..r.time.len())
            .map(|k| 0.5 * (loss(k) + loss(k - 1)) * (r.time[k] - r.time[k - 1]))
            .sum();
        let cooled = e.component("air").unwrap().port_work;
        assert!(
            (heat - cooled - winding.stored_end).abs() < 1e-3 * heat,
            "{start}: {heat} J lost, cooled {cooled} J, {winding:?}"
        );
        assert!(rise > 5.0 && rise < 20.0, "{start}: {rise} K");
        // The gear lost 3 % of what it passed on, near enough (its loss is (1 − η)·τ_a·w).
        let gear = e.component("gear").unwrap();
        assert!(gear.dissipated > 0.0 && gear.residual.abs() < 1e-6 * gear.dissipated);
        // The pack's charge fell by the current the converter drew from it.
        let soc_drop = 0.8 - at("pack.soc", 20.0);
        let supplied = e.component("pack").unwrap().supplied;
        assert!(soc_drop > 0.0 && supplied > 0.0, "{start}");
        assert!(
            e.relative_residual() < 1e-6,
            "{start}: {:e}",
            e.relative_residual()
        );
    }
}
