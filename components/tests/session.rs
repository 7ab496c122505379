//! A run advanced by its caller, as a co-simulation master drives it: taken from one
//! communication point to the next, its inputs changed between, against closed forms and
//! against the same model run whole.

use clutchwork_components::friction::{Clutch, FrictionLaw, IdealClutch};
use clutchwork_components::logical::GreaterThreshold;
use clutchwork_components::rotational::Inertia;
use clutchwork_components::signals::{Constant, Step};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{
    simulate_with, EventKind, OutputGrid, Session, SimError, SimOptions, SimResult,
};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Two unit inertias, at 10 and 0 rad/s, joined by a Coulomb clutch pressed with a torque
/// of 5 N·m from the start: the relative speed falls at 10 rad/s² and the clutch locks at
/// exactly 1 s, both bodies then at 5 rad/s.
fn slipping_pair() -> Result<HybridSystem, ModelError> {
    let mut m = Model::new("slipping_pair");
    m.add("a", Box::new(Inertia::spinning(1.0, 10.0)))?;
    m.add("b", Box::new(Inertia::new(1.0)))?;
    m.add(
        "clutch",
        Box::new(Clutch::new(10.0, FrictionLaw::Coulomb { mu: 0.5 })),
    )?;
    m.add("press", Box::new(Constant { k: 1.0 }))?;
    m.connect("a.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "b.flange_a")?;
    m.connect("press.y", "clutch.f_normalized")?;
    HybridSystem::new(m)
}

fn tight(stop: f64) -> SimOptions {
    SimOptions::until(stop).tolerances(1e-10, 1e-12)
}

fn speed(sys: &HybridSystem, session: &Session, var: &str) -> Result<f64, ModelError> {
    Ok(session.values()[sys.model().var_id(var)?.index()])
}

/// Advanced in steps of 0.3 s, the session meets the closed form at every point, and the
/// lock-up, which falls inside the step from 0.9 to 1.2, is taken inside it at 1 s.
#[test]
fn a_lock_up_inside_a_communication_step_is_taken_at_its_time() -> TestResult {
    let sys = slipping_pair()?;
    let mut session = Session::start(&sys, sys.model().param_values(), tight(2.1))?;
    let slipping = session.discretes().to_vec();
    for k in 1..=7 {
        let t = 0.3 * k as f64;
        let events = session.advance_to(t)?;
        if k == 4 {
            assert_eq!(events.len(), 1, "{events:?}");
            assert_eq!(events[0].kind, EventKind::State);
            assert!((events[0].time - 1.0).abs() < 1e-9, "{}", events[0].time);
            assert_eq!(events[0].transitions[0].to, "stuck");
        } else {
            assert!(events.is_empty(), "at {t}: {events:?}");
        }
        assert_eq!(session.time(), t);
        let (w_a, w_b) = if t < 1.0 {
            (10.0 - 5.0 * t, 5.0 * t)
        } else {
            (5.0, 5.0)
        };
        assert!((speed(&sys, &session, "a.w")? - w_a).abs() < 1e-8, "at {t}");
        assert!((speed(&sys, &session, "b.w")? - w_b).abs() < 1e-8, "at {t}");
        // The discrete state in force: the clutch's mode, slipping (as the start's event
        // left it), then stuck.
        let modes = sys.model().describe_mode(session.discretes());
        if t < 1.0 {
            assert_eq!(session.discretes(), slipping.as_slice(), "at {t}");
            assert!(!modes.contains("clutch.mode=stuck"), "at {t}: {modes}");
        } else {
            assert!(modes.contains("clutch.mode=stuck"), "at {t}: {modes}");
        }
    }
    // The heat of the slip: 5 N·m over a relative speed falling from 10 to 0 in 1 s.
    let result = session.finish()?;
    let clutch = result
        .energy
        .component("clutch")
        .ok_or("no clutch in the ledger")?;
    assert!(
        (clutch.dissipated - 25.0).abs() < 1e-6,
        "{}",
        clutch.dissipated
    );
    Ok(())
}

/// A session advanced at communication points samples the grid as a whole run does: the
/// same rows, the same events, times and values equal to the integrator's tolerance (the
/// integrator stops at each point, and goes on from there with its history).
#[test]
fn a_session_advanced_in_steps_reproduces_the_whole_run() -> TestResult {
    let sys = slipping_pair()?;
    let opts = tight(2.0).every(0.05);
    let whole = simulate_with(&sys, &sys.model().param_values(), &opts)?;
    let mut session = Session::start(&sys, sys.model().param_values(), opts)?;
    let mut steps_before = 0;
    for k in 1..=13 {
        session.advance_to((0.15 * k as f64).min(2.0))?;
        // What the session reports so far is the whole run's up to its time.
        let t = session.time();
        let so_far: Vec<_> = whole.events.iter().filter(|e| e.time <= t).collect();
        assert_eq!(session.events().len(), so_far.len(), "at {t}");
        for (x, y) in session.events().iter().zip(so_far) {
            assert_eq!(
                (&x.kind, &x.transitions),
                (&y.kind, &y.transitions),
                "at {t}"
            );
        }
        let steps = session.stats().steps;
        assert!(steps > steps_before, "at {t}: {:?}", session.stats());
        steps_before = steps;
    }
    session.advance_to(2.0)?;
    let (events, stats) = (session.events().to_vec(), session.stats().clone());
    let stepped = session.finish()?;
    assert_eq!(
        (events, stats),
        (stepped.events.clone(), stepped.stats.clone())
    );
    assert_same_run(&whole, &stepped, 1e-9);
    // The integrator went on from each point rather than starting again: it started where
    // the whole run's did, at the start and after the lock-up.
    assert_eq!(stepped.stats.restarts, whole.stats.restarts);
    // Advanced to the stop at once, a session is the whole run, to the bit.
    let mut session = Session::start(&sys, sys.model().param_values(), tight(2.0).every(0.05))?;
    session.advance_to(2.0)?;
    assert_eq!(session.finish()?, whole);
    Ok(())
}

fn assert_same_run(a: &SimResult, b: &SimResult, tol: f64) {
    assert_eq!(a.events.len(), b.events.len());
    for (x, y) in a.events.iter().zip(&b.events) {
        assert_eq!((&x.kind, &x.transitions), (&y.kind, &y.transitions));
        assert!((x.time - y.time).abs() < tol, "{} and {}", x.time, y.time);
    }
    // The rows away from the events; at an event, a grid time that it falls on (or ulps
    // from) is its two rows.
    let near_event = |t: f64| a.events.iter().any(|e| (e.time - t).abs() < tol);
    let rows = |r: &SimResult| -> Vec<usize> {
        (0..r.time.len())
            .filter(|&k| !near_event(r.time[k]))
            .collect()
    };
    let (ka, kb) = (rows(a), rows(b));
    assert_eq!(ka.len(), kb.len());
    for (&i, &j) in ka.iter().zip(&kb) {
        assert_eq!(a.time[i], b.time[j]);
        for (name, (x, y)) in a.variables.iter().zip(a.columns.iter().zip(&b.columns)) {
            let (u, v) = (x[i], y[j]);
            assert!(
                (u - v).abs() <= tol * (1.0 + u.abs()),
                "{name} at {}: {u} and {v}",
                a.time[i]
            );
        }
    }
}

/// Two bodies at 10 and 0 rad/s (2 and 3 kg·m²) and an ideal clutch engaged when a
/// command signal passes 0.5: from a constant the caller sets, or from a step at 0.3 s.
fn engaged_pair(command: impl Component + 'static) -> Result<HybridSystem, ModelError> {
    let mut m = Model::new("engaged_pair");
    m.add("a", Box::new(Inertia::spinning(2.0, 10.0)))?;
    m.add("b", Box::new(Inertia::new(3.0)))?;
    m.add("clutch", Box::new(IdealClutch { capacity: None }))?;
    m.add("command", Box::new(command))?;
    m.add("engage", Box::new(GreaterThreshold { threshold: 0.5 }))?;
    m.connect("a.flange_b", "clutch.flange_a")?;
    m.connect("clutch.flange_b", "b.flange_a")?;
    m.connect("command.y", "engage.u")?;
    m.connect("engage.y", "clutch.engaged")?;
    HybridSystem::new(m)
}

/// An input set at a communication point is an event there: the clutch it engages locks
/// with the impulse that conserves momentum (20 kg·m²/s over 5 kg·m², 4 rad/s) and loses
/// ½·(J_a·J_b/(J_a + J_b))·Δw² = 60 J, exactly as when a step in the model engages it.
#[test]
fn an_input_set_between_steps_is_an_event_that_conserves_momentum() -> TestResult {
    let sys = engaged_pair(Constant { k: 0.0 })?;
    let command = sys.model().param_id("command.k")?;
    let opts = tight(1.0).every(0.1);
    let mut session = Session::start(&sys, sys.model().param_values(), opts.clone())?;
    assert!(session.advance_to(0.3)?.is_empty());
    session.set_input(command, 1.0)?;
    assert_eq!(
        session.params()[command.index()],
        0.0,
        "not before it applies"
    );
    let events = session.advance_to(0.6)?;
    assert_eq!(events.len(), 1, "{events:?}");
    let input = &events[0];
    assert_eq!((input.kind.clone(), input.time), (EventKind::Input, 0.3));
    assert_eq!(input.causes, ["command.k: 0 → 1"]);
    assert!(
        (input.energy_lost - 60.0).abs() < 1e-9,
        "{}",
        input.energy_lost
    );
    assert!((speed(&sys, &session, "a.w")? - 4.0).abs() < 1e-12);
    assert!((speed(&sys, &session, "b.w")? - 4.0).abs() < 1e-12);
    // Setting what is already in force is no event.
    session.set_input(command, 1.0)?;
    assert!(session.apply_inputs()?.is_none());
    session.advance_to(1.0)?;
    let stepped = session.finish()?;

    let step = Step {
        height: 1.0,
        offset: 0.0,
        start: 0.3,
    };
    let stepped_natively = engaged_pair(step)?;
    let native = simulate_with(
        &stepped_natively,
        &stepped_natively.model().param_values(),
        &opts,
    )?;
    // The same rows (two at the event) and transitions, the values to the last bits: only
    // the source of the command differs.
    assert_eq!(native.time, stepped.time);
    let transitions = |r: &SimResult| -> Vec<_> {
        (r.events.iter().skip(1))
            .map(|e| (e.time, e.transitions.clone(), e.energy_lost))
            .collect()
    };
    assert_eq!(transitions(&native), transitions(&stepped));
    for var in ["a.w", "b.w", "clutch.tau"] {
        let (x, y) = (native.column(var).unwrap(), stepped.column(var).unwrap());
        for (u, v) in x.iter().zip(y) {
            assert!((u - v).abs() < 1e-12, "{var}: {u} and {v}");
        }
    }
    Ok(())
}

/// What a session cannot do is refused, naming what was asked, and leaves it as it was.
#[test]
fn a_session_refuses_to_go_back_past_its_stop_or_out_of_range() -> TestResult {
    let sys = slipping_pair()?;
    let opts = SimOptions {
        output: OutputGrid::EventsOnly,
        ..tight(2.0)
    };
    let mut session = Session::start(&sys, sys.model().param_values(), opts)?;
    session.advance_to(0.5)?;
    let refused = |e: SimError| e.to_string();
    let back = refused(session.advance_to(0.4).unwrap_err());
    assert!(
        back.contains("cannot advance to t = 0.4: the run is at t = 0.5"),
        "{back}"
    );
    let past = refused(session.advance_to(2.5).unwrap_err());
    assert!(past.contains("stops at t = 2"), "{past}");
    let nan = refused(session.advance_to(f64::NAN).unwrap_err());
    assert!(nan.contains("cannot advance to t = NaN"), "{nan}");
    let inertia = sys.model().param_id("b.J")?;
    let negative = refused(session.set_input(inertia, -1.0).unwrap_err());
    assert!(
        negative.contains("at t = 0.5: b: parameter 'J' = -1 is invalid"),
        "{negative}"
    );
    assert!(session.apply_inputs()?.is_none());
    // Still where it was, and it goes on to the lock-up.
    assert_eq!(session.time(), 0.5);
    let events = session.advance_to(2.0)?;
    assert_eq!(events.len(), 1);
    Ok(())
}

/// The event budget counts over the whole session: the initial event and two inputs fit
/// in three, a third input is one too many.
#[test]
fn the_event_budget_counts_over_the_whole_session() -> TestResult {
    let sys = engaged_pair(Constant { k: 0.0 })?;
    let command = sys.model().param_id("command.k")?;
    let opts = SimOptions {
        max_events: 3,
        ..tight(1.0)
    };
    let mut session = Session::start(&sys, sys.model().param_values(), opts)?;
    for (k, t) in [0.1, 0.2, 0.3].into_iter().enumerate() {
        session.advance_to(t)?;
        session.set_input(command, 0.25 * (k + 1) as f64)?;
    }
    let error = session.advance_to(0.4).unwrap_err();
    assert!(
        matches!(error, SimError::TooManyEvents { time, limit: 3 } if time == 0.3),
        "{error}"
    );
    Ok(())
}

/// A communication point before a time event ends there, the event waiting for the step
/// that contains it: the command's step at 0.3 s engages the clutch in the step from 0.2 to
/// 0.4, not in the one to 0.2.
#[test]
fn a_point_before_a_time_event_ends_there_and_the_next_step_takes_it() -> TestResult {
    let step = Step {
        height: 1.0,
        offset: 0.0,
        start: 0.3,
    };
    let sys = engaged_pair(step)?;
    let mut session = Session::start(&sys, sys.model().param_values(), tight(1.0))?;
    assert!(session.advance_to(0.2)?.is_empty());
    assert_eq!(session.time(), 0.2);
    assert_eq!(speed(&sys, &session, "a.w")?, 10.0);
    let events = session.advance_to(0.4)?;
    assert_eq!(events.len(), 1, "{events:?}");
    assert_eq!(
        (events[0].kind.clone(), events[0].time),
        (EventKind::Time, 0.3)
    );
    assert!((speed(&sys, &session, "a.w")? - 4.0).abs() < 1e-12);
    Ok(())
}
