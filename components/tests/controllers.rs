//! The limited PI and the idle-speed controller against closed-form and independent results.

use std::error::Error;
use std::f64::consts::PI as HALF_TURN;

use clutchwork_components::controllers::{IdleSpeedController, PI};
use clutchwork_components::electrical::{DcPmMachine, Ground, VoltageSource};
use clutchwork_components::rotational::{Damper, Fixed, Inertia, SpeedSensor, TorqueSource};
use clutchwork_components::signals::Constant;
use clutchwork_core::{Component, HybridSystem, Model, ModelError};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn Error>>;

fn run(m: Model, stop: f64, every: f64) -> Result<SimResult, Box<dyn Error>> {
    let sys = HybridSystem::new(m)?;
    Ok(simulate(
        &sys,
        &SimOptions::until(stop)
            .every(every)
            .tolerances(1e-10, 1e-12),
    )?)
}

fn col<'a>(res: &'a SimResult, name: &str) -> Result<&'a [f64], Box<dyn Error>> {
    res.column(name)
        .ok_or_else(|| format!("no column {name}").into())
}

/// A first-order plant, `J·dw/dt = y − d·w` (an inertia on a damper to ground, driven by the
/// torque `y`), under a PI holding `w_set`, with `ti = J/d` (pole-zero cancellation).
#[derive(Clone, Copy)]
struct Loop {
    j: f64,
    d: f64,
    kp: f64,
    w_set: f64,
    w0: f64,
    y_min: f64,
    y_max: f64,
}

impl Loop {
    /// The integral starts at `d·w0`, the torque that holds the initial speed.
    fn model(&self) -> Result<Model, ModelError> {
        let mut m = Model::new("pi_loop");
        m.add("setpoint", Constant { k: self.w_set })?;
        m.add(
            "pi",
            PI {
                kp: self.kp,
                ti: self.j / self.d,
                y_min: self.y_min,
                y_max: self.y_max,
                y0: self.d * self.w0,
            },
        )?;
        m.add("drive", TorqueSource)?;
        m.add("body", Inertia::spinning(self.j, self.w0))?;
        m.add(
            "damper",
            Damper {
                d: self.d,
                use_heat_port: false,
            },
        )?;
        m.add("ground", Fixed)?;
        m.add("sensor", SpeedSensor)?;
        m.connect("setpoint.y", "pi.u_s")?;
        m.connect("sensor.w", "pi.u_m")?;
        m.connect("pi.y", "drive.tau")?;
        m.connect("drive.flange", "body.flange_a")?;
        m.connect("ground.flange", "damper.flange_a")?;
        m.connect("damper.flange_b", "body.flange_b")?;
        m.connect("sensor.flange", "body.flange_b")?;
        Ok(m)
    }

    /// The speed at `t`. With `ti = J/d` and `x(0) = d·w0`, the integral and back-calculation
    /// keep `x = d·w` at all times, saturated or not. Unsaturated, `J·dw/dt = kp·(w_set − w)`:
    /// the error decays at the rate `kp/J`. Saturated at `y_lim`, `J·dw/dt = y_lim − d·w`,
    /// until `v = kp·(w_set − w) + d·w` reaches `y_lim` at `w1 = (kp·w_set − y_lim)/(kp − d)`;
    /// from there the error decays unsaturated (`v` moves monotonically to `d·w_set`).
    fn speed(&self, t: f64) -> f64 {
        let v0 = self.kp * (self.w_set - self.w0) + self.d * self.w0;
        let limit = if v0 > self.y_max {
            Some(self.y_max)
        } else if v0 < self.y_min {
            Some(self.y_min)
        } else {
            None
        };
        let (t1, w1) = match limit {
            None => (0.0, self.w0),
            Some(y_lim) => {
                let w_inf = y_lim / self.d;
                let w1 = (self.kp * self.w_set - y_lim) / (self.kp - self.d);
                let t1 = self.j / self.d * ((self.w0 - w_inf) / (w1 - w_inf)).ln();
                if t < t1 {
                    return w_inf + (self.w0 - w_inf) * (-self.d * t / self.j).exp();
                }
                (t1, w1)
            }
        };
        self.w_set - (self.w_set - w1) * (-self.kp * (t - t1) / self.j).exp()
    }

    /// Simulates and checks speed, output and integral against the closed form.
    fn check(&self, stop: f64) -> TestResult {
        let res = run(self.model()?, stop, 0.05)?;
        let (w, y, x) = (col(&res, "body.w")?, col(&res, "pi.y")?, col(&res, "pi.x")?);
        let rising = self.w_set >= self.w0;
        for (k, &t) in res.time.iter().enumerate() {
            let exact = self.speed(t);
            let scale = (self.w_set - self.w0).abs();
            assert!(
                (w[k] - exact).abs() < 1e-7 * scale,
                "w({t}) = {} vs {exact}",
                w[k]
            );
            let y_exact =
                (self.kp * (self.w_set - exact) + self.d * exact).clamp(self.y_min, self.y_max);
            assert!(
                (y[k] - y_exact).abs() < 1e-6 * self.kp * scale,
                "y({t}) = {}",
                y[k]
            );
            // Limits hold exactly; the integral does not wind up past them (x = d·w).
            assert!(
                y[k] >= self.y_min && y[k] <= self.y_max,
                "y({t}) = {}",
                y[k]
            );
            assert!(
                (x[k] - self.d * w[k]).abs() < 1e-7 * self.d * scale,
                "x({t}) = {}",
                x[k]
            );
            // The analytic response has no overshoot; neither has the simulation.
            let past = if rising {
                w[k] - self.w_set
            } else {
                self.w_set - w[k]
            };
            assert!(past < 1e-9 * scale, "overshoot {past} at {t}");
        }
        let w_end = w[w.len() - 1];
        assert!(
            (w_end - self.w_set).abs() < 1e-6 * self.w_set,
            "w_end = {w_end}"
        );
        Ok(())
    }
}

const PLANT: Loop = Loop {
    j: 2.0,
    d: 0.5,
    kp: 4.0,
    w_set: 10.0,
    w0: 0.0,
    y_min: -100.0,
    y_max: 100.0,
};

#[test]
fn pi_holds_a_set_point_on_a_first_order_plant() -> TestResult {
    // Unsaturated: w = w_set·(1 − e^(−kp·t/J)).
    PLANT.check(10.0)
}

#[test]
fn pi_saturated_at_the_upper_limit_recovers_without_windup() -> TestResult {
    // y would start at kp·w_set = 40; limited to 8, it saturates until w = 64/7 at
    // t = 4·ln(7/3) = 3.39 s, then the error decays at rate kp/J.
    Loop {
        y_max: 8.0,
        ..PLANT
    }
    .check(12.0)
}

#[test]
fn pi_saturated_at_the_lower_limit_recovers_without_windup() -> TestResult {
    // Spinning at 20 with a set-point of 10 and no braking torque allowed (y ≥ 0): it coasts
    // down on the damper to w = 80/7, then settles.
    Loop {
        w0: 20.0,
        y_min: 0.0,
        ..PLANT
    }
    .check(12.0)
}

/// The paper's Table 1 motor (L_a = 1 mH assumed) idling under the controller: returns the
/// result and the machine.
fn idle(
    u_max: f64,
    kp: f64,
    ti: f64,
    w_set: f64,
) -> Result<(SimResult, DcPmMachine), Box<dyn Error>> {
    let motor = DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5);
    let mut m = Model::new("idle");
    m.add(
        "idle",
        IdleSpeedController {
            w_set,
            kp,
            ti,
            u_max,
        },
    )?;
    m.add("src", VoltageSource)?;
    m.add("ground", Ground)?;
    m.add("motor", motor.clone())?;
    m.add("sensor", SpeedSensor)?;
    m.connect("idle.u", "src.v")?;
    m.connect("src.p", "motor.p")?;
    m.connect("motor.n", "src.n")?;
    m.connect("src.n", "ground.p")?;
    m.connect("sensor.flange", "motor.flange")?;
    m.connect("sensor.w", "idle.w")?;
    Ok((run(m, 1.5, 0.01)?, motor))
}

/// An independent fixed-step RK4 integration of the same loop, unsaturated:
/// `L·di/dt = u − R·i − k·w`, `J·dw/dt = k·i`, `dx/dt = kp·e/ti` with `u = kp·e + x`.
fn idle_rk4(motor: &DcPmMachine, kp: f64, ti: f64, w_set: f64, t_end: f64) -> (f64, f64) {
    let f = |s: [f64; 3]| {
        let [i, w, x] = s;
        let e = w_set - w;
        let u = kp * e + x;
        [
            (u - motor.r_a * i - motor.k * w) / motor.l_a,
            motor.k * i / motor.j_r,
            kp * e / ti,
        ]
    };
    let h = 1e-5;
    let steps = (t_end / h).round() as usize;
    let mut s = [0.0; 3];
    let add =
        |s: [f64; 3], k: [f64; 3], c: f64| [s[0] + c * k[0], s[1] + c * k[1], s[2] + c * k[2]];
    for _ in 0..steps {
        let k1 = f(s);
        let k2 = f(add(s, k1, h / 2.0));
        let k3 = f(add(s, k2, h / 2.0));
        let k4 = f(add(s, k3, h));
        for n in 0..3 {
            s[n] += h / 6.0 * (k1[n] + 2.0 * k2[n] + 2.0 * k3[n] + k4[n]);
        }
    }
    (s[1], kp * (w_set - s[1]) + s[2])
}

#[test]
fn idle_speed_controller_holds_the_motor_at_the_idle_speed() -> TestResult {
    // Idle at 30 r/min; ti = R·J/k² cancels the mechanical pole, kp gives ≈ 0.1 s.
    let w_set = 30.0 * HALF_TURN / 30.0;
    let probe = DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5);
    let ti = probe.r_a * probe.j_r / (probe.k * probe.k);
    let kp = ti * probe.k / 0.1;
    let (res, motor) = idle(60.0, kp, ti, w_set)?;
    let (w, u) = (col(&res, "motor.rotor.w")?, col(&res, "idle.u")?);
    for (k, &t) in res.time.iter().enumerate() {
        assert!((0.0..=60.0).contains(&u[k]), "u({t}) = {}", u[k]);
        if k % 10 == 0 && t > 0.0 {
            let (w_ref, u_ref) = idle_rk4(&motor, kp, ti, w_set, t);
            assert!(
                (w[k] - w_ref).abs() < 1e-6 * w_set,
                "w({t}) = {} vs {w_ref}",
                w[k]
            );
            assert!(
                (u[k] - u_ref).abs() < 1e-6 * motor.k * w_set,
                "u({t}) = {} vs {u_ref}",
                u[k]
            );
        }
    }
    // Idling without load: the speed is the set-point, the voltage k·w0 and the current 0.
    let end = |n: &str| res.value_at(n, 1.5).ok_or(format!("no {n}"));
    assert!((end("motor.rotor.w")? - w_set).abs() < 1e-6 * w_set);
    assert!((end("idle.u")? - motor.k * w_set).abs() < 1e-6 * motor.k * w_set);
    assert!(end("motor.la.i")?.abs() < 1e-5);
    Ok(())
}

#[test]
fn idle_speed_controller_respects_its_voltage_limit() -> TestResult {
    // 2 V cannot hold 30 r/min (it needs k·w0 = 3.18 V): the command saturates, the motor
    // settles at u_max/k, and the integral relaxes to the limit instead of winding up.
    let w_set = HALF_TURN;
    let probe = DcPmMachine::from_rating(60.0, 56.0, 540.0, 0.05, 1e-3, 0.5);
    let ti = probe.r_a * probe.j_r / (probe.k * probe.k);
    let kp = ti * probe.k / 0.1;
    let (res, motor) = idle(2.0, kp, ti, w_set)?;
    for (&u, &x) in col(&res, "idle.u")?.iter().zip(col(&res, "idle.x")?) {
        assert!((0.0..=2.0).contains(&u), "u = {u}");
        assert!(x <= 2.0 + 1e-12, "the integral wound up to {x}");
    }
    let w_end = res.value_at("motor.rotor.w", 1.5).ok_or("no w")?;
    assert!((w_end - 2.0 / motor.k).abs() < 1e-6, "w_end = {w_end}");
    Ok(())
}

fn expect_invalid(c: impl Component, parameter: &str) {
    let mut m = Model::new("bad");
    match m.add("x", c) {
        Err(
            ModelError::InvalidParameter {
                component,
                parameter: p,
                ..
            }
            | ModelError::RelationBroken {
                component,
                parameter: p,
                ..
            },
        ) => assert_eq!((component.as_str(), p.as_str()), ("x", parameter)),
        other => panic!("expected an invalid '{parameter}', got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_named() {
    let pi = PI {
        kp: 1.0,
        ti: 1.0,
        y_min: 0.0,
        y_max: 10.0,
        y0: 0.0,
    };
    expect_invalid(
        PI {
            kp: 0.0,
            ..pi.clone()
        },
        "kp",
    );
    expect_invalid(
        PI {
            ti: -1.0,
            ..pi.clone()
        },
        "ti",
    );
    expect_invalid(
        PI {
            y_min: 10.0,
            ..pi.clone()
        },
        "y_min",
    );
    expect_invalid(
        PI {
            y_max: f64::NAN,
            ..pi.clone()
        },
        "y_max",
    );
    expect_invalid(PI { y0: 11.0, ..pi }, "y0");
    let idle = IdleSpeedController {
        w_set: 3.0,
        kp: 1.0,
        ti: 0.1,
        u_max: 60.0,
    };
    expect_invalid(
        IdleSpeedController {
            u_max: 0.0,
            ..idle.clone()
        },
        "u_max",
    );
    expect_invalid(
        IdleSpeedController {
            w_set: -1.0,
            ..idle.clone()
        },
        "w_set",
    );
    expect_invalid(
        IdleSpeedController {
            kp: f64::NAN,
            ..idle
        },
        "kp",
    );
}

#[test]
fn drive_limits_grant_the_torque_within_the_constant_torque_and_power_envelope() {
    use clutchwork_components::controllers::DriveLimits;
    use clutchwork_components::signals::{Ramp, Sine};
    let (tau_max, p_max) = (200.0, 50e3);
    let mut m = Model::new("envelope");
    m.add("limits", DriveLimits { tau_max, p_max }).unwrap();
    m.add(
        "ask",
        Sine {
            amplitude: 300.0,
            frequency: 3.0,
            phase: 0.3,
            offset: 0.0,
            start: 0.0,
        },
    )
    .unwrap();
    // From standstill through the base speed (250 rad/s) to 1000 rad/s, then back below 0.
    m.add(
        "speed",
        Ramp {
            height: 1000.0,
            duration: 1.0,
            offset: -100.0,
            start: 0.0,
        },
    )
    .unwrap();
    m.connect("ask.y", "limits.tau_ref").unwrap();
    m.connect("speed.y", "limits.w").unwrap();
    let sys = HybridSystem::new(m).unwrap();
    let res = simulate(&sys, &SimOptions::until(1.0).every(1e-3)).unwrap();
    let col = |n: &str| res.column(n).unwrap();
    let (asked, w, tau) = (col("limits.tau_ref"), col("limits.w"), col("limits.tau"));
    let mut clipped = [false; 2];
    for k in 0..tau.len() {
        let limit = tau_max.min(p_max / w[k].abs());
        let want = asked[k].clamp(-limit, limit);
        assert!(
            (tau[k] - want).abs() <= 1e-9 * want.abs().max(1.0),
            "t = {}: {} vs {want}",
            res.time[k],
            tau[k]
        );
        clipped[usize::from(w[k].abs() > 250.0)] |= asked[k].abs() > limit;
    }
    assert_eq!(clipped, [true, true], "clipped in both regions");
    let e = Model::new("m")
        .add(
            "limits",
            DriveLimits {
                p_max: 0.0,
                ..DriveLimits::default()
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("'p_max'"), "{e}");
}
