//! The paper's claims next to our numbers. Ours are computed from the study, never copied;
//! where they differ the note says why, with the numbers that explain it.

use std::fmt;

use super::params::{rpm, to_rpm};
use super::run::StartRun;
use super::study::Study;

/// Whether our number supports the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Within the claim's "approximately" (±25 %), or the same yes/no.
    Agrees,
    /// Outside it.
    Differs,
}

/// One claim of the paper and our result.
#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    /// `simulation` or `rig`.
    pub source: &'static str,
    /// What the paper says.
    pub statement: &'static str,
    /// The paper's number.
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// How they compare.
    pub verdict: Verdict,
    /// Why they differ, or what the number rests on.
    pub note: String,
}

/// `≈ paper`: within ±25 % of it.
fn approx(ours: f64, paper: f64) -> Verdict {
    if ((ours - paper) / paper).abs() <= 0.25 {
        Verdict::Agrees
    } else {
        Verdict::Differs
    }
}

fn same(ours: bool, paper: bool) -> Verdict {
    if ours == paper {
        Verdict::Agrees
    } else {
        Verdict::Differs
    }
}

fn reduction(clutch: f64, direct: f64) -> f64 {
    1.0 - clutch / direct
}

fn pct(x: f64) -> String {
    format!("{:.0} %", 100.0 * x)
}

/// A reduction as a percentage, or as a factor if it is an increase.
fn reduction_text(clutch: f64, direct: f64) -> String {
    let r = reduction(clutch, direct);
    if r >= 0.0 {
        pct(r)
    } else {
        format!("none: {:.0}× larger", clutch / direct)
    }
}

fn final_current(run: &StartRun, path: &str) -> f64 {
    run.result
        .column(path)
        .and_then(|c| c.last().copied())
        .unwrap_or(0.0)
}

/// The lowest 100 Hz acceleration of the load's linear speed after `start` (the first sample
/// after the lock-up's speed step excluded).
fn lowest_acceleration_after(run: &StartRun, path: &str, radius: f64, start: f64) -> f64 {
    let t = &run.result.time;
    let w: Vec<f64> = run
        .result
        .column(path)
        .unwrap_or(&[])
        .iter()
        .map(|w| w * radius)
        .collect();
    let h = crate::metrics::SAMPLE_INTERVAL;
    let (_, v) = crate::metrics::resample(
        t,
        &w,
        start,
        run.result.time.last().copied().unwrap_or(start),
        h,
    );
    crate::metrics::acceleration(&v, h)
        .into_iter()
        .skip(2)
        .fold(f64::INFINITY, f64::min)
}

/// Every claim, in the paper's order.
pub fn claims(s: &Study) -> Vec<Claim> {
    let v = &s.vehicle;
    let p = &v.params;
    let (d, c, cs) = (
        &v.direct.metrics,
        &v.clutch.metrics,
        &v.clutch_slipping.metrics,
    );
    let mut out = Vec::new();

    let t_d = d.load_moves_at.map_or(f64::NAN, |t| t - p.start);
    let tau = p.l_a / p.r_a;
    let eq26 = -tau * (1.0 - p.static_torque() * p.r_a / (p.direct_voltage() * p.k())).ln();
    out.push(Claim {
        source: "simulation",
        statement: "direct start: the wheel starts about 0.2 s after the voltage is applied",
        paper: "0.2 s".into(),
        ours: format!("{t_d:.3} s"),
        verdict: approx(t_d, 0.2),
        note: format!(
            "eq. (26) (its logarithm's sign corrected) gives {eq26:.3} s for the chosen L_a = {} mH and a {:.0} % voltage margin; both are open in the paper, so this checks their consistency",
            p.l_a * 1e3,
            100.0 * (p.direct_margin - 1.0)
        ),
    });

    let ratio = d.peak_current_pu / c.peak_current_pu;
    let w1 = p.j_e * rpm(p.idle_rpm) / (p.j_e + p.j_v());
    let drive = (p.idle_voltage(p.idle_rpm) - p.k() * w1) / p.r_a / p.rated_current;
    out.push(Claim {
        source: "simulation",
        statement: "the direct start's peak current is about 3 times the clutch start's",
        paper: "3".into(),
        ours: format!("{ratio:.2} ({:.2} vs {:.2} p.u.)", d.peak_current_pu, c.peak_current_pu),
        verdict: approx(ratio, 3.0),
        note: format!(
            "the direct start peaks just above the static load current ({:.2} p.u.); after the lock-up the motor speed has fallen to ω₁ = {:.1} % of ω₀, so the held idle voltage drives up to (u − Kω₁)/R_a = {drive:.2} p.u. before the vehicle gathers speed, not the dynamic load current ({:.2} p.u.) the paper's 3 = f_s/f_r suggests",
            p.static_torque() / p.k() / p.rated_current,
            100.0 * w1 / rpm(p.idle_rpm),
            p.dynamic_torque() / p.k() / p.rated_current
        ),
    });

    let heat = reduction(c.heating_pu, d.heating_pu);
    out.push(Claim {
        source: "simulation",
        statement: "the clutch start reduces the equivalent armature heating by about 40 %",
        paper: "40 %".into(),
        ours: format!(
            "{} (Q* {:.2} vs {:.2})",
            pct(heat),
            c.heating_pu,
            d.heating_pu
        ),
        verdict: approx(heat, 0.4),
        note: format!("Q* = ∫(i/I_N)² dt over {}–{} s", p.start, p.stop),
    });

    let jerk_ratio = c.max_jerk / d.max_jerk;
    let jerk_ratio_slipping = cs.max_jerk / d.max_jerk;
    // The engagement torque that would make the clutch start's acceleration step 60 % of the
    // direct start's breakaway step: (T_c − T_r)/J_v = 0.6·(T_s − T_r)/(J_e + J_v).
    let t_c_60 = p.dynamic_torque()
        + 0.6 * (p.static_torque() - p.dynamic_torque()) * p.j_v() / (p.j_e + p.j_v());
    out.push(Claim {
        source: "simulation",
        statement: "the clutch start's max jerk is about 60 % of the direct start's",
        paper: "60 %".into(),
        ours: format!(
            "{} with the ideal clutch, {} with a finite engagement",
            pct(jerk_ratio),
            pct(jerk_ratio_slipping)
        ),
        verdict: approx(jerk_ratio, 0.6),
        note: format!(
            "the ideal lock-up is a step of the wheel speed (r·ω₁ = {:.4} m/s within one 10 ms sample), whose 100 Hz second difference is {:.0} m/s³; with the finite engagement (T_c = {:.0} N·m) the step is in the acceleration instead. The paper's 60 % needs an engagement torque of about {t_c_60:.0} N·m or less (a softer, longer engagement)",
            p.wheel_radius * w1,
            c.max_jerk,
            p.engagement_torque()
        ),
    });

    let creep = v.sweep.creep_from;
    // The idle speed at which the torque at lock-up matches the dynamic load (finite
    // engagement: with the ideal clutch the current cannot jump, so it is the idle current).
    let match_pu = p.dynamic_torque() / p.k() / p.rated_current;
    let balance = v.sweep_slipping.points.windows(2).find_map(|w| {
        let (a, b) = (
            w[0].metrics.lockup_current_pu?,
            w[1].metrics.lockup_current_pu?,
        );
        (a < match_pu && b >= match_pu)
            .then(|| w[0].idle_rpm + (w[1].idle_rpm - w[0].idle_rpm) * (match_pu - a) / (b - a))
    });
    out.push(Claim {
        source: "simulation",
        statement: "the knee of the jerk curve is near 42 r/min, where the lock-up torque matches the dynamic load",
        paper: "42 r/min".into(),
        ours: format!(
            "creeps from {} r/min; lock-up torque = dynamic load {}",
            creep.map_or("—".into(), |x| format!("{x}")),
            balance.map_or_else(
                || format!(
                    "beyond the sweep (finite engagement: {:.2} p.u. at {} r/min)",
                    v.sweep_slipping.points.last().and_then(|q| q.metrics.lockup_current_pu).unwrap_or(0.0),
                    v.sweep_slipping.points.last().map_or(0.0, |q| q.idle_rpm)
                ),
                |x| format!("at {x:.0} r/min (finite engagement)")
            )
        ),
        verdict: creep.map_or(Verdict::Differs, |x| approx(x, 42.0)),
        note: format!(
            "below the creep threshold the wheel stops before the current (τ_a = {:.0} ms) builds the dynamic load torque, and static friction then holds it; the threshold moves with L_a and the engagement, which the paper does not give. The lock-up current reaches the dynamic load's {match_pu:.2} p.u. only with a finite engagement (the ideal lock-up leaves the current at its idle value). The paper's jerk rule finds no knee on our curve: the ideal lock-up's jerk grows in proportion to ω₀",
            1e3 * tau
        ),
    });

    // Fig. 6: after lock-up the wheel decelerates until the current has built up.
    let paths = super::vehicle::paths(super::vehicle::Form::Composed);
    let lowest = lowest_acceleration_after(&v.clutch, &paths.load_speed, p.wheel_radius, p.start);
    out.push(Claim {
        source: "simulation",
        statement: "after lock-up the wheel's acceleration turns negative (Fig. 6)",
        paper: "negative".into(),
        ours: format!("{lowest:.3} m/s² at its lowest"),
        verdict: same(lowest < 0.0, true),
        note: "the armature current cannot jump, so right after lock-up the motor torque is its idle value, below the rolling resistance".into(),
    });

    let r = &s.rig;
    let rp = &r.params;
    let (rd, r22, r32) = (&r.direct.metrics, &r.idle_22.metrics, &r.idle_32.metrics);
    let steady = final_current(&r.direct, "motor.la.i") / rp.rated_current;
    let peak_ratio = rd.peak_current_pu / steady;
    out.push(Claim {
        source: "rig",
        statement: "the direct start's peak current is about 3 times the steady current",
        paper: "3".into(),
        ours: format!("{peak_ratio:.2} ({:.3} vs {:.3} p.u.)", rd.peak_current_pu, steady),
        verdict: approx(peak_ratio, 3.0),
        note: format!(
            "the load breaks away at the static torque ({} N·m, {:.2} p.u.), 3× the steady one; the current then keeps rising toward the stall current u/R_a = {:.2} p.u. of the {} V start until the back-EMF builds",
            rp.static_load(),
            rp.static_load() / rp.k() / rp.rated_current,
            rp.direct_voltage() / rp.r_a / rp.rated_current,
            rp.direct_voltage()
        ),
    });
    out.push(Claim {
        source: "rig",
        statement: "idling at 22 r/min the load falls back to rest",
        paper: "falls back".into(),
        ours: (if r22.fell_back {
            "falls back"
        } else {
            "creeps"
        })
        .into(),
        verdict: same(r22.fell_back, true),
        note: final_speed_note(r22.final_load_speed),
    });
    out.push(Claim {
        source: "rig",
        statement: "idling at 32 r/min the load creeps",
        paper: "creeps".into(),
        ours: (if r32.fell_back {
            "falls back"
        } else {
            "creeps"
        })
        .into(),
        verdict: same(r32.fell_back, false),
        note: final_speed_note(r32.final_load_speed),
    });
    let rig_creep = r.sweep.creep_from;
    out.push(Claim {
        source: "rig",
        statement: "32 r/min is the knee (the Pareto-optimal idle speed)",
        paper: "32 r/min".into(),
        ours: format!(
            "creeps from {} r/min (finite engagement: {})",
            rig_creep.map_or("—".into(), |x| format!("{x}")),
            r.sweep_slipping
                .creep_from
                .map_or("—".into(), |x| format!("{x} r/min"))
        ),
        verdict: rig_creep.map_or(Verdict::Differs, |x| approx(x, 32.0)),
        note: "the least idle speed in the sweep (steps of 2 r/min) at which the load keeps moving"
            .into(),
    });
    for (statement, paper, ours, what) in [
        (
            "the clutch start reduces the peak current by about 67 %",
            0.67,
            reduction(r32.peak_current_pu, rd.peak_current_pu),
            "peak current",
        ),
        (
            "the clutch start reduces the max jerk by about 50 %",
            0.5,
            reduction(r32.max_jerk, rd.max_jerk),
            "max jerk",
        ),
        (
            "the clutch start reduces the armature heating by about 40 %",
            0.4,
            reduction(r32.heating_pu, rd.heating_pu),
            "heating",
        ),
    ] {
        let note = if what == "max jerk" {
            format!(
                "the ideal lock-up steps the load speed (to {:.0} % of the idle speed) within one sample; the paper filters its measured acceleration (100 Hz low-pass), and its clutch slips for a while",
                100.0 * rp.j_drive() / (rp.j_drive() + rp.j_m)
            )
        } else {
            format!(
                "clutch start at 32 r/min against the direct start at {} V",
                rp.direct_voltage()
            )
        };
        let (clutch_value, direct_value) = match what {
            "peak current" => (r32.peak_current_pu, rd.peak_current_pu),
            "max jerk" => (r32.max_jerk, rd.max_jerk),
            _ => (r32.heating_pu, rd.heating_pu),
        };
        out.push(Claim {
            source: "rig",
            statement,
            paper: pct(paper),
            ours: reduction_text(clutch_value, direct_value),
            verdict: approx(ours, paper),
            note,
        });
    }
    let eq =
        (v.direct_lumped.metrics.peak_current_pu - d.peak_current_pu).abs() / d.peak_current_pu;
    out.push(Claim {
        source: "simulation",
        statement: "lumping the vehicle into J_v = M r²/G² (eq. 4) leaves the direct start unchanged",
        paper: "eq. (5)".into(),
        ours: format!("peak current differs by {eq:.1e} (relative)"),
        verdict: if eq < 1e-6 { Verdict::Agrees } else { Verdict::Differs },
        note: format!(
            "wheel + mass + rolling resistance against an inertia of {} kg·m² with static-kinetic friction",
            p.j_v()
        ),
    });
    out
}

impl fmt::Display for Claim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mark = match self.verdict {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "DIFFERS",
        };
        write!(
            f,
            "[{}] {}\n    paper: {} | ours: {} | {mark}\n    {}",
            self.source, self.statement, self.paper, self.ours, self.note
        )
    }
}

/// The note on a rig start's final load speed; a load at rest reads 0.00 whichever sign its
/// zero carries (`+ 0.0` turns −0 into 0).
fn final_speed_note(w: f64) -> String {
    format!("final load speed {:.2} r/min", to_rpm(w) + 0.0)
}
