//! Conditions judged just after an event instant: a relation whose expression sits exactly
//! on zero at an event holds or not by where the expression is heading, read from its
//! Taylor coefficients along the mode's trajectory (the rate, or a higher one where the
//! rate is zero too), never by firing and undoing a transition. And guards that leave zero
//! at the start of a phase: one that does not move fires as soon as it leaves zero the
//! firing way, one heading away fires where it comes back, even within the same step, and
//! one that is not a number until it appears past zero has not crossed it.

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

/// A mode without states that leaves `waiting` when `(t − t₀)·(t − t₀ − width) + lift`
/// rises through zero: on zero at `t₀` (`lift` is within what its rate covers in 1e-12 s),
/// heading down, it crosses back up at `t₀ + width` (less `lift / width`).
struct Dip {
    t0: f64,
    width: f64,
    lift: f64,
}

impl Component for Dip {
    fn type_name(&self) -> &'static str {
        "Dip"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let since = Expr::time() - self.t0;
        let mode = s.modes("mode", &["waiting", "risen"], 0)?;
        let guard = &since * (&since - self.width) + self.lift;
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
/// unresolved return to zero; at any time of the run, and when it starts a hair's breadth on
/// the firing side.
#[test]
fn a_guard_leaving_zero_the_other_way_fires_when_it_comes_back_in_the_same_step() {
    for (t0, width, lift) in [(0.0, 1.0, 0.0), (10.0, 0.1, 0.0), (0.0, 1.0, 1e-15)] {
        let res = dip_run(Dip { t0, width, lift }).unwrap();
        let fired = with_transitions(&res);
        assert_eq!(fired.len(), 1, "{:#?}", res.events);
        let at = t0 + width;
        assert!((fired[0].time - at).abs() < 1e-12, "{:#?}", res.events);
    }
}

/// A return however soon after the start is located where the guard comes back, from on
/// zero or a hair across: a hundredth of the step down to ten times the time (`1e-9·t₀`)
/// over which the side of a guard on zero is judged (a sooner one heads across at once).
#[test]
fn a_guard_coming_back_soon_after_the_start_is_located() {
    for width in [0.01, 1e-5, 1e-7] {
        for lift in [0.0, 1e-13 * width] {
            let res = dip_run(Dip {
                t0: 10.0,
                width,
                lift,
            })
            .unwrap();
            let fired = with_transitions(&res);
            assert_eq!(fired.len(), 1, "{width}, {lift}: {:#?}", res.events);
            let at = 10.0 + width;
            assert!(
                (fired[0].time - at).abs() < 1e-12,
                "{width}, {lift}: {:#?}",
                res.events
            );
        }
    }
}

/// A mode without states that leaves `waiting` when `e^{k·(t − crossing)} − 1` rises
/// through zero: from −1 it grows by `k` nepers a second, three hundred decades between the
/// crossing and the end of its step.
struct Explosive {
    crossing: f64,
    k: f64,
}

impl Component for Explosive {
    fn type_name(&self) -> &'static str {
        "Explosive"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let guard = ((Expr::time() - self.crossing) * self.k).exp() - 1.0;
        let mode = s.modes("mode", &["waiting", "risen"], 0)?;
        s.transition(mode, &[0], 1, Condition::rises(guard), "rises")
    }
}

/// A guard too steep for the secant, which creeps from the side where it is −1, is still
/// located: at its crossing, not at the end of the step that brackets it.
#[test]
fn a_guard_that_grows_by_hundreds_of_decades_in_a_step_is_located() {
    let crossing = 0.3;
    let mut opts = SimOptions::until(1.0);
    opts.max_step = Some(1.0);
    let mut m = Model::new("m");
    m.add(
        "c",
        Explosive {
            crossing,
            k: 1000.0,
        },
    )
    .unwrap();
    let res = simulate(&HybridSystem::new(m).unwrap(), &opts).unwrap();
    let fired = with_transitions(&res);
    assert_eq!(fired.len(), 1, "{:#?}", res.events);
    assert!(
        (fired[0].time - crossing).abs() < 1e-12,
        "{:#?}",
        res.events
    );
}

/// A mode without states with guards on `√(t − ½)`, undefined (NaN) before `t = ½`: `x`
/// appears there at 0 and grows, `x − offset` rising through zero and `offset − x` falling.
struct Appears {
    offset: f64,
}

impl Component for Appears {
    fn type_name(&self) -> &'static str {
        "Appears"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = (Expr::time() - 0.5).sqrt();
        let up = s.modes("up", &["waiting", "risen"], 0)?;
        let down = s.modes("down", &["waiting", "fallen"], 0)?;
        s.transition(up, &[0], 1, Condition::rises(&x - self.offset), "rises")?;
        s.transition(down, &[0], 1, Condition::falls(self.offset - &x), "falls")
    }
}

/// A guard that is not a number until it appears past zero has not crossed zero: it does
/// not fire; one that appears before zero fires where it crosses (`√(t − ½) = ½` at
/// `t = ¾`).
#[test]
fn a_guard_that_appears_past_zero_does_not_fire() {
    for (offset, crossing) in [(-0.1, None), (0.5, Some(0.75))] {
        let res = run(Appears { offset });
        let fired = with_transitions(&res);
        match crossing {
            None => assert!(fired.is_empty(), "{:#?}", res.events),
            Some(at) => {
                assert_eq!(fired.len(), 1, "{:#?}", res.events);
                assert_eq!(fired[0].transitions.len(), 2, "{:#?}", res.events);
                assert!((fired[0].time - at).abs() < 1e-12, "{:#?}", res.events);
            }
        }
    }
}
