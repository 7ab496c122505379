//! Impulse equations: the instant a mode with new velocity-level constraints is entered.
//!
//! Integrating the DAE of the new mode over an instant, `der(x)` becomes the jump
//! `x⁺ − x⁻`, algebraic (through) variables become impulses `ẑ = ∫z dt`, and finite terms
//! vanish; the new mode's velocity-level constraints must hold after the jump. For two
//! inertias meeting in a clutch this is the inelastic collision of the paper's eq. (12):
//! `ω⁺ = (J_a ω_a + J_b ω_b)/(J_a + J_b)`; for any network of inertias, clutches, gears and
//! brakes it conserves the momentum the constraints allow and dissipates the rest.

use crate::compile::diff::{diff, Wrt};
use crate::compile::flatten::{flatten, Alias, AliasLevel, Equations, FlatMode};
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::ids::{DiscreteId, VarId};
use rustc_hash::FxHashMap as HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use crate::compile::blocks::BlockSolver;
use crate::compile::ledger::LedgerSpec;
use crate::compile::tape::{InputLayout, Instant, Tape, TapeWorkspace};
use crate::model::{Model, VarKind};

/// An unknown of the impulse problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Unknown {
    /// The value of a state just after the instant.
    Post(VarId),
    /// The impulse of an algebraic variable over the instant.
    Impulse(VarId),
}

/// One row of the impulse problem: `(column, output index)` pairs of its coefficients.
#[derive(Clone, Debug)]
enum Row {
    /// `Σ a·(x⁺ − x⁻) + Σ c·ẑ = 0`, coefficients from the coefficient tape.
    Impulse(Vec<(usize, usize)>),
    /// `g(x⁺) = 0`: `g` is output `value` of the constraint tape, `∂g/∂x⁺` the others.
    Constraint {
        value: usize,
        gradient: Vec<(usize, usize)>,
    },
}

/// A holding constraint left out of the impulse problem, checked afterwards.
#[derive(Clone, Debug)]
struct ReleaseCheck {
    discrete: DiscreteId,
    positive: u32,
    negative: u32,
}

/// The values of the variables eliminated as aliases in an impulse problem, from their
/// representatives. An impulse is flattened with the aliases valid on both sides of the
/// instant: where those are the model's invariant ones, they are the same in every mode, and
/// one of these serves every mode's problem ([`ImpulseShared`]).
#[derive(Debug)]
pub(crate) struct AliasValues {
    tape: Tape,
    vars: Vec<VarId>,
    /// The representative each alias is expressed in (`None` for a parametric constant).
    reps: Vec<Option<VarId>>,
}

/// What the impulse problems of one model share: the layout of all its variables (which
/// every impulse tape reads), and the [`AliasValues`] of its invariant aliases, compiled
/// with the first problem that needs them.
#[derive(Debug)]
pub(crate) struct ImpulseShared {
    all_vars: Arc<InputLayout>,
    aliases: OnceLock<Arc<AliasValues>>,
}

impl ImpulseShared {
    /// Over `all_vars`, the layout reading each of the model's variables by its index.
    pub(crate) fn new(all_vars: Arc<InputLayout>) -> ImpulseShared {
        ImpulseShared {
            all_vars,
            aliases: OnceLock::new(),
        }
    }
}

impl AliasValues {
    /// Compiles the values of `aliases`; `mode` and `unknowns` name the problem if that fails.
    fn compile(
        model: &Model,
        all_vars: &InputLayout,
        mode: &str,
        unknowns: &[Unknown],
        aliases: &[Alias],
    ) -> Result<AliasValues, ModelError> {
        let exprs: Vec<Expr> = aliases.iter().map(|a| a.value.clone()).collect();
        Ok(AliasValues {
            tape: compile_over_all(model, all_vars, mode, unknowns, &exprs, "aliases")?,
            vars: aliases.iter().map(|a| a.var).collect(),
            reps: aliases
                .iter()
                .map(|a| a.value.vars().into_iter().next())
                .collect(),
        })
    }

    /// `flat`'s alias values: the model's shared ones where its aliases are the invariant
    /// ones (compiled on first use), otherwise its own.
    fn of(
        model: &Model,
        equations: &Equations,
        shared: &ImpulseShared,
        mode: &str,
        unknowns: &[Unknown],
        flat: &FlatMode,
    ) -> Result<Arc<AliasValues>, ModelError> {
        let compile = || {
            AliasValues::compile(model, &shared.all_vars, mode, unknowns, &flat.aliases)
                .map(Arc::new)
        };
        if !equations.shares_invariant_aliases() {
            return compile();
        }
        if let Some(values) = shared.aliases.get() {
            return Ok(values.clone());
        }
        let values = compile()?;
        Ok(shared.aliases.get_or_init(|| values).clone())
    }

    fn heap_bytes(&self) -> usize {
        self.tape.heap_bytes() + 12 * self.vars.len()
    }
}

/// The compiled impulse problem of entering one mode. The new mode's velocity-level
/// constraints are compiled with it; the rest of the problem (every equation's impulse row and
/// the Newton matrix's solver) only when an entry finds a constraint violated: most mode
/// changes (a clutch starting to slip, a friction breaking away) add none, and then the state
/// does not jump.
#[derive(Debug)]
pub(crate) struct ImpulseSystem {
    mode: String,
    /// The mode flattened with the aliases valid on both sides of the instant.
    flat: FlatMode,
    unknowns: Vec<Unknown>,
    /// By constrained equation, in equation order: `g` and `∂g/∂x⁺` in the constraint tape.
    constraint_rows: Vec<Row>,
    constraints: Tape,
    /// The holding constraints' `g`, evaluated after the jump.
    releases: Tape,
    release_checks: Vec<ReleaseCheck>,
    /// Values of the variables eliminated as aliases, from their representatives.
    aliases: Arc<AliasValues>,
    /// The model's layout of all its variables, for the Newton problem's tape.
    all_vars: Arc<InputLayout>,
    /// The whole problem, compiled on the first entry that needs it.
    newton: OnceLock<Result<Newton, ModelError>>,
    /// An estimate of the heap bytes it holds, as built ([`ImpulseSystem::heap_bytes`]).
    bytes: usize,
    /// Buffers of earlier impulses, for reuse ([`ImpulseSystem::with_workspace`]).
    pool: Mutex<Vec<ImpulseWorkspace>>,
}

/// The impulse problem's rows (in equation order), their coefficients, and the solver of its
/// Newton matrix (rows × unknowns).
#[derive(Debug)]
struct Newton {
    rows: Vec<Row>,
    coefficients: Tape,
    solver: BlockSolver,
}

/// What an impulse did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpulseReport {
    /// The impulses carried by through variables (N·m·s, N·s, A·s), by variable, where
    /// non-zero.
    pub impulses: Vec<(VarId, f64)>,
    /// Stored energy just before the instant.
    pub energy_before: f64,
    /// Stored energy just after.
    pub energy_after: f64,
    /// The largest violation of a new constraint before the jump.
    pub violation: f64,
    /// Holding constraints (static friction) the impulse left violated: each component's
    /// mode variable and the mode it must enter (it breaks away under the impact).
    pub releases: Vec<(DiscreteId, u32)>,
}

impl ImpulseReport {
    /// The energy dissipated by the impulse.
    pub fn energy_lost(&self) -> f64 {
        self.energy_before - self.energy_after
    }
}

/// Reusable buffers for [`ImpulseSystem::apply`].
#[derive(Debug)]
pub(crate) struct ImpulseWorkspace {
    constraints: TapeWorkspace,
    aliases: TapeWorkspace,
    releases: TapeWorkspace,
    /// The coefficient tape's buffers and the Newton matrix, once the problem is compiled.
    newton: Option<(TapeWorkspace, BlockSolver)>,
}

impl ImpulseSystem {
    /// Builds the impulse problem of entering mode `d` (its constraints; the rest on demand).
    pub(crate) fn build(
        model: &Model,
        equations: &Equations,
        shared: &ImpulseShared,
        d: &[u32],
    ) -> Result<ImpulseSystem, ModelError> {
        let flat: FlatMode = flatten(model, equations, d, AliasLevel::Invariant);
        let mode = model.describe_mode(d);
        let mut unknowns: Vec<Unknown> = flat.states.iter().map(|&v| Unknown::Post(v)).collect();
        unknowns.extend(flat.algebraics.iter().map(|&v| Unknown::Impulse(v)));
        if flat.equations.len() != unknowns.len() {
            // The continuous analysis of the same mode reports this with the parts at fault.
            return Err(ModelError::SingularImpulse {
                mode,
                unknowns: describe(model, &unknowns),
            });
        }
        let columns = Columns::new(&unknowns);
        let mut constraint_exprs = Vec::new();
        let mut constraint_rows = Vec::new();
        let mut release_exprs = Vec::new();
        let mut release_checks = Vec::new();
        for e in &flat.equations {
            if let Some(release) = &e.release {
                release_exprs.push(e.stated.clone().unwrap_or_else(|| e.residual.clone()));
                release_checks.push(ReleaseCheck {
                    discrete: release.discrete,
                    positive: release.positive,
                    negative: release.negative,
                });
            } else if let Some(g) = &e.stated {
                let value = constraint_exprs.len();
                constraint_exprs.push(g.clone());
                let mut gradient = Vec::new();
                for v in g.vars() {
                    if let Some(c) = columns.of(Unknown::Post(v)) {
                        gradient.push((c, constraint_exprs.len()));
                        constraint_exprs.push(diff(g, Wrt::Var(v)));
                    }
                }
                constraint_rows.push(Row::Constraint { value, gradient });
            }
        }
        let all_vars = &shared.all_vars;
        let compile = |outs: &[Expr], what: &str| {
            compile_over_all(model, all_vars, &mode, &unknowns, outs, what)
        };
        let constraints = compile(&constraint_exprs, "constraints")?;
        let aliases = AliasValues::of(model, equations, shared, &mode, &unknowns, &flat)?;
        let releases = compile(&release_exprs, "holding constraints")?;
        // Shared alias values are the model's, not this problem's.
        let own_aliases = if equations.shares_invariant_aliases() {
            0
        } else {
            aliases.heap_bytes()
        };
        let bytes = std::mem::size_of::<ImpulseSystem>()
            + flat.heap_bytes()
            + constraints.heap_bytes()
            + releases.heap_bytes()
            + own_aliases
            + std::mem::size_of_val(unknowns.as_slice())
            + std::mem::size_of_val(constraint_rows.as_slice())
            + std::mem::size_of_val(release_checks.as_slice())
            + mode.len();
        Ok(ImpulseSystem {
            mode,
            flat,
            unknowns,
            constraint_rows,
            constraints,
            releases,
            release_checks,
            aliases,
            all_vars: shared.all_vars.clone(),
            newton: OnceLock::new(),
            pool: Mutex::new(Vec::new()),
            bytes,
        })
    }

    /// An estimate of the heap bytes it holds as built (what the system's cache budget
    /// counts): its flattened equations and tapes. The Newton problem compiled on the first
    /// entry that needs it is not counted.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.bytes
    }

    /// The whole impulse problem, compiled on first use: one row per equation, in equation
    /// order. A holding constraint's row says its force carries no impulse; a constraint's is
    /// the compiled one; every other equation's is its derivatives read as jumps and its
    /// algebraic variables as impulses.
    fn newton(&self, model: &Model) -> Result<&Newton, ModelError> {
        self.newton
            .get_or_init(|| {
                let columns = Columns::new(&self.unknowns);
                let alias_of: HashMap<VarId, &Expr> = self
                    .flat
                    .aliases
                    .iter()
                    .map(|a| (a.var, &a.value))
                    .collect();
                let mut coefficient_exprs = Vec::new();
                let mut constraint_rows = self.constraint_rows.iter();
                let mut rows = Vec::with_capacity(self.flat.equations.len());
                for e in &self.flat.equations {
                    let mut entries = Vec::new();
                    let mut coefficient = |c: usize, a: Expr| {
                        entries.push((c, coefficient_exprs.len()));
                        coefficient_exprs.push(a);
                    };
                    if let Some(release) = &e.release {
                        // A bounded force carries no impulse: instead of the constraint, the
                        // force's impulse is zero (through its alias if it was eliminated).
                        let force = match alias_of.get(&release.force) {
                            Some(value) => (*value).clone(),
                            None => Expr::var(release.force),
                        };
                        for v in force.vars() {
                            if let Some(c) = columns.of(Unknown::Impulse(v)) {
                                coefficient(c, diff(&force, Wrt::Var(v)));
                            }
                        }
                    } else if e.stated.is_some() {
                        match constraint_rows.next() {
                            Some(row) => rows.push(row.clone()),
                            None => return Err(self.singular(model)),
                        }
                        continue;
                    } else {
                        for &v in e.ders.iter() {
                            if let Some(c) = columns.of(Unknown::Post(v)) {
                                coefficient(c, diff(&e.residual, Wrt::Der(v)));
                            }
                        }
                        for &v in e.vars.iter() {
                            if let Some(c) = columns.of(Unknown::Impulse(v)) {
                                coefficient(c, diff(&e.residual, Wrt::Var(v)));
                            }
                        }
                    }
                    rows.push(Row::Impulse(entries));
                }
                let coefficients = compile_over_all(
                    model,
                    &self.all_vars,
                    &self.mode,
                    &self.unknowns,
                    &coefficient_exprs,
                    "coefficients",
                )?;
                let pattern: Vec<Vec<usize>> = rows
                    .iter()
                    .map(|row| {
                        let mut cols: Vec<usize> = match row {
                            Row::Impulse(entries) => entries.iter().map(|&(c, _)| c).collect(),
                            Row::Constraint { gradient, .. } => {
                                gradient.iter().map(|&(c, _)| c).collect()
                            }
                        };
                        cols.sort_unstable();
                        cols.dedup();
                        cols
                    })
                    .collect();
                let solver = BlockSolver::new(&pattern).ok_or_else(|| self.singular(model))?;
                Ok(Newton {
                    rows,
                    coefficients,
                    solver,
                })
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Runs `f` with buffers from this system's pool (fresh ones if every pooled set is in
    /// use), and returns them to the pool: an event reuses the block solver's storage instead
    /// of copying the whole model's pattern.
    pub(crate) fn with_workspace<R>(&self, f: impl FnOnce(&mut ImpulseWorkspace) -> R) -> R {
        let pooled = self.pool.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let mut ws = pooled.unwrap_or_else(|| self.workspace());
        let out = f(&mut ws);
        self.pool.lock().unwrap_or_else(|p| p.into_inner()).push(ws);
        out
    }

    /// Fresh buffers.
    fn workspace(&self) -> ImpulseWorkspace {
        ImpulseWorkspace {
            constraints: self.constraints.workspace(),
            aliases: self.aliases.tape.workspace(),
            releases: self.releases.workspace(),
            newton: None,
        }
    }

    /// Applies the impulse to `values` (every model variable, just before the instant): the
    /// states jump, aliases follow; algebraic values are left for the new mode to recompute.
    /// Where every constraint of the new mode already holds (to the Newton iteration's own
    /// tolerance) nothing jumps, and the rest of the problem is not needed.
    pub fn apply(
        &self,
        model: &Model,
        ledger: &LedgerSpec,
        ws: &mut ImpulseWorkspace,
        at: Instant,
        values: &mut [f64],
    ) -> Result<ImpulseReport, ModelError> {
        let pre = values.to_vec();
        let mut energy_ws = ledger.workspace();
        let energy_before = ledger.total_stored(at, &pre, &mut energy_ws);
        let mut u: Vec<f64> = self
            .unknowns
            .iter()
            .map(|u| match u {
                Unknown::Post(v) => pre[v.index()],
                Unknown::Impulse(_) => 0.0,
            })
            .collect();
        self.constraints
            .eval(&at.args(&pre), &mut ws.constraints)
            .map_err(|_| self.singular(model))?;
        let mut violation = 0.0f64;
        let mut holds = true;
        for row in &self.constraint_rows {
            if let Row::Constraint { value, gradient } = row {
                let (res, size) = constraint_residual(
                    &self.constraints,
                    &ws.constraints,
                    *value,
                    gradient,
                    &u,
                    |_, _| {},
                );
                violation = violation.max(res.abs());
                holds &= res.abs() <= 1e-12 * size;
            }
        }
        if !holds {
            self.jump(model, ws, at, &pre, values, &mut u)?;
        }
        // Aliases follow their representatives.
        let aliases = &self.aliases;
        aliases
            .tape
            .eval(&at.args(values), &mut ws.aliases)
            .map_err(|_| self.singular(model))?;
        for (k, v) in aliases.vars.iter().enumerate() {
            values[v.index()] = aliases.tape.output(&ws.aliases, k);
        }
        let impulses = if holds {
            Vec::new()
        } else {
            self.impulses(model, ws, at, &u, values.len())?
        };
        let energy_after = ledger.total_stored(at, values, &mut energy_ws);
        // Holding constraints the jump left violated give way.
        self.releases
            .eval(&at.args(values), &mut ws.releases)
            .map_err(|_| self.singular(model))?;
        let scale = u.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let releases = self
            .release_checks
            .iter()
            .enumerate()
            .filter_map(|(k, check)| {
                let g = self.releases.output(&ws.releases, k);
                if g.abs() <= 1e-10 * scale {
                    None
                } else if g > 0.0 {
                    Some((check.discrete, check.positive))
                } else {
                    Some((check.discrete, check.negative))
                }
            })
            .collect();
        Ok(ImpulseReport {
            impulses,
            energy_before,
            energy_after,
            violation,
            releases,
        })
    }

    /// The impulses through variables carry, where non-zero, from the solution `u`: the
    /// unknowns' own, and those of aliased through variables as the linear part of their
    /// alias expression evaluated on the impulses.
    fn impulses(
        &self,
        model: &Model,
        ws: &mut ImpulseWorkspace,
        at: Instant,
        u: &[f64],
        n_values: usize,
    ) -> Result<Vec<(VarId, f64)>, ModelError> {
        let mut impulse_frame = vec![0.0; n_values];
        for (k, unk) in self.unknowns.iter().enumerate() {
            if let Unknown::Impulse(v) = unk {
                impulse_frame[v.index()] = u[k];
            }
        }
        let zero_frame = vec![0.0; n_values];
        let aliases = &self.aliases;
        let mut on_impulses = vec![0.0; aliases.vars.len()];
        let mut on_zero = vec![0.0; aliases.vars.len()];
        aliases
            .tape
            .eval_into(&at.args(&impulse_frame), &mut ws.aliases, &mut on_impulses)
            .map_err(|_| self.singular(model))?;
        aliases
            .tape
            .eval_into(&at.args(&zero_frame), &mut ws.aliases, &mut on_zero)
            .map_err(|_| self.singular(model))?;
        for (k, v) in aliases.vars.iter().enumerate() {
            impulse_frame[v.index()] = on_impulses[k] - on_zero[k];
        }
        Ok(model
            .vars()
            .iter()
            .enumerate()
            .filter(|(i, info)| info.kind == VarKind::Through && impulse_frame[*i].abs() > 1e-12)
            .map(|(i, _)| (VarId(i as u32), impulse_frame[i]))
            .collect())
    }

    /// Solves the impulse equations by Newton's method from `u` (the states before, no
    /// impulses; the constraint buffers hold their values there), leaving the states after in
    /// `u` and `values`.
    fn jump(
        &self,
        model: &Model,
        ws: &mut ImpulseWorkspace,
        at: Instant,
        pre: &[f64],
        values: &mut [f64],
        u: &mut [f64],
    ) -> Result<(), ModelError> {
        let newton = self.newton(model)?;
        let ImpulseWorkspace {
            constraints: constraints_ws,
            newton: newton_ws,
            ..
        } = ws;
        let (coefficients_ws, solver) = newton_ws
            .get_or_insert_with(|| (newton.coefficients.workspace(), newton.solver.clone()));
        newton
            .coefficients
            .eval(&at.args(pre), coefficients_ws)
            .map_err(|_| self.singular(model))?;
        let mut residual = vec![0.0; u.len()];
        let mut worst = f64::INFINITY;
        for iteration in 0..20 {
            for (k, unk) in self.unknowns.iter().enumerate() {
                if let Unknown::Post(v) = unk {
                    values[v.index()] = u[k];
                }
            }
            // The first iterate is the state before, where `apply` evaluated the constraints.
            if iteration > 0 {
                self.constraints
                    .eval(&at.args(values), constraints_ws)
                    .map_err(|_| self.singular(model))?;
            }
            solver.clear();
            // Each row's residual is judged against the size of the terms it sums, so rows
            // of inertias decades apart converge alike.
            let mut within = true;
            worst = 0.0;
            for (r, row) in newton.rows.iter().enumerate() {
                let (res, size) = match row {
                    Row::Impulse(entries) => {
                        let (mut res, mut size) = (0.0, 0.0);
                        for &(c, k) in entries {
                            let a = newton.coefficients.output(coefficients_ws, k);
                            solver.set(r, c, a);
                            let (term, magnitude) = match self.unknowns[c] {
                                Unknown::Post(v) => {
                                    (u[c] - pre[v.index()], u[c].abs() + pre[v.index()].abs())
                                }
                                Unknown::Impulse(_) => (u[c], u[c].abs()),
                            };
                            res += a * term;
                            size += a.abs() * magnitude;
                        }
                        (res, size)
                    }
                    Row::Constraint { value, gradient } => constraint_residual(
                        &self.constraints,
                        constraints_ws,
                        *value,
                        gradient,
                        u,
                        |c, g| solver.set(r, c, g),
                    ),
                };
                residual[r] = -res;
                worst = worst.max(res.abs());
                within &= res.abs() <= 1e-12 * size;
            }
            if within && iteration > 0 {
                return Ok(());
            }
            if !worst.is_finite() {
                return Err(self.singular(model));
            }
            if let Err(columns) = solver.factor() {
                let unknowns: Vec<Unknown> = columns.iter().map(|&c| self.unknowns[c]).collect();
                return Err(ModelError::SingularImpulse {
                    mode: self.mode.clone(),
                    unknowns: describe(model, &unknowns),
                });
            }
            solver.solve_in_place(&mut residual);
            for (uk, dk) in u.iter_mut().zip(&residual) {
                *uk += dk;
            }
        }
        Err(ModelError::ImpulseDiverged {
            mode: self.mode.clone(),
            residual: worst,
        })
    }

    /// Checks that variables merged as aliases were not given different start values: an
    /// eliminated variable's start must be what its representative's start (in `values`)
    /// implies, or one of them would be silently dropped. A guess may be dropped.
    pub(crate) fn check_starts(
        &self,
        model: &Model,
        ws: &mut ImpulseWorkspace,
        at: Instant,
        values: &[f64],
    ) -> Result<(), ModelError> {
        let aliases = &self.aliases;
        aliases
            .tape
            .eval(&at.args(values), &mut ws.aliases)
            .map_err(|_| self.singular(model))?;
        for (k, v) in aliases.vars.iter().enumerate() {
            let info = &model.vars()[v.index()];
            if info.start.is_none() || info.start_is_guess {
                continue;
            }
            let (given, implied) = (values[v.index()], aliases.tape.output(&ws.aliases, k));
            if (given - implied).abs() > 1e-12 * given.abs().max(implied.abs()) {
                return Err(ModelError::ConflictingStart {
                    var: model.vars()[v.index()].path.clone(),
                    start: given,
                    with: aliases.reps[k].map(|r| model.vars()[r.index()].path.clone()),
                    implied,
                });
            }
        }
        Ok(())
    }

    fn singular(&self, model: &Model) -> ModelError {
        ModelError::SingularImpulse {
            mode: self.mode.clone(),
            unknowns: describe(model, &self.unknowns),
        }
    }
}

/// A constraint row's residual `g` and the size of the terms it sums (`Σ |∂g/∂x⁺|·|x⁺|`, its
/// convergence scale), calling `set(column, ∂g/∂x⁺)` for each gradient entry.
fn constraint_residual(
    tape: &Tape,
    ws: &TapeWorkspace,
    value: usize,
    gradient: &[(usize, usize)],
    u: &[f64],
    mut set: impl FnMut(usize, f64),
) -> (f64, f64) {
    let mut size = 0.0;
    for &(c, k) in gradient {
        let g = tape.output(ws, k);
        set(c, g);
        size += g.abs() * u[c].abs();
    }
    (tape.output(ws, value), size)
}

/// Compiles an impulse tape over every model variable; a tape that reads what it cannot is a
/// singular impulse problem of `mode`.
fn compile_over_all(
    model: &Model,
    all_vars: &InputLayout,
    mode: &str,
    unknowns: &[Unknown],
    outs: &[Expr],
    what: &str,
) -> Result<Tape, ModelError> {
    Tape::compile(outs, all_vars, format!("impulse of [{mode}] {what}")).map_err(|_| {
        ModelError::SingularImpulse {
            mode: mode.to_string(),
            unknowns: describe(model, unknowns),
        }
    })
}

/// The columns of the impulse problem, by unknown.
struct Columns(HashMap<Unknown, usize>);

impl Columns {
    fn new(unknowns: &[Unknown]) -> Columns {
        Columns(unknowns.iter().enumerate().map(|(i, &u)| (u, i)).collect())
    }

    fn of(&self, u: Unknown) -> Option<usize> {
        self.0.get(&u).copied()
    }
}

fn describe(model: &Model, unknowns: &[Unknown]) -> Vec<String> {
    unknowns
        .iter()
        .map(|u| match u {
            Unknown::Post(v) => format!("{}(+)", model.vars()[v.index()].path),
            Unknown::Impulse(v) => format!("impulse of {}", model.vars()[v.index()].path),
        })
        .collect()
}
