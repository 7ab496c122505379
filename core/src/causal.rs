//! Causalisation: solving a mode's equations, block by block, for the derivatives of the
//! states and the algebraic variables, as expressions of time and the states.
//!
//! Scalar blocks that are linear in their unknown are solved symbolically; larger linear
//! blocks (a locked clutch couples two accelerations and a torque) become [`Node::Solve`]
//! nodes, factorised numerically when evaluated. The result is an explicit ODE
//! `x' = g(t, x)` whose Jacobian is exact by symbolic differentiation (through the solves).

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::diff::{diff, Wrt};
use crate::error::ModelError;
use crate::expr::{Expr, LinearSystem, Node, SparseMatrix};
use crate::flatten::FlatMode;
use crate::ids::VarId;
use crate::model::Model;
use crate::structure::{Blt, Unknown};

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

/// Solves the blocks in order.
pub fn solve(model: &Model, flat: &FlatMode, blt: &Blt) -> Result<Solution, ModelError> {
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
        // The coefficients ∂F/∂u; linear if none of them reads a block unknown.
        let mut entries = Vec::new();
        let mut linear = true;
        for (r, f) in residuals.iter().enumerate() {
            for (c, &u) in unknowns.iter().enumerate() {
                let a = diff(f, wrt(u));
                if a.is_const(0.0) {
                    continue;
                }
                if unknowns.iter().any(|&w| a.depends_on(&|n| is_leaf(n, w))) {
                    linear = false;
                }
                entries.push((r, c, a));
            }
        }
        if !linear {
            return Err(ModelError::NonlinearLoop {
                mode: model.describe_mode(&flat.discretes),
                unknowns: unknowns.iter().map(|u| u.describe(model)).collect(),
                equations: block
                    .iter()
                    .map(|&e| flat.quote(model, &flat.equations[e]))
                    .collect(),
            });
        }
        // b = −F(u = 0)
        let rhs: Vec<Expr> = residuals
            .iter()
            .map(|f| {
                -f.map_leaves(&mut |n| unknowns.iter().any(|&u| is_leaf(n, u)).then(Expr::zero))
            })
            .collect();
        if entries.is_empty() {
            // Matched structurally, but the unknown cancels out of its equation.
            return Err(ModelError::OverDetermined {
                mode: model.describe_mode(&flat.discretes),
                equations: block
                    .iter()
                    .map(|&e| flat.quote(model, &flat.equations[e]))
                    .collect(),
                components: block
                    .iter()
                    .flat_map(|&e| {
                        flat.equations[e]
                            .origins
                            .iter()
                            .filter_map(|o| o.component(model))
                    })
                    .collect(),
            });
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
            let resolved = crate::flatten::resolve_modes(observed, model, &flat.discretes);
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
                None => state_ders(&crate::diff::time_derivative(&self.values[v.index()])),
            }),
            _ => None,
        })
    }
}
