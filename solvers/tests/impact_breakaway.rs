//! An element held by static friction (a holding constraint) that its start values leave
//! slipping breaks away at the start, and the run goes on: the engine lets holding
//! constraints give way in as many rounds as there are discrete variables, so a lone element
//! breaking away in one round is not a non-settling event iteration.
//!
//! A model whose holding constraints give way to one another without end is stopped there,
//! naming the component, rather than looping.
//!
//! The element here starts stuck on purpose (the library's elements start free), which is the one way
//! a model with a single discrete variable reaches that bound: the projection of the start
//! values releases it in the first round.

use clutchwork_core::{der, Component, Condition, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventKind, SimError, SimOptions, SimResult};

/// A body of inertia `j` spinning from `w0` on a bearing with static and sliding torque `t`,
/// stuck at the start: modes `stuck` (`w = 0`, held by a bounded torque), `forward`
/// (`tau = t`), `backward` (`tau = −t`); sliding sticks again when `w` crosses zero.
struct StuckBearing {
    j: f64,
    w0: f64,
    t: f64,
}

impl Component for StuckBearing {
    fn type_name(&self) -> &'static str {
        "StuckBearing"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "rad/s", self.w0)?;
        let tau = s.var("tau", "N.m")?;
        let mode = s.modes("mode", &["stuck", "forward", "backward"], 0)?;
        s.eq(self.j * der(&w), -&tau)?;
        s.holding_constraint_in(mode.is(&[0]), w.clone(), &tau, mode, 1, 2)?;
        s.eq_in(mode.is(&[1]), &tau, self.t)?;
        s.eq_in(mode.is(&[2]), &tau, -self.t)?;
        s.transition(mode, &[1], 0, Condition::falls(w.clone()), "sticks")?;
        s.transition(mode, &[2], 0, Condition::rises(w.clone()), "sticks")?;
        s.energy(0.5 * self.j * &w * &w);
        Ok(())
    }
}

fn run(bearings: Vec<(&str, StuckBearing)>, stop: f64) -> SimResult {
    let mut m = Model::new("breakaway");
    for (name, bearing) in bearings {
        m.add(name, bearing).unwrap();
    }
    let sys = HybridSystem::new(m).unwrap();
    simulate(&sys, &SimOptions::until(stop).tolerances(1e-10, 1e-12)).unwrap()
}

/// The `(from, to)` of `component`'s transitions at the start.
fn initial_steps(res: &SimResult, component: &str) -> Vec<(String, String, String)> {
    let initial = &res.events[0];
    assert_eq!(initial.kind, EventKind::Initial);
    initial
        .transitions
        .iter()
        .filter(|t| t.component == component)
        .map(|t| (t.from.clone(), t.to.clone(), t.transition.clone()))
        .collect()
}

fn broke(from: &str, to: &str) -> (String, String, String) {
    (
        from.into(),
        to.into(),
        "breaks away under the impact".into(),
    )
}

/// The only discrete variable of the model breaks away at the start (one round, as many as
/// there are discrete variables): the body then slides backward against `t` from `w0 < 0`
/// and sticks at `J·|w0|/t`, as the closed form says.
#[test]
fn a_lone_stuck_element_that_slips_at_the_start_breaks_away() {
    let (j, w0, t) = (0.5, -2.0, 0.25);
    let res = run(vec![("bearing", StuckBearing { j, w0, t })], 6.0);
    assert_eq!(
        initial_steps(&res, "bearing"),
        [broke("stuck", "backward")],
        "{:#?}",
        res.events[0]
    );
    let sticks: Vec<f64> = res
        .events_of("bearing")
        .filter(|e| e.kind != EventKind::Initial)
        .map(|e| e.time)
        .collect();
    let t_stop = j * w0.abs() / t;
    assert_eq!(sticks.len(), 1, "{:#?}", res.events);
    assert!(((sticks[0] - t_stop) / t_stop).abs() < 1e-9, "{sticks:?}");
}

/// Two elements, one slipping at the start and one at rest: the slipping one breaks away
/// (one round of two allowed), the one at rest stays stuck.
#[test]
fn of_two_stuck_elements_only_the_slipping_one_breaks_away() {
    let res = run(
        vec![
            (
                "slipping",
                StuckBearing {
                    j: 1.0,
                    w0: 1.0,
                    t: 1.0,
                },
            ),
            (
                "resting",
                StuckBearing {
                    j: 1.0,
                    w0: 0.0,
                    t: 1.0,
                },
            ),
        ],
        2.0,
    );
    assert_eq!(
        initial_steps(&res, "slipping"),
        [broke("stuck", "forward")],
        "{:#?}",
        res.events[0]
    );
    assert_eq!(initial_steps(&res, "resting"), [], "{:#?}", res.events[0]);
    let w = res.column("resting.w").unwrap();
    assert!(w.iter().all(|&w| w == 0.0), "{w:?}");
}

/// A body of inertia 1 spinning from `w0`, held in either of two modes by a holding
/// constraint `w = 0` that gives way into the other mode: a (faulty) component whose
/// breakaways never settle.
struct Flipper {
    w0: f64,
}

impl Component for Flipper {
    fn type_name(&self) -> &'static str {
        "Flipper"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "rad/s", self.w0)?;
        let tau = s.var("tau", "N.m")?;
        let mode = s.modes("mode", &["left", "right"], 0)?;
        s.eq(der(&w), -&tau)?;
        s.holding_constraint_in(mode.is(&[0]), w.clone(), &tau, mode, 1, 1)?;
        s.holding_constraint_in(mode.is(&[1]), w.clone(), &tau, mode, 0, 0)?;
        Ok(())
    }
}

/// Breakaways that keep giving way to one another end the run after one round more than
/// there are discrete variables, with an event-iteration error naming the component (the
/// run is watched from another thread, so that a loop fails the test instead of hanging).
#[test]
fn breakaways_that_never_settle_stop_the_run_and_name_the_component() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut m = Model::new("flip");
        m.add("flipper", Flipper { w0: 1.0 }).unwrap();
        let sys = HybridSystem::new(m).unwrap();
        let _ = tx.send(simulate(&sys, &SimOptions::until(1.0)).map(|_| ()));
    });
    let outcome = rx
        .recv_timeout(std::time::Duration::from_secs(30))
        .expect("the run did not stop within 30 s");
    let err = outcome.expect_err("breakaways that never settle must stop the run");
    let SimError::EventIteration {
        time,
        passes,
        components,
    } = &err
    else {
        panic!("expected an event-iteration error, got {err}");
    };
    assert_eq!((*time, *passes), (0.0, 2), "{err}");
    assert_eq!(components, &vec!["flipper".to_string()], "{err}");
}
