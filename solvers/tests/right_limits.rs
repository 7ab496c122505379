//! Conditions judged just after an event instant: a relation whose expression sits exactly
//! on zero at an event holds or not by where the expression is heading, read from its
//! Taylor coefficients along the mode's trajectory (the rate, or a higher one where the
//! rate is zero too), never by firing and undoing a transition.

use clutchwork_core::{der, Component, Condition, Expr, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, EventRecord, SimOptions, SimResult};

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
