//! Conditions judged just after an event instant: a relation whose expression sits exactly
//! on zero at an event holds or not by where the expression is heading, read from its
//! Taylor coefficients along the mode's trajectory (the rate, or a higher one where the
//! rate is zero too), never by firing and undoing a transition.

use clutchwork_core::{der, Component, Condition, Expr, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventRecord, SimError, SimOptions, SimResult};

/// `w' = a`, `a` a ramp of time starting at `t = 1` (so `w = (t − 1)²/2` after it), and a
/// mode that leaves `waiting` when `w > 0`. At the ramp's start (a time event) `w`, its
/// rate and its only non-zero coefficient is the second: `w` heads up.
struct Accelerating;

impl Component for Accelerating {
    fn type_name(&self) -> &'static str {
        "Accelerating"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.time_table("ramp", vec![1.0, 2.0], vec![0.0, 1.0])?;
        let w = s.var_start("w", "rad/s", 0.0)?;
        s.eq(der(&w), a)?;
        let mode = s.modes("mode", &["waiting", "moving"], 0)?;
        s.transition(mode, &[0], 1, Condition::gt(w), "moves")
    }
}

/// A mode that leaves `clear` when `(t − 1)² ≤ 0`, with a time event at `t = 1`: there the
/// expression touches zero and rises again (its second coefficient is 1), so the relation
/// does not hold just after the instant.
struct Touching;

impl Component for Touching {
    fn type_name(&self) -> &'static str {
        "Touching"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let tick = s.time_table("tick", vec![1.0, 1.0], vec![0.0, 1.0])?;
        let y = s.var("y", "1")?;
        s.eq(&y, tick)?;
        let mode = s.modes("mode", &["clear", "touched"], 0)?;
        let square = (Expr::time() - 1.0).pow(2.0);
        s.transition(mode, &[0], 1, Condition::le(square), "touched")
    }
}

fn run(component: impl Component) -> SimResult {
    let mut m = Model::new("m");
    m.add("c", component).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    simulate(&sys, &SimOptions::until(3.0).every(0.5)).unwrap()
}

fn with_transitions(res: &SimResult) -> Vec<&EventRecord> {
    res.events
        .iter()
        .filter(|e| !e.transitions.is_empty())
        .collect()
}

#[test]
fn a_state_on_zero_with_zero_rate_heading_up_fires_at_the_event_itself() {
    let res = run(Accelerating);
    let fired = with_transitions(&res);
    assert_eq!(fired.len(), 1, "{:#?}", res.events);
    assert_eq!(fired[0].time, 1.0, "{:#?}", res.events);
    assert_eq!(fired[0].transitions[0].to, "moving");
    // w = (t − 1)²/2 up to t = 2, then w = 1/2 + (t − 2): the trajectory is undisturbed.
    let w = res.value_at("c.w", 3.0).unwrap();
    assert!((w - 1.5).abs() < 1e-6, "{w}");
}

#[test]
fn an_expression_that_touches_zero_and_rises_does_not_hold_its_relation() {
    let res = run(Touching);
    assert!(with_transitions(&res).is_empty(), "{:#?}", res.events);
    assert!(res.events.iter().any(|e| e.time == 1.0));
}

/// `x = t⁶/6` (from `x' = t⁵`): on zero at the start with every Taylor coefficient the
/// engine reads (up to the fourth) zero, so its side just after the start is neither; and
/// three guards on it: `x` rising and `−x` falling, which leave zero the firing way at once,
/// and `−x` rising, which leaves it the other way.
struct Flat;

impl Component for Flat {
    fn type_name(&self) -> &'static str {
        "Flat"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let t = Expr::time();
        let x = s.var("x", "1")?;
        s.eq(der(&x), &t * &t * &t * &t * &t)?;
        let up = s.modes("up", &["resting", "risen"], 0)?;
        let down = s.modes("down", &["resting", "fallen"], 0)?;
        let wrong = s.modes("wrong", &["resting", "risen"], 0)?;
        s.transition(up, &[0], 1, Condition::rises(x.clone()), "x rises")?;
        s.transition(down, &[0], 1, Condition::falls(-&x), "-x falls")?;
        s.transition(wrong, &[0], 1, Condition::rises(-&x), "-x rises")
    }
}

/// A guard on zero that does not move counts as before its crossing: it fires as soon as it
/// leaves zero the firing way (`t⁶/6 > 0` for every `t > 0`, so at the start, within the
/// location's tolerance), and one leaving the other way never fires.
#[test]
fn a_guard_resting_on_zero_fires_as_soon_as_it_leaves_the_firing_way() {
    let res = run(Flat);
    let fired = with_transitions(&res);
    assert_eq!(fired.len(), 1, "{:#?}", res.events);
    assert!(fired[0].time < 1e-12, "{:#?}", res.events);
    let names: Vec<&str> = fired[0]
        .transitions
        .iter()
        .map(|t| t.transition.as_str())
        .collect();
    assert_eq!(names, ["x rises", "-x falls"], "{:#?}", res.events);
    let x = res.value_at("c.x", 3.0).unwrap();
    assert!((x - 3f64.powi(6) / 6.0).abs() < 1e-6 * x, "{x}");
}

/// A mode without states that leaves `waiting` when `(t − t₀)·(t − t₀ − width)` rises
/// through zero: on zero at `t₀`, heading down, it crosses back up at `t₀ + width`.
struct Dip {
    t0: f64,
    width: f64,
}

impl Component for Dip {
    fn type_name(&self) -> &'static str {
        "Dip"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let since = Expr::time() - self.t0;
        let mode = s.modes("mode", &["waiting", "risen"], 0)?;
        let guard = &since * (&since - self.width);
        s.transition(mode, &[0], 1, Condition::rises(guard), "rises")
    }
}

/// A run of `dip` from its `t₀` for 2 s, in one step (the phase has no states: its steps are
/// `max_step`).
fn dip_run(dip: Dip) -> Result<SimResult, SimError> {
    let mut opts = SimOptions::until(dip.t0 + 2.0);
    opts.start = dip.t0;
    opts.max_step = Some(2.0);
    let mut m = Model::new("m");
    m.add("c", dip).unwrap();
    simulate(&HybridSystem::new(m).unwrap(), &opts)
}

/// A guard on zero at the start that heads away from its crossing and comes back through
/// zero within the same step fires where it comes back, not at the start nor as an
/// unresolved return to zero; at any time of the run.
#[test]
fn a_guard_leaving_zero_the_other_way_fires_when_it_comes_back_in_the_same_step() {
    for (t0, width) in [(0.0, 1.0), (10.0, 0.1)] {
        let res = dip_run(Dip { t0, width }).unwrap();
        let fired = with_transitions(&res);
        assert_eq!(fired.len(), 1, "{:#?}", res.events);
        let at = t0 + width;
        assert!((fired[0].time - at).abs() < 1e-12, "{:#?}", res.events);
    }
}

/// A return shorter than the engine samples a step with (1/32 of it) is either located or
/// reported unresolved, naming the transition: never fired where the guard did not cross.
#[test]
fn a_guard_coming_back_too_fast_to_sample_is_located_or_reported() {
    match dip_run(Dip {
        t0: 10.0,
        width: 0.01,
    }) {
        Ok(res) => {
            let fired = with_transitions(&res);
            assert_eq!(fired.len(), 1, "{:#?}", res.events);
            assert!((fired[0].time - 10.01).abs() < 1e-12, "{:#?}", res.events);
        }
        Err(SimError::Unresolved { transition, .. }) => {
            assert!(transition.contains("c: rises"), "{transition}")
        }
        Err(e) => panic!("{e}"),
    }
}
