//! Electrical components and DC machines against closed-form results, and their errors.

use std::error::Error;

use clutchwork_components::electrical::{
    Capacitor, CurrentSource, DcEeMachine, DcField, DcPmMachine, Ground, IdealSwitch, Inductor,
    Resistor, VoltageSource,
};
use clutchwork_components::rotational::{Inertia, TorqueSource};
use clutchwork_components::signals::{BooleanSchedule, Constant};
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{
    simulate, simulate_streaming, Method, Samples, SimError, SimOptions, SimResult,
};

type TestResult = Result<(), Box<dyn Error>>;

/// Adds a constant voltage source `src` (with its minus pin grounded) of `u` volts.
fn grounded_source(m: &mut Model, u: f64) -> Result<(), ModelError> {
    m.add("u", Constant { k: u })?;
    m.add("src", VoltageSource)?;
    m.add("ground", Ground)?;
    m.connect("u.y", "src.v")?;
    m.connect("src.n", "ground.p")
}

/// Closes the loop `src.p → parts[0] → parts[1] → … → src.n` through one-ports already added.
fn series(m: &mut Model, parts: &[&str]) -> Result<(), ModelError> {
    let mut from = "src.p".to_string();
    for name in parts {
        m.connect(&from, &format!("{name}.p"))?;
        from = format!("{name}.n");
    }
    m.connect(&from, "src.n")
}

fn run(m: Model, stop: f64, every: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop).every(every).tolerances(1e-9, 1e-11),
    )?)
}

fn col<'a>(res: &'a SimResult, name: &str) -> Result<&'a [f64], Box<dyn Error>> {
    res.column(name)
        .ok_or_else(|| format!("no column {name}").into())
}

#[test]
fn rl_step_current_rises_exponentially() -> TestResult {
    let (u, r, l) = (10.0, 2.0, 0.5);
    let mut m = Model::new("rl");
    grounded_source(&mut m, u)?;
    m.add("r", Resistor { r })?;
    m.add("l", Inductor { l, i0: 0.0 })?;
    series(&mut m, &["r", "l"])?;
    let res = run(m, 2.0, 0.05)?;
    let i = col(&res, "l.i")?;
    let v_l = col(&res, "l.v")?;
    for (k, &t) in res.time.iter().enumerate() {
        let exact = u / r * (1.0 - (-t * r / l).exp());
        assert!(
            (i[k] - exact).abs() < 1e-7 * u / r,
            "i({t}) = {} vs {exact}",
            i[k]
        );
        let v_exact = u * (-t * r / l).exp();
        assert!((v_l[k] - v_exact).abs() < 1e-6 * u, "v_L({t}) = {}", v_l[k]);
    }
    // The source delivers the current: it flows out of its plus pin.
    for (src, coil) in col(&res, "src.i")?.iter().zip(i) {
        assert_eq!(*src, -coil);
    }
    Ok(())
}

/// An RL circuit on a constant source with default run options, as a user would start.
fn stiff_rl(l: f64) -> Result<Result<SimResult, SimError>, Box<dyn Error>> {
    let mut m = Model::new("rl");
    grounded_source(&mut m, 10.0)?;
    m.add("r", Resistor { r: 2.0 })?;
    m.add("l", Inductor { l, i0: 0.0 })?;
    series(&mut m, &["r", "l"])?;
    let sys = HybridSystem::new(m)?;
    Ok(simulate(&sys, &SimOptions::until(1.0)))
}

#[test]
fn an_rl_circuit_that_bdf_fails_is_completed_by_esdirk34_with_a_warning() -> TestResult {
    // L/R = 5e-13 s: BDF gives up in its first steps ("step size is too small"); ESDIRK34,
    // which needs no history of steps, steps over the transient.
    let res = stiff_rl(1e-12)??;
    let i = col(&res, "l.i")?;
    assert!((i[i.len() - 1] - 5.0).abs() < 1e-9, "{}", i[i.len() - 1]);
    assert_eq!(res.warnings.len(), 1, "{:?}", res.warnings);
    let w = &res.warnings[0];
    assert!(
        w.starts_with("BDF failed at t = ")
            && w.contains("the fastest states: l.i of l (time constant 5e-13 s)")
            && w.contains("parameters out of scale: l.L = 1e-12 H")
            && w.contains("repeated once with ESDIRK34, which completed it"),
        "{w}"
    );
    // A run that BDF completes has nothing to warn of.
    assert!(stiff_rl(0.5)??.warnings.is_empty());
    Ok(())
}

#[test]
fn an_integrator_failure_names_the_fastest_state_and_the_parameter_out_of_scale() -> TestResult {
    // L/R = 5e-31 s: neither BDF nor ESDIRK34 can take a step.
    let e = stiff_rl(1e-30)?.unwrap_err();
    let d = e.diagnosis().ok_or("a diagnosis")?;
    let fastest = &d.fastest[0];
    assert_eq!(
        (fastest.state.as_str(), fastest.component.as_str()),
        ("l.i", "l")
    );
    assert!((fastest.time_constant - 5e-31).abs() < 1e-45, "{e}");
    assert_eq!(d.suspects, vec![("l.L".to_string(), 1e-30, "H")]);
    assert_eq!(d.tried, vec![Method::Bdf, Method::Esdirk34]);
    let text = e.to_string();
    assert!(
        text.contains("bdf and esdirk34 failed: try solver = \"tr_bdf2\" in [simulation]")
            && !text.contains("0.0000000"),
        "{text}"
    );
    Ok(())
}

/// The RL circuit of `stiff_rl`, run with `opts`.
fn rl_with(l: f64, opts: &SimOptions) -> Result<Result<SimResult, SimError>, Box<dyn Error>> {
    let mut m = Model::new("rl");
    grounded_source(&mut m, 10.0)?;
    m.add("r", Resistor { r: 2.0 })?;
    m.add("l", Inductor { l, i0: 0.0 })?;
    series(&mut m, &["r", "l"])?;
    let sys = HybridSystem::new(m)?;
    Ok(simulate(&sys, opts))
}

#[test]
fn a_run_given_a_one_step_method_that_fails_is_not_repeated() -> TestResult {
    // L/R = 5e-31 s: no method can take a step. Only a BDF run is repeated with ESDIRK34;
    // one the user gave ESDIRK34 or TR-BDF2 fails with that method alone, and says so.
    for (method, name) in [(Method::Esdirk34, "esdirk34"), (Method::TrBdf2, "tr_bdf2")] {
        let e = rl_with(1e-30, &SimOptions::until(1.0).method(method))?.unwrap_err();
        let d = e.diagnosis().ok_or("a diagnosis")?;
        assert_eq!(d.tried, vec![method], "{e}");
        let text = e.to_string();
        assert!(text.contains(&format!("{name} failed: try ")), "{text}");
    }
    Ok(())
}

/// A sink that keeps what a streaming run hands it.
#[derive(Default)]
struct Kept {
    time: Vec<f64>,
    rows: Vec<Vec<f64>>,
    restarts: usize,
}

impl Samples for Kept {
    fn sample(&mut self, t: f64, values: &[f64]) -> std::io::Result<()> {
        self.time.push(t);
        self.rows.push(values.to_vec());
        Ok(())
    }
    fn restart(&mut self) -> std::io::Result<()> {
        self.time.clear();
        self.rows.clear();
        self.restarts += 1;
        Ok(())
    }
}

#[test]
fn a_streamed_run_hands_over_the_samples_a_run_returns() -> TestResult {
    // L = 0.5 H: BDF completes the run. L = 1e-12 H: BDF fails, and the sink is told to
    // forget what it was given before ESDIRK34 runs again from the start.
    for (l, restarts) in [(0.5, 0), (1e-12, 1)] {
        let mut m = Model::new("rl");
        grounded_source(&mut m, 10.0)?;
        m.add("r", Resistor { r: 2.0 })?;
        m.add("l", Inductor { l, i0: 0.0 })?;
        series(&mut m, &["r", "l"])?;
        let sys = HybridSystem::new(m)?;
        let opts = SimOptions::until(1.0).every(0.1).record(&["l.i", "src.i"]);
        let whole = simulate(&sys, &opts)?;
        let mut kept = Kept::default();
        let streamed = simulate_streaming(&sys, &sys.model().param_values(), &opts, &mut kept)?;
        assert_eq!(kept.restarts, restarts, "L = {l}");
        assert!(streamed.time.is_empty() && streamed.columns.iter().all(Vec::is_empty));
        assert_eq!(streamed.variables, whole.variables);
        assert_eq!(streamed.warnings, whole.warnings);
        assert_eq!(streamed.warnings.len(), restarts, "{:?}", streamed.warnings);
        assert_eq!(streamed.events.len(), whole.events.len());
        assert_eq!(kept.time, whole.time, "L = {l}");
        for (k, row) in kept.rows.iter().enumerate() {
            let expected: Vec<f64> = whole.columns.iter().map(|c| c[k]).collect();
            assert_eq!(row, &expected, "L = {l}, t = {}", kept.time[k]);
        }
        let exact = 5.0 * (1.0 - (-2.0 / l).exp());
        assert!((kept.rows.last().ok_or("samples")?[0] - exact).abs() < 1e-5);
    }
    Ok(())
}

#[test]
fn rc_step_voltage_and_current() -> TestResult {
    let (u, r, c) = (5.0, 1e3, 1e-4);
    let tau = r * c;
    let mut m = Model::new("rc");
    grounded_source(&mut m, u)?;
    m.add("r", Resistor { r })?;
    m.add("c", Capacitor { c, v0: 0.0 })?;
    series(&mut m, &["r", "c"])?;
    let res = run(m, 5.0 * tau, tau / 10.0)?;
    let (v, i) = (col(&res, "c.v")?, col(&res, "c.i")?);
    for (k, &t) in res.time.iter().enumerate() {
        let decay = (-t / tau).exp();
        assert!(
            (v[k] - u * (1.0 - decay)).abs() < 1e-7 * u,
            "v({t}) = {}",
            v[k]
        );
        assert!(
            (i[k] - u / r * decay).abs() < 1e-6 * u / r,
            "i({t}) = {}",
            i[k]
        );
    }
    Ok(())
}

/// A capacitor charged to 5 V put across an ideal 12 V source: its start cannot hold, and
/// the run is refused saying so, with the voltage the source fixes. A capacitor started at
/// the source's voltage runs.
#[test]
fn a_capacitor_across_a_source_must_start_at_its_voltage() -> TestResult {
    let across = |v0: f64| -> Result<SimResult, Box<dyn Error>> {
        let mut m = Model::new("across");
        grounded_source(&mut m, 12.0)?;
        m.add("cap", Capacitor { c: 1.0, v0 })?;
        m.connect("src.p", "cap.p")?;
        m.connect("cap.n", "ground.p")?;
        run(m, 1.0, 0.5)
    };
    let text = across(5.0).err().ok_or("a start of 5 V ran")?.to_string();
    assert!(
        text.contains("'cap.v' starts at 5, but the equations tie it to 12"),
        "{text}"
    );
    assert_eq!(col(&across(12.0)?, "cap.v")?, [12.0; 3]);
    Ok(())
}

#[test]
fn capacitor_discharges_through_a_current_source() -> TestResult {
    // A constant current drawn from a charged capacitor: v(t) = v0 − I·t/C.
    let (v0, cap, current) = (12.0, 2e-3, 0.5);
    let mut m = Model::new("discharge");
    m.add("ground", Ground)?;
    m.add("c", Capacitor { c: cap, v0 })?;
    m.add("draw", Constant { k: current })?;
    m.add("load", CurrentSource)?;
    m.connect("draw.y", "load.i")?;
    m.connect("c.p", "load.p")?;
    m.connect("c.n", "load.n")?;
    m.connect("c.n", "ground.p")?;
    let res = run(m, 0.04, 0.01)?;
    for (k, &t) in res.time.iter().enumerate() {
        let exact = v0 - current * t / cap;
        assert!((col(&res, "c.v")?[k] - exact).abs() < 1e-9 * v0, "t = {t}");
        assert!((col(&res, "load.v")?[k] - exact).abs() < 1e-9 * v0);
    }
    Ok(())
}

#[test]
fn switch_closes_an_rl_circuit() -> TestResult {
    let (u, r, l, t_close) = (10.0, 2.0, 0.5, 0.1);
    let sw = IdealSwitch::default();
    let mut m = Model::new("switched");
    grounded_source(&mut m, u)?;
    m.add("cmd", BooleanSchedule::on_at(t_close))?;
    m.add("sw", sw.clone())?;
    m.add("r", Resistor { r })?;
    m.add("l", Inductor { l, i0: 0.0 })?;
    series(&mut m, &["sw", "r", "l"])?;
    m.connect("cmd.y", "sw.closed")?;
    let res = run(m, 1.0, 0.01)?;
    let i = col(&res, "l.i")?;
    // Open: i settles within microseconds at U/(R + 1/G_off).
    let i_open = u / (r + 1.0 / sw.g_off);
    let tau_closed = l / (r + sw.r_on);
    let i_closed = u / (r + sw.r_on);
    for (k, &t) in res.time.iter().enumerate() {
        let exact = if t < t_close || (t == t_close && res.time.get(k + 1) == Some(&t)) {
            i_open
        } else {
            i_closed + (i_open - i_closed) * (-(t - t_close) / tau_closed).exp()
        };
        if t > 1e-3 {
            assert!(
                (i[k] - exact).abs() < 1e-7 * i_closed,
                "i({t}) = {} vs {exact}",
                i[k]
            );
        }
    }
    // The switch voltage: U·(1/G_off)/(R + 1/G_off) open, R_on·i closed.
    let v_sw = res.value_at("sw.v", 1.0).ok_or("no sw.v")?;
    assert!((v_sw - sw.r_on * i[i.len() - 1]).abs() < 1e-12);
    Ok(())
}

/// ω(t) of a lossless-shaft PM machine started from rest by a voltage step `u`:
/// s² + (R/L)s + k²/(LJ) = 0 with real roots s1, s2 (overdamped), and i = J/k·dω/dt.
fn dc_step_response(u: f64, r: f64, l: f64, k: f64, j: f64, t: f64) -> (f64, f64) {
    let (b, c) = (r / l, k * k / (l * j));
    let disc = (b * b - 4.0 * c).sqrt();
    let (s1, s2) = ((-b + disc) / 2.0, (-b - disc) / 2.0);
    let (e1, e2) = ((s1 * t).exp(), (s2 * t).exp());
    let w = u / k * (1.0 + (s2 * e1 - s1 * e2) / (s1 - s2));
    let i = j / k * u / k * s1 * s2 * (e1 - e2) / (s1 - s2);
    (w, i)
}

#[test]
fn pm_machine_voltage_step_matches_the_second_order_response() -> TestResult {
    let machine = DcPmMachine {
        r_a: 1.0,
        l_a: 0.01,
        k: 0.5,
        j_r: 0.1,
        w0: 0.0,
        ..DcPmMachine::default()
    };
    let u = 24.0;
    let mut m = Model::new("pm_step");
    grounded_source(&mut m, u)?;
    m.add("motor", machine.clone())?;
    m.connect("src.p", "motor.p")?;
    m.connect("motor.n", "src.n")?;
    let res = run(m, 6.0, 0.05)?;
    let (w, i) = (col(&res, "motor.rotor.w")?, col(&res, "motor.la.i")?);
    let tau = col(&res, "motor.emf.tau")?;
    for (k, &t) in res.time.iter().enumerate() {
        let (we, ie) = dc_step_response(u, machine.r_a, machine.l_a, machine.k, machine.j_r, t);
        assert!(
            (w[k] - we).abs() < 1e-6 * u / machine.k,
            "w({t}) = {} vs {we}",
            w[k]
        );
        assert!(
            (i[k] - ie).abs() < 1e-6 * u / machine.r_a,
            "i({t}) = {} vs {ie}",
            i[k]
        );
        assert!((tau[k] - machine.k * i[k]).abs() < 1e-12);
    }
    // No load, no losses: it ends at u/k drawing no current (slow root −2.57/s: e^−15 left).
    assert!((w[w.len() - 1] - u / machine.k).abs() < 1e-5 * u / machine.k);
    assert!(i[i.len() - 1].abs() < 1e-5 * u / machine.r_a);
    Ok(())
}

/// Rated voltage on the armature, a load torque `tau_load` on the shaft (against +w).
fn loaded_machine(m: &mut Model, motor: impl Component, u: f64, tau_load: f64) -> TestResult {
    grounded_source(m, u)?;
    m.add("motor", motor)?;
    m.add("load_torque", Constant { k: -tau_load })?;
    m.add("load", TorqueSource)?;
    m.connect("src.p", "motor.p")?;
    m.connect("motor.n", "src.n")?;
    m.connect("load_torque.y", "load.tau")?;
    m.connect("load.flange", "motor.flange")?;
    Ok(())
}

#[test]
fn pm_machine_from_the_papers_rating_runs_at_rated_speed_under_rated_load() -> TestResult {
    // Table 1: 60 V, 56 A, 540 r/min, R_a = 0.05 Ω, J_e = 0.5 kg m² (L_a not given: 1 mH).
    let machine = DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5);
    let w_n = 540.0 * std::f64::consts::PI / 30.0;
    assert!((machine.k - 57.2 / w_n).abs() < 1e-15);
    assert!((machine.k - 1.011518).abs() < 1e-6);
    let mut m = Model::new("rated_pm");
    loaded_machine(&mut m, machine.clone(), 60.0, machine.k * 56.0)?;
    let res = run(m, 1.5, 0.5)?;
    let w = res.value_at("motor.rotor.w", 1.5).ok_or("no w")?;
    let i = res.value_at("motor.la.i", 1.5).ok_or("no i")?;
    // Eigenvalues −25 ± 35j /s: settled to ~e^−37 by 1.5 s.
    assert!((w - w_n).abs() < 1e-6 * w_n, "w = {w}, rated {w_n}");
    assert!((i - 56.0).abs() < 1e-6 * 56.0, "i = {i}");
    Ok(())
}

/// The rig's driving motor (Table 2) with a 10 H field winding (L_f is not given).
fn rig_motor() -> DcEeMachine {
    DcEeMachine::from_rating(
        110.0,
        35.0,
        750.0,
        0.412,
        5e-3,
        0.5,
        DcField {
            u_f: 220.0,
            i_f: 1.36,
            l_f: 10.0,
        },
    )
}

/// Adds a field supply `uf` (with its own ground) on the machine `motor`'s field pins.
fn field_supply(m: &mut Model, u_f: f64) -> TestResult {
    m.add("uf", Constant { k: u_f })?;
    m.add("field_src", VoltageSource)?;
    m.add("field_ground", Ground)?;
    m.connect("uf.y", "field_src.v")?;
    m.connect("field_src.p", "motor.fp")?;
    m.connect("motor.fn", "field_src.n")?;
    m.connect("field_src.n", "field_ground.p")?;
    Ok(())
}

#[test]
fn separately_excited_rig_motor_runs_at_rated_speed_under_rated_load() -> TestResult {
    let motor = rig_motor();
    assert!((motor.r_f - 220.0 / 1.36).abs() < 1e-12);
    let w_n = 750.0 * std::f64::consts::PI / 30.0;
    let k_rated = (110.0 - 35.0 * 0.412) / w_n;
    assert!((motor.k_f * 1.36 - k_rated).abs() < 1e-14);
    let mut m = Model::new("rated_se");
    loaded_machine(&mut m, motor, 110.0, k_rated * 35.0)?;
    field_supply(&mut m, 220.0)?;
    let res = run(m, 3.0, 0.5)?;
    let at_end = |n: &str| res.value_at(n, 3.0).ok_or(format!("no {n}"));
    assert!((at_end("motor.rotor.w")? - w_n).abs() < 1e-6 * w_n);
    assert!((at_end("motor.la.i")? - 35.0).abs() < 1e-6 * 35.0);
    // Excited from the start, the field stays at its rated current.
    for &i_f in col(&res, "motor.lf.i")? {
        assert!((i_f - 1.36).abs() < 1e-9, "i_f = {i_f}");
    }
    assert!((at_end("motor.airgap.psi")? - k_rated).abs() < 1e-9);
    Ok(())
}

#[test]
fn field_current_builds_up_with_the_field_time_constant() -> TestResult {
    let motor = DcEeMachine {
        i_f0: 0.0,
        ..rig_motor()
    };
    let tau_f = motor.l_f / motor.r_f;
    let mut m = Model::new("field");
    // Armature short-circuited through the source at 0 V: no torque while the field builds.
    loaded_machine(&mut m, motor, 0.0, 0.0)?;
    field_supply(&mut m, 220.0)?;
    let res = run(m, 5.0 * tau_f, tau_f / 4.0)?;
    for (k, &t) in res.time.iter().enumerate() {
        let exact = 1.36 * (1.0 - (-t / tau_f).exp());
        let i_f = col(&res, "motor.lf.i")?[k];
        assert!((i_f - exact).abs() < 1e-7, "i_f({t}) = {i_f} vs {exact}");
        assert!(col(&res, "motor.rotor.w")?[k].abs() < 1e-12);
    }
    Ok(())
}

fn expect_invalid(c: impl Component, component: &str, parameter: &str) {
    let mut m = Model::new("bad");
    match m.add(component, c) {
        Err(ModelError::InvalidParameter {
            component: c,
            parameter: p,
            ..
        }) => assert_eq!((c.as_str(), p.as_str()), (component, parameter)),
        other => panic!("expected an invalid {component}.{parameter}, got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    expect_invalid(Resistor { r: -1.0 }, "r", "R");
    expect_invalid(Resistor { r: 0.0 }, "r", "R");
    expect_invalid(Inductor { l: 0.0, i0: 0.0 }, "l", "L");
    expect_invalid(
        Inductor {
            l: 1.0,
            i0: f64::NAN,
        },
        "l",
        "i0",
    );
    expect_invalid(
        Capacitor {
            c: f64::INFINITY,
            v0: 0.0,
        },
        "c",
        "C",
    );
    expect_invalid(
        IdealSwitch {
            r_on: 1e-5,
            g_off: 0.0,
        },
        "sw",
        "G_off",
    );
    let pm = DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5);
    expect_invalid(
        DcPmMachine {
            k: 0.0,
            ..pm.clone()
        },
        "motor",
        "k",
    );
    expect_invalid(
        DcPmMachine {
            l_a: -1e-3,
            ..pm.clone()
        },
        "motor",
        "l_a",
    );
    expect_invalid(DcPmMachine { w0: f64::NAN, ..pm }, "motor", "w0");
    // A rating that gives no positive EMF constant: I_N·R_a above U_N, or zero speed.
    expect_invalid(
        DcPmMachine::from_rating(60.0, 56.0, 540.0, 2.0, 1e-3, 0.5),
        "motor",
        "k",
    );
    expect_invalid(
        DcPmMachine::from_rating(60.0, 56.0, 0.0, 0.05, 1e-3, 0.5),
        "motor",
        "k",
    );
    expect_invalid(
        DcEeMachine {
            r_f: -1.0,
            ..rig_motor()
        },
        "motor",
        "r_f",
    );
    let zero_field = DcField {
        u_f: 220.0,
        i_f: 0.0,
        l_f: 1.0,
    };
    expect_invalid(
        DcEeMachine::from_rating(110.0, 35.0, 750.0, 0.412, 5e-3, 0.5, zero_field),
        "motor",
        "r_f",
    );
}

#[test]
fn bad_wiring_is_named() -> TestResult {
    // A pin connected to a flange, named as the user wrote it (the machine exposes it as `p`).
    let mut m = Model::new("wiring");
    m.add(
        "motor",
        DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5),
    )?;
    m.add("body", Inertia::new(1.0))?;
    match m.connect("motor.p", "body.flange_a") {
        Err(ModelError::DomainMismatch { a, b, .. }) => {
            assert_eq!((a.as_str(), b.as_str()), ("motor.p", "body.flange_a"))
        }
        other => panic!("{other:?}"),
    }
    // A connector the machine does not have: the error lists the ones it has.
    match m.connect("motor.pin_ap", "body.flange_a") {
        Err(ModelError::UnknownConnector { available, .. }) => {
            assert_eq!(available, ["flange", "n", "p"])
        }
        other => panic!("{other:?}"),
    }

    // A circuit without ground: its potentials are free, found when the first mode is compiled.
    let mut m = Model::new("floating");
    m.add("u", Constant { k: 1.0 })?;
    m.add("src", VoltageSource)?;
    m.add("r", Resistor { r: 1.0 })?;
    m.connect("u.y", "src.v")?;
    m.connect("src.p", "r.p")?;
    m.connect("r.n", "src.n")?;
    let sys = HybridSystem::new(m)?;
    match simulate(&sys, &SimOptions::until(1.0)) {
        Err(SimError::Model {
            source: ModelError::UnderDetermined { unknowns, .. },
            ..
        }) => assert!(
            unknowns.iter().any(|u| u.contains("needs a Ground")),
            "{unknowns:?}"
        ),
        other => panic!(
            "expected the floating circuit to be rejected, got {:?}",
            other.err()
        ),
    }

    // A source whose voltage input is left open.
    let mut m = Model::new("open_input");
    m.add("src", VoltageSource)?;
    m.add("ground", Ground)?;
    m.connect("src.n", "ground.p")?;
    match HybridSystem::new(m) {
        Err(ModelError::UnconnectedInput { connector }) => assert_eq!(connector, "src.v"),
        other => panic!("{:?}", other.err()),
    }
    Ok(())
}

#[test]
fn a_voltage_step_across_a_capacitor_charges_it_at_once() -> TestResult {
    // An ideal source stepping across an ideal capacitor moves the charge C·Δu in an instant;
    // the parallel resistor then draws u/R.
    let mut m = Model::new("charge");
    m.add(
        "u",
        clutchwork_components::signals::Step {
            height: 4.0,
            offset: 1.0,
            start: 0.2,
        },
    )?;
    m.add("src", VoltageSource)?;
    m.add("ground", Ground)?;
    m.connect("u.y", "src.v")?;
    m.connect("src.n", "ground.p")?;
    m.add("cap", Capacitor { c: 0.5, v0: 1.0 })?;
    m.add("load", Resistor { r: 2.0 })?;
    series(&mut m, &["cap"])?;
    m.connect("src.p", "load.p")?;
    m.connect("load.n", "src.n")?;
    let res = run(m, 0.5, 0.1)?;
    assert!((res.value_at("cap.v", 0.1).ok_or("no cap.v")? - 1.0).abs() < 1e-12);
    assert!((res.value_at("cap.v", 0.5).ok_or("no cap.v")? - 5.0).abs() < 1e-12);
    let step = res
        .events
        .iter()
        .find(|e| (e.time - 0.2).abs() < 1e-12)
        .ok_or("no event at the step")?;
    let charge = step
        .impulses
        .iter()
        .map(|(_, q)| q.abs())
        .fold(0.0, f64::max);
    assert!(
        (charge - 0.5 * 4.0).abs() < 1e-9,
        "impulses {:?}",
        step.impulses
    );
    Ok(())
}

#[test]
fn a_machines_keys_name_its_parts_parameters() -> TestResult {
    let mut m = Model::new("keys");
    m.add("pm", DcPmMachine::default())?;
    m.add("se", DcEeMachine::default())?;
    for (key, part) in [
        ("pm.r_a", "pm.ra.R"),
        ("pm.l_a", "pm.la.L"),
        ("pm.k", "pm.emf.k"),
        ("pm.j_r", "pm.rotor.J"),
        ("pm.w0", "pm.rotor.w0"),
        ("se.r_f", "se.rf.R"),
        ("se.l_f", "se.lf.L"),
        ("se.k_f", "se.airgap.k_f"),
        ("se.i_f0", "se.lf.i0"),
    ] {
        assert_eq!(m.param_id(key)?, m.param_id(part)?, "{key}");
    }
    // Set through the key, the part's parameter changes.
    m.set_param("pm.k", 2.0)?;
    assert_eq!(m.params()[m.param_id("pm.emf.k")?.index()].value, 2.0);
    // A mistyped key finds the machine's key for the same part parameter, not the nearest
    // spelling (`pm.k`).
    match m.param_id("pm.J") {
        Err(ModelError::UnknownParameter { nearest, .. }) => {
            assert_eq!(nearest.as_deref(), Some("pm.j_r"))
        }
        other => panic!("{other:?}"),
    }
    Ok(())
}

#[test]
fn sensors_read_the_current_in_series_and_the_voltage_in_parallel_without_loading() {
    use clutchwork_components::electrical::{CurrentSensor, VoltageSensor};
    // 12 V across 3 Ω through a current sensor, a voltage sensor across the resistor.
    let mut m = Model::new("sensed");
    m.add("u", Constant { k: 12.0 }).unwrap();
    m.add("source", VoltageSource).unwrap();
    m.add("ammeter", CurrentSensor).unwrap();
    m.add("r", Resistor { r: 3.0 }).unwrap();
    m.add("voltmeter", VoltageSensor).unwrap();
    m.add("ground", Ground).unwrap();
    m.connect("u.y", "source.v").unwrap();
    m.connect("source.p", "ammeter.p").unwrap();
    m.connect("ammeter.n", "r.p").unwrap();
    m.connect("r.n", "source.n").unwrap();
    m.connect("source.n", "ground.p").unwrap();
    m.connect("voltmeter.p", "r.p").unwrap();
    m.connect("voltmeter.n", "r.n").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(0.1)).unwrap();
    assert_eq!(res.value_at("ammeter.i", 0.1), Some(4.0));
    assert_eq!(res.value_at("voltmeter.v", 0.1), Some(12.0));
    assert_eq!(
        res.value_at("r.i", 0.1),
        Some(4.0),
        "the sensors take no current"
    );
}
