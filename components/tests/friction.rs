//! Clutches, brakes and friction against closed-form results.

use clutchwork_components::friction::{
    BearingFriction, Brake, Clutch, FrictionLaw, IdealClutch, OneWayClutch, RollingResistance,
};
use clutchwork_components::rotational::{Fixed, Inertia, TorqueSource};
use clutchwork_components::signals::{BooleanSchedule, Constant, Ramp, Step, TimeTable};
use clutchwork_components::G_N;
use clutchwork_core::model::Check;
use clutchwork_core::{der, Component, Domain, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventKind, EventRecord, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// A named part of a test model.
fn part(name: &str, c: impl Component + 'static) -> (&str, Box<dyn Component>) {
    (name, Box::new(c))
}

/// The model of `parts` joined by `wires`: every test model is built here, so that a part
/// or wire that fails is an error naming it, not a panic.
fn model(
    name: &str,
    parts: Vec<(&str, Box<dyn Component>)>,
    wires: &[(&str, &str)],
) -> Result<Model, ModelError> {
    let mut m = Model::new(name);
    for (name, c) in parts {
        m.add(name, c)?;
    }
    for (a, b) in wires {
        m.connect(a, b)?;
    }
    Ok(m)
}

fn run(m: Model, stop: f64, dt: f64) -> SimResult {
    let sys = HybridSystem::new(m).unwrap();
    simulate(
        &sys,
        &SimOptions::until(stop).every(dt).tolerances(1e-10, 1e-12),
    )
    .unwrap()
}

/// The events (after the start) at which `component` changed mode.
fn mode_changes<'a>(res: &'a SimResult, component: &'a str) -> Vec<&'a EventRecord> {
    res.events_of(component)
        .filter(|e| e.kind != EventKind::Initial)
        .collect()
}

/// The `(from, to)` pairs of `component`'s transitions at an event.
fn steps(e: &EventRecord, component: &str) -> Vec<(String, String)> {
    e.transitions
        .iter()
        .filter(|t| t.component == component)
        .map(|t| (t.from.clone(), t.to.clone()))
        .collect()
}

fn pair(from: &str, to: &str) -> (String, String) {
    (from.into(), to.into())
}

/// A body spinning at `w0` held back by a bearing with a Coulomb torque `t_c`: it
/// decelerates uniformly, stops at `J·w0/t_c` and then stays stuck.
#[test]
fn coulomb_friction_stops_a_spinning_inertia_and_holds_it() -> TestResult {
    let (j, w0, t_c) = (2.0, 3.0, 1.5);
    let m = model(
        "coast",
        vec![
            part("body", Inertia::spinning(j, w0)),
            part(
                "bearing",
                BearingFriction {
                    peak: 1.0,
                    law: FrictionLaw::Coulomb { mu: t_c },
                    use_heat_port: false,
                },
            ),
            part("ground", Fixed),
        ],
        &[
            ("body.flange_b", "bearing.flange_a"),
            ("bearing.support", "ground.flange"),
        ],
    )?;
    let res = run(m, 6.0, 0.25);
    let t_stop = j * w0 / t_c;
    let events = mode_changes(&res, "bearing");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert!(
        ((events[0].time - t_stop) / t_stop).abs() < 1e-9,
        "{}",
        events[0].time
    );
    assert_eq!(steps(events[0], "bearing"), [pair("forward", "stuck")]);
    let init = &res.events[0];
    assert_eq!(steps(init, "bearing"), [pair("free", "forward")]);
    let (w, tau) = (
        res.column("body.w").unwrap(),
        res.column("bearing.tau").unwrap(),
    );
    let t_event = events[0].time;
    for (k, &t) in res.time.iter().enumerate() {
        if t < t_event {
            assert!(
                (w[k] - (w0 - t_c / j * t)).abs() < 1e-9,
                "w({t}) = {}",
                w[k]
            );
            assert_eq!(tau[k], t_c);
        } else if t > t_event {
            // Stuck: exactly at rest, and nothing to hold.
            assert_eq!(w[k], 0.0, "w({t})");
            assert_eq!(tau[k], 0.0);
        }
    }
    Ok(())
}

/// A torque ramp `4·t` (N·m) driving an inertia `j` against a bearing of friction `law`.
fn ramp_against_bearing(j: f64, law: FrictionLaw) -> Result<Model, ModelError> {
    model(
        "breakaway",
        vec![
            part(
                "torque",
                Ramp {
                    height: 40.0,
                    duration: 10.0,
                    offset: 0.0,
                    start: 0.0,
                },
            ),
            part("drive", TorqueSource),
            part("body", Inertia::new(j)),
            part(
                "bearing",
                BearingFriction {
                    peak: 1.0,
                    law,
                    use_heat_port: false,
                },
            ),
            part("ground", Fixed),
        ],
        &[
            ("torque.y", "drive.tau"),
            ("drive.flange", "body.flange_a"),
            ("body.flange_b", "bearing.flange_a"),
            ("bearing.support", "ground.flange"),
        ],
    )
}

/// A ramp torque `k·t` against static friction: the body stays put while `k·t ≤ T_s`,
/// breaks away exactly at `t = T_s/k` and then accelerates against the kinetic torque:
/// `J·w = k(t² − t_b²)/2 − T_k(t − t_b)`.
#[test]
fn stiction_breaks_away_exactly_at_the_static_limit() -> TestResult {
    let (j, k, t_s, t_k) = (0.5, 4.0, 3.0, 1.0);
    let m = ramp_against_bearing(
        j,
        FrictionLaw::StaticKinetic {
            mu_static: t_s,
            mu_kinetic: t_k,
        },
    )?;
    let res = run(m, 1.5, 0.05);
    let t_b = t_s / k;
    let events = mode_changes(&res, "bearing");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert_eq!(events[0].kind, EventKind::State);
    assert!(
        ((events[0].time - t_b) / t_b).abs() < 1e-9,
        "{}",
        events[0].time
    );
    assert_eq!(steps(events[0], "bearing"), [pair("stuck", "forward")]);
    let (w, tau) = (
        res.column("body.w").unwrap(),
        res.column("bearing.tau").unwrap(),
    );
    let t_event = events[0].time;
    for (i, &t) in res.time.iter().enumerate() {
        if t < t_event {
            assert_eq!(w[i], 0.0);
            // The holding torque is the drive torque, up to the limit.
            assert!((tau[i] - k * t).abs() < 1e-9, "tau({t}) = {}", tau[i]);
        } else if t > t_event {
            let exact = (0.5 * k * (t * t - t_b * t_b) - t_k * (t - t_b)) / j;
            assert!((w[i] - exact).abs() < 1e-8, "w({t}) = {} vs {exact}", w[i]);
            assert_eq!(tau[i], t_k, "the torque drops to the kinetic value");
        }
    }
    Ok(())
}

/// A ramp torque against a Stribeck bearing: it breaks away when the torque reaches the
/// curve's value at rest, and the friction torque then follows the curve, continuous at
/// the breakaway (no drop, unlike the static-kinetic law).
#[test]
fn a_stribeck_bearing_breaks_away_at_its_value_at_rest() -> TestResult {
    let (j, k) = (0.5, 4.0);
    let (st, kin, w_s, delta, visc) = (3.0, 1.0, 0.5, 2.0, 0.2);
    let curve = |w: f64| kin + (st - kin) * (-(w / w_s).powf(delta)).exp() + visc * w;
    let m = ramp_against_bearing(
        j,
        FrictionLaw::Stribeck {
            static_: st,
            kinetic: kin,
            w_s,
            delta,
            viscous: visc,
        },
    )?;
    let res = run(m, 1.5, 0.05);
    let events = mode_changes(&res, "bearing");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    let t_b = st / k;
    assert!(
        ((events[0].time - t_b) / t_b).abs() < 1e-9,
        "{}",
        events[0].time
    );
    assert_eq!(steps(events[0], "bearing"), [pair("stuck", "forward")]);
    let (w, tau) = (
        res.column("body.w").unwrap(),
        res.column("bearing.tau").unwrap(),
    );
    let rows: Vec<usize> = (0..res.time.len())
        .filter(|&i| res.time[i] == events[0].time)
        .collect();
    assert!((tau[rows[1]] - st).abs() < 1e-12, "continuous at breakaway");
    for (i, &t) in res.time.iter().enumerate() {
        if t > events[0].time {
            assert!(w[i] > 0.0, "w({t}) = {}", w[i]);
            assert!((tau[i] - curve(w[i])).abs() < 1e-12);
        }
    }
    Ok(())
}

/// A brake applied at `t_on` to a coasting inertia: free (no torque) before, then a
/// uniform deceleration by `cgeo·fn·mu` to rest at `t_on + J·w0/(cgeo·fn·mu)`.
#[test]
fn a_brake_stops_an_inertia() -> TestResult {
    let (j, w0, fn_max, cgeo, mu, t_on) = (1.5, 8.0, 40.0, 0.5, 0.3, 0.5);
    let m = model(
        "braking",
        vec![
            part("body", Inertia::spinning(j, w0)),
            part(
                "pedal",
                Step {
                    height: 1.0,
                    offset: 0.0,
                    start: t_on,
                },
            ),
            part(
                "brake",
                Brake {
                    fn_max,
                    cgeo,
                    peak: 1.2,
                    law: FrictionLaw::Coulomb { mu },
                    use_heat_port: false,
                },
            ),
            part("ground", Fixed),
        ],
        &[
            ("body.flange_b", "brake.flange_a"),
            ("pedal.y", "brake.f_normalized"),
            ("brake.support", "ground.flange"),
        ],
    )?;
    let res = run(m, 4.0, 0.1);
    let torque = cgeo * fn_max * mu;
    let t_stop = t_on + j * w0 / torque;
    let events = mode_changes(&res, "brake");
    assert_eq!(events.len(), 2, "{:#?}", res.events);
    assert_eq!(events[0].kind, EventKind::Time);
    assert_eq!(events[0].time, t_on);
    assert_eq!(steps(events[0], "brake"), [pair("free", "forward")]);
    assert!(((events[1].time - t_stop) / t_stop).abs() < 1e-9);
    assert_eq!(steps(events[1], "brake"), [pair("forward", "stuck")]);
    // The angle turned: w0·t_on while coasting, then w0²·J/(2·torque) while braking.
    let phi_end = w0 * t_on + 0.5 * j * w0 * w0 / torque;
    let phi = res.value_at("body.phi", 4.0).unwrap();
    assert!((phi - phi_end).abs() < 1e-8, "{phi} vs {phi_end}");
    assert_eq!(res.value_at("body.w", 4.0).unwrap(), 0.0);
    assert!((res.value_at("brake.fn", 1.0).unwrap() - fn_max).abs() < 1e-12);
    Ok(())
}

/// `body`, driven by a torque source of the signal `torque`, braked to the ground by `brake`
/// pressed fully from the start.
fn driven_brake(
    name: &str,
    torque: impl Component + 'static,
    body: Inertia,
    brake: Brake,
) -> Result<Model, ModelError> {
    model(
        name,
        vec![
            part("torque", torque),
            part("drive", TorqueSource),
            part("body", body),
            part("pedal", Constant { k: 1.0 }),
            part("brake", brake),
            part("ground", Fixed),
        ],
        &[
            ("torque.y", "drive.tau"),
            ("drive.flange", "body.flange_a"),
            ("body.flange_b", "brake.flange_a"),
            ("pedal.y", "brake.f_normalized"),
            ("brake.support", "ground.flange"),
        ],
    )
}

/// A pressed brake holding an inertia against a torque ramping up at 10 N·m/s: it holds
/// until the torque exceeds its static limit `cgeo·fn·peak·mu` (7.2 N·m), at 0.72 s.
#[test]
fn a_brake_holds_up_to_its_static_limit() -> TestResult {
    let (fn_max, cgeo, peak, mu) = (40.0, 0.5, 1.2, 0.3);
    let ramp = Ramp {
        height: 20.0,
        duration: 2.0,
        offset: 0.0,
        start: 0.0,
    };
    let brake = Brake {
        fn_max,
        cgeo,
        peak,
        law: FrictionLaw::Coulomb { mu },
        use_heat_port: false,
    };
    let m = driven_brake("holding", ramp, Inertia::new(1.0), brake)?;
    let res = run(m, 1.0, 0.1);
    let t_break = cgeo * fn_max * peak * mu / 10.0;
    let events = mode_changes(&res, "brake");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert!((events[0].time - t_break).abs() < 1e-9, "{:#?}", res.events);
    assert_eq!(steps(events[0], "brake"), [pair("stuck", "forward")]);
    assert_eq!(res.value_at("body.w", 0.7).unwrap(), 0.0);
    Ok(())
}

/// A brake sliding forward against a drive torque larger than its static limit: when the
/// body stops, the same event finds the holding torque too large and slides backward.
#[test]
fn a_friction_that_cannot_hold_reverses_in_the_same_event() -> TestResult {
    let (j, w0, t_d, t_k) = (1.0, 2.0, 3.0, 1.0);
    let brake = Brake {
        fn_max: 2.0,
        cgeo: 1.0,
        peak: 1.25,
        law: FrictionLaw::Coulomb { mu: 0.5 },
        use_heat_port: false,
    };
    let m = driven_brake(
        "reverse",
        Constant { k: -t_d },
        Inertia::spinning(j, w0),
        brake,
    )?;
    let res = run(m, 2.0, 0.1);
    let t_stop = j * w0 / (t_d + t_k);
    let events = mode_changes(&res, "brake");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert!(((events[0].time - t_stop) / t_stop).abs() < 1e-9);
    assert_eq!(
        steps(events[0], "brake"),
        [pair("forward", "stuck"), pair("stuck", "backward")]
    );
    let w_end = -(t_d - t_k) / j * (2.0 - t_stop);
    let w = res.value_at("body.w", 2.0).unwrap();
    assert!((w - w_end).abs() < 1e-9, "{w} vs {w_end}");
    Ok(())
}

/// A spinning motor inertia and a wheel at rest, joined by an ideal clutch at `t = 1`:
/// the paper's eq. (12), `ω₁ = J_e·ω₀/(J_e + J_v)`, and the energy lost
/// `½·J_e·J_v/(J_e + J_v)·ω₀²`.
#[test]
fn ideal_clutch_lock_up_is_the_inelastic_collision_of_eq_12() -> TestResult {
    let (je, jv, w0) = (0.05, 1.8, 40.0);
    let m = model(
        "lockup",
        vec![
            part("motor", Inertia::spinning(je, w0)),
            part("wheel", Inertia::new(jv)),
            part("clutch", IdealClutch::default()),
            part("command", BooleanSchedule::on_at(1.0)),
        ],
        &[
            ("motor.flange_b", "clutch.flange_a"),
            ("clutch.flange_b", "wheel.flange_a"),
            ("command.y", "clutch.engaged"),
        ],
    )?;
    let res = run(m, 2.0, 0.5);
    let events = mode_changes(&res, "clutch");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    let lock = events[0];
    assert_eq!((lock.kind.clone(), lock.time), (EventKind::Time, 1.0));
    assert_eq!(steps(lock, "clutch"), [pair("open", "locked")]);
    let w1 = je * w0 / (je + jv);
    let lost = 0.5 * je * jv / (je + jv) * w0 * w0;
    assert!(((lock.energy_lost - lost) / lost).abs() < 1e-12, "{lock:?}");
    // The impulse the clutch carries: the wheel's change of momentum.
    let impulse = lock
        .impulses
        .iter()
        .find(|(v, _)| v == "clutch.flange_b.tau")
        .map(|(_, p)| *p)
        .unwrap();
    assert!(
        (impulse.abs() - jv * w1).abs() < 1e-12 * jv * w1,
        "{impulse}"
    );
    for body in ["motor.w", "wheel.w"] {
        let w = res.value_at(body, 1.5).unwrap();
        assert!(((w - w1) / w1).abs() < 1e-12, "{body} = {w} vs {w1}");
    }
    // Open before: the wheel stayed at rest.
    assert_eq!(res.value_at("wheel.w", 0.5).unwrap(), 0.0);
    Ok(())
}

/// Two unit inertias locked by a clutch of capacity C = 2, the first driven by a torque
/// rising as 10·t and cut off at t = 1. Locked, the clutch holds half the torque, so it
/// breaks into slip at t = 0.4; it slips with ±C until the speeds meet again at t = 1.45
/// (w = 2.5), and then stays locked.
#[test]
fn a_capacity_limited_clutch_slips_and_locks_again() -> TestResult {
    let m = model(
        "capacity",
        vec![
            part(
                "torque",
                TimeTable {
                    times: vec![0.0, 1.0, 1.0],
                    values: vec![0.0, 10.0, 0.0],
                },
            ),
            part("drive", TorqueSource),
            part("motor", Inertia::new(1.0)),
            part("load", Inertia::new(1.0)),
            part(
                "clutch",
                IdealClutch {
                    capacity: Some(2.0),
                },
            ),
            part(
                "command",
                BooleanSchedule {
                    initial: true,
                    times: vec![],
                },
            ),
        ],
        &[
            ("torque.y", "drive.tau"),
            ("drive.flange", "motor.flange_a"),
            ("motor.flange_b", "clutch.flange_a"),
            ("clutch.flange_b", "load.flange_a"),
            ("command.y", "clutch.engaged"),
        ],
    )?;
    let res = run(m, 2.0, 0.05);
    assert_eq!(steps(&res.events[0], "clutch"), [pair("open", "locked")]);
    let events = mode_changes(&res, "clutch");
    assert_eq!(events.len(), 2, "{:#?}", res.events);
    assert!((events[0].time - 0.4).abs() < 1e-9, "{}", events[0].time);
    assert_eq!(
        steps(events[0], "clutch"),
        [pair("locked", "slipping_backward")]
    );
    assert!((events[1].time - 1.45).abs() < 1e-9, "{}", events[1].time);
    assert_eq!(
        steps(events[1], "clutch"),
        [pair("slipping_backward", "locked")]
    );
    // Slipping: the load accelerates with C, the motor with 10·t − C.
    let t = 0.8;
    let w_motor = 0.4 + 5.0 * (t * t - 0.16) - 2.0 * (t - 0.4);
    let w_load = 0.4 + 2.0 * (t - 0.4);
    assert!((res.value_at("motor.w", t).unwrap() - w_motor).abs() < 1e-9);
    assert!((res.value_at("load.w", t).unwrap() - w_load).abs() < 1e-9);
    assert!((res.value_at("clutch.tau", t).unwrap() + 2.0).abs() < 1e-12);
    // Locked again, no torque: both at the common speed.
    for body in ["motor.w", "load.w"] {
        assert!((res.value_at(body, 2.0).unwrap() - 2.5).abs() < 1e-9);
    }
    // The speeds met by themselves: no impulse worth reporting.
    assert_eq!(events[1].energy_lost, 0.0);
    Ok(())
}

/// A freewheel: the driving side pushes the driven side along (locked) while it
/// accelerates it, and lets it run on when it slows down; with the clutch pressed the
/// driven side is dragged down by the sliding torque.
#[test]
fn a_one_way_clutch_drives_forward_and_freewheels() -> TestResult {
    for pressed in [0.0, 1.0] {
        let m = model(
            "freewheel",
            vec![
                part(
                    "torque",
                    TimeTable {
                        times: vec![1.0, 1.0],
                        values: vec![2.0, -2.0],
                    },
                ),
                part("drive", TorqueSource),
                part("a", Inertia::new(1.0)),
                part("b", Inertia::new(1.0)),
                part("pedal", Constant { k: pressed }),
                part(
                    "freewheel",
                    OneWayClutch {
                        fn_max: 1.0,
                        cgeo: 1.0,
                        peak: 1.1,
                        law: FrictionLaw::Coulomb { mu: 0.5 },
                        use_heat_port: false,
                    },
                ),
            ],
            &[
                ("torque.y", "drive.tau"),
                ("drive.flange", "a.flange_a"),
                ("a.flange_b", "freewheel.flange_a"),
                ("freewheel.flange_b", "b.flange_a"),
                ("pedal.y", "freewheel.f_normalized"),
            ],
        )?;
        let res = run(m, 2.0, 0.1);
        assert_eq!(steps(&res.events[0], "freewheel"), [pair("free", "stuck")]);
        // Locked, pushing b: both at t (the freewheel holds a negative torque).
        assert!((res.value_at("b.w", 0.5).unwrap() - 0.5).abs() < 1e-9);
        assert!((res.value_at("freewheel.tau", 0.5).unwrap() + 1.0).abs() < 1e-9);
        let events = mode_changes(&res, "freewheel");
        assert_eq!(events.len(), 1, "{:#?}", res.events);
        assert_eq!(events[0].time, 1.0);
        assert_eq!(steps(events[0], "freewheel"), [pair("stuck", "forward")]);
        // Then b runs on, dragged by the sliding torque 0.5·pressed.
        let drag = 0.5 * pressed;
        let t = 2.0;
        let w_b = 1.0 - drag * (t - 1.0);
        let w_a = 1.0 - (2.0 - drag) * (t - 1.0);
        assert!((res.value_at("b.w", t).unwrap() - w_b).abs() < 1e-9);
        assert!((res.value_at("a.w", t).unwrap() - w_a).abs() < 1e-9);
    }
    Ok(())
}

/// A freewheel whose driven side starts slower than the driver locks at once: the
/// momentum is shared (an inelastic collision).
#[test]
fn a_one_way_clutch_starting_backward_locks_with_an_impulse() -> TestResult {
    let m = model(
        "freewheel",
        vec![
            part("a", Inertia::spinning(1.0, 2.0)),
            part("b", Inertia::new(3.0)),
            part("pedal", Constant { k: 0.0 }),
            part(
                "freewheel",
                OneWayClutch {
                    fn_max: 1.0,
                    cgeo: 1.0,
                    peak: 1.0,
                    law: FrictionLaw::Coulomb { mu: 0.5 },
                    use_heat_port: false,
                },
            ),
        ],
        &[
            ("a.flange_b", "freewheel.flange_a"),
            ("freewheel.flange_b", "b.flange_a"),
            ("pedal.y", "freewheel.f_normalized"),
        ],
    )?;
    let res = run(m, 1.0, 0.5);
    let init = &res.events[0];
    assert_eq!(steps(init, "freewheel"), [pair("free", "stuck")]);
    assert!(
        (init.energy_lost - 0.5 * 0.75 * 4.0).abs() < 1e-12,
        "{init:?}"
    );
    for body in ["a.w", "b.w"] {
        assert!((res.value_at(body, 1.0).unwrap() - 0.5).abs() < 1e-12);
    }
    Ok(())
}

/// A test mass on a translational flange: `m·der(v) = flange.f`.
struct Body {
    m: f64,
}

impl Component for Body {
    fn type_name(&self) -> &'static str {
        "Body"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let m = s.param("m", self.m, "kg", Check::Positive)?;
        let v = s.var("v", "m/s")?;
        let x = s.var("x", "m")?;
        let flange = s.port_on("flange", Domain::Translational, &v)?;
        s.eq(der(&x), &v)?;
        s.eq(&m * der(&v), flange.f().clone())?;
        s.energy(0.5 * m * &v * &v);
        Ok(())
    }
}

/// A test force source pushing the connected body with its input `f`, and carrying the
/// rolling resistance's reaction through a second flange.
struct Push;

impl Component for Push {
    fn type_name(&self) -> &'static str {
        "Push"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.input("f", Domain::Real)?;
        let flange = s.port("flange", Domain::Translational)?;
        s.eq(flange.f(), -f)
    }
}

/// A vehicle of 1200 kg pushed by a force rising at 100 N/s on a 5° road: it stays put
/// while the force is within `f_s·m·g·cos(5°)`, then rolls against `f_r·m·g·cos(5°)`.
#[test]
fn rolling_resistance_holds_then_breaks_away() -> TestResult {
    let (mass, f_s, f_r, k, grade) = (1200.0, 0.03, 0.01, 100.0, 5f64.to_radians());
    let m = model(
        "vehicle",
        vec![
            part(
                "force",
                Ramp {
                    height: 1000.0,
                    duration: 10.0,
                    offset: 0.0,
                    start: 0.0,
                },
            ),
            part("push", Push),
            part("car", Body { m: mass }),
            part(
                "rolling",
                RollingResistance {
                    grade,
                    ..RollingResistance::new(mass, f_s, f_r)
                },
            ),
        ],
        &[
            ("force.y", "push.f"),
            ("push.flange", "car.flange"),
            ("car.flange", "rolling.flange"),
        ],
    )?;
    let res = run(m, 6.0, 0.25);
    let n = mass * G_N * grade.cos();
    let t_b = f_s * n / k;
    let events = mode_changes(&res, "rolling");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert!(
        ((events[0].time - t_b) / t_b).abs() < 1e-9,
        "{} vs {t_b}",
        events[0].time
    );
    assert_eq!(steps(events[0], "rolling"), [pair("stuck", "forward")]);
    let (v, f) = (
        res.column("car.v").unwrap(),
        res.column("rolling.f").unwrap(),
    );
    let t_event = events[0].time;
    for (i, &t) in res.time.iter().enumerate() {
        if t < t_event {
            assert_eq!(v[i], 0.0);
            assert!(
                (f[i] - k * t).abs() < 1e-9,
                "holding force at {t}: {}",
                f[i]
            );
        } else if t > t_event {
            let exact = (0.5 * k * (t * t - t_b * t_b) - f_r * n * (t - t_b)) / mass;
            assert!((v[i] - exact).abs() < 1e-9, "v({t}) = {} vs {exact}", v[i]);
            assert!((f[i] - f_r * n).abs() < 1e-9);
        }
    }
    Ok(())
}

/// The time a bearing with friction torque `T(w)` takes to stop an inertia `J` from `w0`:
/// `∫₀^w0 J/T(w) dw`, by Simpson's rule on a fine grid.
fn time_to_stop(j: f64, w0: f64, torque: impl Fn(f64) -> f64) -> f64 {
    let n = 20_000;
    let h = w0 / n as f64;
    let f = |w: f64| j / torque(w);
    let mut sum = f(0.0) + f(w0);
    for i in 1..n {
        sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

/// Coasting down against a speed-dependent friction curve: the torque follows the law at
/// every sample and the body stops when the integral `∫ J/T(w) dw` says.
#[test]
fn stribeck_and_table_laws_shape_the_coast_down() -> TestResult {
    let (j, w0) = (0.2, 6.0);
    let stribeck = |w: f64| 1.0 + (2.5 - 1.0) * (-(w / 0.8f64).powf(1.5)).exp() + 0.1 * w;
    let speeds = vec![0.0, 1.0, 3.0];
    let values = vec![2.0, 1.2, 1.6];
    // Linear in each segment, on through the last two points beyond 3 rad/s.
    let table = |w: f64| {
        if w < 1.0 {
            2.0 - 0.8 * w
        } else {
            1.2 + 0.2 * (w - 1.0)
        }
    };
    let cases: Vec<(FrictionLaw, &dyn Fn(f64) -> f64)> = vec![
        (
            FrictionLaw::Stribeck {
                static_: 2.5,
                kinetic: 1.0,
                w_s: 0.8,
                delta: 1.5,
                viscous: 0.1,
            },
            &stribeck,
        ),
        (FrictionLaw::Table { speeds, values }, &table),
    ];
    for (law, curve) in cases {
        let m = model(
            "coast",
            vec![
                part("body", Inertia::spinning(j, w0)),
                part(
                    "bearing",
                    BearingFriction {
                        peak: 1.0,
                        law: law.clone(),
                        use_heat_port: false,
                    },
                ),
                part("ground", Fixed),
            ],
            &[
                ("body.flange_b", "bearing.flange_a"),
                ("bearing.support", "ground.flange"),
            ],
        )?;
        let res = run(m, 2.0, 0.01);
        let t_stop = time_to_stop(j, w0, curve);
        let events = mode_changes(&res, "bearing");
        assert_eq!(events.len(), 1, "{law:?}: {:#?}", res.events);
        assert!(
            (events[0].time - t_stop).abs() < 1e-8,
            "{law:?}: stops at {} vs {t_stop}",
            events[0].time
        );
        let (w, tau) = (
            res.column("body.w").unwrap(),
            res.column("bearing.tau").unwrap(),
        );
        for (i, &t) in res.time.iter().enumerate() {
            if t < events[0].time {
                assert!((tau[i] - curve(w[i])).abs() < 1e-12, "{law:?}: tau({t})");
            }
        }
    }
    Ok(())
}

/// The `(component, parameter)` an invalid-parameter error names (out of its range, or of
/// its relation with another).
fn named(e: ModelError) -> (String, String) {
    match e {
        ModelError::InvalidParameter {
            component,
            parameter,
            ..
        }
        | ModelError::RelationBroken {
            component,
            parameter,
            ..
        } => (component, parameter),
        other => panic!("expected an invalid parameter, got {other}"),
    }
}

fn add_err(c: impl Component) -> (String, String) {
    let mut m = Model::new("bad");
    named(m.add("part", c).unwrap_err())
}

#[test]
fn bad_parameters_are_named_errors() {
    let coulomb = FrictionLaw::Coulomb { mu: 0.5 };
    let clutch = Clutch::new(10.0, coulomb.clone());
    let p = |name: &str| ("part".to_string(), name.to_string());
    for (c, param) in [
        (
            Clutch {
                fn_max: -1.0,
                ..clutch.clone()
            },
            "fn_max",
        ),
        (
            Clutch {
                fn_max: f64::NAN,
                ..clutch.clone()
            },
            "fn_max",
        ),
        (
            Clutch {
                cgeo: 0.0,
                ..clutch.clone()
            },
            "cgeo",
        ),
        (
            Clutch {
                peak: 0.9,
                ..clutch.clone()
            },
            "peak",
        ),
        (Clutch::new(10.0, FrictionLaw::Coulomb { mu: 0.0 }), "mu"),
        (
            Clutch::new(
                10.0,
                FrictionLaw::StaticKinetic {
                    mu_static: 0.2,
                    mu_kinetic: 0.3,
                },
            ),
            "mu_static",
        ),
        (
            Clutch {
                peak: 1.2,
                ..Clutch::new(
                    10.0,
                    FrictionLaw::StaticKinetic {
                        mu_static: 0.4,
                        mu_kinetic: 0.3,
                    },
                )
            },
            "peak",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Stribeck {
                    static_: 0.4,
                    kinetic: 0.3,
                    w_s: 0.1,
                    delta: 0.5,
                    viscous: 0.0,
                },
            ),
            "delta",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Stribeck {
                    static_: 0.4,
                    kinetic: 0.3,
                    w_s: 0.0,
                    delta: 2.0,
                    viscous: 0.0,
                },
            ),
            "w_s",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Stribeck {
                    static_: 0.4,
                    kinetic: 0.3,
                    w_s: 0.1,
                    delta: 2.0,
                    viscous: -0.1,
                },
            ),
            "viscous",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Table {
                    speeds: vec![0.5, 1.0],
                    values: vec![0.3, 0.2],
                },
            ),
            "speeds[0]",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Table {
                    speeds: vec![0.0, 1.0, 1.0],
                    values: vec![0.3, 0.2, 0.1],
                },
            ),
            "speeds[2]",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Table {
                    speeds: vec![0.0, 1.0],
                    values: vec![0.3, f64::INFINITY],
                },
            ),
            "values[1]",
        ),
        (
            Clutch::new(
                10.0,
                FrictionLaw::Table {
                    speeds: vec![0.0, 1.0],
                    values: vec![0.3],
                },
            ),
            "values",
        ),
    ] {
        assert_eq!(add_err(c), p(param));
    }
    assert_eq!(
        add_err(Brake {
            peak: f64::NAN,
            ..Brake::new(1.0, coulomb.clone())
        }),
        p("peak")
    );
    assert_eq!(
        add_err(BearingFriction {
            peak: 1.0,
            law: FrictionLaw::Coulomb { mu: -2.0 },
            use_heat_port: false,
        }),
        p("mu")
    );
    assert_eq!(
        add_err(OneWayClutch {
            fn_max: 0.0,
            cgeo: 1.0,
            peak: 1.0,
            law: coulomb,
            use_heat_port: false,
        }),
        p("fn_max")
    );
    assert_eq!(
        add_err(IdealClutch {
            capacity: Some(0.0)
        }),
        p("capacity")
    );
    let rolling = RollingResistance::new(1000.0, 0.03, 0.01);
    for (r, param) in [
        (
            RollingResistance {
                mass: 0.0,
                ..rolling.clone()
            },
            "mass",
        ),
        (
            RollingResistance {
                g: -9.81,
                ..rolling.clone()
            },
            "g",
        ),
        (
            RollingResistance {
                f_static: 0.005,
                ..rolling.clone()
            },
            "f_static",
        ),
        (
            RollingResistance {
                f_dynamic: 0.0,
                ..rolling.clone()
            },
            "f_dynamic",
        ),
        (
            RollingResistance {
                grade: std::f64::consts::FRAC_PI_2,
                ..rolling.clone()
            },
            "grade",
        ),
    ] {
        assert_eq!(add_err(r), p(param));
    }
}

#[test]
fn bad_wiring_is_a_named_error() -> TestResult {
    // A clutch whose normal force is not connected.
    let m = model(
        "open_input",
        vec![
            part("a", Inertia::spinning(1.0, 1.0)),
            part(
                "clutch",
                Clutch::new(10.0, FrictionLaw::Coulomb { mu: 0.5 }),
            ),
        ],
        &[("a.flange_b", "clutch.flange_a")],
    )?;
    let e = HybridSystem::new(m).unwrap_err();
    assert_eq!(
        e,
        ModelError::UnconnectedInput {
            connector: "clutch.f_normalized".into()
        }
    );
    // A rolling resistance on a rotational flange.
    let mut m = model(
        "domains",
        vec![
            part("a", Inertia::new(1.0)),
            part("rolling", RollingResistance::new(1000.0, 0.03, 0.01)),
        ],
        &[],
    )?;
    let e = m.connect("a.flange_b", "rolling.flange").unwrap_err();
    assert!(
        matches!(&e, ModelError::DomainMismatch { a, b, .. } if a == "a.flange_b" && b == "rolling.flange"),
        "{e}"
    );
    // A brake with nothing to react on: its support's torque is both 0 (unconnected) and
    // the brake torque, so its support's speed is free and the unconnected support named.
    let m = model(
        "no_support",
        vec![
            part("body", Inertia::spinning(1.0, 1.0)),
            part("pedal", Constant { k: 1.0 }),
            part("brake", Brake::new(1.0, FrictionLaw::Coulomb { mu: 0.5 })),
        ],
        &[
            ("body.flange_b", "brake.flange_a"),
            ("pedal.y", "brake.f_normalized"),
        ],
    )?;
    let sys = HybridSystem::new(m).unwrap();
    let e = simulate(&sys, &SimOptions::until(1.0))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("under-determined") && e.contains("nothing is connected to brake.support"),
        "{e}"
    );
    // A misspelt connector names what the clutch offers.
    let mut m = model(
        "typo",
        vec![
            part("clutch", IdealClutch::default()),
            part("command", BooleanSchedule::on_at(1.0)),
        ],
        &[],
    )?;
    let e = m
        .connect("command.y", "clutch.engage")
        .unwrap_err()
        .to_string();
    assert!(e.contains("engaged") && e.contains("clutch"), "{e}");
    Ok(())
}

/// An idling motor inertia engaged onto a wheel inertia by a clutch of capacity C: the sides
/// slip under ±C and synchronise after t_c = J_e·J_v·ω₀ / ((J_e + J_v)·C) (the paper's eq. 10
/// with no motor or load torque), at the momentum-weighted speed of eq. (12), having
/// dissipated the same energy as the impulsive lock.
#[test]
fn a_capacity_limited_clutch_synchronises_in_finite_time() -> TestResult {
    let (je, jv, w0, c, t_engage) = (0.5, 90.0, 3.0, 20.0, 0.5);
    let m = model(
        "sync",
        vec![
            part("motor", Inertia::spinning(je, w0)),
            part("wheel", Inertia::new(jv)),
            part("clutch", IdealClutch { capacity: Some(c) }),
            part("command", BooleanSchedule::on_at(t_engage)),
        ],
        &[
            ("motor.flange_b", "clutch.flange_a"),
            ("clutch.flange_b", "wheel.flange_a"),
            ("command.y", "clutch.engaged"),
        ],
    )?;
    let res = run(m, 1.0, 0.01);
    let changes = mode_changes(&res, "clutch");
    assert_eq!(
        steps(changes[0], "clutch"),
        [pair("open", "slipping_backward")]
    );
    assert!((changes[0].time - t_engage).abs() < 1e-12);
    assert_eq!(
        changes[0].energy_lost, 0.0,
        "engaging a slipping clutch is no collision"
    );
    let t_c = je * jv * w0 / ((je + jv) * c);
    assert_eq!(
        steps(changes[1], "clutch"),
        [pair("slipping_backward", "locked")]
    );
    assert!(
        ((changes[1].time - t_engage) - t_c).abs() < 1e-9,
        "{} vs {t_c}",
        changes[1].time
    );
    let w1 = je * w0 / (je + jv);
    for body in ["motor.w", "wheel.w"] {
        let w = res.value_at(body, 1.0).unwrap();
        assert!(((w - w1) / w1).abs() < 1e-9, "{body}: {w} vs {w1}");
    }
    Ok(())
}

/// The paper's clutch start in its simplest form: an idling motor inertia locks impulsively
/// onto a wheel that static rolling resistance holds at rest. Static friction is a bounded
/// force and carries no impulse, so the wheel takes the momentum-weighted speed of eq. (12)
/// and the rolling resistance breaks away under the impact (it does not stop the motor).
#[test]
fn an_impulsive_lock_breaks_static_rolling_resistance_away() -> TestResult {
    use clutchwork_components::friction::RollingResistance;
    use clutchwork_components::translational::{IdealWheel, Mass};
    let (je, w0, mass, r) = (0.5, 3.0, 1000.0, 0.3);
    let mut m = model(
        "start",
        vec![
            part("motor", Inertia::spinning(je, w0)),
            part("clutch", IdealClutch::default()),
            part("command", BooleanSchedule::on_at(0.5)),
            part("wheel", IdealWheel { radius: r }),
            part("body", Mass::new(mass)),
            part("road", RollingResistance::new(mass, 0.03, 0.01)),
        ],
        &[],
    )?;
    for (a, b) in [
        ("motor.flange_b", "clutch.flange_a"),
        ("clutch.flange_b", "wheel.flange_a"),
        ("wheel.flange_b", "body.flange_a"),
        ("body.flange_b", "road.flange"),
        ("command.y", "clutch.engaged"),
    ] {
        m.connect(a, b).unwrap();
    }
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(
        &sys,
        &SimOptions::until(0.6).every(0.05).tolerances(1e-10, 1e-12),
    )
    .unwrap();
    let lock = res.events.iter().find(|e| e.time == 0.5).unwrap();
    assert_eq!(steps(lock, "clutch"), [pair("open", "locked")]);
    assert_eq!(steps(lock, "road"), [pair("stuck", "forward")], "{lock:#?}");
    let jv = mass * r * r;
    let w1 = je * w0 / (je + jv);
    let k = res.time.iter().rposition(|&t| t == 0.5).unwrap();
    let v_after = res.column("body.v").unwrap()[k];
    assert!(
        ((v_after - r * w1) / (r * w1)).abs() < 1e-12,
        "{v_after} vs {}",
        r * w1
    );
    let lost = 0.5 * je * jv / (je + jv) * w0 * w0;
    assert!(
        ((lock.energy_lost - lost) / lost).abs() < 1e-12,
        "{}",
        lock.energy_lost
    );
    Ok(())
}

/// A bearing whose support is not fixed but turns with a housing of its own: the friction
/// acts between shaft and housing, so their momentum `J1·w1 + J2·w2` is conserved, they
/// close at `T·(1/J1 + 1/J2)` and lock at the common speed. The shaft is two inertias, one
/// on each of the bearing's flanges, which turn as one body of `J1`. (Every other test
/// fixes the support, where its speed and reaction torque cannot show, and loads one
/// flange.)
#[test]
fn a_bearing_on_a_turning_housing_acts_between_the_two() -> TestResult {
    let (j1, w1, j2, w2, t_c) = (1.0, 4.0, 3.0, 0.0, 1.5);
    let m = model(
        "housing",
        vec![
            part("shaft", Inertia::spinning(0.25 * j1, w1)),
            part("rotor", Inertia::spinning(0.75 * j1, w1)),
            part(
                "bearing",
                BearingFriction {
                    peak: 1.0,
                    law: FrictionLaw::Coulomb { mu: t_c },
                    use_heat_port: false,
                },
            ),
            part("housing", Inertia::spinning(j2, w2)),
        ],
        &[
            ("shaft.flange_b", "bearing.flange_a"),
            ("bearing.flange_b", "rotor.flange_a"),
            ("bearing.support", "housing.flange_a"),
        ],
    )?;
    let res = run(m, 3.0, 0.25);
    let t_lock = (w1 - w2) / (t_c * (1.0 / j1 + 1.0 / j2));
    let common = (j1 * w1 + j2 * w2) / (j1 + j2);
    let events = mode_changes(&res, "bearing");
    assert_eq!(events.len(), 1, "{:#?}", res.events);
    assert!(
        (events[0].time - t_lock).abs() < 1e-9 * t_lock,
        "{}",
        events[0].time
    );
    let (a, b) = (
        res.column("shaft.w").ok_or("shaft.w")?,
        res.column("housing.w").ok_or("housing.w")?,
    );
    assert_eq!(Some(a), res.column("rotor.w"), "one shaft");
    for (k, &t) in res.time.iter().enumerate() {
        assert!(
            (j1 * a[k] + j2 * b[k] - (j1 * w1 + j2 * w2)).abs() < 1e-9,
            "momentum at {t}"
        );
        if t < events[0].time {
            assert!(
                (a[k] - (w1 - t_c / j1 * t)).abs() < 1e-9,
                "shaft.w({t}) = {}",
                a[k]
            );
        } else if t > events[0].time {
            assert!(
                (a[k] - common).abs() < 1e-9 && (b[k] - common).abs() < 1e-9,
                "at {t}"
            );
        }
    }
    Ok(())
}
