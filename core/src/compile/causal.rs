//! Causalisation: solving a mode's equations, block by block, for the derivatives of the
//! states and the algebraic variables, as expressions of time and the states.
//!
//! Scalar blocks that are linear in their unknown are solved symbolically; larger linear
//! blocks (a locked clutch couples two accelerations and a torque) become [`Node::Solve`]
//! nodes, factorised numerically when evaluated; blocks that are not linear in their
//! unknowns become [`Node::Newton`] nodes, solved by Newton's method with their exact
//! Jacobian. A linear block singular at the parameters' values is rejected by name. The result is an explicit ODE
//! `x' = g(t, x)` whose Jacobian is exact by symbolic differentiation (through the solves).

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::compile::diff::{diff, Wrt};
use crate::compile::eval::parametric_value;
use crate::compile::flatten::{FlatMode, Origin};
use crate::compile::linalg::Lu;
use crate::compile::structure::{Blt, Unknown};
use crate::model::error::ModelError;
use crate::model::expr::{Expr, LinearSystem, Node, NonlinearSystem, SparseMatrix};
use crate::model::ids::VarId;
use crate::model::Model;

/// The solution of a mode: every unknown as an expression of `t`, the states and parameters.
#[derive(Clone, Debug)]
pub struct Solution {
    /// `der(x)` of each state, in the mode's state order.
    pub derivatives: Vec<Expr>,
    /// Every model variable's value (states are themselves, aliases their alias value).
    pub values: Vec<Expr>,
    /// Each state's index in `derivatives`.
    state_index: HashMap<VarId, usize>,
}

impl Solution {
    /// An estimate of the heap bytes it holds (its expressions by [`Expr::dag_bytes`]).
    pub(crate) fn heap_bytes(&self) -> usize {
        Expr::dag_bytes(self.derivatives.iter().chain(&self.values))
            + std::mem::size_of::<Expr>() * (self.derivatives.len() + self.values.len())
            + self.state_index.capacity() * (std::mem::size_of::<(VarId, usize)>() + 1)
    }
}

fn wrt(u: Unknown) -> Wrt {
    match u {
        Unknown::Der(v) => Wrt::Der(v),
        Unknown::Var(v) => Wrt::Var(v),
    }
}

fn is_leaf(n: &Node, u: Unknown) -> bool {
    matches!((n, u), (Node::Der(a), Unknown::Der(b)) if *a == b)
        || matches!((n, u), (Node::Var(a), Unknown::Var(b)) if *a == b)
}

/// Blocks of more unknowns than this find which unknowns each residual reads before
/// differentiating it (smaller ones differentiate by each: cheaper than looking).
const SPARSE_BLOCK: usize = 4;

/// A block's unknowns, to find a leaf's column: by a scan in a small block, by hash in a
/// large one.
struct BlockUnknowns<'u> {
    unknowns: &'u [Unknown],
    /// By unknown, its column, in a block of more than [`SPARSE_BLOCK`] unknowns.
    column: Option<HashMap<Unknown, usize>>,
}

impl<'u> BlockUnknowns<'u> {
    fn new(unknowns: &'u [Unknown]) -> BlockUnknowns<'u> {
        let column = (unknowns.len() > SPARSE_BLOCK)
            .then(|| unknowns.iter().enumerate().map(|(c, &u)| (u, c)).collect());
        BlockUnknowns { unknowns, column }
    }

    /// Whether the block is large enough to look up which unknowns a residual reads.
    fn sparse(&self) -> bool {
        self.column.is_some()
    }

    /// The column of the block unknown the leaf `n` is, if it is one.
    fn column_of(&self, n: &Node) -> Option<usize> {
        let Some(column) = &self.column else {
            return self.unknowns.iter().position(|&u| is_leaf(n, u));
        };
        let u = match n {
            Node::Der(v) => Unknown::Der(*v),
            Node::Var(v) => Unknown::Var(*v),
            _ => return None,
        };
        column.get(&u).copied()
    }
}

/// Solves the blocks in order.
pub fn solve(model: &Model, flat: &FlatMode, blt: &Blt) -> Result<Solution, ModelError> {
    let params = model.param_values();
    let mut known: HashMap<Unknown, Expr> = HashMap::default();
    let substitute = |e: &Expr, known: &HashMap<Unknown, Expr>| {
        e.map_leaves(&mut |n| match n {
            Node::Der(v) => known.get(&Unknown::Der(*v)).cloned(),
            Node::Var(v) => known.get(&Unknown::Var(*v)).cloned(),
            _ => None,
        })
    };
    for block in &blt.blocks {
        let unknowns: Vec<Unknown> = block
            .iter()
            .map(|&e| blt.unknowns[blt.matching[e]])
            .collect();
        let residuals: Vec<Expr> = block
            .iter()
            .map(|&e| substitute(&flat.equations[e].residual, &known))
            .collect();
        // The coefficients ∂F/∂u; linear if none of them reads a block unknown. In a large
        // block a residual is differentiated only by the unknowns it reads (a few each).
        let block_unknowns = BlockUnknowns::new(&unknowns);
        let mut entries = Vec::new();
        let mut linear = true;
        for (r, f) in residuals.iter().enumerate() {
            let mut columns = Vec::new();
            if block_unknowns.sparse() {
                f.visit(&mut |e| columns.extend(block_unknowns.column_of(e.node())));
                columns.sort_unstable();
                columns.dedup();
            } else {
                columns.extend(0..unknowns.len());
            }
            for c in columns {
                let a = diff(f, wrt(unknowns[c]));
                if a.is_const(0.0) {
                    continue;
                }
                if linear && a.depends_on(&|n| block_unknowns.column_of(n).is_some()) {
                    linear = false;
                }
                entries.push((r, c, a));
            }
        }
        if !linear {
            // Solved by Newton's method when evaluated (its Jacobian is `entries`).
            let system = nonlinear_system(model, &unknowns, &residuals, &entries);
            for (k, &u) in unknowns.iter().enumerate() {
                known.insert(u, Expr::newton(system.clone(), k));
            }
            continue;
        }
        // b = −F(u = 0)
        let rhs: Vec<Expr> = residuals
            .iter()
            .map(|f| -f.map_leaves(&mut |n| block_unknowns.column_of(n).map(|_| Expr::zero())))
            .collect();
        if let Some(reason) = singular_at_parameters(&params, &entries, &rhs, unknowns.len()) {
            return Err(singular_loop(model, flat, block, &unknowns, reason));
        }
        if unknowns.len() == 1 {
            let a = entries.pop().map(|(_, _, a)| a).unwrap_or_else(Expr::zero);
            known.insert(unknowns[0], &rhs[0] / a);
        } else {
            let label: Vec<String> = unknowns.iter().map(|u| u.describe(model)).collect();
            let system = Arc::new(LinearSystem {
                matrix: Arc::new(SparseMatrix {
                    label: label.join(", ").into(),
                    n: unknowns.len(),
                    entries,
                }),
                rhs,
            });
            for (c, &u) in unknowns.iter().enumerate() {
                known.insert(u, Expr::solve(system.clone(), c));
            }
        }
    }
    let derivatives = flat
        .states
        .iter()
        .map(|&x| known[&Unknown::Der(x)].clone())
        .collect();
    let aliases: HashMap<VarId, &Expr> = flat.aliases.iter().map(|a| (a.var, &a.value)).collect();
    let mut values: Vec<Expr> = (0..model.vars().len() as u32)
        .map(VarId)
        .map(|v| {
            if let Some(value) = aliases.get(&v) {
                // Alias values are in terms of representatives, themselves states or solved.
                substitute(value, &known)
            } else if let Some(e) = known.get(&Unknown::Var(v)) {
                e.clone()
            } else {
                Expr::var(v)
            }
        })
        .collect();
    // Observed variables: their expressions over the others' solutions, in this mode.
    for (k, info) in model.vars().iter().enumerate() {
        if let Some(observed) = &info.observed {
            let resolved = crate::compile::flatten::resolve_modes(observed, model, &flat.discretes);
            values[k] = resolved.map_leaves(&mut |n| match n {
                Node::Var(v) => Some(values[v.index()].clone()),
                _ => None,
            });
        }
    }
    Ok(Solution {
        derivatives,
        values,
        state_index: flat
            .states
            .iter()
            .enumerate()
            .map(|(i, v)| (*v, i))
            .collect(),
    })
}

/// The nonlinear block `F(u) = 0` (its residuals and `∂F/∂u` entries) as a
/// [`NonlinearSystem`]: the block's unknowns read as [`Node::Unknown`], first guessed at their
/// start values (0 for those without one, and for derivatives).
fn nonlinear_system(
    model: &Model,
    unknowns: &[Unknown],
    residuals: &[Expr],
    entries: &[(usize, usize, Expr)],
) -> Arc<NonlinearSystem> {
    let slot: HashMap<Unknown, usize> = unknowns.iter().enumerate().map(|(k, u)| (*u, k)).collect();
    let placeholders = |e: &Expr| {
        e.map_leaves(&mut |n| {
            let u = match n {
                Node::Var(v) => Unknown::Var(*v),
                Node::Der(v) => Unknown::Der(*v),
                _ => return None,
            };
            slot.get(&u).map(|&k| Expr::unknown(k))
        })
    };
    let label: Vec<String> = unknowns.iter().map(|u| u.describe(model)).collect();
    Arc::new(NonlinearSystem {
        label: label.join(", ").into(),
        residuals: residuals.iter().map(placeholders).collect(),
        jacobian: entries
            .iter()
            .map(|(r, c, a)| (*r, *c, placeholders(a)))
            .collect(),
        start: unknowns
            .iter()
            .map(|u| match u {
                Unknown::Var(v) => model.vars()[v.index()]
                    .start
                    .clone()
                    .unwrap_or_else(Expr::zero),
                Unknown::Der(_) => Expr::zero(),
            })
            .collect(),
    })
}

/// Why the linear block `A·u = b` (entries of `A`, `b`) has no unique solution at the
/// parameters' values, if its matrix reads parameters only and is singular there (always,
/// if it has no entry left: the unknowns cancelled out).
fn singular_at_parameters(
    p: &[f64],
    entries: &[(usize, usize, Expr)],
    rhs: &[Expr],
    n: usize,
) -> Option<&'static str> {
    if let ([(_, _, a)], 1) = (entries, n) {
        // One entry (a block of one unknown): singular where it is zero, as its 1 × 1
        // factorisation finds.
        let a = parametric_value(a, p)?;
        if a != 0.0 && a.is_finite() {
            return None;
        }
    } else if !entries.is_empty() {
        let pattern: Vec<(usize, usize)> = entries.iter().map(|&(r, c, _)| (r, c)).collect();
        let mut lu = Lu::new(n, &pattern);
        for (r, c, a) in entries {
            lu.set(*r, *c, parametric_value(a, p)?);
        }
        if lu.factor() {
            return None;
        }
    }
    let values: Option<Vec<f64>> = rhs.iter().map(|b| parametric_value(b, p)).collect();
    Some(match values {
        Some(b) if b.iter().all(|&v| v == 0.0) && n == 1 => {
            "its equation holds for any value (0 = 0 at these parameter values), so nothing fixes it"
        }
        Some(_) if n == 1 => {
            "its equation has no solution at these parameter values (it reads 0 = a non-zero constant)"
        }
        _ => "its equations are linearly dependent at these parameter values, so they either contradict each other or leave the unknowns free",
    })
}

/// The error of a block that cannot be solved, naming its equations and where they come
/// from.
fn singular_loop(
    model: &Model,
    flat: &FlatMode,
    block: &[usize],
    unknowns: &[Unknown],
    reason: &'static str,
) -> ModelError {
    let mut components = std::collections::BTreeSet::new();
    let mut connections = std::collections::BTreeSet::new();
    for &e in block {
        for o in flat.equations[e].origins.iter() {
            match o {
                Origin::Component(i) => {
                    components.insert(model.instance_path(*i));
                }
                Origin::Connection(c) | Origin::Unconnected(c) => {
                    let info = &model.connectors()[c.0 as usize];
                    components.insert(model.instance_path(info.owner));
                    if matches!(o, Origin::Connection(_)) {
                        connections.insert(info.path.clone());
                    }
                }
            }
        }
    }
    let mut parts: Vec<String> = components.into_iter().collect();
    if !connections.is_empty() {
        let joints: Vec<String> = connections.into_iter().collect();
        parts.push(format!("connected at {}", joints.join(", ")));
    }
    ModelError::SingularLoop {
        mode: model.describe_mode(&flat.discretes),
        unknowns: unknowns.iter().map(|u| u.describe(model)).collect(),
        reason,
        parts,
        equations: block
            .iter()
            .map(|&e| flat.quote(model, &flat.equations[e]))
            .collect(),
    }
}

impl Solution {
    /// Rewrites `e` (over any model variables and derivatives) in terms of the states only.
    pub fn in_states(&self, e: &Expr) -> Expr {
        let state_ders = |e: &Expr| {
            e.map_leaves(&mut |n| match n {
                Node::Der(v) => self
                    .state_index
                    .get(v)
                    .map(|&i| self.derivatives[i].clone()),
                _ => None,
            })
        };
        e.map_leaves(&mut |n| match n {
            Node::Var(v) => Some(self.values[v.index()].clone()),
            Node::Der(v) => Some(match self.state_index.get(v) {
                Some(&i) => self.derivatives[i].clone(),
                // The derivative of an algebraic variable, through its solution.
                None => state_ders(&crate::compile::diff::time_derivative(
                    &self.values[v.index()],
                )),
            }),
            _ => None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_by_one(a: f64) -> Option<&'static str> {
        singular_at_parameters(&[], &[(0, 0, Expr::from(a))], &[Expr::from(1.0)], 1)
    }

    #[test]
    fn a_block_of_one_unknown_is_singular_where_its_coefficient_is_zero_or_not_finite() {
        assert_eq!(one_by_one(2.0), None);
        assert_eq!(one_by_one(-1e-300), None);
        for a in [0.0, f64::INFINITY, f64::NAN] {
            assert!(
                one_by_one(a).is_some_and(|r| r.contains("no solution")),
                "{a}"
            );
        }
        // A single entry does not make a block of two regular.
        let two = singular_at_parameters(&[], &[(0, 0, Expr::from(2.0))], &[], 2);
        assert!(two.is_some_and(|r| r.contains("linearly dependent")));
    }
}
