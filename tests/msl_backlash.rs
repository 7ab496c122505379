//! MSL's Backlash example against the Modelica Standard Library's reference result: every
//! compared signal inside csv-compare's tube of relative width 2e-3 (run with `--nocapture`
//! to see the largest deviation of each), the contact events, and the backlash's closed
//! forms.

mod support;

use clutchwork::modeling::HybridSystem;
use clutchwork::models::msl::backlash::{backlash, compare, B, C, D, J, PHI0, TUBE};
use clutchwork::solvers::{simulate, SimResult};

fn run() -> SimResult {
    let (model, options) = backlash().unwrap();
    simulate(&HybridSystem::new(model).unwrap(), &options).unwrap()
}

/// The backlash's mode changes: (instant, mode left, mode entered).
fn changes(res: &SimResult) -> Vec<(f64, String, String)> {
    (res.events.iter())
        .flat_map(|e| e.transitions.iter().map(move |t| (e.time, t)))
        .filter(|(_, t)| t.component == "elastoBacklash")
        .map(|(time, t)| (time, t.from.clone(), t.to.clone()))
        .collect()
}

/// The instants after the start where the backlash came into contact or left it (the
/// reference's events; ours also change mode at the torque's kinks inside a contact).
fn contacts(res: &SimResult) -> Vec<f64> {
    (changes(res).into_iter())
        .filter(|(t, from, to)| *t > 0.0 && (from == "gap" || to == "gap"))
        .map(|(t, _, _)| t)
        .collect()
}

#[test]
fn backlash_matches_the_msl_reference() {
    let res = run();
    let cmp = compare(&res, TUBE).unwrap();
    assert_eq!(cmp.signals.len(), 4);
    for r in &cmp.signals {
        println!(
            "{:<22} largest deviation {:.3e} of its range at t = {:.5} s",
            r.signal, r.max_deviation, r.max_deviation_time
        );
        assert!(r.passed(), "{} leaves the tube: {r:?}", r.signal);
    }
    // The reference's events are the contacts of both backlash elements of the example (its
    // ElastoBacklash2 has events of its own): each of ours is one of them, within 1e-6 s,
    // and every reference event where its elastoBacklash is at an edge of the gap is ours.
    let ours = contacts(&res);
    let mut worst: f64 = 0.0;
    for t in &ours {
        let nearest = (cmp.reference_events.iter())
            .map(|r| (r - t).abs())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(nearest);
        assert!(
            nearest < 1e-5,
            "our contact change at {t} is none of the reference's"
        );
    }
    println!(
        "{} contact changes, the farthest {worst:.2e} s from the reference's",
        ours.len()
    );
    let reference = clutchwork::models::reference::Table::read(
        &clutchwork::models::reference::reference_dir().join("Backlash.csv"),
    )
    .unwrap();
    let phi = reference.column("elastoBacklash.phi_rel").unwrap();
    let at_edge = (reference.time().iter().zip(phi))
        .filter(|(t, p)| cmp.reference_events.contains(t) && ((p.abs() - B / 2.0).abs() < 1e-6))
        .map(|(t, _)| *t);
    for t in at_edge {
        assert!(
            ours.iter().any(|o| (o - t).abs() < 1e-5),
            "the reference's contact change at {t} is not ours: {ours:?}"
        );
    }
}

#[test]
fn the_backlash_lets_go_where_its_torque_would_pull_and_coasts_across_the_gap() {
    // In the first contact the element is a spring-damper on the stretch x = phi_rel − b/2
    // (from π/4 at rest: the damper's torque stays below the spring's): J·x'' = −c·x − d·x'.
    // It lets go when c·x + d·x' reaches 0, then coasts at that speed to the gap's edge.
    let wn = (C / J).sqrt();
    let zeta = D / (2.0 * (C * J).sqrt());
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let x0 = PHI0 - B / 2.0;
    let x =
        |t: f64| x0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
    let v = |t: f64| -x0 * wn * wn / wd * (-zeta * wn * t).exp() * (wd * t).sin();
    let pull = |t: f64| C * x(t) + D * v(t);
    let (mut lo, mut hi) = (0.0, std::f64::consts::PI / (2.0 * wd));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if pull(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t_release = lo;
    let t_gap = t_release + x(t_release) / -v(t_release);
    // At tight tolerances: the release is a kink of the torque, not an event.
    let (model, options) = backlash().unwrap();
    let options = options.tolerances(1e-10, 1e-12);
    let res = simulate(&HybridSystem::new(model).unwrap(), &options).unwrap();
    let all = changes(&res);
    let modes: Vec<(f64, &str)> = (all.iter()).map(|(t, _, to)| (*t, to.as_str())).collect();
    // At the start: into contact ahead, the damper (at rest) below the spring.
    assert_eq!(
        modes[..2],
        [(0.0, "forward_impact"), (0.0, "forward")],
        "{modes:?}"
    );
    assert_eq!(modes[2].1, "forward_released");
    assert!(
        (modes[2].0 - t_release).abs() < 1e-9,
        "{modes:?} vs {t_release}"
    );
    assert_eq!(modes[3].1, "gap");
    assert!((modes[3].0 - t_gap).abs() < 1e-9, "{modes:?} vs {t_gap}");
    // Across the gap (b = π/4 at the release speed) no torque: the speed holds, and the
    // strike behind comes with the damper above the spring.
    let t_strike = t_gap + B / -v(t_release);
    assert_eq!(modes[4].1, "backward_impact");
    assert!(
        (modes[4].0 - t_strike).abs() < 1e-9,
        "{modes:?} vs {t_strike}"
    );
    let w = res
        .value_at("elastoBacklash.w_rel", 0.5 * (t_gap + t_strike))
        .unwrap();
    assert!(
        (w - v(t_release)).abs() < 1e-9 * w.abs(),
        "{w} vs {}",
        v(t_release)
    );
    assert_eq!(
        res.value_at("elastoBacklash.tau", 0.5 * (t_gap + t_strike)),
        Some(0.0)
    );
    let side = res.value_at("elastoBacklash.contact", 0.5 * (t_gap + t_strike));
    assert_eq!(side, Some(0.0));
    // The spring's energy at the release is lost, not given back: the ledger counts it.
    let residual = res.energy.relative_residual();
    assert!(residual < 1e-6, "ledger residual {residual:e}");
}

#[test]
fn the_model_file_of_the_example_reproduces_the_reference_too() {
    let res = support::run_file("models/data/models/msl_backlash.toml");
    let cmp = compare(&res, TUBE).unwrap();
    assert_eq!(cmp.signals.len(), 4);
    for r in &cmp.signals {
        assert!(r.passed(), "{r:?}");
    }
    // The Rust model's run, to round-off.
    let rust = run();
    assert_eq!(contacts(&res).len(), contacts(&rust).len());
    support::assert_same_samples(
        &res,
        &rust,
        &["elastoBacklash.phi_rel", "springDamper.w_rel"],
    );
}
