//! The discrete part of a model: modes, conditions and transitions.

use serde::{Deserialize, Serialize};

use crate::model::expr::Expr;
use crate::model::ids::{DiscreteId, VarId};

/// The direction of a zero crossing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Direction {
    /// From negative to positive.
    Rising,
    /// From positive to negative.
    Falling,
}

/// A comparison of an expression with zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Relation {
    /// `e > 0`
    Gt,
    /// `e ≥ 0`
    Ge,
    /// `e < 0`
    Lt,
    /// `e ≤ 0`
    Le,
}

impl Relation {
    /// Whether `value` satisfies the relation.
    pub fn holds(self, value: f64) -> bool {
        match self {
            Relation::Gt => value > 0.0,
            Relation::Ge => value >= 0.0,
            Relation::Lt => value < 0.0,
            Relation::Le => value <= 0.0,
        }
    }

    /// The crossing direction that makes the relation become true.
    pub fn becomes_true(self) -> Direction {
        match self {
            Relation::Gt | Relation::Ge => Direction::Rising,
            Relation::Lt | Relation::Le => Direction::Falling,
        }
    }

    /// The symbol, for printing.
    pub fn symbol(self) -> &'static str {
        match self {
            Relation::Gt => ">",
            Relation::Ge => ">=",
            Relation::Lt => "<",
            Relation::Le => "<=",
        }
    }
}

/// When a transition fires.
#[derive(Clone, Debug)]
pub enum Condition {
    /// The expression crossed zero in the direction during continuous integration (an edge;
    /// true only at the event where the crossing happened, before any other mode change).
    Crosses(Expr, Direction),
    /// The relation holds just after the event instant (a level, re-checked in every event
    /// iteration and monitored by a zero-crossing so that it is noticed when it becomes
    /// true). An expression exactly on zero is judged by where it is heading: `fn > 0`
    /// holds at the instant a ramp starts raising `fn` from zero.
    Holds(Expr, Relation),
    /// The relation holds for the value at the event instant (on zero is on zero, wherever
    /// it heads). Not monitored: it only chooses between transitions at events that other
    /// leaves raise (a clutch engaging slides the way its slip already is, or sticks).
    Now(Expr, Relation),
    /// Every condition holds.
    All(Vec<Condition>),
    /// At least one condition holds.
    Any(Vec<Condition>),
}

impl Condition {
    /// `e > 0`.
    pub fn gt(e: impl Into<Expr>) -> Condition {
        Condition::Holds(e.into(), Relation::Gt)
    }
    /// `e ≥ 0`.
    pub fn ge(e: impl Into<Expr>) -> Condition {
        Condition::Holds(e.into(), Relation::Ge)
    }
    /// `e < 0`.
    pub fn lt(e: impl Into<Expr>) -> Condition {
        Condition::Holds(e.into(), Relation::Lt)
    }
    /// `e ≤ 0`.
    pub fn le(e: impl Into<Expr>) -> Condition {
        Condition::Holds(e.into(), Relation::Le)
    }
    /// `e > 0` at the instant (see [`Condition::Now`]).
    pub fn now_gt(e: impl Into<Expr>) -> Condition {
        Condition::Now(e.into(), Relation::Gt)
    }
    /// `e < 0` at the instant (see [`Condition::Now`]).
    pub fn now_lt(e: impl Into<Expr>) -> Condition {
        Condition::Now(e.into(), Relation::Lt)
    }
    /// `e` crosses zero upwards.
    pub fn rises(e: impl Into<Expr>) -> Condition {
        Condition::Crosses(e.into(), Direction::Rising)
    }
    /// `e` crosses zero downwards.
    pub fn falls(e: impl Into<Expr>) -> Condition {
        Condition::Crosses(e.into(), Direction::Falling)
    }
    /// Both hold.
    pub fn and(self, other: Condition) -> Condition {
        match self {
            Condition::All(mut v) => {
                v.push(other);
                Condition::All(v)
            }
            c => Condition::All(vec![c, other]),
        }
    }

    /// Every leaf comparison, in evaluation order.
    pub fn leaves(&self) -> Vec<Leaf<'_>> {
        let mut out = Vec::new();
        self.collect_leaves(&mut out);
        out
    }

    fn collect_leaves<'a>(&'a self, out: &mut Vec<Leaf<'a>>) {
        match self {
            Condition::Crosses(e, d) => out.push(Leaf {
                expr: e,
                kind: LeafKind::Edge(*d),
            }),
            Condition::Holds(e, r) => out.push(Leaf {
                expr: e,
                kind: LeafKind::Level(*r),
            }),
            Condition::Now(e, r) => out.push(Leaf {
                expr: e,
                kind: LeafKind::Instant(*r),
            }),
            Condition::All(cs) | Condition::Any(cs) => {
                cs.iter().for_each(|c| c.collect_leaves(out))
            }
        }
    }

    /// Evaluates the condition; `leaf(i)` gives the truth of leaf `i` (in [`Condition::leaves`]
    /// order).
    pub fn evaluate(&self, leaf: &mut dyn FnMut(usize) -> bool) -> bool {
        let mut next = 0;
        self.eval_rec(leaf, &mut next)
    }

    fn eval_rec(&self, leaf: &mut dyn FnMut(usize) -> bool, next: &mut usize) -> bool {
        match self {
            Condition::Crosses(..) | Condition::Holds(..) | Condition::Now(..) => {
                let i = *next;
                *next += 1;
                leaf(i)
            }
            Condition::All(cs) => {
                // Evaluate every child so that leaf numbering stays aligned.
                let mut all = true;
                for c in cs {
                    all &= c.eval_rec(leaf, next);
                }
                all
            }
            Condition::Any(cs) => {
                let mut any = false;
                for c in cs {
                    any |= c.eval_rec(leaf, next);
                }
                any
            }
        }
    }
}

/// A comparison at the leaf of a condition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeafKind {
    /// A zero crossing in a direction.
    Edge(Direction),
    /// A relation that holds or not just after the instant.
    Level(Relation),
    /// A relation that holds or not at the instant, not monitored.
    Instant(Relation),
}

/// One leaf of a condition.
#[derive(Clone, Copy, Debug)]
pub struct Leaf<'a> {
    /// The expression compared with zero.
    pub expr: &'a Expr,
    /// How it is compared.
    pub kind: LeafKind,
}

impl Leaf<'_> {
    /// Whether the leaf is monitored as a zero crossing (every kind but [`LeafKind::Instant`]).
    pub fn is_watched(&self) -> bool {
        !matches!(self.kind, LeafKind::Instant(_))
    }

    /// The crossing direction that can make the leaf true.
    pub fn direction(&self) -> Direction {
        match self.kind {
            LeafKind::Edge(d) => d,
            LeafKind::Level(r) | LeafKind::Instant(r) => r.becomes_true(),
        }
    }
}

/// A change of a component's mode.
#[derive(Clone, Debug)]
pub struct Transition {
    /// The discrete variable (the component's mode).
    pub discrete: DiscreteId,
    /// The modes it leaves.
    pub from: Vec<u32>,
    /// The mode it enters.
    pub to: u32,
    /// When it fires.
    pub when: Condition,
    /// Variables re-initialised when it fires, to expressions of the values just before.
    pub reinit: Vec<(VarId, Expr)>,
    /// A short description for the event log (e.g. `stuck -> forward (breakaway)`).
    pub label: String,
}
