//! Evaluation of one mode at given states, with reusable buffers (nothing is allocated per
//! step; each tape's buffers on its first use, so that a probe asked for values only makes
//! none for the leaves): every variable's value, and the condition leaves with the side of
//! zero each takes just after an instant.

use std::sync::Arc;

use clutchwork_core::compile::mode::{CompiledMode, SeriesBuffers};
use clutchwork_core::compile::tape::{EvalError, Instant, Series, Tape, TapeWorkspace, SERIES_LEN};
use clutchwork_core::VarId;

/// The condition leaves of a mode at an instant and the side of zero each takes just after
/// it, as [`Probe::sides`] found them.
#[derive(Clone, Debug)]
pub(crate) struct LeafSides {
    pub leaves: Vec<f64>,
    pub sides: Vec<f64>,
    pub on_zero: Vec<bool>,
}

/// [`LeafSides`] with where they were found. A mode's leaves and their sides are a function
/// of the instant, the state, the discrete state (which names the mode) and the parameters,
/// so they serve again where all of these are the same, bit for bit.
#[derive(Clone, Debug)]
pub(crate) struct SidesAt {
    t: f64,
    x: Vec<f64>,
    d: Vec<u32>,
    p: Vec<f64>,
    sides: LeafSides,
}

impl SidesAt {
    /// `sides`, found at `t` for state `x`, discrete state `d` and parameters `p`.
    pub fn new(t: f64, x: &[f64], d: &[u32], p: &[f64], sides: LeafSides) -> SidesAt {
        SidesAt {
            t,
            x: x.to_vec(),
            d: d.to_vec(),
            p: p.to_vec(),
            sides,
        }
    }

    /// The sides, if they were found at exactly `t`, `x`, `d` and `p`.
    pub fn at(self, t: f64, x: &[f64], d: &[u32], p: &[f64]) -> Option<LeafSides> {
        let same = |a: &[f64], b: &[f64]| {
            a.len() == b.len() && a.iter().zip(b).all(|(u, v)| u.to_bits() == v.to_bits())
        };
        let here =
            self.t.to_bits() == t.to_bits() && same(&self.x, x) && self.d == d && same(&self.p, p);
        here.then_some(self.sides)
    }
}

/// Evaluates a mode at `(t, x)` for fixed parameters and discrete values.
pub(crate) struct Probe<'m> {
    /// The mode.
    pub mode: &'m CompiledMode,
    p: &'m [f64],
    d: &'m [u32],
    values_ws: Option<TapeWorkspace>,
    leaves_ws: Option<TapeWorkspace>,
    series: Option<SeriesBuffers>,
    /// Every model variable, then the derivative of each state (after [`Probe::values`]).
    pub values: Vec<f64>,
    /// The condition leaves (after [`Probe::leaves`]).
    pub leaves: Vec<f64>,
    /// The side of zero (−1, 0 or 1) each leaf takes just after the instant (after
    /// [`Probe::sides`]).
    pub sides: Vec<f64>,
    /// Whether each leaf sits on zero at the instant (after [`Probe::sides`]).
    pub on_zero: Vec<bool>,
    recorder: Arc<Tape>,
    recorder_ws: TapeWorkspace,
    /// The recorded variables (after [`Probe::record_state`]).
    pub recorded: Vec<f64>,
    /// A state buffer for [`Probe::record_state`].
    pub state: Vec<f64>,
}

impl<'m> Probe<'m> {
    /// Buffers for `mode` with `n_vars` model variables, recording `record`.
    pub fn new(
        mode: &'m CompiledMode,
        p: &'m [f64],
        d: &'m [u32],
        n_vars: usize,
        record: &[VarId],
    ) -> Result<Probe<'m>, EvalError> {
        let recorder = mode.recorder(record).map_err(|e| EvalError::Singular {
            label: e.to_string(),
        })?;
        Ok(Probe {
            mode,
            p,
            d,
            values_ws: None,
            leaves_ws: None,
            series: None,
            values: vec![0.0; n_vars + mode.n_states()],
            leaves: vec![0.0; mode.leaves.n_outputs()],
            sides: vec![0.0; mode.leaves.n_outputs()],
            on_zero: vec![false; mode.leaves.n_outputs()],
            recorder_ws: recorder.workspace(),
            recorded: vec![0.0; recorder.n_outputs()],
            state: vec![0.0; mode.n_states()],
            recorder,
        })
    }

    /// The recorded variables at `t` and the state in `self.state`, into `self.recorded`.
    pub fn record_state(&mut self, t: f64) -> Result<(), EvalError> {
        let args = self.at(t).args(&self.state);
        self.recorder
            .eval_into(&args, &mut self.recorder_ws, &mut self.recorded)
    }

    fn at(&self, t: f64) -> Instant<'m> {
        Instant {
            t,
            p: self.p,
            d: self.d,
        }
    }

    /// Every variable's value at `(t, x)`, into `self.values`.
    pub fn values(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        let args = self.at(t).args(x);
        let values = &self.mode.values;
        let ws = self.values_ws.get_or_insert_with(|| values.workspace());
        values.eval_into(&args, ws, &mut self.values)
    }

    /// The condition leaves at `(t, x)`, into `self.leaves`.
    pub fn leaves(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        let args = self.at(t).args(x);
        let leaves = &self.mode.leaves;
        let ws = self.leaves_ws.get_or_insert_with(|| leaves.workspace());
        leaves.eval_into(&args, ws, &mut self.leaves)
    }

    /// The leaves at `(t, x)` into `self.leaves`, and the side of zero each takes just after
    /// `t` into `self.sides`. A leaf within what its rate covers in `1e-12·max(|t|, 1)` of
    /// zero sits on zero; its side is then the sign its Taylor series along the mode's
    /// trajectory takes [`AHEAD`]`·max(|t|, 1)` later, so that a normal force a ramp starts
    /// raising from zero counts as positive, one that stays at zero as zero, and a rate that
    /// is zero but for round-off (a Coulomb element's slip acceleration at its breakaway,
    /// where the sliding torque equals the holding torque) gives way to the next order.
    pub fn sides(&mut self, t: f64, x: &[f64]) -> Result<(), EvalError> {
        self.leaves(t, x)?;
        let at = self.at(t);
        let mode = self.mode;
        let series = self.series.get_or_insert_with(|| mode.series_buffers());
        mode.leaf_series(at, x, 2, None, series)?;
        let near = 1e-12 * t.abs().max(1.0);
        let mut any = false;
        for (j, &v) in self.leaves.iter().enumerate() {
            let rate = series.out[j][1];
            self.on_zero[j] = v == 0.0 || v.abs() <= rate.abs() * near;
            any |= self.on_zero[j];
        }
        if any {
            // Only the leaves on zero need the higher orders.
            let on_zero = Some(&self.on_zero[..]);
            mode.leaf_series(at, x, SERIES_LEN, on_zero, series)?;
        }
        let ahead = AHEAD * t.abs().max(1.0);
        for (j, &v) in self.leaves.iter().enumerate() {
            self.sides[j] = if self.on_zero[j] {
                side_ahead(&series.out[j], ahead)
            } else {
                v.signum()
            };
        }
        Ok(())
    }

    /// The leaves and their sides after [`Probe::sides`].
    pub fn leaf_sides(&self) -> LeafSides {
        LeafSides {
            leaves: self.leaves.clone(),
            sides: self.sides.clone(),
            on_zero: self.on_zero.clone(),
        }
    }

    /// The leaves and their sides after [`Probe::sides`] at `(t, x)`, with where.
    pub fn sides_at(&self, t: f64, x: &[f64]) -> SidesAt {
        SidesAt::new(t, x, self.d, self.p, self.leaf_sides())
    }

    /// Takes `known` as what [`Probe::sides`] would find (found at the same instant, state
    /// and discrete values in this mode).
    pub fn take_sides(&mut self, known: &LeafSides) {
        self.leaves.copy_from_slice(&known.leaves);
        self.sides.copy_from_slice(&known.sides);
        self.on_zero.copy_from_slice(&known.on_zero);
    }
}

/// How far after an instant (relative to `max(|t|, 1)`) a leaf on zero is judged: far below
/// what event location resolves, far above what a rate's round-off decides.
pub(crate) const AHEAD: f64 = 1e-9;

/// The sign of `s` without its constant term, `dt` after its instant: `Σ s[k]·dtᵏ` for
/// `k ≥ 1`, up to the first coefficient that cannot be formed (NaN); 0 if that is zero.
fn side_ahead(s: &Series, dt: f64) -> f64 {
    let formed = s.iter().skip(1).take_while(|c| !c.is_nan());
    let (mut sum, mut power) = (0.0, 1.0);
    for c in formed {
        power *= dt;
        sum += c * power;
    }
    if sum == 0.0 {
        0.0
    } else {
        sum.signum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_serve_again_only_where_they_were_found() {
        let sides = LeafSides {
            leaves: vec![0.0, 2.0],
            sides: vec![1.0, 1.0],
            on_zero: vec![true, false],
        };
        let found = SidesAt::new(0.5, &[1.0, -0.0], &[1, 0], &[3.0], sides);
        let at = |t: f64, x: &[f64], d: &[u32], p: &[f64]| found.clone().at(t, x, d, p);
        let again = at(0.5, &[1.0, -0.0], &[1, 0], &[3.0]).unwrap();
        assert_eq!(
            (again.leaves, again.on_zero),
            (vec![0.0, 2.0], vec![true, false])
        );
        let next = f64::from_bits(0.5f64.to_bits() + 1);
        assert!(at(next, &[1.0, -0.0], &[1, 0], &[3.0]).is_none());
        // −0 and 0 are equal, but not the same state.
        assert!(at(0.5, &[1.0, 0.0], &[1, 0], &[3.0]).is_none());
        assert!(at(0.5, &[1.0], &[1, 0], &[3.0]).is_none());
        assert!(at(0.5, &[1.0, -0.0], &[1, 1], &[3.0]).is_none());
        assert!(at(0.5, &[1.0, -0.0], &[1, 0], &[4.0]).is_none());
    }

    #[test]
    fn a_rate_of_round_off_gives_way_to_the_next_order() {
        assert_eq!(side_ahead(&[0.0, -1e-16, 1.0, 0.0, 0.0], 1e-9), 1.0);
        assert_eq!(side_ahead(&[0.0, 1e-16, -1.0, 0.0, 0.0], 1e-9), -1.0);
    }

    #[test]
    fn a_real_rate_decides() {
        assert_eq!(side_ahead(&[0.0, -1e-3, 1.0, 0.0, 0.0], 1e-9), -1.0);
        assert_eq!(side_ahead(&[5.0, 0.0, 0.0, 2.0, -1.0], 1e-9), 1.0);
    }

    #[test]
    fn zero_and_unformed_series_have_no_side() {
        assert_eq!(side_ahead(&[0.0; SERIES_LEN], 1e-9), 0.0);
        assert_eq!(side_ahead(&[0.0, f64::NAN, 1.0, 0.0, 0.0], 1e-9), 0.0);
        assert_eq!(side_ahead(&[0.0, 2.0, f64::NAN, 0.0, 0.0], 1e-9), 1.0);
    }

    use clutchwork_core::{der, Component, Condition, HybridSystem, Model, ModelError, Scope};

    /// A guard on `x`, with `der(x) = y` and `der(y) = 2·c`: its leaf is `x`, of rate `y` and
    /// second-order coefficient `c`.
    struct Guard {
        c: f64,
    }

    impl Component for Guard {
        fn type_name(&self) -> &'static str {
            "Guard"
        }
        fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
            let x = s.var_start("x", "1", 0.0)?;
            let y = s.var_start("y", "1", 0.0)?;
            s.eq(der(&x), &y)?;
            s.eq(der(&y), 2.0 * self.c)?;
            let mode = s.modes("mode", &["below", "above"], 0)?;
            s.transition(mode, &[0], 1, Condition::gt(x.clone()), "rises")
        }
    }

    /// The side of zero the guard's leaf `x` takes just after `t`, with `x` and its rate
    /// `y` given at `t` and second-order coefficient `c`.
    fn side(t: f64, x: f64, y: f64, c: f64) -> f64 {
        let mut m = Model::new("probe");
        m.add("g", Guard { c }).unwrap();
        let sys = HybridSystem::new(m).unwrap();
        let p = sys.model().param_values();
        let d = sys.initial_discretes(t);
        let mode = sys.mode(&d).unwrap();
        let vars = sys.model().vars();
        let mut values = vec![0.0; vars.len()];
        for (name, v) in [("g.x", x), ("g.y", y)] {
            let k = vars.iter().position(|var| var.path == name).unwrap();
            values[k] = v;
        }
        let state = crate::events::gather(&mode, &values);
        let mut probe = Probe::new(&mode, &p, &d, vars.len(), &[]).unwrap();
        probe.sides(t, &state).unwrap();
        assert_eq!(probe.sides.len(), 1);
        probe.sides[0]
    }

    /// A leaf farther from zero than its rate covers in `1e-12·max(|t|, 1)` keeps its own
    /// sign, whatever its rate says.
    #[test]
    fn a_leaf_off_zero_keeps_its_sign() {
        assert_eq!(side(0.0, -0.5, 1.0, 0.0), -1.0);
        assert_eq!(side(0.0, 0.5, -1.0, 0.0), 1.0);
        assert_eq!(side(1000.0, -2e-9, 1.0, 0.0), -1.0);
    }

    /// Within what its rate covers in `1e-12·max(|t|, 1)`, a leaf sits on zero and takes
    /// the side its rate heads to: at `t = 1000` that reach is `1e-9` per unit rate.
    #[test]
    fn a_leaf_within_its_rate_s_reach_of_zero_takes_the_side_it_heads_to() {
        assert_eq!(side(1000.0, -0.5e-9, 1.0, 0.0), 1.0);
        assert_eq!(side(1000.0, 0.5e-9, -1.0, 0.0), -1.0);
        assert_eq!(side(0.0, 0.0, -1.0, 0.0), -1.0);
    }

    /// On zero with no rate, the second order decides.
    #[test]
    fn a_leaf_on_zero_without_rate_takes_the_side_of_its_curvature() {
        assert_eq!(side(0.0, 0.0, 0.0, 1.0), 1.0);
        assert_eq!(side(0.0, 0.0, 0.0, -1.0), -1.0);
        assert_eq!(side(0.0, 0.0, 0.0, 0.0), 0.0);
    }

    /// The side is judged `AHEAD·max(|t|, 1)` after the instant: a small rate against a
    /// curvature of the other sign decides at `t = 0` (`1e-9` ahead, the rate's term
    /// dominates) and loses at `t = 1000` (`1e-6` ahead, the curvature's does).
    #[test]
    fn the_side_is_judged_ahead_in_proportion_to_the_time() {
        assert_eq!(side(0.0, 0.0, -1e-3, 1.0), -1.0);
        assert_eq!(side(1000.0, 0.0, -1e-7, 1.0), 1.0);
        assert_eq!(side(1000.0, 0.0, -1e-5, 1.0), -1.0);
    }
}
