//! The run options a user gives are checked before anything runs: each one out of range is
//! refused with a message that names it, and the values at the edges of the ranges that are
//! allowed run.

use std::io;

use clutchwork_core::{der, Component, HybridSystem, Model, ModelError, Scope};
use clutchwork_solvers::{simulate, simulate_streaming, Samples, SimError, SimOptions};

/// A counter, `x' = 1`.
struct Counter;

impl Component for Counter {
    fn type_name(&self) -> &'static str {
        "Counter"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var("x", "s")?;
        s.eq(der(&x), 1.0)?;
        Ok(())
    }
}

fn counter() -> HybridSystem {
    let mut m = Model::new("options");
    m.add("c", Counter).unwrap();
    HybridSystem::new(m).unwrap()
}

/// The message of the refusal of `opts`, or a panic if they ran.
fn refusal(sys: &HybridSystem, opts: &SimOptions) -> String {
    match simulate(sys, opts) {
        Err(SimError::Options(m)) => m,
        Err(e) => panic!("{opts:?}: expected the options refused, got {e}"),
        Ok(_) => panic!("{opts:?}: expected the options refused, they ran"),
    }
}

#[test]
fn a_stop_time_not_after_a_finite_start_is_refused() {
    let sys = counter();
    for (start, stop) in [
        (0.0, 0.0),
        (1.0, 0.5),
        (0.0, f64::INFINITY),
        (f64::NEG_INFINITY, 1.0),
        (f64::NAN, 1.0),
        (0.0, f64::NAN),
    ] {
        let opts = SimOptions {
            start,
            ..SimOptions::until(stop)
        };
        let m = refusal(&sys, &opts);
        assert!(
            m.contains("must be after the start time"),
            "{start}, {stop}: {m}"
        );
    }
    // A run may start before zero, and be short.
    let opts = SimOptions {
        start: -1.0,
        ..SimOptions::until(-1.0 + 1e-3)
    };
    let res = simulate(&sys, &opts).unwrap();
    assert_eq!(res.time.first(), Some(&-1.0));
    assert_eq!(res.time.last(), Some(&(-1.0 + 1e-3)));
}

#[test]
fn tolerances_must_be_positive_and_the_relative_one_below_one() {
    let sys = counter();
    for (rtol, atol) in [
        (0.0, 1e-8),
        (-1e-6, 1e-8),
        (1.0, 1e-8),
        (f64::NAN, 1e-8),
        (1e-6, 0.0),
        (1e-6, -1e-8),
        (1e-6, f64::NAN),
    ] {
        let m = refusal(&sys, &SimOptions::until(1.0).tolerances(rtol, atol));
        assert!(
            m.contains("tolerances must be positive"),
            "{rtol}, {atol}: {m}"
        );
    }
    // The loosest relative tolerance below one is allowed (a counter is exact at any).
    let loose = 1.0 - f64::EPSILON / 2.0;
    let res = simulate(&sys, &SimOptions::until(1.0).tolerances(loose, 1e-8)).unwrap();
    assert!((res.value_at("c.x", 1.0).unwrap() - 1.0).abs() < 1e-9);
}

#[test]
fn steps_must_be_positive() {
    let sys = counter();
    for h in [0.0, -0.1, f64::NAN] {
        let mut opts = SimOptions::until(1.0);
        opts.max_step = Some(h);
        let m = refusal(&sys, &opts);
        assert!(m.contains("max_step must be positive"), "{h}: {m}");
        let mut opts = SimOptions::until(1.0);
        opts.first_step = Some(h);
        let m = refusal(&sys, &opts);
        assert!(m.contains("first_step must be positive"), "{h}: {m}");
    }
}

#[test]
fn the_output_interval_must_be_positive() {
    let sys = counter();
    for dt in [0.0, -0.01, f64::NAN] {
        let m = refusal(&sys, &SimOptions::until(1.0).every(dt));
        assert!(
            m.contains("the output interval must be positive"),
            "{dt}: {m}"
        );
    }
}

/// A sink that refuses every sample: a run it is given stops at its first sample.
struct Full;

impl Samples for Full {
    fn sample(&mut self, _: f64, _: &[f64]) -> io::Result<()> {
        Err(io::Error::other("the disk is full"))
    }
    fn restart(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[test]
fn an_output_interval_may_give_up_to_a_hundred_million_samples() {
    let sys = counter();
    let p = sys.model().param_values();
    // Over 2 s from −1 s, every 1e-8 s: 2e8 samples.
    let opts = SimOptions {
        start: -1.0,
        ..SimOptions::until(1.0).every(1e-8)
    };
    let m = refusal(&sys, &opts);
    assert!(
        m.contains(
            "an output interval of 0.00000001 s over 2 s gives 200000000 samples; the limit is 1e8"
        ),
        "{m}"
    );
    // Exactly 1e8 (an interval of 2⁻²⁰ s, exact in binary, over 1e8 of them) is allowed:
    // the run starts, and stops at its first sample, which the sink refuses.
    let dt = 2f64.powi(-20);
    let opts = SimOptions::until(1e8 * dt).every(dt);
    let err = simulate_streaming(&sys, &p, &opts, &mut Full).unwrap_err();
    assert!(
        matches!(&err, SimError::Output { time, message } if *time == 0.0 && message == "the disk is full"),
        "{err}"
    );
    // One interval more is refused.
    let opts = SimOptions::until(1e8 * dt + dt).every(dt);
    let m = refusal(&sys, &opts);
    assert!(
        m.contains("gives 100000001 samples; the limit is 1e8"),
        "{m}"
    );
}
