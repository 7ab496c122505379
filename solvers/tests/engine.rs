//! The hybrid engine against closed-form results: a DC motor breaking away from static
//! friction (the paper's eq. 26), a bouncing ball, simultaneous guards, lock-up momentum.

use clutchwork_core::model::Check;
use clutchwork_core::{
    der, Component, Condition, Domain, Expr, HybridSystem, Model, ModelError, Scope,
};
use clutchwork_solvers::{
    simulate, EventKind, LinearSolver, Method, OutputGrid, SimError, SimOptions,
};

/// A DC motor on a shaft held by static friction: L di/dt = u − R i − K w,
/// J dw/dt = K i − T_k while sliding; w = 0 while stuck (|K i| ≤ T_s).
struct StictionMotor {
    u: f64,
    r: f64,
    l: f64,
    k: f64,
    j: f64,
    t_static: f64,
    t_kinetic: f64,
}

impl Component for StictionMotor {
    fn type_name(&self) -> &'static str {
        "StictionMotor"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let (u, r, l, k, j) = (self.u, self.r, self.l, self.k, self.j);
        let ts = s.param("T_s", self.t_static, "N.m", Check::NonNegative)?;
        let tk = s.param("T_k", self.t_kinetic, "N.m", Check::NonNegative)?;
        let i = s.var("i", "A")?;
        let w = s.var("w", "rad/s")?;
        let tf = s.var("tau_friction", "N.m")?;
        let mode = s.modes("mode", &["stuck", "sliding"], 0)?;
        s.eq(l * der(&i), u - r * &i - k * &w)?;
        s.eq(j * der(&w), k * &i - &tf)?;
        s.constraint_in(mode.is(&[0]), w.clone())?;
        s.eq_in(mode.is(&[1]), &tf, &tk)?;
        s.transition(mode, &[0], 1, Condition::gt(k * &i - &ts), "breakaway")?;
        s.energy(0.5 * j * &w * &w + 0.5 * l * &i * &i);
        Ok(())
    }
}

#[test]
fn stiction_breakaway_time_matches_eq_26() {
    let m = StictionMotor {
        u: 6.0,
        r: 0.05,
        l: 1e-3,
        k: 1.0115,
        j: 90.5,
        t_static: 88.3,
        t_kinetic: 29.4,
    };
    let tau_a = m.l / m.r;
    // The paper's eq. (26) with the logarithm's sign corrected: t_d = −τ_a ln(1 − T_s R/(u K)).
    let t_d = -tau_a * (1.0 - m.t_static * m.r / (m.u * m.k)).ln();
    let mut model = Model::new("stiction");
    model.add("drive", m).unwrap();
    let sys = HybridSystem::new(model).unwrap();
    let opts = SimOptions::until(0.2).tolerances(1e-12, 1e-12).every(0.01);
    let res = simulate(&sys, &opts).unwrap();
    let breakaway: Vec<_> = res
        .events
        .iter()
        .filter(|e| e.kind == EventKind::State)
        .collect();
    assert_eq!(breakaway.len(), 1, "{:#?}", res.events);
    let t = breakaway[0].time;
    assert!(
        ((t - t_d) / t_d).abs() < 1e-8,
        "breakaway at {t}, eq. (26) gives {t_d}"
    );
    assert_eq!(breakaway[0].transitions[0].to, "sliding");
    // Held still until then.
    let w = res.column("drive.w").unwrap();
    for (k, &tk) in res.time.iter().enumerate() {
        if tk < t {
            assert_eq!(w[k], 0.0);
        }
    }
    assert!(*w.last().unwrap() > 0.0);
}

/// A ball: der(h) = v, der(v) = −g; at impact (h falls through 0) v ← −e·v, or it comes to
/// rest (v = 0 on the floor) when the rebound speed would be below `v_rest`.
struct Ball {
    h0: f64,
    e: f64,
    v_rest: f64,
}

impl Component for Ball {
    fn type_name(&self) -> &'static str {
        "Ball"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let g = 9.81;
        let h = s.var_start("h", "m", self.h0)?;
        let v = s.var("v", "m/s")?;
        let f = s.var("f_floor", "N")?;
        let mode = s.modes("mode", &["flying", "resting"], 0)?;
        s.eq(der(&h), &v)?;
        s.eq(der(&v), &f - g)?;
        // Per unit mass.
        s.energy(0.5 * &v * &v + g * &h);
        s.eq_in(mode.is(&[0]), &f, 0.0)?;
        s.constraint_in(mode.is(&[1]), v.clone())?;
        // Declared first, so it wins when both could fire.
        s.transition(
            mode,
            &[0],
            1,
            Condition::falls(h.clone()).and(Condition::le(-self.e * &v - self.v_rest)),
            "comes to rest",
        )?;
        s.transition_with_reinit(
            mode,
            &[0],
            0,
            Condition::falls(h.clone()),
            vec![(v.clone(), -self.e * &v)],
            "bounce",
        )?;
        Ok(())
    }
}

fn ball(e: f64, v_rest: f64) -> HybridSystem {
    let mut m = Model::new("ball");
    m.add("ball", Ball { h0: 1.0, e, v_rest }).unwrap();
    HybridSystem::new(m).unwrap()
}

#[test]
fn bouncing_ball_impacts_match_the_closed_form() {
    let (g, e, h0) = (9.81f64, 0.8f64, 1.0f64);
    let sys = ball(e, 0.0);
    for method in [Method::Bdf, Method::Esdirk34] {
        let opts = SimOptions::until(3.7)
            .tolerances(1e-12, 1e-12)
            .method(method);
        let res = simulate(&sys, &opts).unwrap();
        let impacts: Vec<_> = res
            .events
            .iter()
            .filter(|e| e.kind == EventKind::State)
            .collect();
        assert!(impacts.len() >= 10, "{method:?}: {} impacts", impacts.len());
        let t1 = (2.0 * h0 / g).sqrt();
        let v1 = g * t1;
        for (n, ev) in impacts.iter().take(10).enumerate() {
            // t_n = t1 (1 + 2 e (1 − e^(n−1)) / (1 − e)); impact speed v1 e^(n−1).
            let n = n as i32;
            let t_exact = t1 * (1.0 + 2.0 * e * (1.0 - e.powi(n)) / (1.0 - e));
            assert!(
                ((ev.time - t_exact) / t_exact).abs() < 1e-9,
                "{method:?} impact {n}: {} vs {t_exact}",
                ev.time
            );
            let k = res.time.iter().position(|&t| t == ev.time).unwrap();
            let v_before = res.column("ball.v").unwrap()[k];
            let v_exact = -v1 * e.powi(n);
            assert!(
                ((v_before - v_exact) / v_exact).abs() < 1e-9,
                "{v_before} vs {v_exact}"
            );
            let v_after = res.column("ball.v").unwrap()[k + 1];
            assert!(((v_after + e * v_before) / v_before).abs() < 1e-14);
            // The re-initialisation dissipates (1 − e²) of the kinetic energy.
            let lost = 0.5 * (1.0 - e * e) * v_before * v_before;
            assert!(((ev.energy_lost - lost) / lost).abs() < 1e-12, "{ev:?}");
        }
    }
}

/// With the Zeno window widened to 50 ms, the accumulating bounces are too many in it: the
/// run stops near the accumulation point, naming the ball.
#[test]
fn bouncing_ball_accumulation_is_detected_and_named() {
    let (g, e, h0) = (9.81f64, 0.8f64, 1.0f64);
    let t_inf = (2.0 * h0 / g).sqrt() * (1.0 + e) / (1.0 - e);
    let sys = ball(e, 0.0);
    let mut opts = SimOptions::until(10.0).tolerances(1e-10, 1e-12);
    opts.zeno_window = 0.05;
    let err = simulate(&sys, &opts).unwrap_err();
    let SimError::Zeno {
        time, components, ..
    } = &err
    else {
        panic!("expected the accumulation to be detected, got {err}");
    };
    assert_eq!(components, &vec!["ball".to_string()]);
    assert!(
        *time < t_inf && *time > t_inf - 0.05,
        "{err} (t_inf = {t_inf})"
    );
}

/// Without a rest speed the bounces accumulate at `t∞ = √(2h₀/g)·(1 + e)/(1 − e)`: once a
/// bounce's rise is lost in the absolute tolerance (1e-12 m), the height is judged falling at
/// once and the ball comes to rest, within a few microseconds of `t∞` (what the bounces left
/// would have taken), having lost all its energy at the impacts.
#[test]
fn bouncing_ball_comes_to_rest_at_its_accumulation_point() {
    let (g, e, h0) = (9.81f64, 0.8f64, 1.0f64);
    let t_inf = (2.0 * h0 / g).sqrt() * (1.0 + e) / (1.0 - e);
    let res = simulate(
        &ball(e, 0.0),
        &SimOptions::until(10.0).tolerances(1e-12, 1e-12),
    )
    .unwrap();
    let rest = res
        .events
        .iter()
        .find(|ev| ev.transitions.iter().any(|t| t.to == "resting"))
        .expect("the ball comes to rest");
    assert!(
        rest.time < t_inf && t_inf - rest.time < 1e-6 * t_inf,
        "{} (t_inf = {t_inf})",
        rest.time
    );
    let ball = res.energy.component("ball").unwrap();
    assert!((ball.lost_at_events - g * h0).abs() < 1e-9, "{ball:?}");
    assert!(ball.stored_end.abs() < 1e-12, "{ball:?}");
}

#[test]
fn bouncing_ball_comes_to_rest_by_its_transition() {
    let (g, e, h0) = (9.81f64, 0.8f64, 1.0f64);
    let t_inf = (2.0 * h0 / g).sqrt() * (1.0 + e) / (1.0 - e);
    let sys = ball(e, 1e-3);
    let res = simulate(&sys, &SimOptions::until(6.0).tolerances(1e-10, 1e-12)).unwrap();
    let rest = res
        .events
        .iter()
        .find(|ev| ev.transitions.iter().any(|t| t.to == "resting"))
        .expect("the ball comes to rest");
    assert!(
        rest.time < t_inf && rest.time > 0.99 * t_inf,
        "{}",
        rest.time
    );
    assert_eq!(*res.column("ball.v").unwrap().last().unwrap(), 0.0);
    let h_end = *res.column("ball.h").unwrap().last().unwrap();
    assert!(h_end.abs() < 1e-6, "{h_end}");
    // Resting: the floor carries the weight.
    assert!((res.column("ball.f_floor").unwrap().last().unwrap() - g).abs() < 1e-12);
}

/// Two counters of time that cross their thresholds at the same instant, and one that
/// starts exactly at its threshold.
struct Clocks;

impl Component for Clocks {
    fn type_name(&self) -> &'static str {
        "Clocks"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let b = s.var_start("b", "1", 2.0)?;
        let c = s.var("c", "1")?;
        let ma = s.modes("ma", &["below", "above"], 0)?;
        let mb = s.modes("mb", &["below", "above"], 0)?;
        let mc = s.modes("mc", &["start", "left", "back"], 0)?;
        s.eq(der(&a), 1.0)?;
        s.eq(der(&b), 2.0)?;
        // c starts at 0 (its guard is zero at the start), rises, then falls back through 0.
        s.eq(der(&c), 1.0 - Expr::time())?;
        s.transition(ma, &[0], 1, Condition::rises(&a - 0.75), "a up")?;
        s.transition(mb, &[0], 1, Condition::rises(&b - 3.5), "b up")?;
        s.transition(mc, &[0], 2, Condition::falls(c.clone()), "c back")?;
        Ok(())
    }
}

#[test]
fn simultaneous_guards_fire_in_one_event_and_a_zero_start_still_fires() {
    let mut m = Model::new("clocks");
    m.add("clocks", Clocks).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(3.0).tolerances(1e-10, 1e-12)).unwrap();
    let states: Vec<_> = res
        .events
        .iter()
        .filter(|e| e.kind == EventKind::State)
        .collect();
    assert_eq!(states.len(), 2, "{states:#?}");
    // a = t and b = 2 + 2t cross 0.75 and 3.5 both at t = 0.75: one event, both handled,
    // in declaration order.
    assert!((states[0].time - 0.75).abs() < 1e-9);
    let names: Vec<&str> = states[0]
        .transitions
        .iter()
        .map(|t| t.transition.as_str())
        .collect();
    assert_eq!(names, ["a up", "b up"]);
    // c = t − t²/2 is zero at the start and falls back through zero at t = 2.
    assert!((states[1].time - 2.0).abs() < 1e-9, "{}", states[1].time);
    assert_eq!(states[1].transitions[0].transition, "c back");
}

/// An inertia with a clutch to a second inertia that locks at `t_lock`.
struct Inertia(f64, f64);

impl Component for Inertia {
    fn type_name(&self) -> &'static str {
        "Inertia"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let w = s.var_start("w", "rad/s", self.1)?;
        let a = s.port_on("flange_a", Domain::Rotational, &w)?;
        let b = s.port_on("flange_b", Domain::Rotational, &w)?;
        s.eq(self.0 * der(&w), a.tau() + b.tau())?;
        s.energy(0.5 * self.0 * &w * &w);
        Ok(())
    }
}

struct LockingClutch(f64);

impl Component for LockingClutch {
    fn type_name(&self) -> &'static str {
        "LockingClutch"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.flange("flange_a")?;
        let b = s.flange("flange_b")?;
        let mode = s.modes("mode", &["open", "locked"], 0)?;
        s.eq(a.tau() + b.tau(), 0.0)?;
        s.eq_in(mode.is(&[0]), b.tau().clone(), 0.0)?;
        s.constraint_in(mode.is(&[1]), b.w() - a.w())?;
        let cmd = s.time_table("command", vec![self.0, self.0], vec![0.0, 1.0])?;
        s.transition(mode, &[0], 1, Condition::gt(cmd - 0.5), "lock")?;
        Ok(())
    }
}

#[test]
fn lock_up_conserves_momentum_and_logs_the_energy_lost() {
    let (je, jv, w0) = (0.5, 90.0, 3.0);
    let mut m = Model::new("lockup");
    m.add("motor", Inertia(je, w0)).unwrap();
    m.add("clutch", LockingClutch(1.0)).unwrap();
    m.add("wheel", Inertia(jv, 0.0)).unwrap();
    m.connect("motor.flange_b", "clutch.flange_a").unwrap();
    m.connect("clutch.flange_b", "wheel.flange_a").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(2.0).every(0.1)).unwrap();
    let lock = res
        .events
        .iter()
        .find(|e| e.kind == EventKind::Time)
        .unwrap();
    assert_eq!(lock.time, 1.0);
    let lost = 0.5 * je * jv / (je + jv) * w0 * w0;
    assert!(((lock.energy_lost - lost) / lost).abs() < 1e-12, "{lock:?}");
    let w1 = je * w0 / (je + jv);
    let after = res.value_at("wheel.w", 1.5).unwrap();
    let momentum = je * res.value_at("motor.w", 1.5).unwrap() + jv * after;
    assert!(((momentum - je * w0) / (je * w0)).abs() < 1e-12);
    assert!(((after - w1) / w1).abs() < 1e-12);
    // Two rows at the event: before and after.
    let rows: Vec<usize> = (0..res.time.len())
        .filter(|&k| res.time[k] == 1.0)
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(res.column("wheel.w").unwrap()[rows[0]], 0.0);
}

#[test]
fn lock_up_of_badly_scaled_inertias_conserves_momentum() {
    // Nine decades between the inertias and a fast light one: the impulse problem's rows
    // differ by as much, and its convergence must be judged row by row.
    for (je, jv, w0) in [(1e-3, 1e6, 1e4), (1e6, 1e-3, 1e4), (1e-3, 1e6, 1e-6)] {
        let mut m = Model::new("lockup");
        m.add("motor", Inertia(je, w0)).unwrap();
        m.add("clutch", LockingClutch(1.0)).unwrap();
        m.add("wheel", Inertia(jv, 0.0)).unwrap();
        m.connect("motor.flange_b", "clutch.flange_a").unwrap();
        m.connect("clutch.flange_b", "wheel.flange_a").unwrap();
        let sys = HybridSystem::new(m).unwrap();
        let res = simulate(&sys, &SimOptions::until(1.5).every(0.5)).unwrap();
        let w1 = je * w0 / (je + jv);
        for name in ["motor.w", "wheel.w"] {
            let w = res.value_at(name, 1.5).unwrap();
            assert!(
                ((w - w1) / w1).abs() < 1e-12,
                "{je} {jv} {w0}: {name} = {w} vs {w1}"
            );
        }
    }
}

#[test]
fn options_are_checked() {
    let sys = ball(0.8, 0.0);
    let mut o = SimOptions::until(1.0);
    o.rtol = -1.0;
    assert!(matches!(simulate(&sys, &o), Err(SimError::Options(_))));
    let mut o = SimOptions::until(1.0);
    o.output = OutputGrid::Interval(0.0);
    assert!(matches!(simulate(&sys, &o), Err(SimError::Options(_))));
    let o = SimOptions::until(1.0).record(&["ball.hh"]);
    let e = simulate(&sys, &o).unwrap_err().to_string();
    assert!(e.contains("did you mean 'ball.h'"), "{e}");
    for times in [
        vec![0.5, 0.2],
        vec![0.2, 0.2],
        vec![0.1, f64::NAN],
        vec![f64::NAN],
    ] {
        let mut o = SimOptions::until(1.0);
        o.output = OutputGrid::Times(times.clone());
        let e = simulate(&sys, &o).unwrap_err().to_string();
        assert!(e.contains("output times"), "{times:?}: {e}");
    }
    let mut o = SimOptions::until(1.0);
    o.output = OutputGrid::Times(vec![0.25, 0.5]);
    let time = simulate(&sys, &o).unwrap().time;
    assert!(time.contains(&0.25) && time.contains(&0.5), "{time:?}");
}

#[test]
fn methods_and_linear_solvers_agree_on_the_breakaway() {
    let motor = || StictionMotor {
        u: 6.0,
        r: 0.05,
        l: 1e-3,
        k: 1.0115,
        j: 90.5,
        t_static: 88.3,
        t_kinetic: 29.4,
    };
    let mut model = Model::new("stiction");
    model.add("drive", motor()).unwrap();
    let sys = HybridSystem::new(model).unwrap();
    let base = SimOptions::until(1.0).tolerances(1e-9, 1e-10).every(0.1);
    let reference = simulate(&sys, &base).unwrap();
    let w_ref = reference.value_at("drive.w", 1.0).unwrap();
    for (method, solver) in [
        (Method::Esdirk34, LinearSolver::Dense),
        (Method::TrBdf2, LinearSolver::Dense),
        (Method::Bdf, LinearSolver::Sparse),
    ] {
        let mut opts = base.clone().method(method);
        opts.linear_solver = solver;
        let res = simulate(&sys, &opts).unwrap();
        let w = res.value_at("drive.w", 1.0).unwrap();
        assert!(
            ((w - w_ref) / w_ref).abs() < 1e-6,
            "{method:?}/{solver:?}: {w} vs {w_ref}"
        );
        let t_event = res
            .events
            .iter()
            .find(|e| e.kind == EventKind::State)
            .unwrap()
            .time;
        let t_ref = reference
            .events
            .iter()
            .find(|e| e.kind == EventKind::State)
            .unwrap()
            .time;
        assert!((t_event - t_ref).abs() < 1e-7, "{t_event} vs {t_ref}");
    }
}

#[test]
fn max_step_and_first_step_are_honoured() {
    let sys = ball(0.8, 0.0);
    let free = simulate(&sys, &SimOptions::until(0.4)).unwrap();
    let mut opts = SimOptions::until(0.4);
    opts.max_step = Some(0.002);
    let limited = simulate(&sys, &opts).unwrap();
    // Falling freely needs few steps; limited to 2 ms it needs at least 200.
    assert!(free.stats.steps < 100, "{:?}", free.stats);
    assert!(limited.stats.steps >= 200, "{:?}", limited.stats);
    let mut opts = SimOptions::until(0.4);
    opts.first_step = Some(1e-9);
    let tiny = simulate(&sys, &opts).unwrap();
    assert!(
        tiny.stats.steps > free.stats.steps,
        "{:?} vs {:?}",
        tiny.stats,
        free.stats
    );
}

#[test]
fn results_serialise_and_write_csv() {
    let sys = ball(0.8, 0.0);
    let res = simulate(
        &sys,
        &SimOptions::until(0.5)
            .every(0.25)
            .record(&["ball.h", "ball.v"]),
    )
    .unwrap();
    let mut csv = Vec::new();
    res.write_csv(&mut csv).unwrap();
    let text = String::from_utf8(csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "\"time\",\"ball.h\",\"ball.v\"");
    assert_eq!(lines[1], "0,1,0");
    // The impact at 0.4515 s appears as two rows: before and after.
    let impact: Vec<&&str> = lines.iter().filter(|l| l.starts_with("0.4515")).collect();
    assert_eq!(impact.len(), 2, "{text}");
    let json = serde_json::to_string(&res).unwrap();
    let back: clutchwork_solvers::SimResult = serde_json::from_str(&json).unwrap();
    assert_eq!(back, res);
}

/// A counter whose transition needs two conditions; only one of them ever holds.
struct HalfCondition;

impl Component for HalfCondition {
    fn type_name(&self) -> &'static str {
        "HalfCondition"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let m = s.modes("m", &["waiting", "done"], 0)?;
        s.eq(der(&a), 1.0)?;
        s.transition(
            m,
            &[0],
            1,
            Condition::rises(&a - 0.5).and(Condition::gt(&a - 100.0)),
            "never",
        )?;
        Ok(())
    }
}

#[test]
fn a_crossing_that_fires_nothing_is_not_an_event() {
    let mut m = Model::new("half");
    m.add("half", HalfCondition).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).every(0.25)).unwrap();
    assert_eq!(res.stats.state_events, 0, "{:#?}", res.events);
    assert_eq!(res.stats.restarts, 1);
    assert_eq!(res.time, [0.0, 0.25, 0.5, 0.75, 1.0]);
}

/// Counters whose guards meet the edge cases of zero-crossing detection: `a = t` against
/// thresholds 0.1·3 and 0.3 (one ulp apart), and `c = t²/2`, on zero with zero rate at the
/// start.
struct EdgeClocks;

impl Component for EdgeClocks {
    fn type_name(&self) -> &'static str {
        "EdgeClocks"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let c = s.var("c", "1")?;
        let m1 = s.modes("m1", &["below", "above"], 0)?;
        let m2 = s.modes("m2", &["below", "above"], 0)?;
        let m3 = s.modes("m3", &["rest", "moving"], 0)?;
        s.eq(der(&a), 1.0)?;
        s.eq(der(&c), Expr::time())?;
        s.transition(m1, &[0], 1, Condition::rises(&a - 0.1 * 3.0), "0.1·3")?;
        s.transition(m2, &[0], 1, Condition::rises(&a - 0.3), "0.3")?;
        s.transition(m3, &[0], 1, Condition::rises(c.clone()), "c leaves zero")?;
        Ok(())
    }
}

fn state_events(res: &clutchwork_solvers::SimResult) -> Vec<&clutchwork_solvers::EventRecord> {
    res.events
        .iter()
        .filter(|e| e.kind == EventKind::State)
        .collect()
}

#[test]
fn guards_crossing_ulps_apart_are_one_event_and_a_resting_guard_fires_when_it_moves() {
    let mut m = Model::new("edges");
    m.add("clocks", EdgeClocks).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0)).unwrap();
    let events = state_events(&res);
    assert_eq!(events.len(), 2, "{events:#?}");
    // c = t²/2 starts on zero without moving and is positive for every t > 0.
    assert!(events[0].time < 1e-6, "{}", events[0].time);
    assert_eq!(events[0].transitions[0].transition, "c leaves zero");
    assert!((events[1].time - 0.3).abs() < 1e-12);
    let names: Vec<&str> = events[1]
        .transitions
        .iter()
        .map(|t| t.transition.as_str())
        .collect();
    assert_eq!(names, ["0.1·3", "0.3"]);
}

/// `x = (t − 1)²` (from `x' = 2(t − 1)`, `x(0) = 1`) and a guard on `x` rising through 1/4:
/// `x` starts above it, falls below it at `t = 1/2` (not the guard's direction) and rises
/// through it at `t = 3/2`, all in one continuous phase.
struct Parabola;

impl Component for Parabola {
    fn type_name(&self) -> &'static str {
        "Parabola"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var_start("x", "1", 1.0)?;
        let m = s.modes("m", &["waiting", "risen"], 0)?;
        s.eq(der(&x), 2.0 * (Expr::time() - 1.0))?;
        s.transition(m, &[0], 1, Condition::rises(&x - 0.25), "rises")?;
        Ok(())
    }
}

#[test]
fn a_guard_that_starts_past_its_crossing_fires_when_it_comes_back() {
    let mut m = Model::new("parabola");
    m.add("p", Parabola).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(2.0).tolerances(1e-10, 1e-12)).unwrap();
    let events = state_events(&res);
    assert_eq!(events.len(), 1, "{events:#?}");
    assert!((events[0].time - 1.5).abs() < 1e-9, "{events:#?}");
    assert_eq!(events[0].transitions[0].to, "risen");
}

/// A counter `a = t` and two thresholds it rises through.
struct TwoThresholds(f64, f64);

impl Component for TwoThresholds {
    fn type_name(&self) -> &'static str {
        "TwoThresholds"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let m1 = s.modes("m1", &["below", "above"], 0)?;
        let m2 = s.modes("m2", &["below", "above"], 0)?;
        s.eq(der(&a), 1.0)?;
        s.transition(m1, &[0], 1, Condition::rises(&a - self.0), "first")?;
        s.transition(m2, &[0], 1, Condition::rises(&a - self.1), "second")?;
        Ok(())
    }
}

/// The state events of a counter through `thresholds`, in steps of half a second (the
/// counter's integration is exact in any step).
fn threshold_events(thresholds: TwoThresholds) -> Vec<clutchwork_solvers::EventRecord> {
    let mut m = Model::new("thresholds");
    m.add("clocks", thresholds).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let mut opts = SimOptions::until(4.0);
    opts.first_step = Some(0.5);
    let res = simulate(&sys, &opts).unwrap();
    state_events(&res).into_iter().cloned().collect()
}

#[test]
fn guards_crossing_in_one_step_at_different_times_are_separate_events() {
    let events = threshold_events(TwoThresholds(0.3, 0.4));
    assert_eq!(events.len(), 2, "{events:#?}");
    for (event, at) in events.iter().zip([0.3, 0.4]) {
        assert!((event.time - at).abs() < 1e-12, "{events:#?}");
        assert_eq!(event.transitions.len(), 1, "{events:#?}");
    }
}

/// What counts as simultaneous scales with the time: at 3 s, thresholds 32 ulps apart
/// (1.4e-14 s, a third of the window `64·ε·3 s`) are crossed in one event.
#[test]
fn guards_crossing_ulps_apart_late_in_a_run_are_one_event() {
    let ulp = 2.0 * f64::EPSILON;
    let events = threshold_events(TwoThresholds(3.0, 3.0 + 32.0 * ulp));
    assert_eq!(events.len(), 1, "{events:#?}");
    assert_eq!(events[0].transitions.len(), 2, "{events:#?}");
    assert!((events[0].time - 3.0).abs() < 1e-12, "{events:#?}");
}

#[test]
fn a_guard_exactly_on_zero_at_a_step_end_fires_just_after() {
    // With steps of 0.25, a = t lands exactly on the threshold 0.5 at a step's end, and only
    // the next step shows it across.
    let mut m = Model::new("half");
    m.add("half", HalfCondition).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let mut opts = SimOptions::until(1.0);
    opts.max_step = Some(0.25);
    let res = simulate(&sys, &opts).unwrap();
    assert_eq!(res.stats.state_events, 0, "{:#?}", res.events);
    let mut m = Model::new("clocks");
    m.add("clocks", Clocks).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let mut opts = SimOptions::until(1.0);
    opts.max_step = Some(0.25);
    let res = simulate(&sys, &opts).unwrap();
    let events = state_events(&res);
    assert_eq!(events.len(), 1, "{events:#?}");
    assert!((events[0].time - 0.75).abs() < 1e-12, "{}", events[0].time);
}

#[test]
fn max_step_chunks_end_on_the_stop_without_a_sliver() {
    // A linear counter is integrated exactly in one step per chunk: no step is longer than
    // `max_step` (so at least one per chunk, the last remainder included), and round-off in
    // the chunk ends must not add a sliver of a step before the stop.
    let mut m = Model::new("half");
    m.add("half", HalfCondition).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let cases = [
        (0.1, 10),
        (1.0 / 6.0, 6),
        (0.25, 4),
        (0.3, 4),
        (0.7, 2),
        (1.0 / 1024.0, 1024),
    ];
    for method in [Method::Bdf, Method::Esdirk34, Method::TrBdf2] {
        for (h, chunks) in cases {
            let mut opts = SimOptions::until(1.0);
            opts.output = OutputGrid::EventsOnly;
            opts.max_step = Some(h);
            opts.first_step = Some(h);
            opts.method = method;
            let res = simulate(&sys, &opts).unwrap();
            assert_eq!(res.time, [0.0, 1.0]);
            assert_eq!(
                res.stats.steps, chunks,
                "{method:?}, h = {h}: {:?}",
                res.stats
            );
        }
    }
}

/// Two counters that trade values when `a` reaches 1: simultaneous re-initialisations.
struct Swap;

impl Component for Swap {
    fn type_name(&self) -> &'static str {
        "Swap"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let a = s.var("a", "1")?;
        let b = s.var_start("b", "1", 5.0)?;
        let ma = s.modes("ma", &["before", "after"], 0)?;
        let mb = s.modes("mb", &["before", "after"], 0)?;
        s.eq(der(&a), 1.0)?;
        s.eq(der(&b), 0.0)?;
        let at_one = || Condition::rises(&a - 1.0);
        s.transition_with_reinit(
            ma,
            &[0],
            1,
            at_one(),
            vec![(a.clone(), b.clone())],
            "a <- b",
        )?;
        s.transition_with_reinit(
            mb,
            &[0],
            1,
            at_one(),
            vec![(b.clone(), a.clone())],
            "b <- a",
        )?;
        Ok(())
    }
}

#[test]
fn simultaneous_reinitialisations_read_the_values_before_the_event() {
    let mut m = Model::new("swap");
    m.add("swap", Swap).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.5).tolerances(1e-12, 1e-12)).unwrap();
    assert_eq!(state_events(&res)[0].transitions.len(), 2);
    let (a, b) = (
        res.value_at("swap.a", 1.5).unwrap(),
        res.value_at("swap.b", 1.5).unwrap(),
    );
    assert!(
        (a - 5.5).abs() < 1e-9 && (b - 1.0).abs() < 1e-9,
        "a = {a}, b = {b}"
    );
}

/// `x = (t − 1/2)(t − 1)` (from `x' = 2t − 3/2`, `x(0) = 1/2`): it falls through zero at
/// `t = 1/2` (`high` → `low`) and rises through it at `t = 1` (`low` → `risen`).
struct ThroughZeroTwice;

impl Component for ThroughZeroTwice {
    fn type_name(&self) -> &'static str {
        "ThroughZeroTwice"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var_start("x", "1", 0.5)?;
        s.eq(der(&x), 2.0 * Expr::time() - 1.5)?;
        let mode = s.modes("mode", &["high", "low", "risen"], 0)?;
        s.transition(mode, &[0], 1, Condition::lt(&x), "falls")?;
        s.transition(mode, &[1], 2, Condition::gt(x), "rises")
    }
}

#[test]
fn a_phase_that_starts_a_rounding_away_from_zero_takes_a_step() {
    // At tolerances near the state's size, the state at the second crossing is a rounding
    // away from zero, and diffsol's first-step estimate (the state's size over its rate)
    // was below the resolution of time there: every method failed with "step size is too
    // small" before its first step. The step is now raised to one time can resolve.
    let mut m = Model::new("twice");
    m.add("p", ThroughZeroTwice).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    for method in [Method::Bdf, Method::Esdirk34, Method::TrBdf2] {
        let opts = SimOptions::until(2.0)
            .every(0.1)
            .tolerances(1e-10, 1e-12)
            .method(method);
        let res = simulate(&sys, &opts).unwrap_or_else(|e| panic!("{method:?}: {e}"));
        let events = state_events(&res);
        let times: Vec<f64> = events.iter().map(|e| e.time).collect();
        assert_eq!(times.len(), 2, "{method:?}: {times:?}");
        assert!(
            (times[0] - 0.5).abs() < 1e-9 && (times[1] - 1.0).abs() < 1e-9,
            "{times:?}"
        );
        let x = res.value_at("p.x", 2.0).unwrap();
        assert!((x - 1.5).abs() < 1e-8, "{method:?}: x(2) = {x}");
    }
}

/// `x' + x'³ = 2`: a derivative that appears nonlinearly, solved by Newton's method for
/// `x' = 1` at every step.
struct CubicRate;

impl Component for CubicRate {
    fn type_name(&self) -> &'static str {
        "CubicRate"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var("x", "1")?;
        let v = der(&x);
        s.eq(&v + &v * &v * &v, 2.0)?;
        Ok(())
    }
}

#[test]
fn a_derivative_in_a_nonlinear_equation_is_solved_for() {
    let mut m = Model::new("cubic");
    m.add("c", CubicRate).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(2.0).every(0.5)).unwrap();
    for (t, x) in res.time.iter().zip(res.column("c.x").unwrap()) {
        assert!((x - t).abs() < 1e-9, "x({t}) = {x}");
    }
}

/// `x' = t` (so `x = t²/2`) and `y = x²`, with guards on the rates of both: `x' = t` rises
/// through 1/4 at `t = 1/4`, and the algebraic `y' = 2·x·x' = t³` through 1/8 at `t = 1/2`.
struct Rates;

impl Component for Rates {
    fn type_name(&self) -> &'static str {
        "Rates"
    }
    fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
        let x = s.var("x", "1")?;
        let y = s.var("y", "1")?;
        s.eq(der(&x), Expr::time())?;
        s.eq(&y, &x * &x)?;
        let mx = s.modes("mx", &["slow", "fast"], 0)?;
        let my = s.modes("my", &["slow", "fast"], 0)?;
        s.transition(mx, &[0], 1, Condition::rises(der(&x) - 0.25), "x speeds up")?;
        s.transition(
            my,
            &[0],
            1,
            Condition::rises(der(&y) - 0.125),
            "y speeds up",
        )?;
        Ok(())
    }
}

#[test]
fn guards_on_rates_fire_where_the_rates_cross() {
    let mut m = Model::new("rates");
    m.add("r", Rates).unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).tolerances(1e-10, 1e-12)).unwrap();
    let events = state_events(&res);
    assert_eq!(events.len(), 2, "{events:#?}");
    for (event, (at, name)) in events
        .iter()
        .zip([(0.25, "x speeds up"), (0.5, "y speeds up")])
    {
        assert!((event.time - at).abs() < 1e-8, "{events:#?}");
        assert_eq!(event.transitions[0].transition, name, "{events:#?}");
    }
}
