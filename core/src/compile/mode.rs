//! A compiled mode: the explicit ODE of one mode, its exact Jacobian, the values of every
//! variable, and the transition conditions it monitors, as tapes.

use rustc_hash::FxHashMap as HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::compile::causal::{solve, Solution};
use crate::compile::diff::jacobian;
use crate::compile::flatten::{flatten, AliasLevel, Equations, FlatMode};
use crate::compile::structure::{analyse, Blt};
use crate::compile::tape::{
    constant_series, Cone, EvalError, InputLayout, Instant, Series, SeriesArgs, SeriesWorkspace,
    Tape, UnboundInput,
};
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::hybrid::{Direction, LeafKind};
use crate::model::ids::VarId;
use crate::model::Model;

/// The mode `d` flattened and sorted into blocks, as [`CompiledMode::compile`] solves it.
fn analysed(
    model: &Model,
    equations: &Equations,
    d: &[u32],
) -> Result<(FlatMode, Blt), ModelError> {
    let flat = flatten(model, equations, d, AliasLevel::Mode);
    let blt = analyse(model, &flat)?;
    Ok((flat, blt))
}

/// The flattened equations of mode `d` and their blocks in evaluation order, as text
/// (`clutchwork check --equations`): flattened again, the same equations the compiled mode
/// was solved from.
pub(crate) fn dump(model: &Model, equations: &Equations, d: &[u32]) -> Result<String, ModelError> {
    let (flat, blt) = analysed(model, equations, d)?;
    Ok(crate::compile::dump::dump(model, &flat, &blt))
}

/// The flattened mode `d`, for tools and tests.
#[cfg(feature = "inspect")]
pub(crate) fn flatten_mode(model: &Model, equations: &Equations, d: &[u32]) -> FlatMode {
    flatten(model, equations, d, AliasLevel::Mode)
}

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

/// Buffers for a mode's [`CompiledMode::leaf_series`].
#[derive(Debug, Clone)]
pub struct SeriesBuffers {
    rhs: SeriesWorkspace,
    leaves: SeriesWorkspace,
    states: Vec<Series>,
    /// The leaves asked for, and what of the leaves' tape they need.
    leaf_cone: Cone,
    /// By order `k`, the states whose coefficient `k + 1` the leaves asked for need, and
    /// what of the ODE's tape they need.
    rhs_cones: Vec<(Vec<usize>, Cone)>,
    /// By state, whether the orders being planned need it.
    wanted: Vec<bool>,
    /// The series of each leaf, after [`CompiledMode::leaf_series`].
    pub out: Vec<Series>,
}

/// One mode, flattened, analysed, solved and compiled. It keeps its tapes and the solution
/// they were compiled from, not the flattened equations and their blocks (half of a mode's
/// memory), which [`HybridSystem::flat_mode`](crate::HybridSystem) and
/// [`HybridSystem::dump_mode`](crate::HybridSystem::dump_mode) make again when asked for.
#[derive(Debug)]
pub struct CompiledMode {
    /// The discrete values it was compiled for.
    discretes: Vec<u32>,
    /// The number of algebraic variables its equations solve for.
    n_algebraics: usize,
    /// The number of its flattened equations.
    n_equations: usize,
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
    /// Every unknown in the states, for recording tapes of a few variables and the powers.
    solution: Solution,
    /// Recording tapes by the variables they evaluate (compiled on first use).
    recorders: Mutex<HashMap<Vec<VarId>, Arc<Tape>>>,
    /// The energy ledger's powers in this mode (compiled on first use).
    powers: OnceLock<Result<Arc<Tape>, UnboundInput>>,
    /// The values of the condition leaves of every transition that can fire from here.
    pub leaves: Tape,
    /// The transitions that can fire from this mode.
    pub active: Vec<ActiveTransition>,
    /// The leaves monitored as zero crossings (those that can change between events).
    pub guards: Vec<Guard>,
    /// An estimate of the heap bytes it holds, as compiled ([`CompiledMode::heap_bytes`]).
    bytes: usize,
}

impl CompiledMode {
    /// Compiles the mode `d`.
    pub(crate) fn compile(
        model: &Model,
        equations: &Equations,
        d: &[u32],
    ) -> Result<CompiledMode, ModelError> {
        let (flat, blt) = analysed(model, equations, d)?;
        let sol: Solution = solve(model, &flat, &blt)?;
        let layout = InputLayout::from_vars(&flat.states);
        let label = format!("mode [{}]", model.describe_mode(d));
        let tape = |outs: &[Expr], what: &str| {
            Tape::compile(outs, &layout, format!("{label} {what}")).map_err(|e| {
                ModelError::UnderDetermined {
                    mode: model.describe_mode(d),
                    unknowns: vec![model.vars()[e.var.index()].path.clone()],
                    components: vec![model.instance_path(model.vars()[e.var.index()].owner)],
                    hints: Vec::new(),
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
        drop(value_exprs);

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
                let resolved = crate::compile::flatten::resolve_modes(leaf.expr, model, d);
                let s = sol.in_states(&resolved);
                if leaf.is_watched() && !s.is_parametric() {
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
        let bytes = std::mem::size_of::<CompiledMode>()
            + sol.heap_bytes()
            + [&rhs, &jacobian, &values, &leaves]
                .iter()
                .map(|t| t.heap_bytes())
                .sum::<usize>()
            + std::mem::size_of_val(jacobian_pattern.as_slice())
            + std::mem::size_of_val(guards.as_slice())
            + std::mem::size_of_val(active.as_slice())
            + 4 * (flat.discretes.len() + flat.states.len());
        Ok(CompiledMode {
            discretes: flat.discretes,
            n_algebraics: flat.algebraics.len(),
            n_equations: flat.equations.len(),
            states: flat.states,
            rhs,
            jacobian_pattern,
            jacobian,
            values,
            solution: sol,
            recorders: Mutex::new(HashMap::default()),
            powers: OnceLock::new(),
            leaves,
            active,
            guards,
            bytes,
        })
    }

    /// An estimate of the heap bytes it holds as compiled (what the system's cache budget
    /// counts): its tapes and the solution they were compiled from, within a factor of two
    /// of what compiling it keeps (arrays counted by length, not by the allocator's
    /// rounding). The tapes compiled on first use later (recording a few variables, the
    /// ledger's powers) are not counted.
    pub fn heap_bytes(&self) -> usize {
        self.bytes
    }

    /// The number of states.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// The values of the discrete variables this mode was compiled for, in the model's
    /// order ([`Model::describe_mode`] names them).
    pub fn discretes(&self) -> &[u32] {
        &self.discretes
    }

    /// The number of algebraic variables the mode's equations solve for.
    pub fn n_algebraics(&self) -> usize {
        self.n_algebraics
    }

    /// The number of equations of the flattened mode.
    pub fn n_equations(&self) -> usize {
        self.n_equations
    }

    /// A tape evaluating only the variables `vars` (in that order), cached: recording a few
    /// variables at every output time costs their share of the mode, not all of it.
    pub fn recorder(
        &self,
        vars: &[VarId],
    ) -> Result<Arc<Tape>, crate::compile::tape::UnboundInput> {
        let mut cache = self.recorders.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(t) = cache.get(vars) {
            return Ok(t.clone());
        }
        let exprs: Vec<Expr> = vars
            .iter()
            .map(|v| self.solution.values[v.index()].clone())
            .collect();
        let layout = InputLayout::from_vars(&self.states);
        let tape = Arc::new(Tape::compile(&exprs, &layout, "recorder")?);
        cache.insert(vars.to_vec(), tape.clone());
        Ok(tape)
    }

    /// A tape evaluating `powers` (expressions of the model's variables, such as the energy
    /// ledger's [`LedgerSpec::powers`](crate::compile::ledger::LedgerSpec::powers)) from the states,
    /// compiled on the first call: later calls return it whatever they pass.
    pub fn power_tape(&self, model: &Model, powers: &[Expr]) -> Result<Arc<Tape>, UnboundInput> {
        self.powers
            .get_or_init(|| {
                let d = &self.discretes;
                let exprs: Vec<Expr> = powers
                    .iter()
                    .map(|e| {
                        let resolved = crate::compile::flatten::resolve_modes(e, model, d);
                        self.solution.in_states(&resolved)
                    })
                    .collect();
                let layout = InputLayout::from_vars(&self.states);
                Tape::compile(&exprs, &layout, "powers").map(Arc::new)
            })
            .clone()
    }

    /// Buffers for [`CompiledMode::leaf_series`].
    pub fn series_buffers(&self) -> SeriesBuffers {
        SeriesBuffers {
            rhs: self.rhs.series_workspace(),
            leaves: self.leaves.series_workspace(),
            states: vec![[0.0; crate::compile::tape::SERIES_LEN]; self.n_states()],
            leaf_cone: Cone::default(),
            rhs_cones: vec![Default::default(); crate::compile::tape::SERIES_LEN - 1],
            wanted: Vec::new(),
            out: vec![[0.0; crate::compile::tape::SERIES_LEN]; self.leaves.n_outputs()],
        }
    }

    /// The first `n` Taylor coefficients of the condition leaves along this mode's
    /// trajectory from `(at.t, x)`, into `ws.out`: of every leaf, or of those `only` marks
    /// (the others' entries are left as they were). The states' coefficients come from the
    /// ODE one order at a time (`x_{k+1} = g_k/(k + 1)`), then the leaves are evaluated on
    /// them. They tell which side of zero a leaf that sits on zero is about to take. For a
    /// few leaves, only the states they read are expanded, and to each order only those
    /// the higher orders read: the leaves' series are the same, bit for bit, at the cost of
    /// what they depend on.
    pub fn leaf_series(
        &self,
        at: Instant,
        x: &[f64],
        n: usize,
        only: Option<&[bool]>,
        ws: &mut SeriesBuffers,
    ) -> Result<(), EvalError> {
        let n = n.clamp(1, crate::compile::tape::SERIES_LEN);
        if let Some(only) = only.filter(|o| o.len() != self.leaves.n_outputs()) {
            return Err(EvalError::ShortInput {
                label: self.leaves.label().to_string(),
                what: "marks of the leaves asked for (one per leaf)",
                needed: self.leaves.n_outputs(),
                given: only.len(),
            });
        }
        for (s, &xi) in ws.states.iter_mut().zip(x) {
            *s = constant_series(xi);
        }
        if let Some(only) = only {
            self.cones_for(only, n, ws);
        }
        let partial = only.is_some();
        for k in 0..n - 1 {
            let args = SeriesArgs {
                t: at.t,
                x: &ws.states,
                p: at.p,
                d: at.d,
            };
            let (wanted, cone) = &ws.rhs_cones[k];
            self.rhs
                .eval_series_of(&args, k + 1, partial.then_some(cone), &mut ws.rhs)?;
            let mut next = |i: usize| {
                ws.states[i][k + 1] = self.rhs.output_series(&ws.rhs, i)[k] / (k + 1) as f64;
            };
            if partial {
                wanted.iter().for_each(|&i| next(i));
            } else {
                (0..self.n_states()).for_each(next);
            }
        }
        let args = SeriesArgs {
            t: at.t,
            x: &ws.states,
            p: at.p,
            d: at.d,
        };
        let cone = partial.then_some(&ws.leaf_cone);
        self.leaves.eval_series_of(&args, n, cone, &mut ws.leaves)?;
        for (j, out) in ws.out.iter_mut().enumerate() {
            if only.is_none_or(|only| only[j]) {
                *out = self.leaves.output_series(&ws.leaves, j);
            }
        }
        Ok(())
    }

    /// The cones [`CompiledMode::leaf_series`] evaluates for the leaves `only` marks, to
    /// `n` coefficients: the leaves read states to order `n − 1`; coefficient `k + 1` of a
    /// state is its derivative's coefficient `k`, which reads states to order `k`.
    fn cones_for(&self, only: &[bool], n: usize, ws: &mut SeriesBuffers) {
        let marked = (0..self.leaves.n_outputs()).filter(|&j| only[j]);
        self.leaves.cone_into(marked, &mut ws.leaf_cone);
        let wanted = &mut ws.wanted;
        wanted.clear();
        wanted.extend((0..self.n_states()).map(|i| ws.leaf_cone.reads(i)));
        for k in (0..n - 1).rev() {
            let (states, cone) = &mut ws.rhs_cones[k];
            states.clear();
            states.extend((0..wanted.len()).filter(|&i| wanted[i]));
            self.rhs.cone_into(states.iter().copied(), cone);
            for (i, w) in wanted.iter_mut().enumerate() {
                *w |= cone.reads(i);
            }
        }
    }

    /// Picks this mode's state vector out of a vector of every variable's value.
    pub fn gather(&self, values: &[f64], x: &mut [f64]) {
        for (xi, v) in x.iter_mut().zip(&self.states) {
            *xi = values[v.index()];
        }
    }
}
