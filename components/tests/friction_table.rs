//! The table friction law against closed forms: beyond its last row a table goes on through
//! its last two points (a two-row table is one straight line), and its static limit is
//! `peak · values[0]`.

use clutchwork_components::friction::{BearingFriction, FrictionLaw};
use clutchwork_components::rotational::{Fixed, Inertia, TorqueSource};
use clutchwork_components::signals::Ramp;
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, EventKind, SimOptions, SimResult};

/// A body on a bearing with the table law `speeds → values`, optionally driven by a torque
/// ramp `k·t`; the bearing's mode changes after the start.
fn run(w0: f64, speeds: Vec<f64>, values: Vec<f64>, peak: f64, k: f64) -> (SimResult, Vec<f64>) {
    let mut m = Model::new("table");
    m.add(
        "torque",
        Ramp {
            height: 10.0 * k,
            duration: 10.0,
            offset: 0.0,
            start: 0.0,
        },
    )
    .unwrap();
    m.add("drive", TorqueSource).unwrap();
    m.add("body", Inertia::spinning(0.2, w0)).unwrap();
    m.add(
        "bearing",
        BearingFriction {
            peak,
            law: FrictionLaw::Table { speeds, values },
            use_heat_port: false,
        },
    )
    .unwrap();
    m.add("ground", Fixed).unwrap();
    m.connect("torque.y", "drive.tau").unwrap();
    m.connect("drive.flange", "body.flange_a").unwrap();
    m.connect("body.flange_b", "bearing.flange_a").unwrap();
    m.connect("bearing.support", "ground.flange").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(
        &sys,
        &SimOptions::until(3.0).every(0.05).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let times = res
        .events_of("bearing")
        .filter(|e| e.kind != EventKind::Initial)
        .map(|e| e.time)
        .collect();
    (res, times)
}

/// The table `(0, 1), (2, 0.8)` is `μ(w) = 1 − 0.1·w` at every speed, so a body of `J = 0.2`
/// coasting from 6 rad/s stops at `∫₀⁶ J/(1 − 0.1·w) dw = 2·ln 2.5`.
#[test]
fn a_two_row_table_goes_on_through_its_two_points() {
    let (res, stops) = run(6.0, vec![0.0, 2.0], vec![1.0, 0.8], 1.0, 0.0);
    let t_stop = 2.0 * 2.5f64.ln();
    assert_eq!(stops.len(), 1, "{:#?}", res.events);
    assert!((stops[0] - t_stop).abs() < 1e-8, "{stops:?} vs {t_stop}");
}

/// With `peak = 1.5` and `values[0] = 2` the bearing holds up to 3 N·m: the ramp `4·t`
/// breaks it away at 0.75 s.
#[test]
fn a_table_s_static_limit_is_peak_times_its_value_at_rest() {
    let (res, breakaways) = run(0.0, vec![0.0, 1.0], vec![2.0, 1.5], 1.5, 4.0);
    assert_eq!(breakaways.len(), 1, "{:#?}", res.events);
    assert!(
        ((breakaways[0] - 0.75) / 0.75).abs() < 1e-9,
        "{breakaways:?}"
    );
}
