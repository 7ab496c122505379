//! The stick/slip state machine shared by every friction element (and the ideal clutch).

use clutchwork_core::{Condition, Expr, ModeVar, ModelError, Scope};

/// Mode value: not engaged, transmits nothing.
pub(crate) const FREE: u32 = 0;
/// Mode value: no relative motion; the torque is whatever holds it (a constraint's reaction).
pub(crate) const STUCK: u32 = 1;
/// Mode value: sliding with positive relative speed.
pub(crate) const FORWARD: u32 = 2;
/// Mode value: sliding with negative relative speed.
pub(crate) const BACKWARD: u32 = 3;

/// The mode names of the friction elements, indexed by mode value.
pub(crate) const FRICTION_MODES: [&str; 4] = ["free", "stuck", "forward", "backward"];

/// The Modelica library's code of each mode (its `PartialFriction.mode`), indexed by mode
/// value: free 2, stuck 0, forward 1, backward −1.
const MSL_CODES: [i32; 4] = [2, 0, 1, -1];

/// What an element does when it becomes engaged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Engage {
    /// Slides in the direction of the relative speed, or sticks if it is zero (friction).
    BySlip,
    /// Locks at once, an inelastic collision if the sides slip (an ideal clutch).
    Lock,
}

/// The directions an element can slide in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Directions {
    /// Forward and backward.
    Both,
    /// Forward only: the element holds any backward torque (a freewheel).
    ForwardOnly,
}

/// Sliding: the torque while sliding each way and the holding torques at which a stuck
/// element breaks away.
pub(crate) struct Sliding {
    /// The torque while sliding forward.
    pub forward: Expr,
    /// The torque while sliding backward.
    pub backward: Expr,
    /// Stuck, a holding torque above this breaks it away forward.
    pub upper: Expr,
    /// Stuck, a holding torque below this breaks it away backward.
    pub lower: Expr,
}

impl Sliding {
    /// Friction alike both ways: `±torque` while sliding (`torque`, an expression of `|slip|`,
    /// is its magnitude), held within `±limit` while stuck.
    pub(crate) fn symmetric(torque: Expr, limit: Expr) -> Sliding {
        Sliding {
            backward: -&torque,
            forward: torque,
            lower: -&limit,
            upper: limit,
        }
    }
}

/// The stick/slip machine: modes free / stuck / forward / backward (names given per
/// element) with the Modelica Standard Library's `PartialFriction` semantics, adapted to an
/// engine with velocity-level constraints and event iteration.
///
/// - free: `tau = 0`;
/// - stuck: the constraint `slip = 0`; `tau` is its reaction (the holding torque). With a
///   finite static limit it is a holding constraint: impulses do not pass through it, and an
///   impact that leaves it slipping breaks it away (forward or backward by the slip's sign);
/// - forward: `tau = sliding.forward`; backward: `tau = sliding.backward` (`±` the sliding
///   torque for friction alike both ways, [`Sliding::symmetric`]).
///
/// Transitions, in priority order (the first that holds fires; the event iteration then
/// re-checks from the new mode):
/// 1. stuck / forward / backward → free when `normal ≤ 0` (level);
/// 2. stuck → forward when `tau > sliding.upper`, stuck → backward when
///    `tau < sliding.lower` (levels, watched only while stuck);
/// 3. forward → stuck when `slip` falls through 0, backward → stuck when it rises through 0
///    (edges; if the holding torque then exceeds the limit, the next pass slides on);
/// 4. free → forward / backward / stuck when `normal > 0` just after the instant (a normal
///    force rising from exactly zero engages where it starts), by the sign of `slip` at the
///    instant ([`Engage::BySlip`]), or free → stuck at once ([`Engage::Lock`]). Only the
///    normal force is watched for this: while free the slip's sign raises no events.
///
/// Every level condition is judged just after the instant: a normal force that is zero and
/// rising does not release the element, and the breakaway compares the holding torque with
/// the static limit where both are heading, so an element engaged by a ramp from zero
/// against a torque slides at once, one engaged without a torque sticks.
///
/// The machine starts free; the event iteration at the start puts it where the initial
/// values say (so an engaged element starts sliding, or stuck, as the Modelica library's
/// `initial()` terms do).
pub(crate) struct StickSlip {
    /// The relative speed as an expression of flange speeds (the constraint while stuck).
    pub slip: Expr,
    /// The transmitted torque (or force), positive in the sense of `slip`.
    pub tau: Expr,
    /// Engaged while positive (the normal force); `None`: always engaged.
    pub normal: Option<Expr>,
    /// How it slides; `None`: it never slips once stuck (modes free and stuck only).
    pub sliding: Option<Sliding>,
    /// What engaging does.
    pub engage: Engage,
    /// The directions it slides in.
    pub directions: Directions,
    /// The mode names, indexed by [`FREE`], [`STUCK`], [`FORWARD`], [`BACKWARD`].
    pub names: [&'static str; 4],
}

impl StickSlip {
    /// A friction element that engages by the sign of its slip, slides with `sliding` in
    /// `directions`, and names its modes `free`, `stuck`, `forward`, `backward`.
    pub(crate) fn friction(
        slip: Expr,
        tau: Expr,
        normal: Option<Expr>,
        sliding: Sliding,
        directions: Directions,
    ) -> StickSlip {
        StickSlip {
            slip,
            tau,
            normal,
            sliding: Some(sliding),
            engage: Engage::BySlip,
            directions,
            names: FRICTION_MODES,
        }
    }

    /// Declares the Modelica library's flags of a friction element as observed variables:
    /// `free`, `locked` (stuck), and where it slides, `startForward` / `startBackward`: 1 at
    /// the instant a stuck element breaks away that way, while its slip is still exactly
    /// zero (the library holds them over the instants between the breakaway event and the
    /// one where the slip leaves zero; here both are one event).
    fn observe_flags(&self, s: &mut Scope, m: ModeVar, n_modes: usize) -> Result<(), ModelError> {
        let flag = |on: u32| -> Vec<Expr> {
            (0..n_modes as u32)
                .map(|k| Expr::c(f64::from(u8::from(k == on))))
                .collect()
        };
        s.observe("free", "1", m.select(flag(FREE)))?;
        s.observe("locked", "1", m.select(flag(STUCK)))?;
        if n_modes > FORWARD as usize {
            let at_rest = 1.0 - self.slip.abs().sign();
            let start = |way: u32| -> Vec<Expr> {
                (0..n_modes as u32)
                    .map(|k| {
                        if k == way {
                            at_rest.clone()
                        } else {
                            Expr::zero()
                        }
                    })
                    .collect()
            };
            s.observe("startForward", "1", m.select(start(FORWARD)))?;
            if n_modes > BACKWARD as usize {
                s.observe("startBackward", "1", m.select(start(BACKWARD)))?;
            }
        }
        Ok(())
    }

    /// States the machine's equations and transitions on `s`; returns its mode variable
    /// (named `mode`, observed with the library's codes: −1 backward, 0 stuck, 1 forward,
    /// 2 free).
    pub(crate) fn build(self, s: &mut Scope) -> Result<ModeVar, ModelError> {
        let n_modes = match (&self.sliding, self.directions) {
            (None, _) => 2,
            (Some(_), Directions::ForwardOnly) => 3,
            (Some(_), Directions::Both) => 4,
        };
        let has = |m: u32| (m as usize) < n_modes;
        let coded: Vec<(&str, i32)> = self.names[..n_modes]
            .iter()
            .copied()
            .zip(MSL_CODES)
            .collect();
        let m = s.coded_modes("mode", &coded, FREE)?;
        self.observe_flags(s, m, n_modes)?;
        let label = |from: u32, to: u32, why: &str| {
            format!(
                "{} -> {} ({why})",
                self.names[from as usize], self.names[to as usize]
            )
        };
        let tau = &self.tau;
        let slip = &self.slip;

        s.eq_in(m.is(&[FREE]), tau, 0.0)?;
        if self.sliding.is_some() && has(BACKWARD) {
            // Static friction holds the stick with a bounded torque, which carries no
            // impulse: an impact (a clutch locking onto a stuck wheel) breaks it away in the
            // direction the impact leaves it slipping.
            s.holding_constraint_in(m.is(&[STUCK]), slip.clone(), tau, m, FORWARD, BACKWARD)?;
        } else {
            s.constraint_in(m.is(&[STUCK]), slip.clone())?;
        }
        if let Some(sl) = &self.sliding {
            s.eq_in(m.is(&[FORWARD]), tau, &sl.forward)?;
            if has(BACKWARD) {
                s.eq_in(m.is(&[BACKWARD]), tau, &sl.backward)?;
            }
        }

        let engaged: Vec<u32> = (STUCK..n_modes as u32).collect();
        if let Some(normal) = &self.normal {
            for &from in &engaged {
                s.transition(
                    m,
                    &[from],
                    FREE,
                    Condition::le(normal.clone()),
                    &label(from, FREE, "released"),
                )?;
            }
        }
        if let Some(sl) = &self.sliding {
            s.transition(
                m,
                &[STUCK],
                FORWARD,
                Condition::gt(tau - &sl.upper),
                &label(STUCK, FORWARD, "breakaway"),
            )?;
            if has(BACKWARD) {
                s.transition(
                    m,
                    &[STUCK],
                    BACKWARD,
                    Condition::lt(tau - &sl.lower),
                    &label(STUCK, BACKWARD, "breakaway"),
                )?;
            }
            s.transition(
                m,
                &[FORWARD],
                STUCK,
                Condition::falls(slip.clone()),
                &label(FORWARD, STUCK, "sticks"),
            )?;
            if has(BACKWARD) {
                s.transition(
                    m,
                    &[BACKWARD],
                    STUCK,
                    Condition::rises(slip.clone()),
                    &label(BACKWARD, STUCK, "sticks"),
                )?;
            }
        }

        // Engaging: the normal force is positive just after the instant (so a ramp from zero
        // engages where it starts); without one, always (the empty conjunction). The element
        // then slides the way it slips at the instant, or sticks; stuck, its static limit at
        // once decides whether the torque that holds it breaks it away (at the start of a
        // ramp the limit is zero, so any torque does). Only the normal force is watched: the
        // slip's sign raises no events while nothing can engage.
        let engage = match &self.normal {
            Some(n) => Condition::gt(n.clone()),
            None => Condition::All(Vec::new()),
        };
        if self.engage == Engage::BySlip && self.sliding.is_some() {
            s.transition(
                m,
                &[FREE],
                FORWARD,
                engage.clone().and(Condition::now_gt(slip.clone())),
                &label(FREE, FORWARD, "engaged"),
            )?;
            if has(BACKWARD) {
                s.transition(
                    m,
                    &[FREE],
                    BACKWARD,
                    engage.clone().and(Condition::now_lt(slip.clone())),
                    &label(FREE, BACKWARD, "engaged"),
                )?;
            }
        }
        s.transition(m, &[FREE], STUCK, engage, &label(FREE, STUCK, "engaged"))?;
        Ok(m)
    }
}
