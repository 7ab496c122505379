//! The paper's vehicle and rig: analytic checks of what the starts must obey, and snapshot
//! regression of every figure and of the claims table.

use std::sync::OnceLock;

use clutchwork::models::paper::claims::claims;
use clutchwork::models::paper::figures;
use clutchwork::models::paper::params::{rpm, Vehicle};
use clutchwork::models::paper::run::Start;
use clutchwork::models::paper::study::{vehicle_start, Study};

fn study() -> &'static Study {
    static STUDY: OnceLock<Study> = OnceLock::new();
    STUDY.get_or_init(|| Study::run().expect("the study runs"))
}

#[test]
fn lumped_and_composed_vehicles_agree_to_solver_tolerance() {
    let v = &study().vehicle;
    let (a, b) = (&v.direct.result, &v.direct_lumped.result);
    let composed = a.column("wheel.flange_a.w").unwrap();
    let top = composed.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for t in (0..=200).map(|k| k as f64 * 0.1) {
        let (x, y) = (
            a.value_at("wheel.flange_a.w", t).unwrap(),
            b.value_at("vehicle.w", t).unwrap(),
        );
        assert!((x - y).abs() <= 1e-5 * top, "t = {t}: {x} vs {y}");
        let (i, j) = (
            a.value_at("motor.la.i", t).unwrap(),
            b.value_at("motor.la.i", t).unwrap(),
        );
        assert!(
            (i - j).abs() <= 1e-5 * 100.0,
            "current at t = {t}: {i} vs {j}"
        );
    }
    // The same breakaway instant, from the road's friction and from its lumped torque.
    let (ta, tb) = (
        v.direct.metrics.load_moves_at.unwrap(),
        v.direct_lumped.metrics.load_moves_at.unwrap(),
    );
    assert!((ta - tb).abs() < 1e-9, "breakaway at {ta} vs {tb}");
}

#[test]
fn direct_start_breaks_away_when_eq_26_says() {
    let v = &study().vehicle;
    let p = &v.params;
    let tau = p.l_a / p.r_a;
    let t_d = -tau * (1.0 - p.static_torque() * p.r_a / (p.direct_voltage() * p.k())).ln();
    let breakaway = v
        .direct
        .result
        .events
        .iter()
        .find(|e| {
            e.transitions
                .iter()
                .any(|t| t.component == "road" && t.from == "stuck")
        })
        .expect("the road breaks away");
    let t = breakaway.time - p.start;
    assert!(((t - t_d) / t_d).abs() < 1e-6, "{t} vs eq. (26) {t_d}");
}

#[test]
fn clutch_start_locks_at_the_momentum_weighted_speed() {
    let v = &study().vehicle;
    let p = &v.params;
    let w1 = p.j_e * rpm(p.idle_rpm) / (p.j_e + p.j_v());
    let r = &v.clutch.result;
    let k = r
        .time
        .iter()
        .rposition(|&t| t == p.start)
        .expect("an event row at the start");
    for path in ["motor.rotor.w", "wheel.flange_a.w"] {
        let w = r.column(path).unwrap()[k];
        assert!(
            ((w - w1) / w1).abs() < 1e-12,
            "{path}: {w} vs eq. (12) {w1}"
        );
    }
    let lock = r.events.iter().find(|e| e.time == p.start).unwrap();
    let lost = 0.5 * p.j_e * p.j_v() / (p.j_e + p.j_v()) * rpm(p.idle_rpm).powi(2);
    assert!(
        ((lock.energy_lost - lost) / lost).abs() < 1e-9,
        "{}",
        lock.energy_lost
    );
}

#[test]
fn finite_engagement_synchronises_when_eq_10_says() {
    let v = &study().vehicle;
    let p = &v.params;
    let m = &v.clutch_slipping.metrics;
    // Eq. (10) with the motor torque and the rolling resistance during the slip: the motor
    // torque stays near zero (its current has no time to build), the wheel feels T_c − T_r.
    let tc = p.engagement_torque();
    let w0 = rpm(p.idle_rpm);
    let t_c = w0 * p.j_e * p.j_v() / (p.j_v() * tc + p.j_e * (tc - p.dynamic_torque()));
    let took = m.locked_at.unwrap() - m.engaged_at.unwrap();
    assert!(
        ((took - t_c) / t_c).abs() < 0.02,
        "{took} vs eq. (10) {t_c}"
    );
}

#[test]
fn the_strategy_picks_the_creep_threshold_for_the_load() {
    let v = &study().vehicle;
    let (idle, run) = v
        .strategy_start
        .as_ref()
        .expect("the strategy chose an idle speed");
    assert!(
        !run.metrics.fell_back,
        "the chosen idle speed keeps the vehicle moving"
    );
    // A little below it, the vehicle falls back.
    let below = vehicle_start(
        &v.params,
        Start::Clutch {
            idle_rpm: idle - 5.0,
        },
    )
    .unwrap();
    assert!(below.metrics.fell_back, "{idle} − 5 r/min should fall back");
    // Heavier vehicles need more idle speed.
    let t = &v.strategy.table;
    assert!(t.windows(2).all(|w| w[0].1 <= w[1].1), "{t:?}");
}

#[test]
fn rig_idle_speeds_of_figs_12_and_13() {
    let r = &study().rig;
    assert!(r.idle_22.metrics.fell_back);
    assert!(!r.idle_32.metrics.fell_back);
}

fn snapshot_figure(name: &str) {
    let all = figures::all(study());
    let fig = all.iter().find(|f| f.name == name).unwrap();
    insta::assert_snapshot!(name, fig.summary(12));
}

#[test]
fn fig5_snapshot() {
    snapshot_figure("fig5");
}

#[test]
fn fig6_snapshot() {
    snapshot_figure("fig6");
}

#[test]
fn fig7_snapshot() {
    snapshot_figure("fig7");
}

#[test]
fn fig11_snapshot() {
    snapshot_figure("fig11");
}

#[test]
fn fig12_snapshot() {
    snapshot_figure("fig12");
}

#[test]
fn fig13_snapshot() {
    snapshot_figure("fig13");
}

#[test]
fn fig14_snapshot() {
    snapshot_figure("fig14");
}

#[test]
fn claims_snapshot() {
    let table: Vec<String> = claims(study()).iter().map(|c| c.to_string()).collect();
    insta::assert_snapshot!("claims", table.join("\n\n"));
}

#[test]
fn the_paper_parameters_are_table_1() {
    let p = Vehicle::table1();
    assert_eq!(
        (p.rated_voltage, p.rated_current, p.rated_speed_rpm),
        (60.0, 56.0, 540.0)
    );
    assert_eq!(
        (p.r_a, p.j_e, p.mass, p.wheel_radius, p.gear_ratio),
        (0.05, 0.5, 1000.0, 0.3, 1.0)
    );
    assert_eq!((p.f_static, p.f_dynamic), (0.03, 0.01));
}
