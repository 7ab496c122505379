//! The blocks that make events against their closed forms: periodic sources (their values and
//! the times of their edges), comparisons (the crossing times), the boolean blocks and the
//! switch (truth tables on every sample), an integrator's reset, an integrator's limits, a
//! slew-rate limiter, a table lookup; and their keys' checks.

use std::f64::consts::PI;

use clutchwork_components::continuous::{Integrator, LimIntegrator, SlewRateLimiter};
use clutchwork_components::logical::{
    And, Greater, GreaterEqualThreshold, GreaterThreshold, Less, LessThreshold, Not, Or, Switch,
};
use clutchwork_components::math::LookupTable;
use clutchwork_components::periodic::{BooleanPulse, Pulse, Trapezoid};
use clutchwork_components::rotational::TorqueStep;
use clutchwork_components::signals::{BooleanSchedule, Constant, Ramp, Sine, Step};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, EventKind, SimOptions, SimResult};

mod block_run;

use block_run::{check_samples, run, sine, TestResult};

/// A block with no inputs (a source), run for `stop` seconds.
fn source(block: impl Component, stop: f64) -> Result<SimResult, Box<dyn std::error::Error>> {
    Ok(run(block, Vec::new(), stop)??)
}

/// The times of the time events of a run (its breakpoints met), in order.
fn time_events(r: &SimResult) -> Vec<f64> {
    r.events
        .iter()
        .filter(|e| e.kind == EventKind::Time)
        .map(|e| e.time)
        .collect()
}

/// The times at which `b`'s mode `state` or `limit` changed, with the mode entered.
fn transitions(r: &SimResult) -> Vec<(f64, String)> {
    r.events
        .iter()
        .flat_map(|e| {
            e.transitions
                .iter()
                .filter(|t| t.component == "b")
                .map(move |t| (e.time, t.to.clone()))
        })
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// The samples of `name` with their times, but those at an event instant, where a run
/// samples both the value before and the value after and a closed form has one value.
fn off_events(r: &SimResult, name: &str) -> Vec<(f64, f64)> {
    let y = r.column(name).unwrap_or_default();
    r.time
        .iter()
        .zip(y)
        .filter(|(t, _)| !r.events.iter().any(|e| e.time == **t))
        .map(|(t, y)| (*t, *y))
        .collect()
}

/// `b.y` against `f` of the inputs at every sample off the events.
fn check_off_events(r: &SimResult, inputs: &[&str], f: &dyn Fn(&[f64]) -> f64) {
    let y = off_events(r, "b.y");
    let us: Vec<Vec<(f64, f64)>> = inputs
        .iter()
        .map(|u| off_events(r, &format!("b.{u}")))
        .collect();
    assert!(y.len() > 100);
    for (k, (t, y)) in y.iter().enumerate() {
        let args: Vec<f64> = us.iter().map(|u| u[k].1).collect();
        assert_eq!(*y, f(&args), "t = {t}");
    }
}

#[test]
fn a_pulse_train_is_high_for_its_width_of_every_period_without_end() -> TestResult {
    let (amplitude, width, period, offset, start) = (2.0, 0.25, 0.4, -1.0, 0.1);
    let pulse = Pulse {
        amplitude,
        width,
        period,
        nperiod: -1,
        offset,
        start,
    };
    let r = source(pulse.clone(), 2.0)?;
    let want = |t: f64| {
        let phase = (t - start) / period;
        if t >= start && phase - phase.floor() < width {
            offset + amplitude
        } else {
            offset
        }
    };
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        // Samples on an edge (every 0.1 s falls on one) are judged by the right limit,
        // which the closed form's rounding may not reproduce.
        let phase = (t - start) / period * 4.0;
        if (phase - phase.round()).abs() < 1e-9 {
            continue;
        }
        assert_eq!(*y, want(*t), "t = {t}");
    }
    // Each rise and fall is a time event at its exact time: 0.1, 0.2, 0.5, 0.6, ….
    let edges = time_events(&r);
    let expected: Vec<f64> = (0..5)
        .flat_map(|k| {
            let rise = start + k as f64 * period;
            [rise, rise + period * width]
        })
        .filter(|&t| t < 2.0)
        .collect();
    assert_eq!(edges.len(), expected.len(), "{edges:?}");
    for (e, x) in edges.iter().zip(&expected) {
        assert!(close(*e, *x, 1e-12), "{edges:?} vs {expected:?}");
    }
    // The right limit at each edge: high from a rise, low from a fall.
    for (k, &t) in edges.iter().enumerate() {
        let level = if k % 2 == 0 {
            offset + amplitude
        } else {
            offset
        };
        assert_eq!(r.value_at("b.y", t), Some(level), "at the edge {t}");
    }
    // Three pulses, then the offset for good.
    let r = source(
        Pulse {
            nperiod: 3,
            ..pulse.clone()
        },
        2.0,
    )?;
    let y = r.column("b.y").ok_or("no y")?;
    let highs = r
        .time
        .iter()
        .zip(y)
        .filter(|(_, y)| **y == offset + amplitude)
        .map(|(t, _)| *t);
    assert!(highs.clone().count() > 0);
    assert!(
        highs.clone().all(|t| t < start + 3.0 * period),
        "high after the third"
    );
    // A width of 1 is a step held for every period.
    let r = source(
        Pulse {
            width: 1.0,
            ..pulse
        },
        2.0,
    )?;
    assert_eq!(r.value_at("b.y", 0.05), Some(offset));
    assert!(r
        .time
        .iter()
        .zip(r.column("b.y").ok_or("no y")?)
        .all(|(t, y)| *t <= start || *y == offset + amplitude));
    Ok(())
}

#[test]
fn a_trapezoid_rises_holds_falls_and_rests_in_every_period() -> TestResult {
    let (amplitude, up, top, down, period, offset) = (3.0, 0.1, 0.2, 0.05, 0.5, 0.5);
    let shape = |t: f64, period: f64| {
        let tau = t - (t / period).floor() * period;
        if tau < up {
            tau / up
        } else if tau < up + top {
            1.0
        } else if tau < up + top + down {
            1.0 - (tau - up - top) / down
        } else {
            0.0
        }
    };
    for period in [period, up + top + down] {
        let r = source(
            Trapezoid {
                amplitude,
                rising: up,
                width: top,
                falling: down,
                period,
                nperiod: -1,
                offset,
                start: 0.0,
            },
            1.6,
        )?;
        for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
            let want = offset + amplitude * shape(*t, period);
            assert!(
                close(*y, want, 1e-9),
                "period {period}, t = {t}: {y} vs {want}"
            );
        }
        // Its corners are time events: four per period, three when the fall ends it.
        let mut shape_corners = vec![0.0, up, up + top];
        if up + top + down < period {
            shape_corners.push(up + top + down);
        }
        let expected: Vec<f64> = (0..10)
            .flat_map(|k| shape_corners.iter().map(move |c| k as f64 * period + c))
            .filter(|&t| t > 0.0 && t < 1.6)
            .collect();
        let corners = time_events(&r);
        assert_eq!(corners.len(), expected.len(), "{corners:?}");
        for (c, x) in corners.iter().zip(&expected) {
            assert!(close(*c, *x, 1e-12), "{corners:?} vs {expected:?}");
        }
    }
    let too_long = Trapezoid {
        period: 0.3,
        rising: up,
        width: top,
        falling: down,
        ..Trapezoid::default()
    };
    let e = Model::new("m").add("b", too_long).unwrap_err();
    assert!(e.to_string().contains("'period'"), "{e}");
    Ok(())
}

#[test]
fn a_comparison_turns_true_and_false_where_its_input_crosses_the_threshold() -> TestResult {
    // u = 0.5 + sin(2πt) crosses 0.75 upwards at asin(0.25)/(2π) and downwards at
    // 0.5 − asin(0.25)/(2π), every second.
    let rise = 0.25_f64.asin() / (2.0 * PI);
    let r = run(
        GreaterThreshold { threshold: 0.75 },
        vec![(sine(1.0, 1.0, 0.5), "u")],
        2.0,
    )??;
    let changes = transitions(&r);
    let expected = [
        (rise, "true"),
        (0.5 - rise, "false"),
        (1.0 + rise, "true"),
        (1.5 - rise, "false"),
    ];
    assert_eq!(changes.len(), expected.len(), "{changes:?}");
    for ((t, to), (te, want)) in changes.iter().zip(expected) {
        assert!(close(*t, te, 1e-9) && to == want, "{changes:?}");
    }
    check_off_events(&r, &["u"], &|u| f64::from(u8::from(u[0] > 0.75)));
    // An input above the threshold at the start makes the output true from the start.
    let r = run(
        LessThreshold { threshold: 0.75 },
        vec![(sine(1.0, 1.0, 0.5), "u")],
        0.2,
    )??;
    assert_eq!(r.value_at("b.y", 0.0), Some(1.0));
    assert_eq!(r.events[0].kind, EventKind::Initial);
    assert_eq!(transitions(&r)[0], (0.0, "true".to_string()));
    // On the threshold for good: ≥ holds, > does not.
    let on = || vec![(Box::new(Constant { k: 2.0 }) as Box<dyn Component>, "u")];
    let r = run(GreaterEqualThreshold { threshold: 2.0 }, on(), 0.1)??;
    assert_eq!(r.value_at("b.y", 0.1), Some(1.0));
    let r = run(GreaterThreshold { threshold: 2.0 }, on(), 0.1)??;
    assert_eq!(r.value_at("b.y", 0.1), Some(0.0));
    Ok(())
}

#[test]
fn two_signals_compare_where_they_cross() -> TestResult {
    // sin(2πt) and 0.5 cross at 1/12 and 5/12.
    let inputs = || {
        vec![
            (sine(1.0, 1.0, 0.0), "u1"),
            (Box::new(Constant { k: 0.5 }) as Box<dyn Component>, "u2"),
        ]
    };
    let r = run(Greater, inputs(), 0.6)??;
    let changes = transitions(&r);
    assert_eq!(changes.len(), 2, "{changes:?}");
    assert!(close(changes[0].0, 1.0 / 12.0, 1e-9) && changes[0].1 == "true");
    assert!(close(changes[1].0, 5.0 / 12.0, 1e-9) && changes[1].1 == "false");
    check_off_events(&r, &["u1", "u2"], &|u| f64::from(u8::from(u[0] > u[1])));
    let r = run(Less, inputs(), 0.6)??;
    check_off_events(&r, &["u1", "u2"], &|u| f64::from(u8::from(u[0] < u[1])));
    Ok(())
}

/// Two boolean pulse trains whose four combinations all occur: periods 0.2 s and 0.3 s.
fn two_booleans() -> Vec<(Box<dyn Component>, &'static str)> {
    let pulse = |period: f64| {
        Box::new(BooleanPulse {
            width: 0.5,
            period,
            nperiod: -1,
            start: 0.0,
        }) as Box<dyn Component>
    };
    vec![(pulse(0.2), "u1"), (pulse(0.3), "u2")]
}

#[test]
fn the_boolean_blocks_are_their_truth_tables_at_every_sample() -> TestResult {
    let r = run(And, two_booleans(), 1.2)??;
    check_samples(&r, &["u1", "u2"], &|u| {
        f64::from(u[0] == 1.0 && u[1] == 1.0)
    })?;
    let y = r.column("b.y").ok_or("no y")?;
    assert!(y.contains(&1.0) && y.contains(&0.0));
    let r = run(Or, two_booleans(), 1.2)??;
    check_samples(&r, &["u1", "u2"], &|u| {
        f64::from(u[0] == 1.0 || u[1] == 1.0)
    })?;
    let mut one = two_booleans();
    one.truncate(1);
    one[0].1 = "u";
    let r = run(Not, one, 1.2)??;
    check_samples(&r, &["u"], &|u| f64::from(u[0] == 0.0))?;
    // Every input is 0 or 1 at every sample.
    let u = r.column("b.u").ok_or("no u")?;
    assert!(u.iter().all(|u| *u == 0.0 || *u == 1.0));
    Ok(())
}

#[test]
fn a_switch_passes_exactly_the_input_its_boolean_chooses() -> TestResult {
    let mut inputs = two_booleans();
    inputs.truncate(1);
    inputs[0].1 = "u2";
    inputs.push((sine(3.0, 2.3, 0.1), "u1"));
    inputs.push((sine(0.7, 0.9, -2.0), "u3"));
    let r = run(Switch, inputs, 1.0)??;
    let (y, u1, u2, u3) = (
        r.column("b.y").ok_or("no y")?,
        r.column("b.u1").ok_or("no u1")?,
        r.column("b.u2").ok_or("no u2")?,
        r.column("b.u3").ok_or("no u3")?,
    );
    for k in 0..y.len() {
        let want = if u2[k] == 1.0 { u1[k] } else { u3[k] };
        assert_eq!(y[k], want, "t = {}", r.time[k]);
    }
    Ok(())
}

#[test]
fn an_integrator_resets_where_its_reset_rises() -> TestResult {
    // Reset every 0.25 s (true for the first half of each period), integrating 2 per second.
    let reset = || {
        Box::new(BooleanPulse {
            width: 0.5,
            period: 0.25,
            nperiod: -1,
            start: 0.1,
        }) as Box<dyn Component>
    };
    let k = 2.0;
    let ones = || Box::new(Constant { k: 1.0 }) as Box<dyn Component>;
    let integrator = Integrator {
        k,
        y_start: 0.5,
        use_reset: true,
        use_set: false,
    };
    let r = run(
        integrator.clone(),
        vec![(ones(), "u"), (reset(), "reset")],
        1.0,
    )??;
    let since_reset = |t: f64| {
        if t < 0.1 {
            (t, 0.5)
        } else {
            let last = 0.1 + ((t - 0.1) / 0.25).floor() * 0.25;
            (t - last, 0.5)
        }
    };
    for (t, y) in off_events(&r, "b.y") {
        let (elapsed, from) = since_reset(t);
        let want = from + k * elapsed;
        assert!(close(y, want, 1e-9), "t = {t}: {y} vs {want}");
    }
    // Each rise resets, each fall only ends the reset signal's pulse.
    let resets: Vec<f64> = r
        .events
        .iter()
        .filter(|e| e.transitions.iter().any(|t| t.to == "high"))
        .map(|e| e.time)
        .collect();
    assert_eq!(resets.len(), 4, "{resets:?}");
    for (k, t) in resets.iter().enumerate() {
        assert!(close(*t, 0.1 + 0.25 * k as f64, 1e-12), "{resets:?}");
        assert_eq!(
            r.value_at("b.y", *t),
            Some(0.5),
            "the right limit is the reset value"
        );
    }
    // To the input `set` instead: the value of a constant.
    let set = Box::new(Constant { k: -3.0 }) as Box<dyn Component>;
    let r = run(
        Integrator {
            use_set: true,
            ..integrator.clone()
        },
        vec![(ones(), "u"), (reset(), "reset"), (set, "set")],
        1.0,
    )??;
    assert!(close(
        r.value_at("b.y", 0.09).ok_or("no y")?,
        0.5 + k * 0.09,
        1e-9
    ));
    assert!(close(
        r.value_at("b.y", 0.3).ok_or("no y")?,
        -3.0 + k * 0.2,
        1e-9
    ));
    // A set value without a reset is an error naming the key.
    let e = Model::new("m")
        .add(
            "b",
            Integrator {
                use_reset: false,
                use_set: true,
                ..integrator
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'use_set'"), "{e}");
    Ok(())
}

#[test]
fn a_limited_integrator_holds_each_limit_exactly_until_its_input_turns() -> TestResult {
    // u = +1 until 1 s, then −1: y rises from 0.2 at k = 0.5, is held at 0.6 from 0.8 s,
    // falls from 1 s at the same rate and is held at −0.4 from 3 s.
    let u = Box::new(Step {
        height: -2.0,
        offset: 1.0,
        start: 1.0,
    }) as Box<dyn Component>;
    let block = LimIntegrator {
        k: 0.5,
        y_max: 0.6,
        y_min: -0.4,
        y_start: 0.2,
        use_reset: false,
        use_set: false,
    };
    let r = run(block.clone(), vec![(u, "u")], 4.0)??;
    let want = |t: f64| {
        if t < 0.8 {
            0.2 + 0.5 * t
        } else if t < 1.0 {
            0.6
        } else if t < 3.0 {
            0.6 - 0.5 * (t - 1.0)
        } else {
            -0.4
        }
    };
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        assert!(close(*y, want(*t), 1e-9), "t = {t}: {y} vs {}", want(*t));
        if (0.8..1.0).contains(t) {
            assert_eq!(*y, 0.6, "held at the limit exactly");
        }
    }
    let changes = transitions(&r);
    let names: Vec<&str> = changes.iter().map(|(_, to)| to.as_str()).collect();
    assert_eq!(names, ["upper", "free", "lower"], "{changes:?}");
    assert!(close(changes[0].0, 0.8, 1e-9) && changes[1].0 == 1.0);
    assert!(close(changes[2].0, 3.0, 1e-9));
    // A start beyond a limit is held at it from the start.
    let still = Box::new(Constant { k: 0.0 }) as Box<dyn Component>;
    let r = run(
        LimIntegrator {
            y_start: 2.0,
            ..block.clone()
        },
        vec![(still, "u")],
        0.5,
    )??;
    assert_eq!(r.value_at("b.y", 0.0), Some(0.6));
    assert_eq!(r.value_at("b.y", 0.5), Some(0.6));
    let e = Model::new("m")
        .add(
            "b",
            LimIntegrator {
                y_min: 0.6,
                ..block
            },
        )
        .unwrap_err();
    assert!(matches!(e, ModelError::RelationBroken { .. }), "{e}");
    Ok(())
}

#[test]
fn a_slew_rate_limiter_follows_a_step_at_its_rising_rate() -> TestResult {
    let u = Box::new(Step {
        height: 1.0,
        offset: 0.0,
        start: 0.1,
    }) as Box<dyn Component>;
    let (rising, td) = (2.0, 1e-3);
    let r = run(
        SlewRateLimiter {
            rising,
            falling: -1.0,
            td,
            y_start: 0.0,
        },
        vec![(u, "u")],
        1.0,
    )??;
    // At the rate limit until u − y = rising·td, then a lag of td the rest of the way.
    let t_lag = 0.1 + (1.0 - rising * td) / rising;
    for (t, y) in r.time.iter().zip(r.column("b.y").ok_or("no y")?) {
        let want = if *t < 0.1 {
            0.0
        } else if *t < t_lag {
            rising * (t - 0.1)
        } else {
            1.0 - rising * td * (-(t - t_lag) / td).exp()
        };
        assert!(close(*y, want, 1e-6), "t = {t}: {y} vs {want}");
    }
    for falling in [0.0, 1.0] {
        let e = Model::new("m")
            .add(
                "b",
                SlewRateLimiter {
                    falling,
                    ..SlewRateLimiter::default()
                },
            )
            .unwrap_err();
        assert!(e.to_string().contains("'falling'"), "{e}");
    }
    Ok(())
}

#[test]
fn a_lookup_table_interpolates_and_clamps() -> TestResult {
    let table = LookupTable {
        inputs: vec![-0.5, 0.0, 1.0],
        values: vec![2.0, 0.0, 4.0],
    };
    let r = run(table, vec![(sine(1.5, 1.0, 0.2), "u")], 1.0)??;
    check_samples(&r, &["u"], &|u| {
        let u = u[0].clamp(-0.5, 1.0);
        if u < 0.0 {
            -4.0 * u
        } else {
            4.0 * u
        }
    })?;
    let e = Model::new("m")
        .add(
            "b",
            LookupTable {
                inputs: vec![0.0, 1.0, 1.0],
                values: vec![0.0, 1.0, 2.0],
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'inputs[2]'"), "{e}");
    Ok(())
}

#[test]
fn periodic_sources_refuse_timings_they_cannot_repeat() {
    let pulse = |width: f64, period: f64, nperiod: i64| Pulse {
        width,
        period,
        nperiod,
        ..Pulse::default()
    };
    for (p, key) in [
        (pulse(0.0, 1.0, -1), "'width'"),
        (pulse(1.2, 1.0, -1), "'width'"),
        (pulse(0.5, 0.0, -1), "'period'"),
        (pulse(0.5, f64::INFINITY, -1), "'period'"),
        (pulse(0.5, 1.0, -2), "'nperiod'"),
    ] {
        let e = Model::new("m").add("b", p).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    let e = Model::new("m")
        .add(
            "b",
            Trapezoid {
                falling: -0.1,
                ..Trapezoid::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'falling'"), "{e}");
}

/// A time key (when a source starts, how long a ramp takes, a schedule's switching times)
/// that is not a finite number is refused, naming the key, before it reaches a table.
#[test]
fn sources_refuse_a_time_that_is_not_a_finite_number() {
    let nan = f64::NAN;
    let sources: [(Box<dyn Component>, &str); 7] = [
        (
            Box::new(Step {
                start: nan,
                ..Step::default()
            }),
            "'start'",
        ),
        (
            Box::new(Ramp {
                start: f64::INFINITY,
                ..Ramp::default()
            }),
            "'start'",
        ),
        (
            Box::new(Ramp {
                duration: nan,
                ..Ramp::default()
            }),
            "'duration'",
        ),
        (
            Box::new(Sine {
                start: nan,
                ..Sine::new(1.0, 1.0, 0.0)
            }),
            "'start'",
        ),
        (
            Box::new(BooleanSchedule {
                initial: false,
                times: vec![1.0, nan],
            }),
            "'times[1]'",
        ),
        (
            Box::new(Pulse {
                start: f64::NEG_INFINITY,
                ..Pulse::default()
            }),
            "'start'",
        ),
        (
            Box::new(TorqueStep {
                start: nan,
                ..TorqueStep::default()
            }),
            "'start'",
        ),
    ];
    for (source, key) in sources {
        let name = source.type_name();
        let e = Model::new("m").add("b", source).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains(key) && text.contains("finite"),
            "{name}: {text}"
        );
    }
}

#[test]
fn a_pulse_too_fast_for_the_resolution_of_time_stops_the_run_with_its_name() -> TestResult {
    // A nanosecond period is 1e17 periods at 1e8 s, where time resolves 15 ns.
    let mut m = Model::new("fast");
    m.add(
        "p",
        Pulse {
            period: 1e-9,
            ..Pulse::default()
        },
    )?;
    let sys = HybridSystem::new(m)?;
    let mut opts = SimOptions::until(1e8 + 1.0);
    opts.start = 1e8;
    let e = simulate(&sys, &opts).unwrap_err().to_string();
    assert!(
        e.contains("table 'p.shape'") && e.contains("resolution of time"),
        "{e}"
    );
    Ok(())
}
