//! Reference results from other tools, and the tube comparison the Modelica Standard
//! Library's regression tests use (csv-compare): a tube of half-width `tol·(range of t)` in
//! time and `tol·(range of y)` in value around the reference curve; every sample of the
//! result must lie inside.

use std::path::{Path, PathBuf};

use clutchwork_solvers::{interpolate, EventKind, SimResult};

/// A result file: named columns over time (event instants appear as two rows).
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names, `time` first.
    pub names: Vec<String>,
    /// Columns, aligned with `names`.
    pub columns: Vec<Vec<f64>>,
}

/// A reference file that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened.
    #[error("cannot read '{path}': {message}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        message: String,
    },
    /// A line that is not a row of numbers of the header's width.
    #[error("{path}:{line}: {message}")]
    Format {
        /// The file.
        path: String,
        /// The 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl Table {
    /// Reads a CSV with a header of (optionally quoted) names and rows of numbers.
    pub fn read(path: &Path) -> Result<Table, ReadError> {
        let text = std::fs::read_to_string(path).map_err(|e| ReadError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Table::parse(&text, &path.display().to_string())
    }

    /// Parses CSV text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Table, ReadError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(ReadError::Format {
                path: origin.into(),
                line: 1,
                message: "the file is empty".into(),
            });
        };
        let names: Vec<String> = header
            .split(',')
            .map(|n| n.trim().trim_matches('"').to_string())
            .collect();
        let mut columns = vec![Vec::new(); names.len()];
        for (i, line) in lines {
            let cells: Vec<&str> = line.split(',').collect();
            if cells.len() != names.len() {
                return Err(ReadError::Format {
                    path: origin.into(),
                    line: i + 1,
                    message: format!("{} values, the header has {}", cells.len(), names.len()),
                });
            }
            for (c, cell) in columns.iter_mut().zip(cells) {
                let v = cell.trim().parse::<f64>().map_err(|_| ReadError::Format {
                    path: origin.into(),
                    line: i + 1,
                    message: format!("'{}' is not a number", cell.trim()),
                })?;
                c.push(v);
            }
        }
        Ok(Table { names, columns })
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// The time column (the first).
    pub fn time(&self) -> &[f64] {
        &self.columns[0]
    }
}

/// The reference results shipped with the repository (`models/data/reference`).
pub fn reference_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join("reference")
}

/// The consecutive distinct values of a column: the sequence of modes a `mode` column runs
/// through, however long each lasts.
pub fn sequence(values: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for &v in values {
        if out.last() != Some(&v) {
            out.push(v);
        }
    }
    out
}

/// A comparison with a reference that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// A reference file is missing or malformed.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A compared signal is missing from the reference, the model or the result.
    #[error("signal '{signal}' is missing from the {source_name}")]
    Missing {
        /// The signal.
        signal: String,
        /// `reference`, `model` or `result`.
        source_name: &'static str,
    },
}

/// The compared signals listed in a reference's signal file (one name per line, `time`
/// left out).
pub fn signal_list(path: &Path) -> Result<Vec<String>, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|e| ReadError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "time")
        .map(String::from)
        .collect())
}

/// A comparison of a run with a reference result.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// One tube report per compared signal, in the order of the signal list.
    pub signals: Vec<TubeReport>,
    /// The reference's event instants (see [`reference_events`]).
    pub reference_events: Vec<f64>,
    /// Ours (see [`result_events`]).
    pub events: Vec<f64>,
}

/// Compares the run `res` with the reference `name` (`models/data/reference/{name}.csv`,
/// its signals listed in `{name}.signals.txt`): every listed signal, modes and flags
/// included, inside csv-compare's tube of relative width `tol`, and the event instants,
/// those closer than `merge` seconds counting as one.
pub fn compare(
    name: &str,
    res: &SimResult,
    tol: f64,
    merge: f64,
) -> Result<Comparison, CompareError> {
    compare_with(name, res, tol, merge, |signal| {
        res.column(signal).map(<[f64]>::to_vec)
    })
}

/// As [`compare`], with our samples of each listed signal given by `ours` (`None`: missing
/// from the result), for a signal our model computes under another name or in another form.
pub fn compare_with(
    name: &str,
    res: &SimResult,
    tol: f64,
    merge: f64,
    ours: impl Fn(&str) -> Option<Vec<f64>>,
) -> Result<Comparison, CompareError> {
    let dir = reference_dir();
    let reference = Table::read(&dir.join(format!("{name}.csv")))?;
    let signals = signal_list(&dir.join(format!("{name}.signals.txt")))?
        .iter()
        .map(|signal| {
            let ours = ours(signal).ok_or_else(|| CompareError::Missing {
                signal: signal.clone(),
                source_name: "result",
            })?;
            compare_column(&reference, signal, &res.time, &ours, tol)
        })
        .collect::<Result<_, _>>()?;
    Ok(Comparison {
        signals,
        reference_events: reference_events(&reference, merge),
        events: result_events(res, merge),
    })
}

/// A reference's event instants: the times of its repeated rows (before and after), without
/// the final duplicate row; events closer than `merge` seconds count as one.
pub fn reference_events(reference: &Table, merge: f64) -> Vec<f64> {
    let t = reference.time();
    let end = t[t.len() - 1];
    let mut events: Vec<f64> = Vec::new();
    for k in 1..t.len() {
        if t[k] == t[k - 1] && t[k] < end && events.last().is_none_or(|&e| t[k] - e > merge) {
            events.push(t[k]);
        }
    }
    events
}

/// Our event instants after the start (every event but the initial one, as a Modelica
/// result file has two rows at each), those closer than `merge` seconds counting as one.
pub fn result_events(res: &SimResult, merge: f64) -> Vec<f64> {
    let mut events: Vec<f64> = Vec::new();
    for e in res.events.iter().filter(|e| e.kind != EventKind::Initial) {
        if events.last().is_none_or(|&last| e.time - last > merge) {
            events.push(e.time);
        }
    }
    events
}

/// Compares the samples `(t, y)` of signal `name` with the reference's column of that name.
pub fn compare_column(
    reference: &Table,
    name: &str,
    t: &[f64],
    y: &[f64],
    tol: f64,
) -> Result<TubeReport, CompareError> {
    let column = reference
        .column(name)
        .ok_or_else(|| CompareError::Missing {
            signal: name.into(),
            source_name: "reference",
        })?;
    tube(name, reference.time(), column, t, y, tol)
}

/// How a signal compares with its reference.
#[derive(Clone, Debug, PartialEq)]
pub struct TubeReport {
    /// The signal's name.
    pub signal: String,
    /// The largest distance outside the tube, relative to the reference's range (0 if inside).
    pub worst_excess: f64,
    /// Where (time) that happens.
    pub worst_time: f64,
    /// The largest pointwise deviation from the interpolated reference, relative to its range.
    pub max_deviation: f64,
    /// Where that happens.
    pub max_deviation_time: f64,
}

impl TubeReport {
    /// Whether every sample lies inside the tube.
    pub fn passed(&self) -> bool {
        self.worst_excess == 0.0
    }
}

/// Compares `(t, y)` samples with the reference curve `(rt, ry)` inside a tube of relative
/// width `tol` (csv-compare's rectangle tube): a sample passes if it lies within `tol·Δy` of
/// the reference's values over `[t − tol·Δt, t + tol·Δt]`. An error if the reference curve
/// is empty.
pub fn tube(
    signal: &str,
    rt: &[f64],
    ry: &[f64],
    t: &[f64],
    y: &[f64],
    tol: f64,
) -> Result<TubeReport, CompareError> {
    if rt.is_empty() || rt.len() != ry.len() {
        return Err(CompareError::Missing {
            signal: signal.into(),
            source_name: "reference",
        });
    }
    let (t0, t1) = (rt[0], rt[rt.len() - 1]);
    // Defined everywhere now that the curve is not empty.
    let at = |s: f64| interpolate(rt, ry, s).unwrap_or(f64::NAN);
    let (lo, hi) = ry
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let range = (hi - lo).max(1e-15);
    let dt = tol * (t1 - t0);
    let dy = tol * range;
    let mut report = TubeReport {
        signal: signal.into(),
        worst_excess: 0.0,
        worst_time: t0,
        max_deviation: 0.0,
        max_deviation_time: t0,
    };
    for (&ti, &yi) in t.iter().zip(y) {
        if ti < t0 || ti > t1 {
            continue;
        }
        let (a, b) = (ti - dt, ti + dt);
        // The reference's extent over [a, b]: its samples inside, and its values at the ends.
        let mut wlo = at(a.max(t0));
        let mut whi = wlo;
        let end = at(b.min(t1));
        wlo = wlo.min(end);
        whi = whi.max(end);
        let first = rt.partition_point(|&s| s < a);
        for k in first..rt.len() {
            if rt[k] > b {
                break;
            }
            wlo = wlo.min(ry[k]);
            whi = whi.max(ry[k]);
        }
        let excess = ((wlo - dy - yi).max(yi - whi - dy)).max(0.0) / range;
        if excess > report.worst_excess {
            report.worst_excess = excess;
            report.worst_time = ti;
        }
        let dev = (yi - at(ti)).abs() / range;
        if dev > report.max_deviation {
            report.max_deviation = dev;
            report.max_deviation_time = ti;
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_quoted_headers_and_reports_bad_lines() {
        let t = Table::parse("\"time\",\"x\"\n0,1\n0.5,2\n", "t.csv").unwrap();
        assert_eq!(t.names, ["time", "x"]);
        assert_eq!(t.column("x").unwrap(), [1.0, 2.0]);
        let e = Table::parse("time,x\n0,1\n1,abc\n", "t.csv").unwrap_err();
        assert_eq!(e.to_string(), "t.csv:3: 'abc' is not a number");
        let e = Table::parse("time,x\n0\n", "t.csv").unwrap_err();
        assert_eq!(e.to_string(), "t.csv:2: 1 values, the header has 2");
    }

    #[test]
    fn the_tube_accepts_small_shifts_and_rejects_large_ones() {
        let rt: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let ry: Vec<f64> = rt.iter().map(|t| (6.0 * t).sin()).collect();
        // A delay of half the tube's time width passes (away from the clipped ends).
        let shifted: Vec<f64> = rt.iter().map(|t| (6.0 * (t - 0.001)).sin()).collect();
        assert!(tube("s", &rt, &ry, &rt[10..90], &shifted[10..90], 2e-3)
            .unwrap()
            .passed());
        let off: Vec<f64> = ry.iter().map(|y| y + 0.02).collect();
        let r = tube("s", &rt, &ry, &rt, &off, 2e-3).unwrap();
        assert!(!r.passed());
        assert!((r.max_deviation - 0.01).abs() < 1e-3, "{r:?}");
        assert!(tube("s", &[], &[], &rt, &off, 2e-3).is_err());
    }
}
