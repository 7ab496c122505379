//! What the engine decides at event instants, as a user relies on it: the Zeno guard stops a
//! component that keeps switching (and only then), its window is inclusive, and the event
//! iteration gives up after `max_event_iterations` passes, not before, naming who switched.
//!
//! The switching here is driven by time tables, whose breakpoints are time events at exactly
//! the tabulated instants (quarters of a second, exact in binary), so the window's boundary
//! can be tested exactly rather than within a location tolerance.

use clutchwork_core::{der, Component, Condition, Domain, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventKind, SimError, SimOptions};

/// A switch toggled by a square wave: on while the wave is 1, off while it is 0. The wave
/// jumps every `period / 2` from `period / 2` on, so every jump is an event whose transition
/// belongs to the switch.
struct Blinker {
    half_period: f64,
    jumps: usize,
}

impl Component for Blinker {
    fn type_name(&self) -> &'static str {
        "Blinker"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (mut xs, mut ys) = (vec![0.0], vec![0.0]);
        for k in 1..=self.jumps {
            let t = k as f64 * self.half_period;
            let before = ((k - 1) % 2) as f64;
            xs.extend([t, t]);
            ys.extend([before, 1.0 - before]);
        }
        let wave = s.time_table("wave", xs, ys)?;
        let x = s.var("x", "1")?;
        s.eq(der(&x), &wave)?;
        let mode = s.modes("mode", &["off", "on"], 0)?;
        s.transition(mode, &[0], 1, Condition::gt(&wave - 0.5), "switches on")?;
        s.transition(mode, &[1], 0, Condition::lt(&wave - 0.5), "switches off")?;
        Ok(())
    }
}

/// A signal with breakpoints that switches nothing: its time events have no transitions.
struct Staircase {
    steps: usize,
}

impl Component for Staircase {
    fn type_name(&self) -> &'static str {
        "Staircase"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (mut xs, mut ys) = (vec![0.0], vec![0.0]);
        for k in 1..=self.steps {
            let t = k as f64 * 0.25;
            xs.extend([t, t]);
            ys.extend([(k - 1) as f64, k as f64]);
        }
        let level = s.time_table("level", xs, ys)?;
        let x = s.var("x", "1")?;
        s.eq(der(&x), &level)?;
        Ok(())
    }
}

/// A model of one component, named `name`.
fn system(name: &str, component: impl Component) -> HybridSystem {
    let mut m = Model::new("events");
    m.add(name, component).unwrap();
    HybridSystem::new(m).unwrap()
}

fn blinker(jumps: usize) -> HybridSystem {
    let half_period = 0.25;
    system("blinker", Blinker { half_period, jumps })
}

fn zeno_options(stop: f64, events: usize, window: f64) -> SimOptions {
    let mut opts = SimOptions::until(stop);
    opts.zeno_events = events;
    opts.zeno_window = window;
    opts
}

/// More than `zeno_events` switching events within `zeno_window`: the run stops at the event
/// that made one too many, counting them and naming the component that switched.
#[test]
fn the_zeno_guard_stops_a_switch_that_keeps_switching_and_names_it() {
    let sys = blinker(8);
    // Events at 0.25, 0.5, 0.75 and 1.0: the fourth is one more than three within 1 s.
    let err = simulate(&sys, &zeno_options(3.0, 3, 1.0)).unwrap_err();
    let SimError::Zeno {
        time,
        count,
        window,
        components,
    } = &err
    else {
        panic!("expected the guard to stop the switching, got {err}");
    };
    assert_eq!(*time, 1.0, "{err}");
    assert_eq!(*count, 4, "{err}");
    assert_eq!(*window, 1.0);
    assert_eq!(components, &vec!["blinker".to_string()]);
    let message = err.to_string();
    assert!(message.contains("blinker"), "{message}");
    assert!(message.contains("4 events within 1 s"), "{message}");
}

/// Exactly `zeno_events` events in any window is allowed: the run goes on to the end.
#[test]
fn as_many_events_as_the_zeno_limit_pass() {
    let sys = blinker(8);
    // Never more than three events within 0.5 s (both ends counted).
    let res = simulate(&sys, &zeno_options(3.0, 3, 0.5)).unwrap();
    let switching = res
        .events
        .iter()
        .filter(|e| !e.transitions.is_empty())
        .count();
    assert_eq!(switching, 8, "{:#?}", res.events);
}

/// The window includes its ends: events exactly `zeno_window` apart are within it.
#[test]
fn events_exactly_a_window_apart_are_within_it() {
    let sys = blinker(8);
    // At 0.75 the events of 0.25, 0.5 and 0.75 span exactly 0.5 s: three, one too many.
    let err = simulate(&sys, &zeno_options(3.0, 2, 0.5)).unwrap_err();
    let SimError::Zeno { time, count, .. } = &err else {
        panic!("expected the guard to stop the switching, got {err}");
    };
    assert_eq!((*time, *count), (0.75, 3), "{err}");
}

/// Events that switch nothing (a signal's breakpoints) are not chattering.
#[test]
fn time_events_that_switch_nothing_are_not_counted() {
    let sys = system("stairs", Staircase { steps: 8 });
    let res = simulate(&sys, &zeno_options(3.0, 1, 10.0)).unwrap();
    let breakpoints = res
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Time)
        .count();
    assert_eq!(breakpoints, 8, "{:#?}", res.events);
}

/// A counter that steps through `steps` modes at one instant, one mode per event-iteration
/// pass: the iteration settles after exactly `steps` passes.
struct Cascade {
    steps: u32,
}

impl Component for Cascade {
    fn type_name(&self) -> &'static str {
        "Cascade"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let names: Vec<String> = (0..=self.steps).map(|k| format!("m{k}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let mode = s.modes("mode", &names, 0)?;
        let x = s.var("x", "1")?;
        s.eq(der(&x), 1.0)?;
        for k in 0..self.steps {
            s.transition(mode, &[k], k + 1, Condition::All(Vec::new()), "steps")?;
        }
        Ok(())
    }
}

fn cascade(steps: u32) -> HybridSystem {
    system("cascade", Cascade { steps })
}

/// `max_event_iterations` passes are allowed: a cascade that settles in that many runs.
#[test]
fn the_event_iteration_makes_as_many_passes_as_allowed() {
    let sys = cascade(5);
    let mut opts = SimOptions::until(0.1);
    opts.max_event_iterations = 5;
    let res = simulate(&sys, &opts).unwrap();
    let initial = &res.events[0];
    assert_eq!(initial.kind, EventKind::Initial);
    let to: Vec<&str> = initial.transitions.iter().map(|t| t.to.as_str()).collect();
    assert_eq!(to, ["m1", "m2", "m3", "m4", "m5"]);
}

/// One pass fewer than the cascade needs: the run stops, saying how many passes it made
/// and which component was still switching.
#[test]
fn an_event_iteration_that_does_not_settle_names_the_component() {
    let sys = cascade(5);
    let mut opts = SimOptions::until(0.1);
    opts.max_event_iterations = 4;
    let err = simulate(&sys, &opts).unwrap_err();
    let SimError::EventIteration {
        time,
        passes,
        components,
    } = &err
    else {
        panic!("expected the event iteration to give up, got {err}");
    };
    assert_eq!(*time, 0.0);
    assert_eq!(*passes, 4, "{err}");
    assert_eq!(components, &vec!["cascade".to_string()]);
    assert!(err.to_string().contains("after 4 passes"), "{err}");
}

/// A body on one flange: `J·der(w) = flange.tau`.
struct Wheel {
    j: f64,
}

impl Component for Wheel {
    fn type_name(&self) -> &'static str {
        "Wheel"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var("w", "rad/s")?;
        let f = s.port_on("flange", Domain::Rotational, &w)?;
        s.eq(self.j * der(&w), f.tau())?;
        s.energy(0.5 * self.j * &w * &w);
        Ok(())
    }
}

/// Free until a signal jumps at 0.5 s; then it holds its flange at 1 rad/s and, in the next
/// pass of the same event, at 3 rad/s: two impulses through one flange at one instant.
struct Catcher;

impl Component for Catcher {
    fn type_name(&self) -> &'static str {
        "Catcher"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let f = s.flange("flange")?;
        let on = s.time_table("on", vec![0.0, 0.5, 0.5, 1.0], vec![0.0, 0.0, 1.0, 1.0])?;
        let mode = s.modes("mode", &["free", "slow", "fast"], 0)?;
        s.eq_in(mode.is(&[0]), f.tau(), 0.0)?;
        s.constraint_in(mode.is(&[1]), f.w() - 1.0)?;
        s.constraint_in(mode.is(&[2]), f.w() - 3.0)?;
        s.transition(mode, &[0], 1, Condition::gt(on - 0.5), "catches")?;
        s.transition(mode, &[1], 2, Condition::All(Vec::new()), "speeds up")?;
        Ok(())
    }
}

/// The impulses one event delivers through a flange add up: the event reports the total
/// momentum change, `J·(3 − 0)`, not the last impulse nor their difference; and the energy
/// ledger gives the wheel the work of both, `ẑ₁·(0 + 1)/2 + ẑ₂·(1 + 3)/2 = ½·J·3²`, which
/// the catcher delivered at the event.
#[test]
fn two_impulses_on_one_flange_in_one_event_add_up() {
    let j = 2.0;
    let mut m = Model::new("catch");
    m.add("wheel", Wheel { j }).unwrap();
    m.add("catcher", Catcher).unwrap();
    m.connect("wheel.flange", "catcher.flange").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0)).unwrap();
    let event = res
        .events
        .iter()
        .find(|e| e.time == 0.5)
        .unwrap_or_else(|| panic!("no event at 0.5 s: {:#?}", res.events));
    let to: Vec<&str> = event.transitions.iter().map(|t| t.to.as_str()).collect();
    assert_eq!(to, ["slow", "fast"], "{event:#?}");
    // Both impulses are one solve each of a 1×1 system: exact but for the last ulp.
    let momentum = j * 3.0;
    assert!(!event.impulses.is_empty(), "{event:#?}");
    for (name, z) in &event.impulses {
        assert!(
            (z.abs() - momentum).abs() < 1e-12 * momentum,
            "{name}: {z}, expected ±{momentum} ({event:#?})"
        );
    }
    let w = res.column("wheel.w").unwrap();
    assert!((w.last().unwrap() - 3.0).abs() < 1e-12, "{w:?}");
    let kinetic = 0.5 * j * 3.0 * 3.0;
    assert!(
        (event.energy_lost + kinetic).abs() < 1e-12 * kinetic,
        "{event:#?}"
    );
    let wheel = res.energy.component("wheel").unwrap();
    assert!(
        (wheel.port_work - kinetic).abs() < 1e-12 * kinetic,
        "{wheel:?}"
    );
    assert!(wheel.lost_at_events.abs() < 1e-12 * kinetic, "{wheel:?}");
    let catcher = res.energy.component("catcher").unwrap();
    assert!(
        (catcher.lost_at_events + kinetic).abs() < 1e-12 * kinetic,
        "{catcher:?}"
    );
    assert!(res.energy.relative_residual() < 1e-12, "{:?}", res.energy);
}
