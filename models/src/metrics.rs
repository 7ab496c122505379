//! The paper's performance indices, computed from simulated signals.
//!
//! - Peak armature current, per unit of the rated current.
//! - Equivalent armature heating `Q*(t) = ∫ (i_a / I_N)² dt` (per unit; the paper's eq. 27 is
//!   an analytic approximation of this integral for an exponentially decaying current, so we
//!   integrate the simulated current itself, by the trapezoidal rule on the output samples).
//! - Jerk from the wheel's linear speed sampled at 100 Hz: backward differences
//!   `a_k = (v_k − v_{k−1})/h`, `j_k = (a_k − a_{k−1})/h`, `h = 0.01 s`, per unit of the
//!   recommended limit 10 m/s³ (the paper's base value).
//! - The time the wheel starts to move, and the current at the clutch's lock-up.

use clutchwork_solvers::interpolate;

/// The recommended jerk limit (m/s³), the paper's base value for jerk.
pub const JERK_BASE: f64 = 10.0;

/// The paper's sampling interval for jerk (100 Hz).
pub const SAMPLE_INTERVAL: f64 = 0.01;

/// The largest `|y|` and when it occurs (the first time, if repeated).
pub fn peak(t: &[f64], y: &[f64]) -> (f64, f64) {
    let mut best = (0.0, t.first().copied().unwrap_or(0.0));
    for (&ti, &yi) in t.iter().zip(y) {
        if yi.abs() > best.0 {
            best = (yi.abs(), ti);
        }
    }
    best
}

/// `Q*(t) = ∫ (i/base)² dt` at every sample, by the trapezoidal rule (repeated event rows
/// add nothing).
pub fn heating(t: &[f64], i: &[f64], base: f64) -> Vec<f64> {
    let mut q = Vec::with_capacity(t.len());
    let mut acc = 0.0;
    for k in 0..t.len() {
        if k > 0 {
            let (a, b) = (i[k - 1] / base, i[k] / base);
            acc += 0.5 * (a * a + b * b) * (t[k] - t[k - 1]);
        }
        q.push(acc);
    }
    q
}

/// Samples a signal on the uniform grid `t0, t0 + h, …` up to `t1` (linear between samples;
/// at an event instant, the value after it; NaN for an empty signal).
pub fn resample(t: &[f64], y: &[f64], t0: f64, t1: f64, h: f64) -> (Vec<f64>, Vec<f64>) {
    let n = ((t1 - t0) / h + 1e-9).floor() as usize;
    let ts: Vec<f64> = (0..=n).map(|k| t0 + k as f64 * h).collect();
    let ys = ts
        .iter()
        .map(|&s| interpolate(t, y, s).unwrap_or(f64::NAN))
        .collect();
    (ts, ys)
}

/// Jerk from speed samples `v` taken every `h`: backward second differences. Element `k`
/// belongs to sample `k`; the first two are 0.
pub fn jerk(v: &[f64], h: f64) -> Vec<f64> {
    let mut j = vec![0.0; v.len()];
    for k in 2..v.len() {
        let a1 = (v[k] - v[k - 1]) / h;
        let a0 = (v[k - 1] - v[k - 2]) / h;
        j[k] = (a1 - a0) / h;
    }
    j
}

/// Acceleration from speed samples `v` taken every `h`: backward differences; the first is 0.
pub fn acceleration(v: &[f64], h: f64) -> Vec<f64> {
    let mut a = vec![0.0; v.len()];
    for k in 1..v.len() {
        a[k] = (v[k] - v[k - 1]) / h;
    }
    a
}

/// The first time after `after` at which `|y|` exceeds `threshold`.
pub fn first_above(t: &[f64], y: &[f64], after: f64, threshold: f64) -> Option<f64> {
    t.iter()
        .zip(y)
        .find(|(&ti, &yi)| ti >= after && yi.abs() > threshold)
        .map(|(&ti, _)| ti)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jerk_is_the_second_difference_of_speed() {
        // v = t³: the backward second difference of samples h apart is exactly 6·(t_k − h),
        // the second derivative one sample back (the differencing lags by h).
        let h = 0.01;
        let v: Vec<f64> = (0..100).map(|k| (k as f64 * h).powi(3)).collect();
        let j = jerk(&v, h);
        for (k, jk) in j.iter().enumerate().skip(2) {
            let t = k as f64 * h;
            assert!((jk - 6.0 * (t - h)).abs() < 1e-9, "{k}: {jk}");
        }
    }

    #[test]
    fn heating_integrates_the_squared_per_unit_current() {
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let i: Vec<f64> = t.iter().map(|_| 112.0).collect();
        let q = heating(&t, &i, 56.0);
        assert!((q[100] - 4.0).abs() < 1e-12);
        // A repeated event row adds nothing.
        let q2 = heating(&[0.0, 0.5, 0.5, 1.0], &[56.0; 4], 56.0);
        assert!((q2[3] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn peak_resample_and_threshold() {
        let t = [0.0, 1.0, 1.0, 2.0];
        let y = [0.0, 1.0, -3.0, 0.0];
        assert_eq!(peak(&t, &y), (3.0, 1.0));
        let (ts, ys) = resample(&t, &y, 0.0, 2.0, 0.5);
        assert_eq!(ts, [0.0, 0.5, 1.0, 1.5, 2.0]);
        assert_eq!(ys, [0.0, 0.5, -3.0, -1.5, 0.0]);
        assert_eq!(first_above(&t, &y, 0.0, 0.5), Some(1.0));
        assert_eq!(acceleration(&[0.0, 1.0, 3.0], 0.5), [0.0, 2.0, 4.0]);
    }
}
