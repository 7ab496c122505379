//! The translational brake against closed forms: a sliding body braked to a stop (constant
//! deceleration, the stop's time, held after it, its kinetic energy dissipated), and a body
//! pushed by a ramp of force breaking away at the static limit; the same for a body on
//! support friction, whose law is the force itself, and support friction between a body and
//! a carrier that moves.

use clutchwork_components::friction::{
    FrictionLaw, MassWithStopAndFriction, SupportFriction, TranslationalBrake,
};
use clutchwork_components::signals::{Constant, Ramp, TimeTable};
use clutchwork_components::translational::{FixedTranslational, ForceSource, Mass};
use clutchwork_core::{Component, HybridSystem, Model};
use clutchwork_solvers::{simulate, EventKind, SimOptions, SimResult};

/// A 100 kg body moving at `v0`, braked with `fn_max = 500 N` at `pressure` (1: full),
/// pushed by `push` (a force source's input).
fn braked(
    v0: f64,
    (law, peak): (FrictionLaw, f64),
    pressure: f64,
    push: Box<dyn Component>,
    stop: f64,
) -> SimResult {
    let brake = TranslationalBrake {
        fn_max: 500.0,
        peak,
        law,
        use_heat_port: false,
    };
    on_support(v0, Box::new(brake), Some(pressure), push, stop)
}

/// A 100 kg body moving at `v0` on the friction element `brake` against the ground (pressed
/// at `pressure` if there is one), pushed by `push` (a force source's input).
fn on_support(
    v0: f64,
    brake: Box<dyn Component>,
    pressure: Option<f64>,
    push: Box<dyn Component>,
    stop: f64,
) -> SimResult {
    let mut m = Model::new("braked");
    m.add("body", Mass::moving(100.0, v0)).unwrap();
    m.add("brake", brake).unwrap();
    m.add("ground", FixedTranslational).unwrap();
    if let Some(k) = pressure {
        m.add("pressure", Constant { k }).unwrap();
        m.connect("pressure.y", "brake.f_normalized").unwrap();
    }
    m.add("push", push).unwrap();
    m.add("force", ForceSource).unwrap();
    m.connect("body.flange_b", "brake.flange_a").unwrap();
    m.connect("brake.support", "ground.flange").unwrap();
    m.connect("push.y", "force.f").unwrap();
    m.connect("force.flange", "body.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )
    .unwrap()
}

#[test]
fn a_sliding_body_is_braked_to_a_stop_and_held() {
    // μ = 0.4 on 500 N: 200 N against 100 kg moving at 3 m/s: −2 m/s² until 1.5 s; at half
    // the pressure half the force, until 3 s. Either way its kinetic energy is dissipated.
    for pressure in [1.0, 0.5] {
        let nothing = Box::new(Constant { k: 0.0 });
        let law = (FrictionLaw::Coulomb { mu: 0.4 }, 1.0);
        let r = braked(3.0, law, pressure, nothing, 4.0);
        let a = 2.0 * pressure;
        for (t, v) in r.time.iter().zip(r.column("body.v").unwrap()) {
            let want = (3.0 - a * t).max(0.0);
            assert!((v - want).abs() < 1e-8, "t = {t}: {v} vs {want}");
        }
        let stop = r
            .events_of("brake")
            .find(|e| e.kind == EventKind::State)
            .expect("the brake sticks");
        assert!((stop.time - 3.0 / a).abs() < 1e-9, "{}", stop.time);
        assert_eq!(r.value_at("body.v", 4.0), Some(0.0));
        let brake = r.energy.component("brake").unwrap();
        assert!(
            (brake.dissipated - 0.5 * 100.0 * 9.0).abs() < 1e-6,
            "{brake:?}"
        );
        assert!(r.energy.relative_residual() < 1e-9);
    }
}

#[test]
fn a_pushed_body_breaks_away_at_the_static_limit() {
    // Held up to peak·μ·fn = 1.25·0.4·500 = 250 N; a push of 100 N/s breaks away at 2.5 s,
    // then slides against 200 N: a = (100·t − 200)/100.
    let push = Box::new(Ramp {
        height: 500.0,
        duration: 5.0,
        offset: 0.0,
        start: 0.0,
    });
    let r = braked(
        0.0,
        (FrictionLaw::Coulomb { mu: 0.4 }, 1.25),
        1.0,
        push,
        4.0,
    );
    let away = r
        .events_of("brake")
        .find(|e| e.transitions.iter().any(|t| t.to == "forward"))
        .expect("it breaks away");
    assert!((away.time - 2.5).abs() < 1e-9, "{}", away.time);
    let t = 4.0;
    let want = (50.0 * (t * t - 6.25) - 200.0 * (t - 2.5)) / 100.0;
    let v = r.value_at("body.v", t).unwrap();
    assert!((v - want).abs() < 1e-8, "{v} vs {want}");
    assert_eq!(r.value_at("body.v", 2.4), Some(0.0));
}

#[test]
fn support_friction_stops_a_body_and_holds_it_up_to_its_static_force() {
    // 150 N of Coulomb friction (static 1.5 times: 225 N) on 100 kg moving at 3 m/s: −1.5
    // m/s² until 2 s; then a push rising by 100 N/s from 0 at 2 s breaks it away at 4.25 s.
    let friction = SupportFriction {
        peak: 1.5,
        law: FrictionLaw::Coulomb { mu: 150.0 },
        use_heat_port: false,
    };
    let push = Box::new(Ramp {
        height: 500.0,
        duration: 5.0,
        offset: 0.0,
        start: 2.0,
    });
    let r = on_support(3.0, Box::new(friction), None, push, 5.0);
    for (t, v) in r.time.iter().zip(r.column("body.v").unwrap()) {
        if *t <= 4.25 {
            let want = (3.0 - 1.5 * t).max(0.0);
            assert!((v - want).abs() < 1e-8, "t = {t}: {v} vs {want}");
        }
    }
    let modes: Vec<(f64, &str)> = (r.events_of("brake"))
        .flat_map(|e| e.transitions.iter().map(move |t| (e.time, t.to.as_str())))
        .collect();
    let stuck = modes.iter().find(|(_, to)| *to == "stuck").unwrap();
    assert!((stuck.0 - 2.0).abs() < 1e-9, "{modes:?}");
    let away = modes
        .iter()
        .find(|(t, to)| *to == "forward" && *t > 2.0)
        .unwrap();
    assert!((away.0 - 4.25).abs() < 1e-9, "{modes:?}");
    // Sliding again against 150 N: a = (100·(t − 2) − 150)/100.
    let want = (50.0 * ((5.0f64 - 2.0).powi(2) - 2.25f64.powi(2)) - 150.0 * 0.75) / 100.0;
    let v = r.value_at("body.v", 5.0).unwrap();
    assert!((v - want).abs() < 1e-8, "{v} vs {want}");
    assert!(r.energy.relative_residual() < 1e-9);
}

/// Support friction whose support is a carrier free to move, with the body in two parts, one
/// on each flange: 150 N of friction between the 100 kg body at 3 m/s and the 50 kg carrier
/// at rest slows the body by 1.5 m/s² and speeds the carrier up by 3 m/s², so they stick at
/// 2/3 s at their common 2 m/s, with the momentum conserved and 450 − 300 = 150 J
/// dissipated. (The tests above fix the support, where its velocity and reaction cannot
/// show, and load one flange.)
#[test]
fn support_friction_on_a_moving_carrier_acts_between_body_and_carrier() {
    let (front, rear, v0, carrier, f) = (30.0, 70.0, 3.0, 50.0, 150.0);
    let mut m = Model::new("carried");
    m.add("front", Mass::moving(front, v0)).unwrap();
    m.add("rear", Mass::moving(rear, v0)).unwrap();
    let friction = SupportFriction {
        peak: 1.0,
        law: FrictionLaw::Coulomb { mu: f },
        use_heat_port: false,
    };
    m.add("friction", friction).unwrap();
    m.add("carrier", Mass::moving(carrier, 0.0)).unwrap();
    m.connect("front.flange_b", "friction.flange_a").unwrap();
    m.connect("friction.flange_b", "rear.flange_a").unwrap();
    m.connect("friction.support", "carrier.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let r = simulate(
        &sys,
        &SimOptions::until(1.5).every(0.05).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let body = front + rear;
    let t_stick = v0 / (f / body + f / carrier);
    let common = body * v0 / (body + carrier);
    let stuck = (r.events_of("friction"))
        .find(|e| e.transitions.iter().any(|t| t.to == "stuck"))
        .expect("it sticks");
    assert!((stuck.time - t_stick).abs() < 1e-9, "{}", stuck.time);
    let (v, vc) = (r.column("front.v").unwrap(), r.column("carrier.v").unwrap());
    assert_eq!(Some(v), r.column("rear.v"), "one body");
    for (k, &t) in r.time.iter().enumerate() {
        let momentum = body * v[k] + carrier * vc[k];
        assert!((momentum - body * v0).abs() < 1e-8, "momentum at {t}");
        let (want, want_c) = if t < stuck.time {
            (v0 - f / body * t, f / carrier * t)
        } else {
            (common, common)
        };
        assert!(
            (v[k] - want).abs() < 1e-8,
            "body at {t}: {} vs {want}",
            v[k]
        );
        assert!((vc[k] - want_c).abs() < 1e-8, "carrier at {t}");
    }
    let lost = 0.5 * body * v0 * v0 - 0.5 * (body + carrier) * common * common;
    let dissipated = r.energy.component("friction").unwrap().dissipated;
    assert!((dissipated - lost).abs() < 1e-6, "{dissipated} vs {lost}");
    assert!(r.energy.relative_residual() < 1e-9);
}

/// `body` pushed on each of `flanges` (`"a"`, `"b"`) by a force source of the table `push`
/// (N), run for `stop` seconds at tight tolerances.
fn stop_mass_pushed(
    body: MassWithStopAndFriction,
    push: TimeTable,
    flanges: &[&str],
    stop: f64,
) -> SimResult {
    let mut m = Model::new("stopped");
    m.add("body", body).unwrap();
    m.add("push", push).unwrap();
    for flange in flanges {
        m.add(&format!("force_{flange}"), ForceSource).unwrap();
        m.connect("push.y", &format!("force_{flange}.f")).unwrap();
        m.connect(
            &format!("force_{flange}.flange"),
            &format!("body.flange_{flange}"),
        )
        .unwrap();
    }
    let sys = HybridSystem::new(m).unwrap();
    simulate(
        &sys,
        &SimOptions::until(stop).every(0.01).tolerances(1e-10, 1e-12),
    )
    .unwrap()
}

#[test]
fn a_mass_hits_its_stop_inelastically_rests_there_and_is_pulled_away() {
    // 2 kg, 0.2 m long, between stops at -1 m and 1 m, Coulomb friction 4 N: pushed by 10 N
    // from rest at 0 it accelerates at 3 m/s² until its front reaches 1 m (s = 0.9 at
    // t = √0.6 = 0.7746 s, v = 2.3238 m/s), stops dead there (½·m·v² = 5.4 J lost at the
    // event), and rests while pushed. From 1.5 s the force turns round to −10 N in 0.1 s
    // (200 N/s), pulling it away where it reaches the static limit, −4 N at 1.57 s: from
    // there it accelerates at (F + 4)/2 = −100·(t − 1.57) m/s² until 1.6 s and at −3 m/s² on.
    let body = MassWithStopAndFriction {
        m: 2.0,
        l: 0.2,
        s_min: -1.0,
        s_max: 1.0,
        law: FrictionLaw::Coulomb { mu: 4.0 },
        ..MassWithStopAndFriction::default()
    };
    let push = TimeTable {
        times: vec![0.0, 1.5, 1.6],
        values: vec![10.0, 10.0, -10.0],
    };
    let r = stop_mass_pushed(body, push, &["a"], 2.0);
    let hit = (r.events_of("body"))
        .find(|e| e.transitions.iter().any(|t| t.to == "at_max"))
        .expect("it hits the stop");
    let t_hit = 0.6f64.sqrt();
    assert!((hit.time - t_hit).abs() < 1e-9, "{}", hit.time);
    assert!(
        (hit.energy_lost - 0.5 * 2.0 * (3.0 * t_hit).powi(2)).abs() < 1e-6,
        "{hit:?}"
    );
    assert_eq!(r.value_at("body.v", 1.2), Some(0.0));
    assert!((r.value_at("body.s", 1.2).unwrap() - 0.9).abs() < 1e-9);
    assert_eq!(r.value_at("body.stopped", 1.2), Some(1.0));
    let away = (r.events_of("body"))
        .find(|e| e.transitions.iter().any(|t| t.from == "at_max"))
        .expect("it is pulled away");
    assert!((away.time - 1.57).abs() < 1e-9, "{}", away.time);
    let (v1, s1) = (-50.0 * 0.03f64.powi(2), 0.9 - 100.0 / 6.0 * 0.03f64.powi(3));
    let v = r.value_at("body.v", 2.0).unwrap();
    assert!((v - (v1 - 3.0 * 0.4)).abs() < 1e-8, "{v}");
    let s = r.value_at("body.s", 2.0).unwrap();
    assert!((s - (s1 + v1 * 0.4 - 1.5 * 0.16)).abs() < 1e-8, "{s}");
    assert!(r.energy.relative_residual() < 1e-8);
    // Its mode in MSL's codes: forward 1, at a stop 0, backward −1.
    for (t, code) in [(0.5, 1.0), (1.2, 0.0), (2.0, -1.0)] {
        assert_eq!(r.value_at("body.mode", t), Some(code), "mode at {t}");
    }
}

/// The same body, 2.5 kg with 2.5 N of Coulomb friction and a static limit of 3 N, pushed
/// backward by 10 N shared between its two flanges: it breaks away at once, slides back at
/// −3 m/s² until its back end reaches the stop at −1 m (s = −0.9 at √0.6 s, 6.75 J lost),
/// and rests there while the push turns round at 20 N/s from 1.5 s, until it pushes forward
/// by the static limit: at 2.15 s it is pushed away.
#[test]
fn a_mass_pushed_into_its_back_stop_is_pushed_away_at_the_static_limit() {
    let body = MassWithStopAndFriction {
        m: 2.5,
        l: 0.2,
        s_min: -1.0,
        s_max: 1.0,
        peak: 1.2,
        law: FrictionLaw::Coulomb { mu: 2.5 },
        ..MassWithStopAndFriction::default()
    };
    // Each flange takes half of the push.
    let half = TimeTable {
        times: vec![0.0, 1.5, 2.5],
        values: vec![-5.0, -5.0, 5.0],
    };
    let r = stop_mass_pushed(body, half, &["a", "b"], 2.5);
    let hit = (r.events_of("body"))
        .find(|e| e.transitions.iter().any(|t| t.to == "at_min"))
        .expect("it hits the back stop");
    let t_hit = 0.6f64.sqrt();
    assert!((hit.time - t_hit).abs() < 1e-9, "{}", hit.time);
    let lost = 0.5 * 2.5 * (3.0 * t_hit).powi(2);
    assert!((hit.energy_lost - lost).abs() < 1e-6, "{hit:?}");
    let s = r.value_at("body.s", 0.5).unwrap();
    assert!((s + 1.5 * 0.25).abs() < 1e-9, "{s}");
    assert_eq!(r.value_at("body.mode", 0.5), Some(-1.0));
    for t in [1.0, 2.0, 2.14] {
        assert_eq!(r.value_at("body.v", t), Some(0.0), "at rest at {t}");
        assert!((r.value_at("body.s", t).unwrap() + 0.9).abs() < 1e-9);
        assert_eq!(r.value_at("body.stopped", t), Some(-1.0));
        assert_eq!(r.value_at("body.mode", t), Some(0.0));
    }
    let away = (r.events_of("body"))
        .find(|e| e.transitions.iter().any(|t| t.from == "at_min"))
        .expect("it is pushed away");
    assert!((away.time - 2.15).abs() < 1e-9, "{}", away.time);
    assert_eq!(r.value_at("body.mode", 2.3), Some(1.0));
    assert!(r.value_at("body.v", 2.3).unwrap() > 0.0);
    assert!(r.energy.relative_residual() < 1e-8);
}

/// A 2.5 kg body at rest between its stops, with a static limit of 3 N, pushed by a force
/// rising at 10 N/s (or falling): it breaks away forward (backward) at 0.3 s.
#[test]
fn a_mass_at_rest_between_its_stops_breaks_away_at_the_static_limit() {
    for (sign, to, code) in [(1.0, "forward", 1.0), (-1.0, "backward", -1.0)] {
        let body = MassWithStopAndFriction {
            m: 2.5,
            peak: 1.2,
            law: FrictionLaw::Coulomb { mu: 2.5 },
            ..MassWithStopAndFriction::default()
        };
        let push = TimeTable {
            times: vec![0.0, 1.0],
            values: vec![0.0, 10.0 * sign],
        };
        let r = stop_mass_pushed(body, push, &["a"], 0.5);
        let away = (r.events_of("body"))
            .find(|e| e.transitions.iter().any(|t| t.from == "stuck"))
            .expect("it breaks away");
        assert!((away.time - 0.3).abs() < 1e-9, "{to}: {}", away.time);
        assert!(away.transitions.iter().any(|t| t.to == to), "{away:?}");
        assert_eq!(r.value_at("body.v", 0.29), Some(0.0), "{to}");
        assert_eq!(r.value_at("body.mode", 0.4), Some(code), "{to}");
    }
}

/// A body 0.5 m long between stops at 0 and 2 m fits with its centre from 0.25 to 1.75 m,
/// ends against the stops included; a start an eighth of a metre beyond either is refused,
/// and so is a body longer than the room, which the start is not blamed for.
#[test]
fn a_mass_between_stops_starts_within_them_ends_included() {
    let body = |s0: f64, l: f64, s_min: f64| MassWithStopAndFriction {
        l,
        s_min,
        s_max: 2.0,
        s0,
        ..Default::default()
    };
    for s0 in [0.25, 1.0, 1.75] {
        Model::new("fits").add("body", body(s0, 0.5, 0.0)).unwrap();
    }
    for (bad, key) in [
        (body(0.125, 0.5, 0.0), "'s0'"),
        (body(1.875, 0.5, 0.0), "'s0'"),
        (body(1.0, 2.5, 0.0), "'s_max'"),
        (body(1.0, 1.5, 0.5), "'s_max'"),
        (body(30.0, 0.0, -25.0), "'s0'"),
    ] {
        let e = Model::new("bad").add("body", bad).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
}
