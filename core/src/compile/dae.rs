//! The linearly implicit DAE form `M(t, y)·y' = f(t, y)` of a flattened mode, over all its
//! unknowns `y` (states, then algebraic variables), with the mass matrix, `f` and the
//! Jacobian `∂f/∂y` compiled to tapes.

use crate::compile::diff::{diff, jacobian, Wrt};
use crate::compile::flatten::FlatMode;
use crate::compile::tape::{InputLayout, Tape};
use crate::model::error::ModelError;
use crate::model::expr::{Expr, Node};
use crate::model::ids::VarId;
use crate::model::Model;

/// `M(t, y)·y' = f(t, y)`.
#[derive(Clone, Debug)]
pub struct Dae {
    /// The unknowns: the states, then the algebraic variables.
    pub unknowns: Vec<VarId>,
    /// Non-zero mass-matrix entries `(row, column, value)`.
    pub mass: Vec<(usize, usize, Expr)>,
    /// `f`, one entry per equation.
    pub rhs: Vec<Expr>,
}

/// The DAE's tapes, reading `y` in the order of [`Dae::unknowns`].
#[derive(Clone, Debug)]
pub struct CompiledDae {
    /// `(row, column)` of each mass entry, in output order of `mass`.
    pub mass_pattern: Vec<(usize, usize)>,
    /// The mass-matrix entries.
    pub mass: Tape,
    /// `f(t, y)`.
    pub rhs: Tape,
    /// `(row, column)` of each structurally non-zero entry of `∂f/∂y`.
    pub jacobian_pattern: Vec<(usize, usize)>,
    /// The Jacobian entries.
    pub jacobian: Tape,
}

impl Dae {
    /// The DAE of a flattened mode; every equation must be linear in the derivatives.
    pub fn new(model: &Model, flat: &FlatMode) -> Result<Dae, ModelError> {
        let mut unknowns = flat.states.clone();
        unknowns.extend(flat.algebraics.iter().copied());
        let mut mass = Vec::new();
        let mut rhs = Vec::new();
        for (row, e) in flat.equations.iter().enumerate() {
            for v in e.residual.ders() {
                let m = diff(&e.residual, Wrt::Der(v));
                if !m.ders().is_empty() {
                    let q = flat.quote(model, e);
                    return Err(ModelError::InvalidEquation {
                        component: q.origin,
                        equation: q.text,
                        reason: "the equation is nonlinear in a derivative".into(),
                    });
                }
                let Some(col) = unknowns.iter().position(|u| *u == v) else {
                    let q = flat.quote(model, e);
                    return Err(ModelError::InvalidEquation {
                        component: q.origin,
                        equation: q.text,
                        reason: format!(
                            "it reads der({}), which is not an unknown of this mode",
                            model.vars()[v.index()].path
                        ),
                    });
                };
                mass.push((row, col, m));
            }
            let f = -e
                .residual
                .map_leaves(&mut |n| matches!(n, Node::Der(_)).then(Expr::zero));
            rhs.push(f);
        }
        Ok(Dae {
            unknowns,
            mass,
            rhs,
        })
    }

    /// Compiles the mass matrix, `f` and `∂f/∂y`.
    pub fn compile(&self, label: &str) -> Result<CompiledDae, ModelError> {
        let layout = InputLayout::from_vars(&self.unknowns);
        // Every variable `f` and `M` read is an unknown, a parameter or time.
        let unbound = |e: crate::compile::tape::UnboundInput| ModelError::InvalidEquation {
            component: label.into(),
            equation: "the DAE".into(),
            reason: e.to_string(),
        };
        let mass_exprs: Vec<Expr> = self.mass.iter().map(|(_, _, m)| m.clone()).collect();
        let mass = Tape::compile(&mass_exprs, &layout, format!("{label} mass")).map_err(unbound)?;
        let rhs = Tape::compile(&self.rhs, &layout, format!("{label} f")).map_err(unbound)?;
        let (pattern, entries) = jacobian(&self.rhs, &self.unknowns);
        let jacobian =
            Tape::compile(&entries, &layout, format!("{label} jacobian")).map_err(unbound)?;
        Ok(CompiledDae {
            mass_pattern: self.mass.iter().map(|(r, c, _)| (*r, *c)).collect(),
            mass,
            rhs,
            jacobian_pattern: pattern,
            jacobian,
        })
    }
}
