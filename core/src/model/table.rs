//! Piecewise-linear tables: the data behind table signals, schedules and friction curves.

use crate::model::error::ModelError;

/// A piecewise-linear function given by breakpoints, held constant outside them, or
/// repeated with a period.
///
/// Repeated abscissae make a jump (a step). The segment of `x` is the number of breakpoints
/// `≤ x`: segment 0 is before the first breakpoint, segment `n` after the last. A periodic
/// table repeats its breakpoints every `period` from the first on (the `k`-th copy of
/// breakpoint `i` is at `xs[i] + k·period`), without end: its segments count every copy
/// passed, and the last segment of a period runs linearly from the last breakpoint's value to
/// the first's at the next period's start.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1d {
    /// A name for printing (the owner's path).
    pub name: String,
    /// Breakpoint abscissae, non-decreasing.
    pub xs: Vec<f64>,
    /// Values at the breakpoints.
    pub ys: Vec<f64>,
    /// The period of a periodic table, longer than its breakpoints' span.
    pub period: Option<f64>,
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
        Ok(Table1d {
            name,
            xs,
            ys,
            period: None,
        })
    }

    /// A table repeated every `period` from its first breakpoint on; the period must be
    /// finite and longer than the breakpoints' span (so that every copy's breakpoints come
    /// after the previous copy's).
    pub fn periodic(
        name: impl Into<String>,
        xs: Vec<f64>,
        ys: Vec<f64>,
        period: f64,
    ) -> Result<Table1d, ModelError> {
        let mut table = Table1d::new(name, xs, ys)?;
        let span = table.xs[table.xs.len() - 1] - table.xs[0];
        if !(period.is_finite() && period > span) {
            return Err(ModelError::InvalidTable {
                table: table.name,
                reason: format!(
                    "the period {period} must be finite and longer than the breakpoints' span \
                     {span}"
                ),
            });
        }
        table.period = Some(period);
        Ok(table)
    }

    /// The value if the table is constant.
    pub fn as_constant(&self) -> Option<f64> {
        let first = self.ys[0];
        self.ys.iter().all(|&y| y == first).then_some(first)
    }

    /// The number of breakpoints `≤ x` (`strict`: `< x`), counting every copy of a periodic
    /// table's.
    fn count(&self, x: f64, strict: bool) -> usize {
        let before = |k: f64| if strict { k < x } else { k <= x };
        let Some(period) = self.period else {
            return self.xs.partition_point(|&k| before(k));
        };
        let x0 = self.xs[0];
        if !before(x0) {
            return 0;
        }
        // The copy that holds x: the last whose first breakpoint is before it, found from
        // the quotient and moved up by one where it rounded down below a copy's start (where
        // it rounded up past one, that copy has no breakpoint before x, which counts the
        // same as the previous copy's all). Where copies are too many to count exactly, the
        // next breakpoint comes out not after x, which the run reports.
        let mut copy = ((x - x0) / period).floor().max(0.0);
        if before(x0 + (copy + 1.0) * period) {
            copy += 1.0;
        }
        let within = self.xs.partition_point(|&k| before(k + copy * period));
        copy as usize * self.xs.len() + within
    }

    /// The segment of `x` for a right-continuous lookup: the number of breakpoints `≤ x`.
    pub fn segment_of(&self, x: f64) -> usize {
        self.count(x, false)
    }

    /// The segment below `x` for a lookup from the left: the number of breakpoints `< x`.
    pub fn segment_below(&self, x: f64) -> usize {
        self.count(x, true)
    }

    /// The first breakpoint strictly after `x`, if any.
    pub fn next_breakpoint(&self, x: f64) -> Option<f64> {
        let n = self.xs.len();
        let s = self.segment_of(x);
        match self.period {
            None => self.xs.get(s).copied(),
            Some(period) => Some(self.xs[s % n] + (s / n) as f64 * period),
        }
    }

    /// Segment `s`'s ends `(x0, y0, x1, y1)`, in the frame of the table's first copy, and
    /// the shift of `s`'s copy; `None` outside the breakpoints (where the table is held).
    fn ends(&self, s: usize) -> Option<((f64, f64, f64, f64), f64)> {
        let n = self.xs.len();
        let (xs, ys) = (&self.xs, &self.ys);
        match self.period {
            None => (s > 0 && s < n).then(|| ((xs[s - 1], ys[s - 1], xs[s], ys[s]), 0.0)),
            Some(period) => {
                let last = s.checked_sub(1)?;
                let (copy, i) = (last / n, last % n);
                let shift = copy as f64 * period;
                Some(if i + 1 < n {
                    ((xs[i], ys[i], xs[i + 1], ys[i + 1]), shift)
                } else {
                    ((xs[i], ys[i], xs[0] + period, ys[0]), shift)
                })
            }
        }
    }

    /// The value on segment `s` at `x` (extrapolating the segment's line).
    pub fn value_on(&self, s: usize, x: f64) -> f64 {
        match self.ends(s) {
            None if s == 0 => self.ys[0],
            None => self.ys[self.ys.len() - 1],
            Some(((x0, y0, x1, y1), shift)) => {
                if x1 == x0 {
                    y1
                } else {
                    y0 + (y1 - y0) / (x1 - x0) * (x - shift - x0)
                }
            }
        }
    }

    /// The slope on segment `s`.
    pub fn slope_on(&self, s: usize) -> f64 {
        match self.ends(s) {
            Some(((x0, y0, x1, y1), _)) if x1 != x0 => (y1 - y0) / (x1 - x0),
            _ => 0.0,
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
        assert_eq!(t.next_breakpoint(0.0), Some(1.0));
        assert_eq!(t.next_breakpoint(1.0), Some(2.0));
        assert_eq!(t.next_breakpoint(2.0), None);
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(Table1d::new("t", vec![], vec![]).is_err());
        assert!(Table1d::new("t", vec![1.0, 0.0], vec![0.0, 1.0]).is_err());
        assert!(Table1d::new("t", vec![0.0, 1.0], vec![0.0, f64::NAN]).is_err());
        assert!(Table1d::new("t", vec![1.0, 1.0, 1.0], vec![0.0, 1.0, 2.0]).is_err());
        assert!(Table1d::new("t", vec![1.0], vec![0.0, 1.0]).is_err());
    }

    #[test]
    fn a_periodic_table_repeats_its_copies_without_end() {
        // A pulse of 2 from 1 s for 0.25 s in every second, and a ramp back to its first
        // value across each period's end.
        let pulse = Table1d::periodic(
            "p",
            vec![1.0, 1.0, 1.25, 1.25],
            vec![0.0, 2.0, 2.0, 0.0],
            1.0,
        )
        .unwrap();
        assert_eq!(pulse.value_at(0.5), 0.0, "before the first copy");
        for k in [0.0, 1.0, 7.0, 1000.0] {
            assert_eq!(
                pulse.value_at(1.0 + k),
                2.0,
                "the copy at {k} s rises on its time"
            );
            assert_eq!(pulse.value_on(pulse.segment_of(1.0 + k) - 2, 1.0 + k), 0.0);
            assert_eq!(pulse.value_at(1.1 + k), 2.0);
            assert_eq!(pulse.value_at(1.25 + k), 0.0, "and falls on its time");
            assert_eq!(pulse.value_at(1.9 + k), 0.0);
        }
        assert_eq!(pulse.segment_of(1.0), 2);
        assert_eq!(
            pulse.segment_of(2.0),
            6,
            "two breakpoints of each copy passed"
        );
        assert_eq!(pulse.segment_below(2.0), 4);
        assert_eq!(pulse.next_breakpoint(0.0), Some(1.0));
        assert_eq!(pulse.next_breakpoint(1.0), Some(1.25));
        assert_eq!(pulse.next_breakpoint(1.25), Some(2.0));
        assert_eq!(pulse.next_breakpoint(1001.25), Some(1002.0));
        // Every breakpoint a run is brought to moves the segment on: none is met twice.
        let mut t = 0.0;
        for s in 1..=4000 {
            t = pulse.next_breakpoint(t).unwrap();
            assert!(pulse.segment_of(t) >= s, "breakpoint {s} at {t}");
        }
        let saw = Table1d::periodic("s", vec![0.0, 0.75], vec![0.0, 3.0], 1.0).unwrap();
        assert_eq!(saw.value_at(0.5), 2.0);
        assert_eq!(
            saw.value_at(3.875),
            1.5,
            "halfway down from 3 to 0 across 3.75..4"
        );
        assert_eq!(saw.slope_at(3.875), -12.0);
        assert!(Table1d::periodic("s", vec![0.0, 1.0], vec![0.0, 1.0], 1.0).is_err());
        assert!(Table1d::periodic("s", vec![0.0, 1.0], vec![0.0, 1.0], f64::INFINITY).is_err());
    }

    #[test]
    fn a_periodic_tables_copies_are_counted_at_every_breakpoint_of_an_inexact_period() {
        // A period of 0.1 (not a binary fraction) from 0.3 on: the quotient (x − x0)/period
        // rounds either way of a copy's start, which the count corrects against the
        // breakpoints themselves, each copy's at `xs[i] + k·period`.
        let (x0, period) = (0.3, 0.1);
        let xs = vec![x0, x0, x0 + 0.03, x0 + 0.03];
        let pulse = Table1d::periodic("p", xs.clone(), vec![0.0, 1.0, 1.0, 0.0], period).unwrap();
        assert_eq!(pulse.segment_of(0.29), 0);
        for k in 0..20_000usize {
            let shift = k as f64 * period;
            for (i, x) in xs.iter().enumerate() {
                let bp = x + shift;
                // At a breakpoint: its pair counted from the right, not from the left.
                let pair_end = 4 * k + if i < 2 { 2 } else { 4 };
                assert_eq!(pulse.segment_of(bp), pair_end, "copy {k}, breakpoint {i}");
                assert_eq!(
                    pulse.segment_below(bp),
                    pair_end - 2,
                    "copy {k}, breakpoint {i}"
                );
            }
            // Just before the copy's start (where the quotient may round up to it): all of
            // the previous copies' breakpoints, none of this one's.
            assert_eq!(
                pulse.segment_of((x0 + shift).next_down()),
                4 * k,
                "copy {k}"
            );
            // Inside the copy: high between its edges, low after them.
            assert_eq!(pulse.value_at(x0 + 0.015 + shift), 1.0, "copy {k}");
            assert_eq!(pulse.value_at(x0 + 0.06 + shift), 0.0, "copy {k}");
            let next = x0 + (k + 1) as f64 * period;
            assert_eq!(
                pulse.next_breakpoint(x0 + 0.06 + shift),
                Some(next),
                "copy {k}"
            );
        }
    }
}
