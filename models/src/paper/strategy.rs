//! The variable-idle-speed strategy (the paper's Fig. 2) and its offline idle-speed search
//! (§3.2.3).
//!
//! The strategy estimates the starting resistance, chooses the idle speed for it, engages the
//! clutch and lets the load creep. The idle speed for a load comes from an offline search over
//! simulated clutch starts: the least idle speed at which the load keeps moving after lock-up
//! (the paper's "minimal idle speed for assuring continuous acceleration", §3.2.1) — and the
//! paper's own stopping rule on the jerk curve, reported beside it.

use super::run::{RunError, StartMetrics};

/// One clutch start of a sweep over idle speeds.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// The idle speed (r/min).
    pub idle_rpm: f64,
    /// Its metrics.
    pub metrics: StartMetrics,
}

/// The outcome of the offline search over a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Search {
    /// The sweep, ascending in idle speed.
    pub points: Vec<SweepPoint>,
    /// The least idle speed at which the load keeps moving after lock-up (r/min).
    pub creep_from: Option<f64>,
    /// The paper's rule: raise the idle speed while `jerk_n − jerk_{n−1}` stays below the
    /// threshold; the idle speed before the first larger increase (r/min).
    pub jerk_knee: Option<f64>,
}

/// Runs clutch starts at each idle speed of `idle_rpms` (ascending) with `start`.
pub fn sweep(
    idle_rpms: &[f64],
    mut start: impl FnMut(f64) -> Result<StartMetrics, RunError>,
) -> Result<Vec<SweepPoint>, RunError> {
    idle_rpms
        .iter()
        .map(|&idle_rpm| {
            Ok(SweepPoint {
                idle_rpm,
                metrics: start(idle_rpm)?,
            })
        })
        .collect()
}

/// The offline search over a sweep, with the paper's jerk threshold (in the jerk's units).
pub fn search(points: Vec<SweepPoint>, jerk_threshold: f64) -> Search {
    let creep_from = points
        .iter()
        .find(|p| !p.metrics.fell_back && p.metrics.final_load_speed > 0.0)
        .map(|p| p.idle_rpm);
    let jerk_knee = points
        .windows(2)
        .find(|w| w[1].metrics.max_jerk - w[0].metrics.max_jerk > jerk_threshold)
        .map(|w| w[0].idle_rpm);
    Search {
        points,
        creep_from,
        jerk_knee,
    }
}

/// The strategy of Fig. 2: idle speeds found offline for several starting resistances, and
/// the choice for an estimated one.
#[derive(Clone, Debug, PartialEq)]
pub struct VariableIdle {
    /// `(starting resistance torque (N·m), idle speed (r/min))`, ascending in resistance.
    pub table: Vec<(f64, f64)>,
}

impl VariableIdle {
    /// Calibrates the strategy: for each starting resistance, the least idle speed at which
    /// the load keeps moving (`search(resistance)` runs the offline search for it).
    pub fn calibrate(
        resistances: &[f64],
        mut search: impl FnMut(f64) -> Result<Search, RunError>,
    ) -> Result<VariableIdle, RunError> {
        let mut table = Vec::new();
        for &r in resistances {
            if let Some(idle) = search(r)?.creep_from {
                table.push((r, idle));
            }
        }
        Ok(VariableIdle { table })
    }

    /// The idle speed for an estimated starting resistance: interpolated in the table, held
    /// beyond its ends; `None` if the table is empty.
    pub fn idle_for(&self, resistance: f64) -> Option<f64> {
        let (first, last) = (self.table.first()?, self.table.last()?);
        if resistance <= first.0 {
            return Some(first.1);
        }
        if resistance >= last.0 {
            return Some(last.1);
        }
        let k = self.table.partition_point(|(r, _)| *r <= resistance);
        let ((r0, i0), (r1, i1)) = (self.table[k - 1], self.table[k]);
        Some(i0 + (i1 - i0) * (resistance - r0) / (r1 - r0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(idle_rpm: f64, jerk: f64, fell_back: bool) -> SweepPoint {
        SweepPoint {
            idle_rpm,
            metrics: StartMetrics {
                peak_current_pu: 0.0,
                peak_current_time: 0.0,
                heating_pu: 0.0,
                max_jerk: jerk,
                max_jerk_time: 0.0,
                load_moves_at: Some(1.0),
                engaged_at: None,
                locked_at: None,
                lockup_current_pu: None,
                final_load_speed: if fell_back { 0.0 } else { 1.0 },
                fell_back,
            },
        }
    }

    #[test]
    fn the_search_finds_the_creep_threshold_and_the_jerk_knee() {
        let points = vec![
            point(10.0, 5.0, true),
            point(20.0, 4.0, true),
            point(30.0, 3.5, false),
            point(40.0, 3.6, false),
            point(50.0, 6.0, false),
        ];
        let s = search(points, 1.0);
        assert_eq!(s.creep_from, Some(30.0));
        assert_eq!(s.jerk_knee, Some(40.0));
    }

    #[test]
    fn the_strategy_interpolates_its_table() {
        let v = VariableIdle {
            table: vec![(50.0, 20.0), (100.0, 40.0)],
        };
        assert_eq!(v.idle_for(75.0), Some(30.0));
        assert_eq!(v.idle_for(10.0), Some(20.0));
        assert_eq!(v.idle_for(500.0), Some(40.0));
        assert_eq!(VariableIdle { table: vec![] }.idle_for(1.0), None);
    }
}
