//! Zero-crossing detection: the guards of a mode are compared after every step with the sign
//! they had last time they were non-zero; a crossing is located on the dense output by the
//! Illinois method, and every guard that crossed by then belongs to the same event.

use clutchwork_core::compile::mode::{CompiledMode, Guard};
use clutchwork_core::compile::tape::EvalError;
use clutchwork_core::Direction;

use crate::probe::{LeafSides, Probe};

/// Why watching failed.
#[derive(Debug)]
pub(crate) enum WatchError {
    /// The mode could not be evaluated.
    Eval(EvalError),
    /// The dense output could not be evaluated.
    Trajectory(String),
    /// The guard of this transition left zero and came back within one step, too briefly
    /// to be resolved.
    Unresolved(usize),
}

impl From<EvalError> for WatchError {
    fn from(e: EvalError) -> WatchError {
        WatchError::Eval(e)
    }
}

/// A located crossing: the time just after it, the state there, and the leaves that crossed.
pub(crate) struct Crossing {
    pub t: f64,
    pub x: Vec<f64>,
    pub crossed: Vec<usize>,
}

/// The state of a phase's trajectory at a time within the last step.
pub(crate) type StateAt<'a> = dyn FnMut(f64, &mut [f64]) -> Result<(), String> + 'a;

/// Watches one mode's guards along a continuous phase.
pub(crate) struct Watcher {
    /// Per guard, the sign it had when last seen off zero.
    reference: Vec<f64>,
    /// Per guard, whether its reference is the side it was heading to on zero at the start
    /// rather than a value seen: then it may have left zero to the firing side and come back.
    from_rate: Vec<bool>,
    x: Vec<f64>,
}

/// How close to a step's start the search for a guard that left zero the other way begins:
/// `2⁻⁶⁰` of the step, within an ulp of the start unless the step is longer than `2⁸` times
/// the start time.
const SEARCH_HALVINGS: i32 = 60;

fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn crosses(direction: Direction, reference: f64, value: f64) -> bool {
    match direction {
        Direction::Rising => reference < 0.0 && value > 0.0,
        Direction::Falling => reference > 0.0 && value < 0.0,
    }
}

/// The sign of a guard before it crosses.
fn before(direction: Direction) -> f64 {
    match direction {
        Direction::Rising => -1.0,
        Direction::Falling => 1.0,
    }
}

fn after(direction: Direction, v: f64) -> bool {
    match direction {
        Direction::Rising => v > 0.0,
        Direction::Falling => v < 0.0,
    }
}

impl Watcher {
    /// Starts watching at `(t0, x0)`. A guard sitting on zero (see [`Probe::sides`]) takes
    /// the side it is heading to, so it fires when it comes back but not at once; the second
    /// value lists the guards on zero heading across, which cross at once. A guard on zero
    /// that is not moving counts as before its crossing, so it fires as soon as it leaves
    /// zero the firing way.
    /// `known`: the sides at `(t0, x0)` if found already (by the event that ended there).
    pub fn start(
        probe: &mut Probe,
        t0: f64,
        x0: &[f64],
        known: Option<&LeafSides>,
    ) -> Result<(Watcher, Vec<usize>), WatchError> {
        match known {
            Some(known) => probe.take_sides(known),
            None => probe.sides(t0, x0)?,
        }
        let mut immediate = Vec::new();
        let mut from_rate = Vec::with_capacity(probe.mode.guards.len());
        let reference = probe
            .mode
            .guards
            .iter()
            .map(|g| {
                let (v, heading) = (probe.leaves[g.leaf], probe.sides[g.leaf]);
                let on_zero = probe.on_zero[g.leaf];
                from_rate.push(on_zero && heading != 0.0);
                if !on_zero {
                    return sign(v);
                }
                if after(g.direction, heading) {
                    immediate.push(g.leaf);
                }
                if heading == 0.0 {
                    before(g.direction)
                } else {
                    heading
                }
            })
            .collect();
        Ok((
            Watcher {
                reference,
                from_rate,
                x: x0.to_vec(),
            },
            immediate,
        ))
    }

    fn crossed(&self, mode: &CompiledMode, leaves: &[f64]) -> Vec<usize> {
        (0..mode.guards.len())
            .filter(|&k| {
                crosses(
                    mode.guards[k].direction,
                    self.reference[k],
                    leaves[mode.guards[k].leaf],
                )
            })
            .collect()
    }

    /// Checks the step `(t_prev, t]` that ended at state `x`; returns the first crossing in it,
    /// located on `state_at`, or updates the references and returns `None`. Guards that
    /// cross within a few ulps of the first are reported with it, as one event at the
    /// latest of their times.
    pub fn step(
        &mut self,
        probe: &mut Probe,
        t_prev: f64,
        t: f64,
        x: &[f64],
        state_at: &mut StateAt<'_>,
    ) -> Result<Option<Crossing>, WatchError> {
        probe.leaves(t, x)?;
        let crossing = self.crossed(probe.mode, &probe.leaves);
        if crossing.is_empty() {
            self.pass(probe);
            return Ok(None);
        }
        let mode = probe.mode;
        let mut located = Vec::with_capacity(crossing.len());
        for &k in &crossing {
            let guard = &mode.guards[k];
            let from_rate = self.from_rate[k];
            match self.locate(probe, state_at, guard, from_rate, t_prev, t)? {
                Some(tr) => located.push((k, tr)),
                None => return Err(WatchError::Unresolved(guard.transition)),
            }
        }
        let earliest = located.iter().map(|&(_, tr)| tr).fold(t, f64::min);
        let together = 64.0 * f64::EPSILON * earliest.abs().max(1.0);
        let event = located
            .iter()
            .map(|&(_, tr)| tr)
            .filter(|&tr| tr - earliest <= together)
            .fold(earliest, f64::max);
        // The guards located with the first crossed, even one that round-off puts back on
        // zero at the event's time; so did any other across there.
        let mut crossed: Vec<usize> = located
            .iter()
            .filter(|&&(_, tr)| tr <= event)
            .map(|&(k, _)| mode.guards[k].leaf)
            .collect();
        self.eval(probe, state_at, event)?;
        crossed.extend(
            self.crossed(probe.mode, &probe.leaves)
                .into_iter()
                .map(|k| probe.mode.guards[k].leaf),
        );
        crossed.sort_unstable();
        crossed.dedup();
        Ok(Some(Crossing {
            t: event,
            x: self.x.clone(),
            crossed,
        }))
    }

    /// Takes the signs of the leaves in `probe` as the new references: after every step
    /// without a crossing, and just after a crossing that fired nothing, so that it is not
    /// reported again.
    pub fn pass(&mut self, probe: &Probe) {
        for (k, g) in probe.mode.guards.iter().enumerate() {
            let v = probe.leaves[g.leaf];
            if v != 0.0 {
                self.reference[k] = sign(v);
                self.from_rate[k] = false;
            }
        }
    }

    fn eval(
        &mut self,
        probe: &mut Probe,
        state_at: &mut StateAt<'_>,
        t: f64,
    ) -> Result<(), WatchError> {
        state_at(t, &mut self.x).map_err(WatchError::Trajectory)?;
        probe.leaves(t, &self.x)?;
        Ok(())
    }

    /// Locates `guard`'s crossing in `(a, b)` by the Illinois method; returns a time just
    /// after it, within a few ulps, or `None` if the guard left zero and came back within
    /// the step too briefly to be resolved.
    fn locate(
        &mut self,
        probe: &mut Probe,
        state_at: &mut StateAt<'_>,
        guard: &Guard,
        from_rate: bool,
        mut a: f64,
        mut b: f64,
    ) -> Result<Option<f64>, WatchError> {
        let (leaf, direction) = (guard.leaf, guard.direction);
        self.eval(probe, state_at, b)?;
        let mut fb = probe.leaves[leaf];
        self.eval(probe, state_at, a)?;
        let mut fa = probe.leaves[leaf];
        // A guard last seen before its crossing that is on zero at the start of the step left
        // zero in it: the bracket holds; if the dense output puts it across already, it
        // crossed on arriving there. One whose reference came from its rate on zero heads
        // away from its crossing there, though the dense output may put it a hair across:
        // find where it was on the other side, outward from `a` by doubling distances, so
        // that a return however soon after `a` is bracketed.
        if !from_rate && after(direction, fa) {
            return Ok(Some(a));
        }
        if from_rate && (after(direction, fa) || fa == 0.0) {
            let mut found = None;
            for halvings in (1..=SEARCH_HALVINGS).rev() {
                let c = a + (b - a) * 0.5f64.powi(halvings);
                if c <= a {
                    continue;
                }
                self.eval(probe, state_at, c)?;
                let v = probe.leaves[leaf];
                if !after(direction, v) && v != 0.0 {
                    found = Some((c, v));
                    break;
                }
            }
            match found {
                Some(f) => (a, fa) = f,
                None => return Ok(None),
            }
        }
        let tol = 4.0 * f64::EPSILON * b.abs().max(1e-6);
        let mut side = 0;
        for iteration in 0..200 {
            if b - a <= tol {
                break;
            }
            // Regula falsi with Illinois weight halving; every fourth step bisects so the
            // bracket always shrinks.
            let mut c = if iteration % 4 == 3 || fa == fb {
                0.5 * (a + b)
            } else {
                (a * fb - b * fa) / (fb - fa)
            };
            if !(c > a && c < b) {
                c = 0.5 * (a + b);
            }
            self.eval(probe, state_at, c)?;
            let fc = probe.leaves[leaf];
            if after(direction, fc) {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
        }
        Ok(Some(b))
    }
}
