//! The hybrid system handed to an integrator: modes compiled on demand and cached, the
//! discrete semantics (time events, transitions, re-initialisation) and impulses.
//!
//! The integrator needs nothing else from the model: it integrates a [`CompiledMode`]'s ODE,
//! watches its guards, and at an event asks this type which transitions fire and what the
//! state becomes.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use crate::compile::cache::Cache;
use crate::compile::flatten::Equations;
use crate::compile::impulse::{ImpulseReport, ImpulseShared, ImpulseSystem};
use crate::compile::ledger::LedgerSpec;
use crate::compile::mode::CompiledMode;
use crate::compile::tape::{InputLayout, Instant, Tape, TapeArgs};
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::hybrid::LeafKind;
use crate::model::ids::{DiscreteId, VarId};
use crate::model::params::Params;
use crate::model::table::Table1d;
use crate::model::{DiscreteKind, Model};

/// What the system's cache holds for a mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Piece {
    Mode,
    Impulse,
}

/// A cached piece: one cache holds both, so one budget bounds them together.
#[derive(Clone)]
enum Compiled {
    Mode(Arc<CompiledMode>),
    Impulse(Arc<ImpulseSystem>),
}

/// A table's segment as its discrete variable's value. A periodic table's segments count
/// every breakpoint passed; a run would have to stop at more than `u32::MAX` of them (four
/// billion time events, each a restart of the integrator) to reach the limit, where the
/// count stays and the table's copies stop advancing.
fn segment_value(segment: usize) -> u32 {
    u32::try_from(segment).unwrap_or(u32::MAX)
}

/// A transition that fires at an event.
#[derive(Clone, Debug, PartialEq)]
pub struct Firing {
    /// The global index of the transition.
    pub transition: usize,
    /// The discrete variable it changes.
    pub discrete: DiscreteId,
    /// The value before.
    pub from: u32,
    /// The value after.
    pub to: u32,
}

/// A model ready for simulation: validated, with its connection equations, and a cache of
/// compiled modes shared by every run (and thread), within a memory budget
/// ([`HybridSystem::set_cache_budget`]).
#[derive(Debug)]
pub struct HybridSystem {
    model: Model,
    equations: Equations,
    /// Compiled modes and impulse problems by piece and mode.
    cache: Cache<(Piece, Vec<u32>), Compiled>,
    /// How many modes were compiled (a mode evicted and needed again counts again).
    compiled: AtomicUsize,
    ledger: LedgerSpec,
    /// What every mode's impulse problem shares.
    impulse_shared: ImpulseShared,
    starts: Tape,
    reinits: Vec<Option<Tape>>,
}

impl HybridSystem {
    /// Validates the model's connections and prepares it for simulation.
    pub fn new(model: Model) -> Result<HybridSystem, ModelError> {
        let equations = Equations::new(&model)?;
        let all: Vec<VarId> = (0..model.vars().len() as u32).map(VarId).collect();
        let layout = Arc::new(InputLayout::from_vars(&all));
        let ledger = LedgerSpec::new(&model, |owner, e| {
            unbound(&model, Some(owner), "its stored energy", e)
        })?;
        let start_exprs: Vec<Expr> = model
            .vars()
            .iter()
            .map(|v| v.start.clone().unwrap_or_else(Expr::zero))
            .collect();
        let starts =
            Tape::compile(&start_exprs, &InputLayout::default(), "start values").map_err(|e| {
                let owner = model.vars().iter().find(|v| {
                    v.start
                        .as_ref()
                        .is_some_and(|s| s.vars().contains(&e.var) || s.ders().contains(&e.var))
                });
                unbound(&model, owner.map(|v| v.owner), "a start value", &e)
            })?;
        let reinits = model
            .transitions()
            .iter()
            .map(|(owner, t)| {
                if t.reinit.is_empty() {
                    return Ok(None);
                }
                let exprs: Vec<Expr> = t.reinit.iter().map(|(_, e)| e.clone()).collect();
                Tape::compile(&exprs, &layout, format!("reinit of {}", t.label))
                    .map(Some)
                    .map_err(|e| unbound(&model, Some(*owner), "a re-initialisation", &e))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(HybridSystem {
            model,
            equations,
            cache: Cache::new(crate::compile::cache::DEFAULT_BUDGET),
            compiled: AtomicUsize::new(0),
            ledger,
            impulse_shared: ImpulseShared::new(layout),
            starts,
            reinits,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Whether its modes are flattened from the aliases of the equations active in every
    /// mode, found once (`true` unless such an equation reads a mode through a `select`, when
    /// each mode is flattened from scratch): the two paths must give the same motion, and
    /// tests compare them.
    pub fn shares_invariant_aliases(&self) -> bool {
        self.equations.shares_invariant_aliases()
    }

    /// The model's default parameter values, to change by name for a run.
    pub fn params(&self) -> Params<'_> {
        Params::of(self.model())
    }

    /// The cache key of a discrete vector: the mode values, with segments cleared.
    fn key(&self, d: &[u32]) -> Vec<u32> {
        self.model
            .discretes()
            .iter()
            .zip(d)
            .map(|(info, v)| if info.is_mode() { *v } else { 0 })
            .collect()
    }

    /// The compiled mode for the discrete values `d` (compiled on first use, and again if
    /// the cache dropped it since).
    pub fn mode(&self, d: &[u32]) -> Result<Arc<CompiledMode>, ModelError> {
        self.check_discretes(d)?;
        let piece = self
            .cache
            .get_or_build((Piece::Mode, self.key(d)), |(_, key)| {
                let mode = CompiledMode::compile(&self.model, &self.equations, key)?;
                self.compiled.fetch_add(1, Ordering::Relaxed);
                let bytes = mode.heap_bytes();
                Ok((Compiled::Mode(Arc::new(mode)), bytes))
            })?;
        match piece {
            Compiled::Mode(mode) => Ok(mode),
            Compiled::Impulse(_) => unreachable!("the cache keys modes by Piece::Mode"),
        }
    }

    /// Sets the budget of the cache of compiled modes and impulse problems, in bytes
    /// (128 MiB to start with): when what it holds (by [`CompiledMode::heap_bytes`] and the
    /// impulse problems' estimate) exceeds it, the pieces used least recently are dropped,
    /// to be compiled again if a run meets their mode again. A run holds the mode it is in
    /// whatever the budget, so a budget of 0 keeps nothing but what runs use.
    pub fn set_cache_budget(&self, bytes: usize) {
        self.cache.set_budget(bytes);
    }

    /// The cache's budget in bytes ([`HybridSystem::set_cache_budget`]).
    pub fn cache_budget(&self) -> usize {
        self.cache.budget()
    }

    /// What the cache holds now, in bytes (estimated as its budget counts them).
    pub fn cached_bytes(&self) -> usize {
        self.cache.bytes()
    }

    /// How many compiled modes the cache holds now.
    pub fn cached_modes(&self) -> usize {
        self.cache.count(|(piece, _)| *piece == Piece::Mode)
    }

    /// The flattened equations of mode `d` and their blocks in evaluation order, as text
    /// (`clutchwork check --equations`).
    pub fn dump_mode(&self, d: &[u32]) -> Result<String, ModelError> {
        self.check_discretes(d)?;
        crate::compile::mode::dump(&self.model, &self.equations, &self.key(d))
    }

    /// The flattened mode `d`, for tools and tests.
    #[cfg(feature = "inspect")]
    pub fn flat_mode(&self, d: &[u32]) -> Result<crate::compile::flatten::FlatMode, ModelError> {
        self.check_discretes(d)?;
        Ok(crate::compile::mode::flatten_mode(
            &self.model,
            &self.equations,
            &self.key(d),
        ))
    }

    /// The number of modes compiled so far (a mode the cache dropped and a run needed again
    /// counts each time it was compiled).
    pub fn compiled_modes(&self) -> usize {
        self.compiled.load(Ordering::Relaxed)
    }

    /// An error unless `d` holds one valid value per discrete variable.
    fn check_discretes(&self, d: &[u32]) -> Result<(), ModelError> {
        let discretes = self.model.discretes();
        if d.len() != discretes.len() {
            return Err(ModelError::InvalidMode {
                component: self.model.name().to_string(),
                reason: format!(
                    "{} discrete values given for {} discrete variables",
                    d.len(),
                    discretes.len()
                ),
            });
        }
        for (info, &v) in discretes.iter().zip(d) {
            if let DiscreteKind::Mode { names, .. } = &info.kind {
                if v as usize >= names.len() {
                    return Err(ModelError::InvalidMode {
                        component: self.model.instance_path(info.owner),
                        reason: format!("'{}' has no mode {v}", info.path),
                    });
                }
            }
        }
        Ok(())
    }

    fn impulse_system(&self, d: &[u32]) -> Result<Arc<ImpulseSystem>, ModelError> {
        self.check_discretes(d)?;
        let piece = self
            .cache
            .get_or_build((Piece::Impulse, self.key(d)), |(_, key)| {
                let system =
                    ImpulseSystem::build(&self.model, &self.equations, &self.impulse_shared, key)?;
                let bytes = system.heap_bytes();
                Ok((Compiled::Impulse(Arc::new(system)), bytes))
            })?;
        match piece {
            Compiled::Impulse(system) => Ok(system),
            Compiled::Mode(_) => unreachable!("the cache keys impulse problems by Piece::Impulse"),
        }
    }

    /// The discrete values at `t0`: initial modes, and each table's segment at `t0`.
    pub fn initial_discretes(&self, t0: f64) -> Vec<u32> {
        self.model
            .discretes()
            .iter()
            .map(|info| match &info.kind {
                DiscreteKind::Mode { initial, .. } => *initial,
                DiscreteKind::Segment(table) => segment_value(table.segment_of(t0)),
            })
            .collect()
    }

    /// Every variable's start value for parameters `p`; an error if variables the model ties
    /// together in every mode were given start values that disagree.
    pub fn start_values(&self, p: &[f64]) -> Result<Vec<f64>, ModelError> {
        let mut ws = self.starts.workspace();
        let mut out = vec![0.0; self.model.vars().len()];
        // Start values read parameters only, so evaluation cannot fail.
        let _ = self.starts.eval_into(
            &TapeArgs {
                t: 0.0,
                x: &[],
                dx: &[],
                p,
                d: &[],
            },
            &mut ws,
            &mut out,
        );
        let d = self.initial_discretes(0.0);
        // The mode's analysis names the parts at fault of a structural error first.
        self.mode(&d)?;
        let system = self.impulse_system(&d)?;
        system.with_workspace(|ws| {
            system.check_starts(&self.model, ws, Instant { t: 0.0, p, d: &d }, &out)
        })?;
        Ok(out)
    }

    /// The tables of time, with their discrete variables.
    pub(crate) fn time_tables(&self) -> impl Iterator<Item = (DiscreteId, &Arc<Table1d>)> {
        self.model
            .discretes()
            .iter()
            .enumerate()
            .filter_map(|(i, info)| match &info.kind {
                DiscreteKind::Segment(t) => Some((DiscreteId(i as u32), t)),
                DiscreteKind::Mode { .. } => None,
            })
    }

    /// The first time event strictly after `t`; an error naming the table if a periodic
    /// table's next breakpoint rounds onto `t` (its breakpoints are closer together than
    /// the resolution of time there, so the run could not pass them).
    pub fn next_time_event(&self, t: f64) -> Result<Option<f64>, ModelError> {
        let mut next: Option<f64> = None;
        for (_, table) in self.time_tables() {
            let Some(te) = table.next_breakpoint(t) else {
                continue;
            };
            if te <= t {
                return Err(ModelError::InvalidTable {
                    table: table.name.clone(),
                    reason: format!(
                        "its breakpoints are closer together than the resolution of time at \
                         t = {t} s (about {:.1e} s), so a run cannot pass them",
                        t.abs() * f64::EPSILON
                    ),
                });
            }
            next = Some(next.map_or(te, |n| n.min(te)));
        }
        Ok(next)
    }

    /// Advances every table's segment to its value at `t` (right limit); returns the
    /// discrete variables that changed.
    pub fn advance_segments(&self, t: f64, d: &mut [u32]) -> Vec<DiscreteId> {
        let mut changed = Vec::new();
        for (id, table) in self.time_tables() {
            let s = segment_value(table.segment_of(t));
            if d[id.index()] != s {
                d[id.index()] = s;
                changed.push(id);
            }
        }
        changed
    }

    /// The transitions that fire in `mode` given each leaf's value at the instant and the
    /// side of zero (−1, 0, 1) it takes just after: a level leaf holds if its relation holds
    /// for that side (so a relation on zero is judged by where its expression is heading) or
    /// its guard just crossed; an instant leaf if its relation holds for the value; an edge
    /// leaf only in the first pass of an event, if its guard crossed. At most one transition
    /// per discrete variable fires (the first declared).
    pub fn firings(
        &self,
        mode: &CompiledMode,
        d: &[u32],
        values: &[f64],
        sides: &[f64],
        crossed: &dyn Fn(usize) -> bool,
        first_pass: bool,
    ) -> Vec<Firing> {
        let mut out: Vec<Firing> = Vec::new();
        for a in &mode.active {
            let (_, t) = &self.model.transitions()[a.transition];
            if out.iter().any(|f| f.discrete == t.discrete) {
                continue;
            }
            let leaves = t.when.leaves();
            let fires = t.when.evaluate(&mut |k| {
                let index = a.first_leaf + k;
                let hit = crossed(index);
                match leaves[k].kind {
                    LeafKind::Edge(_) => first_pass && hit,
                    LeafKind::Level(rel) => rel.holds(sides[index]) || hit,
                    LeafKind::Instant(rel) => rel.holds(values[index]),
                }
            });
            if fires {
                out.push(Firing {
                    transition: a.transition,
                    discrete: t.discrete,
                    from: d[t.discrete.index()],
                    to: t.to,
                });
            }
        }
        out
    }

    /// Applies a transition's re-initialisations: evaluates them on `pre` (every variable's
    /// value before the event's re-initialisations) and writes them into `values`.
    pub fn reinit(
        &self,
        transition: usize,
        t: f64,
        p: &[f64],
        d: &[u32],
        pre: &[f64],
        values: &mut [f64],
    ) -> Result<(), ModelError> {
        let transitions = self.model.transitions();
        let Some((owner, tr)) = transitions.get(transition) else {
            return Err(ModelError::InvalidMode {
                component: format!("transition #{transition}"),
                reason: format!("the model has {} transitions", transitions.len()),
            });
        };
        let Some(tape) = &self.reinits[transition] else {
            return Ok(());
        };
        let mut ws = tape.workspace();
        let mut out = vec![0.0; tr.reinit.len()];
        tape.eval_into(
            &TapeArgs {
                t,
                x: pre,
                dx: &[],
                p,
                d,
            },
            &mut ws,
            &mut out,
        )
        .map_err(|e| ModelError::InvalidMode {
            component: self.model.instance_path(*owner),
            reason: e.to_string(),
        })?;
        for ((v, _), value) in tr.reinit.iter().zip(out) {
            values[v.index()] = value;
        }
        Ok(())
    }

    /// Enters mode `d` from `values` (every variable just before): solves the impulse
    /// equations so that the mode's velocity-level constraints hold, updating the states.
    pub fn impulse(
        &self,
        t: f64,
        p: &[f64],
        d: &[u32],
        values: &mut [f64],
    ) -> Result<ImpulseReport, ModelError> {
        let system = self.impulse_system(d)?;
        system.with_workspace(|ws| {
            system.apply(&self.model, &self.ledger, ws, Instant { t, p, d }, values)
        })
    }

    /// The total stored energy for `values`.
    pub fn stored_energy(&self, t: f64, p: &[f64], d: &[u32], values: &[f64]) -> f64 {
        let mut ws = self.ledger.workspace();
        self.ledger
            .total_stored(Instant { t, p, d }, values, &mut ws)
    }

    /// The components of the energy ledger, their powers and stored energies.
    pub fn ledger(&self) -> &LedgerSpec {
        &self.ledger
    }

    /// A printable name of a transition: `component: label`.
    pub fn describe_transition(&self, transition: usize) -> String {
        let (owner, t) = &self.model.transitions()[transition];
        format!("{}: {}", self.model.instance_path(*owner), t.label)
    }

    /// The component that declares a transition.
    pub fn transition_owner(&self, transition: usize) -> String {
        self.model
            .instance_path(self.model.transitions()[transition].0)
    }
}

/// The error of a component's expression (`what`) that reads an input it cannot: a derivative,
/// or a variable of another model.
fn unbound(
    model: &Model,
    owner: Option<crate::model::InstanceId>,
    what: &str,
    e: &crate::compile::tape::UnboundInput,
) -> ModelError {
    let name = model.vars().get(e.var.index()).map_or_else(
        || "a variable of another model".to_string(),
        |v| format!("'{}'", v.path),
    );
    ModelError::InvalidEquation {
        component: owner.map_or_else(|| model.name().to_string(), |o| model.instance_path(o)),
        equation: what.into(),
        reason: format!("it reads the {} {name}, which it cannot", e.what),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{der, Component, Scope};

    /// A body whose stated energy reads a derivative.
    struct Odd;

    impl Component for Odd {
        fn type_name(&self) -> &'static str {
            "Odd"
        }
        fn build(&self, s: &mut Scope) -> Result<(), ModelError> {
            let w = s.var("w", "rad/s")?;
            s.eq(der(&w), 1.0)?;
            s.energy(der(&w) * &w);
            Ok(())
        }
    }

    #[test]
    fn an_energy_reading_a_derivative_names_its_component() {
        let mut m = Model::new("m");
        m.add("odd", Odd).unwrap();
        let e = HybridSystem::new(m).unwrap_err().to_string();
        assert!(
            e.contains("odd") && e.contains("stored energy") && e.contains("'odd.w'"),
            "{e}"
        );
    }
}
