//! Piecewise-linear tables: the data behind table signals, schedules and friction curves.

use crate::model::error::ModelError;

/// A piecewise-linear function given by breakpoints, held constant outside them.
///
/// Repeated abscissae make a jump (a step). The segment of `x` is the number of breakpoints
/// `≤ x`: segment 0 is before the first breakpoint, segment `n` after the last.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1d {
    /// A name for printing (the owner's path).
    pub name: String,
    /// Breakpoint abscissae, non-decreasing.
    pub xs: Vec<f64>,
    /// Values at the breakpoints.
    pub ys: Vec<f64>,
}

impl Table1d {
    /// A table from breakpoints; checks that they are finite, non-decreasing and that no
    /// abscissa appears more than twice.
    pub fn new(name: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>) -> Result<Table1d, ModelError> {
        let name = name.into();
        let bad = |reason: String| ModelError::InvalidTable {
            table: name.clone(),
            reason,
        };
        if xs.is_empty() {
            return Err(bad("a table needs at least one breakpoint".into()));
        }
        if xs.len() != ys.len() {
            return Err(bad(format!(
                "{} abscissae but {} values",
                xs.len(),
                ys.len()
            )));
        }
        if let Some(i) = xs.iter().chain(&ys).position(|v| !v.is_finite()) {
            return Err(bad(format!("entry {i} is not finite")));
        }
        for i in 1..xs.len() {
            if xs[i] < xs[i - 1] {
                return Err(bad(format!(
                    "abscissae must not decrease (x[{}] = {} < x[{}] = {})",
                    i,
                    xs[i],
                    i - 1,
                    xs[i - 1]
                )));
            }
            if i >= 2 && xs[i] == xs[i - 2] {
                return Err(bad(format!("abscissa {} appears more than twice", xs[i])));
            }
        }
        Ok(Table1d { name, xs, ys })
    }

    /// The value if the table is constant.
    pub fn as_constant(&self) -> Option<f64> {
        let first = self.ys[0];
        self.ys.iter().all(|&y| y == first).then_some(first)
    }

    /// The number of segments (`breakpoints + 1`).
    pub fn segments(&self) -> usize {
        self.xs.len() + 1
    }

    /// The segment of `x` for a right-continuous lookup: the number of breakpoints `≤ x`.
    pub fn segment_of(&self, x: f64) -> usize {
        self.xs.partition_point(|&k| k <= x)
    }

    /// The value on segment `s` at `x` (extrapolating the segment's line).
    pub fn value_on(&self, s: usize, x: f64) -> f64 {
        let n = self.xs.len();
        if s == 0 {
            self.ys[0]
        } else if s >= n {
            self.ys[n - 1]
        } else {
            let (x0, x1, y0, y1) = (self.xs[s - 1], self.xs[s], self.ys[s - 1], self.ys[s]);
            if x1 == x0 {
                y1
            } else {
                y0 + (y1 - y0) / (x1 - x0) * (x - x0)
            }
        }
    }

    /// The slope on segment `s`.
    pub fn slope_on(&self, s: usize) -> f64 {
        let n = self.xs.len();
        if s == 0 || s >= n {
            0.0
        } else {
            let (x0, x1) = (self.xs[s - 1], self.xs[s]);
            if x1 == x0 {
                0.0
            } else {
                (self.ys[s] - self.ys[s - 1]) / (x1 - x0)
            }
        }
    }

    /// The value at `x` (right-continuous at jumps).
    pub fn value_at(&self, x: f64) -> f64 {
        self.value_on(self.segment_of(x), x)
    }

    /// The slope at `x`.
    pub fn slope_at(&self, x: f64) -> f64 {
        self.slope_on(self.segment_of(x))
    }

    /// The distinct breakpoints, ascending.
    pub fn breakpoints(&self) -> Vec<f64> {
        let mut b = self.xs.clone();
        b.dedup();
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_ramps_and_holds() {
        let t = Table1d::new("step", vec![1.0, 1.0, 2.0], vec![0.0, 5.0, 7.0]).unwrap();
        assert_eq!(t.value_at(0.5), 0.0);
        assert_eq!(t.value_at(1.0), 5.0);
        assert_eq!(t.value_on(0, 1.0), 0.0, "the left limit at the step");
        assert_eq!(t.value_at(1.5), 6.0);
        assert_eq!(t.slope_at(1.5), 2.0);
        assert_eq!(t.value_at(9.0), 7.0);
        assert_eq!(t.breakpoints(), vec![1.0, 2.0]);
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(Table1d::new("t", vec![], vec![]).is_err());
        assert!(Table1d::new("t", vec![1.0, 0.0], vec![0.0, 1.0]).is_err());
        assert!(Table1d::new("t", vec![0.0, 1.0], vec![0.0, f64::NAN]).is_err());
        assert!(Table1d::new("t", vec![1.0, 1.0, 1.0], vec![0.0, 1.0, 2.0]).is_err());
        assert!(Table1d::new("t", vec![1.0], vec![0.0, 1.0]).is_err());
    }
}
