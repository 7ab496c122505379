//! What an integrator failure says about the model: the states that moved fastest where it
//! gave up, the parameters of their components that look out of scale, and what to try.

use std::collections::HashMap;
use std::fmt;

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::TapeArgs;
use clutchwork_core::model::error::number;
use clutchwork_core::model::{InstanceId, Model};
use clutchwork_core::HybridSystem;

use crate::options::Method;

/// States reported, fastest first.
const STATES: usize = 3;

/// Parameters reported.
const SUSPECTS: usize = 3;

/// A parameter this many decades from 1 (or more) looks out of scale.
const DECADES: f64 = 6.0;

/// A state this large looks like a solution that escapes.
const HUGE: f64 = 1e100;

/// Whether a state's value looks like a solution that escapes.
fn escapes(v: f64) -> bool {
    !v.is_finite() || v.abs() >= HUGE
}

/// The integrator's failure, read from the mode's Jacobian where it gave up.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// The fastest states, fastest first.
    pub fastest: Vec<FastState>,
    /// Parameters of their components out of scale: (path, value, unit), furthest first.
    pub suspects: Vec<(String, f64, &'static str)>,
    /// The methods that failed, in the order they were tried.
    pub tried: Vec<Method>,
}

/// A state and how fast it moved.
#[derive(Clone, Debug, PartialEq)]
pub struct FastState {
    /// The state.
    pub state: String,
    /// Its component.
    pub component: String,
    /// Its value.
    pub value: f64,
    /// `1/|λ|` of the fastest rate it takes part in (0 if that is not a finite number).
    pub time_constant: f64,
}

/// The name of a method as a model file's `solver` key gives it.
fn key(m: Method) -> &'static str {
    match m {
        Method::Bdf => "bdf",
        Method::Esdirk34 => "esdirk34",
        Method::TrBdf2 => "tr_bdf2",
    }
}

/// The diagnosis of a failure of `method` in `mode` at `(t, x)`, `None` if the Jacobian
/// cannot be evaluated there.
///
/// A state's rate is the largest of `|J_ii|` and `√|J_ij·J_ji|` over the states it is
/// coupled with: the eigenvalue of its own decay, or of the oscillation of a pair (a spring
/// and its inertia), whichever is faster.
pub(crate) fn diagnose(
    sys: &HybridSystem,
    mode: &CompiledMode,
    method: Method,
    (p, d): (&[f64], &[u32]),
    t: f64,
    x: &[f64],
) -> Option<Diagnosis> {
    let mut ws = mode.jacobian.workspace();
    let mut values = vec![0.0; mode.jacobian_pattern.len()];
    let args = TapeArgs {
        t,
        x,
        dx: &[],
        p,
        d,
    };
    mode.jacobian.eval_into(&args, &mut ws, &mut values).ok()?;
    let entry: HashMap<(usize, usize), f64> = mode
        .jacobian_pattern
        .iter()
        .copied()
        .zip(values.iter().copied())
        .collect();
    let mut rate = vec![0.0f64; x.len()];
    for (&(r, c), &v) in mode.jacobian_pattern.iter().zip(&values) {
        let speed = if r == c {
            v.abs()
        } else {
            (v * entry.get(&(c, r)).copied().unwrap_or(0.0))
                .abs()
                .sqrt()
        };
        let speed = if speed.is_nan() { f64::INFINITY } else { speed };
        rate[r] = rate[r].max(speed);
        rate[c] = rate[c].max(speed);
    }
    // Fastest first; states that escape (huge or not finite) count as fastest of all.
    let mut order: Vec<usize> = (0..x.len())
        .filter(|&i| rate[i] > 0.0 || escapes(x[i]))
        .collect();
    let escaping = |i: usize| escapes(x[i]);
    order.sort_by(|&a, &b| {
        (escaping(b), rate[b])
            .partial_cmp(&(escaping(a), rate[a]))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    order.truncate(STATES);
    let model = sys.model();
    let fastest: Vec<FastState> = order
        .iter()
        .map(|&i| {
            let var = &model.vars()[mode.states[i].index()];
            FastState {
                state: var.path.clone(),
                component: model.instance_path(var.owner),
                value: x[i],
                time_constant: if rate[i].is_finite() {
                    1.0 / rate[i]
                } else {
                    0.0
                },
            }
        })
        .collect();
    let owners: Vec<_> = order
        .iter()
        .map(|&i| model.vars()[mode.states[i].index()].owner)
        .collect();
    let suspects = out_of_scale(model, p, &owners);
    Some(Diagnosis {
        fastest,
        suspects,
        tried: vec![method],
    })
}

/// The parameters of the components `owners` six or more decades from 1 at the values `p`:
/// (path, value, unit), furthest first.
pub(crate) fn out_of_scale(
    model: &Model,
    p: &[f64],
    owners: &[InstanceId],
) -> Vec<(String, f64, &'static str)> {
    let decades = |v: f64| v.abs().log10().abs();
    let mut suspects: Vec<(String, f64, &'static str)> = model
        .params()
        .iter()
        .zip(p)
        .filter(|(info, _)| owners.contains(&info.owner))
        .map(|(info, &v)| (info.path.clone(), v, info.unit))
        .filter(|(_, v, _)| *v != 0.0 && decades(*v) >= DECADES)
        .collect();
    suspects.sort_by(|a, b| {
        decades(b.1)
            .partial_cmp(&decades(a.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    suspects.truncate(SUSPECTS);
    suspects
}

/// Parameters as `path = value unit`, comma-separated.
pub(crate) fn list(suspects: &[(String, f64, &'static str)]) -> String {
    let params: Vec<String> = suspects
        .iter()
        .map(|(path, v, unit)| {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            format!("{path} = {}{unit}", number(*v))
        })
        .collect();
    params.join(", ")
}

impl Diagnosis {
    /// The fastest states and the parameters out of scale, in words (empty if none).
    pub fn findings(&self) -> String {
        let mut parts = Vec::new();
        if !self.fastest.is_empty() {
            let states: Vec<String> = self
                .fastest
                .iter()
                .map(|s| {
                    let how = if escapes(s.value) {
                        format!("at {}", number(s.value))
                    } else if s.time_constant > 0.0 {
                        format!("time constant {} s", number(s.time_constant))
                    } else {
                        "its rate is not a finite number".into()
                    };
                    format!("{} of {} ({how})", s.state, s.component)
                })
                .collect();
            parts.push(format!("the fastest states: {}", states.join(", ")));
        }
        if !self.suspects.is_empty() {
            parts.push(format!("parameters out of scale: {}", list(&self.suspects)));
        }
        parts.join("; ")
    }
}

impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let findings = self.findings();
        if !findings.is_empty() {
            write!(f, "{findings}; ")?;
        }
        let tried: Vec<&str> = self.tried.iter().map(|&m| key(m)).collect();
        let others: Vec<String> = [Method::Bdf, Method::Esdirk34, Method::TrBdf2]
            .into_iter()
            .filter(|m| !self.tried.contains(m))
            .map(|m| format!("solver = \"{}\"", key(m)))
            .collect();
        write!(f, "{} failed: try ", tried.join(" and "))?;
        if !others.is_empty() {
            write!(f, "{} in [simulation], ", others.join(" or "))?;
        }
        write!(f, "other tolerances (rtol, atol) or a max_step")?;
        if !self.suspects.is_empty() {
            write!(f, ", and check the parameters out of scale")?;
        }
        Ok(())
    }
}
