//! Rotational sensors and the signal blocks Gain, Add and Limiter, each in a small simulated
//! model, against closed-form results.

use clutchwork_components::rotational::{
    AngleSensor, Fixed, Inertia, PowerSensor, SpeedSensor, Spring, TorqueSensor, TorqueSource,
};
use clutchwork_components::signals::{Add, Constant, Gain, Limiter, Ramp, Sine};
use clutchwork_core::{HybridSystem, Model};
use clutchwork_solvers::{simulate, SimOptions, SimResult};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn col<'a>(res: &'a SimResult, name: &str) -> Result<&'a [f64], String> {
    res.column(name)
        .ok_or_else(|| format!("no column {name} in {:?}", res.variables))
}

/// Tight tolerances, so that the integration error (~1e-9 relative) stays well below the
/// tolerances the checks use (1e-7 relative).
fn run(m: Model, stop: f64, interval: f64) -> Result<SimResult, Box<dyn std::error::Error>> {
    let sys = HybridSystem::new(m)?;
    let opts = SimOptions::until(stop)
        .every(interval)
        .tolerances(1e-10, 1e-12);
    Ok(simulate(&sys, &opts)?)
}

/// A constant torque `tau` drives an inertia `J` spinning at `w0` through a torque sensor
/// and a power sensor in series; a speed sensor and an angle sensor (starting at its own
/// `phi0`) sit on the body's free flange. Closed form: `w = w0 + tau·t/J`,
/// `phi = phi0 + w0·t + tau·t²/(2J)`, the transmitted torque is `tau` and the power `tau·w`.
#[test]
fn sensors_on_a_uniformly_accelerated_inertia() -> TestResult {
    let (tau, j, w0, phi0) = (3.0, 2.0, -1.5, 0.25);
    let mut m = Model::new("sensors");
    m.add("torque", Constant { k: tau })?;
    m.add("drive", TorqueSource)?;
    m.add("ts", TorqueSensor)?;
    m.add("ps", PowerSensor)?;
    m.add("body", Inertia::spinning(j, w0))?;
    m.add("speed", SpeedSensor)?;
    m.add("angle", AngleSensor { phi0 })?;
    m.connect("torque.y", "drive.tau")?;
    m.connect("drive.flange", "ts.flange_a")?;
    m.connect("ts.flange_b", "ps.flange_a")?;
    m.connect("ps.flange_b", "body.flange_a")?;
    m.connect("body.flange_b", "speed.flange")?;
    m.connect("body.flange_b", "angle.flange")?;
    let res = run(m, 2.0, 0.1)?;
    let (w, phi) = (col(&res, "speed.w")?, col(&res, "angle.phi")?);
    let (ts, ps) = (col(&res, "ts.tau")?, col(&res, "ps.power")?);
    let body_phi = col(&res, "body.phi")?;
    for (k, &t) in res.time.iter().enumerate() {
        let w_exact = w0 + tau * t / j;
        let phi_exact = phi0 + w0 * t + tau * t * t / (2.0 * j);
        assert!((w[k] - w_exact).abs() < 1e-7, "w({t}) = {}", w[k]);
        assert!((phi[k] - phi_exact).abs() < 1e-7, "phi({t}) = {}", phi[k]);
        // The sensor integrates from its own phi0, not from the body's (which starts at 0).
        assert!(
            (phi[k] - body_phi[k] - phi0).abs() < 1e-7,
            "phi({t}) − body.phi = {}",
            phi[k] - body_phi[k]
        );
        assert!((ts[k] - tau).abs() < 1e-9, "tau({t}) = {}", ts[k]);
        // w changes sign at t = 1 s: the power is negative (the body brakes) before.
        assert!(
            (ps[k] - tau * w_exact).abs() < 1e-7,
            "power({t}) = {} vs {}",
            ps[k],
            tau * w_exact
        );
    }
    assert!(ps[0] < 0.0 && ps[ps.len() - 1] > 0.0);
    Ok(())
}

/// An inertia `J` spinning at `w0` against a spring `c` to a fixed support, through a torque
/// and a power sensor: `w = w0·cos(ωt)`, `ω = √(c/J)`, so the torque the body gives the
/// sensor at `flange_a` is `−J·dw/dt = J·w0·ω·sin(ωt)`, and the power it passes to the
/// spring is `−d/dt(½·J·w²) = J·w0²·ω·sin(ωt)·cos(ωt)`. Mounted the other way round the
/// torque sensor reads the opposite sign.
#[test]
fn torque_and_power_sensors_on_an_oscillator() -> TestResult {
    let (j, c, w0, phi0): (f64, f64, f64, f64) = (2.0, 50.0, 3.0, -0.4);
    let omega = (c / j).sqrt();
    let mut m = Model::new("oscillator");
    m.add("body", Inertia::spinning(j, w0))?;
    m.add("ts", TorqueSensor)?;
    m.add("reversed", TorqueSensor)?;
    m.add("ps", PowerSensor)?;
    m.add(
        "spring",
        Spring {
            c,
            ..Spring::default()
        },
    )?;
    m.add("ground", Fixed)?;
    m.add("speed", SpeedSensor)?;
    m.add("angle", AngleSensor { phi0 })?;
    m.connect("body.flange_b", "ts.flange_a")?;
    m.connect("ts.flange_b", "reversed.flange_b")?;
    m.connect("reversed.flange_a", "ps.flange_a")?;
    m.connect("ps.flange_b", "spring.flange_a")?;
    m.connect("spring.flange_b", "ground.flange")?;
    m.connect("body.flange_a", "speed.flange")?;
    m.connect("body.flange_a", "angle.flange")?;
    // Two and a half periods (T = 2π/5 ≈ 1.26 s).
    let res = run(m, 3.0, 0.05)?;
    let (w, phi) = (col(&res, "speed.w")?, col(&res, "angle.phi")?);
    let (ts, rev, ps) = (
        col(&res, "ts.tau")?,
        col(&res, "reversed.tau")?,
        col(&res, "ps.power")?,
    );
    let torque_scale = j * w0 * omega; // 30 N·m
    let power_scale = j * w0 * w0 * omega; // 90 W
    for (k, &t) in res.time.iter().enumerate() {
        let (s, co) = (omega * t).sin_cos();
        assert!((w[k] - w0 * co).abs() < 1e-6 * w0, "w({t}) = {}", w[k]);
        let phi_exact = phi0 + w0 / omega * s;
        assert!(
            (phi[k] - phi_exact).abs() < 1e-6 * w0,
            "phi({t}) = {}",
            phi[k]
        );
        let tau_exact = j * w0 * omega * s;
        assert!(
            (ts[k] - tau_exact).abs() < 1e-6 * torque_scale,
            "tau({t}) = {} vs {tau_exact}",
            ts[k]
        );
        assert!(
            (rev[k] + tau_exact).abs() < 1e-6 * torque_scale,
            "reversed tau({t}) = {}",
            rev[k]
        );
        let power_exact = j * w0 * w0 * omega * s * co;
        assert!(
            (ps[k] - power_exact).abs() < 1e-6 * power_scale,
            "power({t}) = {} vs {power_exact}",
            ps[k]
        );
    }
    Ok(())
}

/// `gain.y = k·u`, `add.y = k1·gain.y + k2·c` for a sine `u = A·sin(2πft)`, driving an
/// inertia `J` from rest: `w = (k1·k·A·(1 − cos(2πft))/(2πf) + k2·c·t)/J`.
#[test]
fn gain_and_add_scale_and_sum_their_inputs() -> TestResult {
    let (a, f, k, c, k1, k2, j) = (2.0, 0.5, -1.5, 0.8, 2.0, -3.0, 4.0);
    let mut m = Model::new("blocks");
    m.add("wave", Sine::new(a, f, 0.0))?;
    m.add("gain", Gain { k })?;
    m.add("bias", Constant { k: c })?;
    m.add("sum", Add { k1, k2 })?;
    m.add("drive", TorqueSource)?;
    m.add("body", Inertia::new(j))?;
    m.connect("wave.y", "gain.u")?;
    m.connect("gain.y", "sum.u1")?;
    m.connect("bias.y", "sum.u2")?;
    m.connect("sum.y", "drive.tau")?;
    m.connect("drive.flange", "body.flange_a")?;
    let res = run(m, 3.0, 0.05)?;
    let (gy, sy, w) = (
        col(&res, "gain.y")?,
        col(&res, "sum.y")?,
        col(&res, "body.w")?,
    );
    let two_pi_f = 2.0 * std::f64::consts::PI * f;
    for (kk, &t) in res.time.iter().enumerate() {
        let u = a * (two_pi_f * t).sin();
        assert!((gy[kk] - k * u).abs() < 1e-12, "gain.y({t}) = {}", gy[kk]);
        let y = k1 * k * u + k2 * c;
        assert!((sy[kk] - y).abs() < 1e-12, "sum.y({t}) = {}", sy[kk]);
        let w_exact = (k1 * k * a * (1.0 - (two_pi_f * t).cos()) / two_pi_f + k2 * c * t) / j;
        assert!(
            (w[kk] - w_exact).abs() < 1e-7,
            "w({t}) = {} vs {w_exact}",
            w[kk]
        );
    }
    Ok(())
}

/// A ramp `u = u0 + s·t` limited to `[lo, hi]`, driving an inertia `J` from rest.
struct LimitedRamp {
    u0: f64,
    slope: f64,
    duration: f64,
    lo: f64,
    hi: f64,
    j: f64,
}

impl LimitedRamp {
    fn input(&self, t: f64) -> f64 {
        self.u0 + self.slope * t.clamp(0.0, self.duration)
    }

    /// When the input reaches `lo` and `hi` (a rising ramp from below `lo` to above `hi`).
    fn crossings(&self) -> (f64, f64) {
        (
            (self.lo - self.u0) / self.slope,
            (self.hi - self.u0) / self.slope,
        )
    }

    /// `∫₀ᵗ clamp(u, lo, hi) dt`, piecewise (the ramp's end lies after the upper crossing).
    fn integral(&self, t: f64) -> f64 {
        let (t1, t2) = self.crossings();
        let linear = |a: f64, b: f64| self.u0 * (b - a) + 0.5 * self.slope * (b * b - a * a);
        if t <= t1 {
            self.lo * t
        } else if t <= t2 {
            self.lo * t1 + linear(t1, t)
        } else {
            self.lo * t1 + linear(t1, t2) + self.hi * (t - t2)
        }
    }

    fn model(&self) -> Result<Model, Box<dyn std::error::Error>> {
        let mut m = Model::new("limited");
        m.add(
            "ramp",
            Ramp {
                height: self.slope * self.duration,
                duration: self.duration,
                offset: self.u0,
                start: 0.0,
            },
        )?;
        m.add(
            "limit",
            Limiter {
                u_min: self.lo,
                u_max: self.hi,
            },
        )?;
        m.add("drive", TorqueSource)?;
        m.add("body", Inertia::new(self.j))?;
        m.connect("ramp.y", "limit.u")?;
        m.connect("limit.y", "drive.tau")?;
        m.connect("drive.flange", "body.flange_a")?;
        Ok(m)
    }
}

/// The limiter clips below and above and passes the input in between; it has no events of
/// its own, so the integrator steps through both kinks and the speed (the integral of the
/// clipped input) still matches the closed form on both sides of each crossing.
#[test]
fn limiter_clips_both_sides_and_crosses_its_limits_continuously() -> TestResult {
    // u = −2 + 4t on [0, 1] s, limited to [−0.5, 1]: crossings at 0.375 s and 0.75 s.
    let case = LimitedRamp {
        u0: -2.0,
        slope: 4.0,
        duration: 1.0,
        lo: -0.5,
        hi: 1.0,
        j: 0.5,
    };
    let (t1, t2) = case.crossings();
    let res = run(case.model()?, 1.5, 0.005)?;
    let (y, w) = (col(&res, "limit.y")?, col(&res, "body.w")?);
    let mut regimes = [0usize; 3];
    for (k, &t) in res.time.iter().enumerate() {
        let exact = case.input(t).clamp(case.lo, case.hi);
        assert!((y[k] - exact).abs() < 1e-12, "y({t}) = {} vs {exact}", y[k]);
        assert!(y[k] >= case.lo && y[k] <= case.hi, "y({t}) = {}", y[k]);
        regimes[usize::from(t > t1) + usize::from(t > t2)] += 1;
        let w_exact = case.integral(t) / case.j;
        assert!(
            (w[k] - w_exact).abs() < 1e-7,
            "w({t}) = {} vs {w_exact}",
            w[k]
        );
        // Continuous output: between samples it moves at most at the input's rate.
        if k > 0 {
            let (dt, dy) = (t - res.time[k - 1], (y[k] - y[k - 1]).abs());
            assert!(dy <= case.slope * dt + 1e-12, "jump {dy} in {dt} s at {t}");
        }
    }
    assert!(
        regimes.iter().all(|&n| n > 10),
        "samples per regime {regimes:?}"
    );
    // Sampled just either side of each crossing: held on one side, following on the other.
    for (tc, limit) in [(t1, case.lo), (t2, case.hi)] {
        for dt in [-1e-3, 1e-3] {
            let t = tc + dt;
            let exact = case.input(t).clamp(case.lo, case.hi);
            let got = res.value_at("limit.y", t).ok_or("no limit.y")?;
            // Linear interpolation between 5 ms samples is exact on either side of a kink
            // only if the kink lies on a sample (it does: 0.375 and 0.75 are on the grid).
            assert!((got - exact).abs() < 1e-9, "y({t}) = {got} vs {exact}");
            assert!((got - limit).abs() <= case.slope * 1e-3 + 1e-9);
        }
    }
    // The limiter causes no events: only the ramp's end at 1 s is one.
    assert!(
        res.events.iter().all(|e| e.time == 0.0 || e.time == 1.0),
        "events at {:?}",
        res.events.iter().map(|e| e.time).collect::<Vec<_>>()
    );
    Ok(())
}

#[test]
fn a_limiter_whose_limits_are_crossed_over_is_an_error() {
    let mut m = Model::new("bad");
    let e = m
        .add(
            "limit",
            Limiter {
                u_min: 2.0,
                u_max: 1.0,
            },
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("limit") && e.contains("min"), "{e}");
    for (name, bad) in [("nan", f64::NAN), ("inf", f64::INFINITY)] {
        let e = m
            .add(
                name,
                Limiter {
                    u_min: -1.0,
                    u_max: bad,
                },
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains(name) && e.contains("max"), "{e}");
    }
}
