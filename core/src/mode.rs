//! A compiled mode: the explicit ODE of one mode, its exact Jacobian, the values of every
//! variable, and the transition conditions it monitors, as tapes.

use rustc_hash::FxHashMap as HashMap;
use std::sync::{Arc, Mutex};

use crate::causal::{solve, Solution};
use crate::diff::{jacobian, time_derivative};
use crate::error::ModelError;
use crate::expr::Expr;
use crate::flatten::{flatten, AliasLevel, Equations, FlatMode};
use crate::hybrid::{Direction, LeafKind};
use crate::ids::VarId;
use crate::model::Model;
use crate::structure::{analyse, Blt};
use crate::tape::{InputLayout, Tape};

/// A transition condition leaf monitored as a zero crossing.
#[derive(Clone, Debug)]
pub struct Guard {
    /// Index into the leaf values ([`CompiledMode::leaves`] outputs).
    pub leaf: usize,
    /// The crossing direction that matters.
    pub direction: Direction,
    /// Whether the condition is an edge (`Crosses`) rather than a level.
    pub edge: bool,
    /// The global index of the transition it belongs to.
    pub transition: usize,
}

/// A transition that can fire from this mode, with its leaves' place in the leaf outputs.
#[derive(Clone, Debug)]
pub struct ActiveTransition {
    /// The global index of the transition ([`Model::transitions`]).
    pub transition: usize,
    /// The first leaf's output index.
    pub first_leaf: usize,
}

/// One mode, flattened, analysed, solved and compiled.
#[derive(Debug)]
pub struct CompiledMode {
    /// The flattened equations.
    pub flat: FlatMode,
    /// The block lower-triangular form.
    pub blt: Blt,
    /// The states, in the order of the ODE's state vector.
    pub states: Vec<VarId>,
    /// `x' = g(t, x)`.
    pub rhs: Tape,
    /// The structurally non-zero entries of `∂g/∂x`, as `(row, column)`, one output each.
    pub jacobian_pattern: Vec<(usize, usize)>,
    /// Evaluates the Jacobian entries in `jacobian_pattern` order.
    pub jacobian: Tape,
    /// Every model variable's value, then the derivative of each state.
    pub values: Tape,
    /// The expressions behind `values`, for recording tapes of a few variables.
    value_exprs: Vec<Expr>,
    /// Recording tapes by the variables they evaluate (compiled on first use).
    recorders: Mutex<HashMap<Vec<VarId>, Arc<Tape>>>,
    /// The values of the condition leaves of every transition that can fire from here.
    pub leaves: Tape,
    /// The time derivatives of the leaves, which tell where a leaf that sits on zero after
    /// an event is heading.
    pub leaf_rates: Tape,
    /// The transitions that can fire from this mode.
    pub active: Vec<ActiveTransition>,
    /// The leaves monitored as zero crossings (those that can change between events).
    pub guards: Vec<Guard>,
}

impl CompiledMode {
    /// Compiles the mode `d`.
    pub(crate) fn compile(
        model: &Model,
        equations: &Equations,
        d: &[u32],
    ) -> Result<CompiledMode, ModelError> {
        let flat = flatten(model, equations, d, AliasLevel::Mode);
        let blt = analyse(model, &flat)?;
        let sol: Solution = solve(model, &flat, &blt)?;
        let layout = InputLayout::from_vars(&flat.states);
        let label = format!("mode [{}]", model.describe_mode(d));
        let tape = |outs: &[Expr], what: &str| {
            Tape::compile(outs, &layout, format!("{label} {what}")).map_err(|e| {
                ModelError::UnderDetermined {
                    mode: model.describe_mode(d),
                    unknowns: vec![model.vars()[e.var.index()].path.clone()],
                    components: vec![model.instance_path(model.vars()[e.var.index()].owner)],
                }
            })
        };
        let rhs = tape(&sol.derivatives, "rhs")?;

        // The exact Jacobian of the derivatives with respect to the states.
        let (jacobian_pattern, entries) = jacobian(&sol.derivatives, &flat.states);
        let jacobian = tape(&entries, "jacobian")?;

        let mut value_exprs = sol.values.clone();
        value_exprs.extend(sol.derivatives.iter().cloned());
        let values = tape(&value_exprs, "values")?;

        // Transitions that can leave this mode, and their condition leaves.
        let mut leaf_exprs = Vec::new();
        let mut active = Vec::new();
        let mut guards = Vec::new();
        for (index, (_, t)) in model.transitions().iter().enumerate() {
            if !t.from.contains(&d[t.discrete.index()]) {
                continue;
            }
            active.push(ActiveTransition {
                transition: index,
                first_leaf: leaf_exprs.len(),
            });
            for leaf in t.when.leaves() {
                let resolved = crate::flatten::resolve_modes(leaf.expr, model, d);
                let s = sol.in_states(&resolved);
                if !s.is_parametric() {
                    guards.push(Guard {
                        leaf: leaf_exprs.len(),
                        direction: leaf.direction(),
                        edge: matches!(leaf.kind, LeafKind::Edge(_)),
                        transition: index,
                    });
                }
                leaf_exprs.push(s);
            }
        }
        let leaves = tape(&leaf_exprs, "conditions")?;
        let rate_exprs: Vec<Expr> = leaf_exprs
            .iter()
            .map(|e| sol.in_states(&time_derivative(e)))
            .collect();
        let leaf_rates = tape(&rate_exprs, "condition rates")?;
        Ok(CompiledMode {
            states: flat.states.clone(),
            flat,
            blt,
            rhs,
            jacobian_pattern,
            jacobian,
            values,
            value_exprs,
            recorders: Mutex::new(HashMap::default()),
            leaves,
            leaf_rates,
            active,
            guards,
        })
    }

    /// The number of states.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// A tape evaluating only the variables `vars` (in that order), cached: recording a few
    /// variables at every output time costs their share of the mode, not all of it.
    pub fn recorder(&self, vars: &[VarId]) -> Result<Arc<Tape>, crate::tape::UnboundInput> {
        let mut cache = self.recorders.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(t) = cache.get(vars) {
            return Ok(t.clone());
        }
        let exprs: Vec<Expr> = vars
            .iter()
            .map(|v| self.value_exprs[v.index()].clone())
            .collect();
        let layout = InputLayout::from_vars(&self.states);
        let tape = Arc::new(Tape::compile(&exprs, &layout, "recorder")?);
        cache.insert(vars.to_vec(), tape.clone());
        Ok(tape)
    }

    /// Picks this mode's state vector out of a vector of every variable's value.
    pub fn gather(&self, values: &[f64], x: &mut [f64]) {
        for (xi, v) in x.iter_mut().zip(&self.states) {
            *xi = values[v.index()];
        }
    }
}
