//! What a run reports about itself, as a user reads it: the causes of its state events, its
//! statistics, its event budget, its output grid, and what the method and linear solver
//! asked for do.

use clutchwork_core::{der, Component, Condition, Expr, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{
    simulate, EventKind, LinearSolver, Method, SimError, SimOptions, SimResult,
};

/// A counter `a = t` that rises through 1/4 ("first") and 3/4 ("second"), and a signal
/// that steps at 1/2 (a time event that switches nothing).
struct Thresholds;

impl Component for Thresholds {
    fn type_name(&self) -> &'static str {
        "Thresholds"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let level = s.time_table("level", vec![0.0, 0.5, 0.5, 1.0], vec![0.0, 0.0, 1.0, 1.0])?;
        let b = s.var("b", "1")?;
        s.eq(der(&a), 1.0)?;
        s.eq(der(&b), &level)?;
        let m1 = s.modes("m1", &["below", "above"], 0)?;
        let m2 = s.modes("m2", &["below", "above"], 0)?;
        s.transition(m1, &[0], 1, Condition::rises(&a - 0.25), "first")?;
        s.transition(m2, &[0], 1, Condition::rises(&a - 0.75), "second")?;
        Ok(())
    }
}

fn system(name: &str, component: impl Component) -> HybridSystem {
    let mut m = Model::new("reports");
    m.add(name, component).unwrap();
    HybridSystem::new(m).unwrap()
}

fn thresholds(opts: &SimOptions) -> Result<SimResult, SimError> {
    simulate(&system("clocks", Thresholds), opts)
}

#[test]
fn a_state_event_names_the_transition_whose_guard_crossed() {
    let res = thresholds(&SimOptions::until(1.0)).unwrap();
    let causes: Vec<(f64, &[String])> = res
        .events
        .iter()
        .filter(|e| e.kind == EventKind::State)
        .map(|e| (e.time, e.causes.as_slice()))
        .collect();
    assert_eq!(causes.len(), 2, "{:#?}", res.events);
    assert!((causes[0].0 - 0.25).abs() < 1e-12 && (causes[1].0 - 0.75).abs() < 1e-12);
    assert_eq!(causes[0].1, ["clocks: first"]);
    assert_eq!(causes[1].1, ["clocks: second"]);
}

#[test]
fn the_statistics_count_the_events_and_the_phases() {
    let res = thresholds(&SimOptions::until(1.0)).unwrap();
    let count = |kind| res.events.iter().filter(|e| e.kind == kind).count();
    let s = &res.stats;
    assert_eq!((s.state_events, s.time_events), (2, 1), "{s:?}");
    assert_eq!((count(EventKind::State), count(EventKind::Time)), (2, 1));
    // Four phases, each integrated from a fresh start.
    assert_eq!(s.restarts, 4, "{s:?}");
}

/// `y' = −50·y`: a decay whose first step, given as a whole second, fails the error test.
struct Decay;

impl Component for Decay {
    fn type_name(&self) -> &'static str {
        "Decay"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let y = s.var_start("y", "1", 1.0)?;
        s.eq(der(&y), -50.0 * &y)?;
        Ok(())
    }
}

#[test]
fn the_statistics_count_the_integrators_work() {
    let sys = system("decay", Decay);
    for method in [Method::Bdf, Method::Esdirk34, Method::TrBdf2] {
        let mut opts = SimOptions::until(1.0).method(method);
        opts.first_step = Some(1.0);
        let res = simulate(&sys, &opts).unwrap();
        let s = &res.stats;
        // The first step, 1 s against a time constant of 20 ms, is rejected at least once.
        assert!(s.rejected_steps >= 1, "{method:?}: {s:?}");
        assert!(s.steps >= 10, "{method:?}: {s:?}");
        // Every step solves its stage equations by Newton's method, with at least one
        // factorisation of a Jacobian; each iteration evaluates the right-hand side.
        assert!(s.newton_iterations >= s.steps, "{method:?}: {s:?}");
        assert!(
            s.rhs_evaluations >= s.newton_iterations,
            "{method:?}: {s:?}"
        );
        assert!(
            s.factorisations >= 1 && s.jacobian_evaluations >= 1,
            "{method:?}: {s:?}"
        );
        let y = res.value_at("decay.y", 1.0).unwrap();
        assert!((y - (-50f64).exp()).abs() < 1e-8, "{method:?}: {y}");
    }
}

#[test]
fn max_events_is_the_most_events_a_run_may_have() {
    // The initial event, the state events at 1/4 and 3/4 and the time event at 1/2: four.
    let mut opts = SimOptions::until(1.0);
    opts.max_events = 4;
    assert_eq!(thresholds(&opts).unwrap().events.len(), 4);
    opts.max_events = 3;
    let err = thresholds(&opts).unwrap_err();
    let SimError::TooManyEvents { time, limit } = &err else {
        panic!("expected the event budget to stop the run, got {err}");
    };
    assert!((time - 0.75).abs() < 1e-12, "{err}");
    assert_eq!(*limit, 3);
    assert!(err.to_string().contains("more than 3 events"), "{err}");
}

#[test]
fn every_grid_time_is_sampled_and_every_event_instant_twice() {
    let res = thresholds(&SimOptions::until(1.0).every(0.1)).unwrap();
    let mut expected: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
    // Two rows at each event, before and after it; 0.5 is a grid time and an event, whose
    // two rows are the event's.
    expected.extend([0.25, 0.25, 0.5, 0.75, 0.75]);
    expected.sort_by(f64::total_cmp);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert_eq!(res.time.len(), expected.len(), "{:?}", res.time);
    for (t, e) in res.time.iter().zip(&expected) {
        assert!(close(*t, *e), "{:?}", res.time);
    }
    // The counter's samples are the times themselves.
    for (t, a) in res.time.iter().zip(res.column("clocks.a").unwrap()) {
        assert!((t - a).abs() < 1e-12, "a({t}) = {a}");
    }
}

/// A chain of `n` masses joined by springs, the first pulled to one side: `2n` coupled
/// states, whose Newton systems the dense and the sparse LU solve with different round-off.
struct Chain(usize);

impl Component for Chain {
    fn type_name(&self) -> &'static str {
        "Chain"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let n = self.0;
        let mut x = Vec::new();
        let mut v = Vec::new();
        for k in 0..n {
            x.push(s.var_start(&format!("x{k}"), "m", if k == 0 { 1.0 } else { 0.0 })?);
            v.push(s.var(&format!("v{k}"), "m/s")?);
        }
        for k in 0..n {
            let left = if k == 0 {
                Expr::zero()
            } else {
                x[k - 1].clone()
            };
            let right = if k + 1 == n {
                Expr::zero()
            } else {
                x[k + 1].clone()
            };
            s.eq(der(&x[k]), &v[k])?;
            s.eq(der(&v[k]), (k + 1) as f64 * (left - 2.0 * &x[k] + right))?;
        }
        Ok(())
    }
}

#[test]
fn auto_factorises_densely_up_to_the_sparse_threshold_and_sparsely_above() {
    let sys = system("chain", Chain(4));
    let run = |solver, threshold| {
        let mut opts = SimOptions::until(2.0).tolerances(1e-8, 1e-10);
        opts.linear_solver = solver;
        opts.sparse_threshold = threshold;
        simulate(&sys, &opts).unwrap().columns
    };
    let dense = run(LinearSolver::Dense, 200);
    let sparse = run(LinearSolver::Sparse, 200);
    // The two agree to the tolerances but not to the bit, so the runs tell which was used.
    assert_ne!(dense, sparse);
    // Eight states: dense at a threshold of 8 or more, sparse below.
    assert_eq!(run(LinearSolver::Auto, 200), dense);
    assert_eq!(run(LinearSolver::Auto, 8), dense);
    assert_eq!(run(LinearSolver::Auto, 7), sparse);
}

#[test]
fn esdirk34_takes_fewer_steps_than_tr_bdf2_at_a_tight_tolerance() {
    // Third order against second: at rtol 1e-10 the step counts differ several times over.
    let sys = system("decay", Decay);
    let steps = |method| {
        let opts = SimOptions::until(0.2)
            .method(method)
            .tolerances(1e-10, 1e-12);
        let res = simulate(&sys, &opts).unwrap();
        let y = res.value_at("decay.y", 0.2).unwrap();
        assert!((y - (-10f64).exp()).abs() < 1e-9, "{method:?}: {y}");
        res.stats.steps
    };
    let (esdirk, tr_bdf2) = (steps(Method::Esdirk34), steps(Method::TrBdf2));
    assert!(
        2 * esdirk < tr_bdf2,
        "ESDIRK34 {esdirk} steps, TR-BDF2 {tr_bdf2}"
    );
}

/// `x' = √(1 − t)`: past t = 1 the derivative is not a number.
struct Root;

impl Component for Root {
    fn type_name(&self) -> &'static str {
        "Root"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var("x", "1")?;
        s.eq(der(&x), (1.0 - Expr::time()).sqrt())?;
        Ok(())
    }
}

#[test]
fn an_integrator_failure_names_the_derivative_that_was_not_a_number() {
    let sys = system("root", Root);
    let err = simulate(&sys, &SimOptions::until(2.0)).unwrap_err();
    let SimError::Integrator { time, detail, .. } = &err else {
        panic!("expected the integrator to fail, got {err}");
    };
    assert!((time - 1.0).abs() < 1e-3, "{err}");
    let detail = detail.as_deref().unwrap_or_default();
    assert!(
        detail.starts_with("der(root.x) of root was not a finite number at t = 1"),
        "{err}"
    );
    assert!(err.to_string().contains(detail), "{err}");
}

/// A counter `a = t` that rises through `threshold`, and a signal that steps at `at`.
struct JustBefore {
    threshold: f64,
    at: f64,
}

impl Component for JustBefore {
    fn type_name(&self) -> &'static str {
        "JustBefore"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let at = self.at;
        let level = s.time_table(
            "level",
            vec![0.0, at, at, at + 1.0],
            vec![0.0, 0.0, 1.0, 1.0],
        )?;
        let b = s.var("b", "1")?;
        s.eq(der(&a), 1.0)?;
        s.eq(der(&b), &level)?;
        let m = s.modes("m", &["below", "above"], 0)?;
        s.transition(m, &[0], 1, Condition::rises(&a - self.threshold), "crossed")?;
        Ok(())
    }
}

/// A state event located a few ulps before a time event (here 32 ulps of the time, within
/// the 64 that count as reached) leaves a phase no step can take: the run goes from one
/// event to the other without integrating, early in a run and later.
#[test]
fn a_state_event_ulps_before_a_time_event_is_followed_by_it() {
    for at in [0.5, 2.0] {
        let threshold = at - 32.0 * f64::EPSILON * at;
        let sys = system("c", JustBefore { threshold, at });
        let mut opts = SimOptions::until(at + 0.5);
        opts.first_step = Some(0.125);
        let res = simulate(&sys, &opts).unwrap();
        let events: Vec<(f64, EventKind, usize)> = res
            .events
            .iter()
            .map(|e| (e.time, e.kind.clone(), e.transitions.len()))
            .collect();
        assert_eq!(events.len(), 3, "{events:?}");
        assert_eq!(events[0], (0.0, EventKind::Initial, 0));
        assert!(events[1].0 < at && at - events[1].0 < 64.0 * f64::EPSILON * at);
        assert_eq!(
            (&events[1].1, events[1].2),
            (&EventKind::State, 1),
            "{events:?}"
        );
        assert_eq!(events[2], (at, EventKind::Time, 0));
        // The phases before the first event and after the second.
        assert_eq!(res.stats.restarts, 2, "{:?}", res.stats);
        assert!((res.value_at("c.b", at + 0.5).unwrap() - 0.5).abs() < 1e-12);
    }
}

/// A signal without states: `y` steps from 0 to 1 at 1/2 (a time event), `z = 2·y`.
struct Step;

impl Component for Step {
    fn type_name(&self) -> &'static str {
        "Step"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let y = s.time_table("y", vec![-5.0, 0.5, 0.5, 5.0], vec![0.0, 0.0, 1.0, 1.0])?;
        let z = s.var("z", "1")?;
        s.eq(&z, 2.0 * y)?;
        Ok(())
    }
}

/// A mode without states is sampled on the grid like any other: each grid time once, and a
/// time event on a grid time twice (before and after it), also from a start before zero.
#[test]
fn a_run_without_states_samples_its_grid_and_its_events() {
    let sys = system("s", Step);
    for start in [0.0, -1.0, -2.0] {
        let opts = SimOptions {
            start,
            ..SimOptions::until(1.0).every(0.25)
        };
        let res = simulate(&sys, &opts).unwrap();
        let mut expected: Vec<f64> = (0..)
            .map(|k| start + k as f64 * 0.25)
            .take_while(|&t| t <= 1.0)
            .collect();
        expected.push(0.5);
        expected.sort_by(f64::total_cmp);
        assert_eq!(res.time, expected, "from {start}");
        let z = res.column("s.z").unwrap();
        for (k, (&t, &z)) in res.time.iter().zip(z).enumerate() {
            let after = t > 0.5 || (t == 0.5 && res.time[k - 1] == 0.5);
            assert_eq!(z, if after { 2.0 } else { 0.0 }, "z({t}) from {start}");
        }
        // Two phases, before and after the step, each started fresh (as the restarts of
        // a run with states count them), and no integrator work.
        assert_eq!(res.stats.restarts, 2, "from {start}: {:?}", res.stats);
        assert_eq!(res.stats.steps, 0, "from {start}");
    }
}
