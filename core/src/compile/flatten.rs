//! Flattening: from the component graph to the equations of one mode.
//!
//! For a mode (a value of every component's mode variable) the flattener collects the active
//! equations and the connection equations, eliminates aliases (`a = k·b + c` with parametric
//! `k`, `c`, from connections and simple component equations), finds the differentiated
//! variables, and differentiates kinematic constraints that bind states only (so that the
//! mode stays index 1: `w_a − w_b = 0` is used as `der(w_a) − der(w_b) = 0`, its original
//! kept as an invariant for impulses and consistent initialisation). The aliases of the
//! equations active in every mode are found once per model (`Equations`); each mode starts
//! from them and rewrites only the equations its own aliases touch.

use std::collections::BTreeSet;
use std::convert::Infallible;
use std::sync::Arc;

use rustc_hash::FxHashMap as HashMap;

use crate::compile::diff::time_derivative;
use crate::compile::eval::parametric_value;
use crate::compile::provenance::Provenance;
use crate::model::connector::{Causality, Domain};
use crate::model::error::{ModelError, QuotedEquation};
use crate::model::expr::{Expr, Node};
use crate::model::ids::{DiscreteId, VarId};
use crate::model::walk::{all_children, Memo, PostOrder, Walker};
use crate::model::{ConnectorId, InstanceId, Model, Release};

/// Where an equation comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Origin {
    /// Stated by a component.
    Component(InstanceId),
    /// A connection set (named by its first connector).
    Connection(ConnectorId),
    /// An unconnected connector (its through variable is zero).
    Unconnected(ConnectorId),
}

impl Origin {
    /// A printable description.
    pub fn describe(&self, model: &Model) -> String {
        match self {
            Origin::Component(i) => model.instance_path(*i),
            Origin::Connection(c) => {
                format!("connection at {}", model.connectors()[c.0 as usize].path)
            }
            Origin::Unconnected(c) => {
                format!("unconnected {}", model.connectors()[c.0 as usize].path)
            }
        }
    }

    /// The component, if stated by one.
    pub fn component(&self, model: &Model) -> Option<String> {
        match self {
            Origin::Component(i) => Some(model.instance_path(*i)),
            Origin::Connection(c) | Origin::Unconnected(c) => {
                Some(model.instance_path(model.connectors()[c.0 as usize].owner))
            }
        }
    }
}

/// A model-level equation, before mode selection.
#[derive(Clone, Debug)]
pub(crate) struct SourceEquation {
    pub residual: Expr,
    pub when: Option<crate::model::ModeSet>,
    pub origin: Origin,
    pub release: Option<Release>,
}

/// A model's equations before mode selection (its components' and its connections'), with
/// the aliases that hold in every mode found once for all modes.
#[derive(Debug)]
pub(crate) struct Equations {
    sources: Vec<SourceEquation>,
    invariant: Option<InvariantAliases>,
}

impl Equations {
    /// The components' and connections' equations of `model`.
    pub(crate) fn new(model: &Model) -> Result<Equations, ModelError> {
        let mut sources: Vec<SourceEquation> = model
            .equations()
            .iter()
            .map(|e| SourceEquation {
                residual: e.residual.clone(),
                when: e.when.clone(),
                origin: Origin::Component(e.owner.unwrap_or(InstanceId(0))),
                release: e.release.clone(),
            })
            .collect();
        sources.extend(connection_equations(model)?);
        let invariant = InvariantAliases::find(model, &sources);
        Ok(Equations { sources, invariant })
    }

    /// Whether each mode's flattening starts from the aliases found once for every mode
    /// (`false`: an every-mode equation reads a mode, so each mode is flattened from
    /// scratch).
    pub(crate) fn shares_invariant_aliases(&self) -> bool {
        self.invariant.is_some()
    }
}

/// The aliases eliminated from the equations active in every mode. They are the same in every
/// mode (unless such an equation reads a mode, when there is no such cache), so each mode's
/// flattening starts from them, and reuses every equation its own aliases leave untouched.
#[derive(Debug)]
struct InvariantAliases {
    alias_set: AliasSet<'static>,
    /// The variables differentiated in the equations active in every mode.
    differentiated: BTreeSet<VarId>,
    /// By source equation: whether it was used up as an alias.
    consumed: Vec<bool>,
    /// The affine equations active in every mode that were not used up, by source index,
    /// with the representatives their terms resolve to here: a mode retries one only once
    /// its own aliases link one of those (otherwise it fails as it did here).
    remaining: Vec<(usize, LinearForm, Vec<VarId>)>,
    /// The eliminated variables in representatives.
    substitution: Substitution<'static>,
    /// By representative: the variables eliminated in its terms.
    members: HashMap<VarId, Vec<VarId>>,
    /// By source equation: the equations active in every mode that were not used up, in
    /// representatives, with the variables they read before substitution.
    substituted: Vec<Option<(FlatEquation, Vec<VarId>)>>,
}

impl InvariantAliases {
    fn find(model: &Model, sources: &[SourceEquation]) -> Option<InvariantAliases> {
        let reads_modes = |e: &Expr| {
            e.depends_on(
                &|n| matches!(n, Node::Select(d, _) if model.discretes()[d.index()].is_mode()),
            )
        };
        if sources
            .iter()
            .any(|e| e.when.is_none() && reads_modes(&e.residual))
        {
            return None;
        }
        let always: Vec<(usize, &Expr)> = sources
            .iter()
            .enumerate()
            .filter(|(_, e)| e.when.is_none())
            .map(|(i, e)| (i, &e.residual))
            .collect();
        let mut differentiated: BTreeSet<VarId> = BTreeSet::new();
        for (_, r) in &always {
            differentiated.extend(r.ders());
        }
        let origins: Vec<Origin> = sources.iter().map(|e| e.origin).collect();
        let mut aliases = AliasSet::default();
        let mut consumed = vec![false; sources.len()];
        let forms = affine_candidates(always.into_iter());
        eliminate_all(
            &mut aliases,
            forms.iter().map(Candidate::new).collect(),
            &origins,
            &mut consumed,
            &differentiated,
            model,
        );
        let remaining = forms
            .into_iter()
            .filter(|(i, _)| !consumed[*i])
            .map(|(i, form)| {
                let mut reps: Vec<VarId> = form
                    .0
                    .iter()
                    .filter_map(|(v, _)| aliases.resolve(*v).rep)
                    .collect();
                reps.sort_unstable();
                reps.dedup();
                (i, form, reps)
            })
            .collect();
        let substitution = Substitution::new(&mut aliases, model.vars().len());
        let mut members: HashMap<VarId, Vec<VarId>> = HashMap::default();
        for (v, s) in substitution.iter() {
            if let Some(r) = s.rep {
                members.entry(r).or_default().push(*v);
            }
        }
        let substituted = sources
            .iter()
            .zip(&consumed)
            .map(|(e, used)| {
                (e.when.is_none() && !used).then(|| {
                    let mut reads = e.residual.vars();
                    reads.extend(e.residual.ders());
                    let eq = substitution.apply(&e.residual, e.release.clone(), e.origin);
                    (eq, reads)
                })
            })
            .collect();
        Some(InvariantAliases {
            alias_set: aliases,
            differentiated,
            consumed,
            remaining,
            substitution,
            members,
            substituted,
        })
    }

    /// The variables whose substitution changes when the mode's own aliases link the
    /// representatives `linked` to others: those and every variable in their terms.
    fn changed_by(&self, linked: &[VarId]) -> rustc_hash::FxHashSet<VarId> {
        let mut changed = rustc_hash::FxHashSet::default();
        for r in linked {
            changed.insert(*r);
            changed.extend(self.members.get(r).into_iter().flatten().copied());
        }
        changed
    }
}

/// The equations among `eqs` (index, residual) that are affine and free of derivatives, with
/// their affine forms: the only ones that can become aliases.
fn affine_candidates<'a>(eqs: impl Iterator<Item = (usize, &'a Expr)>) -> Vec<(usize, LinearForm)> {
    eqs.filter(|(_, r)| !r.depends_on(&|n| matches!(n, Node::Der(_))))
        .filter_map(|(i, r)| {
            linear_form(r)
                .filter(|(terms, _)| !terms.is_empty())
                .map(|f| (i, f))
        })
        .collect()
}

/// An affine equation that may become an alias: its index into the origins and the flags of
/// what was used up, and its affine form.
struct Candidate<'f> {
    at: usize,
    form: &'f LinearForm,
    /// For one left over by a base set (the invariant aliases), the representatives its
    /// terms resolved to there: until one of them is linked, it resolves as it did there, and
    /// fails again.
    base_reps: Option<&'f [VarId]>,
}

impl<'f> Candidate<'f> {
    fn new((at, form): &'f (usize, LinearForm)) -> Candidate<'f> {
        Candidate {
            at: *at,
            form,
            base_reps: None,
        }
    }
}

/// Eliminates aliases with the `candidates` (in order), repeating until none is used up: an
/// equation of three variables becomes an alias once two of them are known to be one. Marks
/// the ones used up in `consumed`.
fn eliminate_all(
    aliases: &mut AliasSet<'_>,
    mut candidates: Vec<Candidate<'_>>,
    origins: &[Origin],
    consumed: &mut [bool],
    differentiated: &BTreeSet<VarId>,
    model: &Model,
) {
    let params = model.param_values();
    loop {
        let before = candidates.len();
        candidates.retain(|c| {
            if c.base_reps.is_some_and(|reps| !aliases.relinks(reps)) {
                return true;
            }
            let used = eliminate(
                aliases,
                c.form,
                origins[c.at],
                differentiated,
                model,
                &params,
            );
            consumed[c.at] |= used;
            !used
        });
        if candidates.len() == before {
            return;
        }
    }
}

/// The connection equations of a model: across equalities and through sums of every
/// connection set, zero through variables of unconnected connectors, signal aliases.
pub(crate) fn connection_equations(model: &Model) -> Result<Vec<SourceEquation>, ModelError> {
    let connectors = model.connectors();
    let mut out = Vec::new();
    let eq = |residual: Expr, origin: Origin| SourceEquation {
        residual,
        when: None,
        origin,
        release: None,
    };
    for set in model.connection_sets() {
        let members: Vec<usize> = set.iter().map(|c| c.0 as usize).collect();
        let first = &connectors[members[0]];
        let origin = Origin::Connection(ConnectorId(members[0] as u32));
        if first.domain.is_signal() {
            let outputs: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&m| connectors[m].causality == Causality::Output)
                .collect();
            let inputs: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&m| connectors[m].causality == Causality::Input)
                .collect();
            if outputs.len() > 1 {
                return Err(ModelError::OutputsConnected {
                    a: connectors[outputs[0]].path.clone(),
                    b: connectors[outputs[1]].path.clone(),
                });
            }
            match outputs.first() {
                None => {
                    if let Some(&i) = inputs.first() {
                        return Err(ModelError::UnconnectedInput {
                            connector: connectors[i].path.clone(),
                        });
                    }
                }
                Some(&o) => {
                    let src = Expr::var(connectors[o].across);
                    for &i in &inputs {
                        out.push(eq(Expr::var(connectors[i].across) - &src, origin));
                    }
                }
            }
            continue;
        }
        if members.len() == 1 {
            if let Some(t) = first.through {
                out.push(eq(
                    Expr::var(t),
                    Origin::Unconnected(ConnectorId(members[0] as u32)),
                ));
            }
            continue;
        }
        // Each across variable is equated with the first member's once: ports on one
        // variable (an inertia's two flanges) share it already, in whatever order they come.
        let a0 = Expr::var(first.across);
        let mut equated = BTreeSet::from([first.across]);
        let mut sum = Expr::zero();
        for &m in &members {
            let c = &connectors[m];
            if equated.insert(c.across) {
                out.push(eq(Expr::var(c.across) - &a0, origin));
            }
            if let Some(t) = c.through {
                sum = sum + Expr::var(t);
            }
        }
        out.push(eq(sum, origin));
    }
    Ok(out)
}

/// Which equations may be used to eliminate aliases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AliasLevel {
    /// Only equations active in every mode: the aliases hold before and after any event, so
    /// the result can be used for impulses.
    Invariant,
    /// Every active equation (fastest continuous integration).
    Mode,
}

/// An eliminated variable: `var = factor · representative + offset` (or a constant).
#[derive(Clone, Debug)]
pub struct Alias {
    /// The eliminated variable.
    pub var: VarId,
    /// Its value as an expression of the representative (or a parametric constant).
    pub value: Expr,
    /// The equations used to eliminate it.
    pub origins: Provenance,
}

/// An equation of a flattened mode.
#[derive(Clone, Debug)]
pub struct FlatEquation {
    /// The residual used in the DAE (`= 0`).
    pub residual: Expr,
    /// The velocity-level form, if the residual is its time derivative.
    pub stated: Option<Expr>,
    /// The component or connection stating it, and those whose aliases it was rewritten with
    /// (shared by the modes that reuse the equation).
    pub origins: Provenance,
    /// For a holding constraint, how it gives way under an impulse.
    pub release: Option<Release>,
    /// The variables whose derivatives `residual` reads (which decide the states).
    pub ders: Arc<[VarId]>,
    /// The variables `residual` reads.
    pub vars: Arc<[VarId]>,
}

/// One mode of a model as a flat DAE over its unknowns.
#[derive(Clone, Debug)]
pub struct FlatMode {
    /// The discrete values this mode was flattened for.
    pub discretes: Vec<u32>,
    /// The variables that appear differentiated (the states).
    pub states: Vec<VarId>,
    /// The remaining unknowns.
    pub algebraics: Vec<VarId>,
    /// The equations: as many as `states.len() + algebraics.len()` in a well-posed mode.
    pub equations: Vec<FlatEquation>,
    /// The eliminated variables.
    pub aliases: Vec<Alias>,
}

impl FlatMode {
    /// An estimate of the heap bytes it holds (its expressions by [`Expr::dag_bytes`]).
    pub(crate) fn heap_bytes(&self) -> usize {
        let roots = self
            .equations
            .iter()
            .flat_map(|e| std::iter::once(&e.residual).chain(&e.stated))
            .chain(self.aliases.iter().map(|a| &a.value));
        Expr::dag_bytes(roots)
            + std::mem::size_of_val(self.equations.as_slice())
            + (self.equations.iter().map(|e| &e.origins))
                .chain(self.aliases.iter().map(|a| &a.origins))
                .map(Provenance::heap_bytes)
                .sum::<usize>()
            + std::mem::size_of_val(self.aliases.as_slice())
            + 4 * (self.discretes.len() + self.states.len() + self.algebraics.len())
    }

    /// Quotes an equation with its origins, for errors.
    pub fn quote(&self, model: &Model, e: &FlatEquation) -> QuotedEquation {
        let origin: Vec<String> = e.origins.iter().map(|o| o.describe(model)).collect();
        QuotedEquation {
            origin: origin.join(" + "),
            text: format!("0 = {}", e.residual.display(model)),
        }
    }
}

/// Resolves every `select` on a mode variable to the case of the mode.
pub(crate) fn resolve_modes(e: &Expr, model: &Model, d: &[u32]) -> Expr {
    if !e.depends_on(&|n| matches!(n, Node::Select(..))) {
        return e.clone();
    }
    rewrite_selects(e, &|id: DiscreteId| {
        model.discretes()[id.index()]
            .is_mode()
            .then(|| d[id.index()])
    })
}

fn rewrite_selects(e: &Expr, value: &dyn Fn(DiscreteId) -> Option<u32>) -> Expr {
    let mut rewrite = RewriteSelects {
        value,
        memo: Memo::new(),
    };
    Walker::new().value(&mut rewrite, e)
}

/// Replaces each `select` whose discrete variable `value` gives by its case, rebuilding what
/// is above it (each shared node once).
struct RewriteSelects<'v> {
    value: &'v dyn Fn(DiscreteId) -> Option<u32>,
    memo: Memo<Expr>,
}

impl<'a> PostOrder<'a> for RewriteSelects<'_> {
    type Value = Expr;
    type Error = Infallible;

    fn enter(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<Expr>, Infallible> {
        if let Some(r) = self.memo.recall(e, remember) {
            return Ok(Some(r));
        }
        match e.node() {
            Node::Select(d, cases) => match (self.value)(*d) {
                Some(v) => children.push(&cases[(v as usize).min(cases.len() - 1)]),
                None => children.extend(cases),
            },
            Node::Unary(..) | Node::Binary(..) | Node::Interp(..) => all_children(e, children),
            _ => return Ok(Some(e.clone())),
        }
        Ok(None)
    }

    fn exit(&mut self, e: &'a Expr, remember: bool, kids: &mut [Expr]) -> Result<Expr, Infallible> {
        let out = match e.node() {
            Node::Select(d, _) => match (self.value)(*d) {
                Some(_) => kids[0].clone(),
                None => Expr::select(*d, kids.to_vec()),
            },
            Node::Unary(op, _) => Expr::unary(*op, kids[0].clone()),
            Node::Binary(op, _, _) => Expr::binary(*op, kids[0].clone(), kids[1].clone()),
            Node::Interp(i) if i.slope => {
                Expr::interp_slope(i.table.clone(), kids[0].clone(), i.segment)
            }
            Node::Interp(i) => Expr::interp(i.table.clone(), kids[0].clone(), i.segment),
            _ => e.clone(),
        };
        Ok(self.memo.keep(e, remember, out))
    }
}

/// `Σ coeff·var + constant`, with parametric coefficients and constant.
type LinearForm = (Vec<(VarId, Expr)>, Expr);

/// The affine form of `e`, if it has one.
fn linear_form(e: &Expr) -> Option<LinearForm> {
    let mut forms = AffineForms { memo: Memo::new() };
    let found = Walker::new().value(&mut forms, e);
    found.form.map(|f| (f.terms, f.constant))
}

/// Terms beyond which a form keeps an index of its variables (sums over large connection
/// sets stay linear in their size).
const INDEXED_ABOVE: usize = 16;

/// An affine form being built: `Σ terms + constant`.
#[derive(Clone)]
struct Form {
    terms: Vec<(VarId, Expr)>,
    /// Where each variable's term is, once there are more than [`INDEXED_ABOVE`].
    index: Option<HashMap<VarId, usize>>,
    constant: Expr,
    /// Whether a coefficient may be zero: the next sum drops those.
    zeros: bool,
}

impl Form {
    fn constant(c: Expr) -> Form {
        Form {
            terms: Vec::new(),
            index: None,
            constant: c,
            zeros: false,
        }
    }

    /// Each coefficient and the constant mapped by `f`.
    fn map(mut self, f: impl Fn(&Expr) -> Expr) -> Form {
        for (_, k) in &mut self.terms {
            *k = f(k);
            self.zeros |= k.is_const(0.0);
        }
        self.constant = f(&self.constant);
        self
    }

    /// `self ± other`.
    fn add(mut self, other: Form, sub: bool) -> Form {
        for (v, k) in other.terms {
            let k = if sub { -k } else { k };
            let at = match &self.index {
                Some(index) => index.get(&v).copied(),
                None => self.terms.iter().position(|(u, _)| *u == v),
            };
            match at {
                Some(i) => {
                    let acc = &mut self.terms[i].1;
                    *acc = &*acc + k;
                    self.zeros |= acc.is_const(0.0);
                }
                None => {
                    self.zeros |= k.is_const(0.0);
                    self.terms.push((v, k));
                    if let Some(index) = &mut self.index {
                        index.insert(v, self.terms.len() - 1);
                    }
                }
            }
            if self.index.is_none() && self.terms.len() > INDEXED_ABOVE {
                self.reindex();
            }
        }
        self.zeros |= other.zeros;
        self.constant = if sub {
            self.constant - other.constant
        } else {
            self.constant + other.constant
        };
        if self.zeros {
            self.terms.retain(|(_, k)| !k.is_const(0.0));
            self.zeros = false;
            self.index = None;
            if self.terms.len() > INDEXED_ABOVE {
                self.reindex();
            }
        }
        self
    }

    fn reindex(&mut self) {
        let index = self.terms.iter().enumerate().map(|(i, (v, _))| (*v, i));
        self.index = Some(index.collect());
    }
}

/// Of a node: whether it is parametric (free of variables, derivatives and time), and its
/// affine form if it has one.
#[derive(Clone, Default)]
struct NodeForm {
    parametric: bool,
    form: Option<Form>,
}

/// Finds affine forms bottom-up, each shared node once.
struct AffineForms {
    memo: Memo<NodeForm>,
}

impl<'a> PostOrder<'a> for AffineForms {
    type Value = NodeForm;
    type Error = Infallible;

    fn enter(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<NodeForm>, Infallible> {
        if let Some(done) = self.memo.recall(e, remember) {
            return Ok(Some(done));
        }
        let leaf = match e.node() {
            Node::Const(_) | Node::Param(_) | Node::Invalid(_) => NodeForm {
                parametric: true,
                form: Some(Form::constant(e.clone())),
            },
            Node::Var(v) => NodeForm {
                parametric: false,
                form: Some(Form {
                    terms: vec![(*v, Expr::one())],
                    index: None,
                    constant: Expr::zero(),
                    zeros: false,
                }),
            },
            Node::Der(_)
            | Node::Time
            | Node::Interp(_)
            | Node::Solve(..)
            | Node::Newton(..)
            | Node::Unknown(_) => NodeForm::default(),
            Node::Unary(..) | Node::Binary(..) | Node::Select(..) => {
                all_children(e, children);
                return Ok(None);
            }
        };
        Ok(Some(leaf))
    }

    fn exit(
        &mut self,
        e: &'a Expr,
        remember: bool,
        kids: &mut [NodeForm],
    ) -> Result<NodeForm, Infallible> {
        use crate::model::expr::BinaryOp::*;
        let out = if kids.iter().all(|k| k.parametric) {
            NodeForm {
                parametric: true,
                form: Some(Form::constant(e.clone())),
            }
        } else {
            let form = match e.node() {
                Node::Unary(crate::model::expr::UnaryOp::Neg, _) => {
                    kids[0].form.take().map(|f| f.map(|k| -k))
                }
                Node::Binary(op @ (Add | Sub), _, _) => {
                    let b = kids[1].form.take();
                    kids[0]
                        .form
                        .take()
                        .zip(b)
                        .map(|(a, b)| a.add(b, *op == Sub))
                }
                Node::Binary(Mul, a, b) => {
                    let (scale, other) = if kids[0].parametric {
                        (a, &mut kids[1])
                    } else if kids[1].parametric {
                        (b, &mut kids[0])
                    } else {
                        return self.done(e, remember, NodeForm::default());
                    };
                    other.form.take().map(|f| f.map(|k| scale * k))
                }
                Node::Binary(Div, _, b) if kids[1].parametric => {
                    kids[0].form.take().map(|f| f.map(|k| k / b))
                }
                _ => None,
            };
            NodeForm {
                parametric: false,
                form,
            }
        };
        self.done(e, remember, out)
    }
}

impl AffineForms {
    fn done(&mut self, e: &Expr, remember: bool, out: NodeForm) -> Result<NodeForm, Infallible> {
        Ok(self.memo.keep(e, remember, out))
    }
}

/// The value of a variable in terms of its class representative: `factor·rep + offset`,
/// or a constant (`rep == None`).
#[derive(Clone, Debug)]
struct Affine {
    rep: Option<VarId>,
    factor: Expr,
    offset: Expr,
    origins: Provenance,
}

/// Weighted union-find over variables, over an optional base set it reads but never changes
/// (a mode's aliases over the model's invariant ones: the base is not copied per mode).
#[derive(Debug, Default)]
struct AliasSet<'b> {
    parent: HashMap<VarId, Affine>,
    base: Option<&'b HashMap<VarId, Affine>>,
    /// The variables linked to a representative in this set, in the order they were.
    linked: Vec<VarId>,
}

impl<'b> AliasSet<'b> {
    /// An empty set over `base`.
    fn over(base: &'b AliasSet<'_>) -> AliasSet<'b> {
        debug_assert!(base.base.is_none(), "a base over a base");
        AliasSet {
            parent: HashMap::default(),
            base: Some(&base.parent),
            linked: Vec::new(),
        }
    }

    fn link(&self, v: VarId) -> Option<&Affine> {
        self.parent
            .get(&v)
            .or_else(|| self.base.and_then(|b| b.get(&v)))
    }

    /// Whether `v` was eliminated.
    fn eliminates(&self, v: VarId) -> bool {
        self.link(v).is_some()
    }

    /// Whether any of `reps`, representatives in the base, is linked in this set (so that
    /// what resolves to it resolves differently here).
    fn relinks(&self, reps: &[VarId]) -> bool {
        reps.iter().any(|r| self.parent.contains_key(r))
    }

    /// Links `v` (a representative) to another representative or a constant.
    fn insert(&mut self, v: VarId, to: Affine) {
        self.linked.push(v);
        self.parent.insert(v, to);
    }

    /// `v = factor·root + offset` (or a constant), following the chain to the root and
    /// compressing it, so that chains of aliases cost their length once.
    fn resolve(&mut self, v: VarId) -> Affine {
        let mut chain: Vec<(VarId, Affine)> = Vec::new();
        let mut cur = v;
        while let Some(link) = self.link(cur) {
            let next = link.rep;
            chain.push((cur, link.clone()));
            match next {
                Some(r) if r != cur => cur = r,
                _ => break,
            }
        }
        // The last link points at the root (or is a constant); compose back down the chain:
        // u = f·next + o and next = f2·root + o2  ⇒  u = f·f2·root + (f·o2 + o).
        let Some((_, mut acc)) = chain.pop() else {
            return Affine {
                rep: Some(v),
                factor: Expr::one(),
                offset: Expr::zero(),
                origins: Provenance::default(),
            };
        };
        for (u, link) in chain.into_iter().rev() {
            acc = Affine {
                rep: acc.rep,
                factor: &link.factor * &acc.factor,
                offset: &link.factor * &acc.offset + &link.offset,
                origins: link.origins.union(&acc.origins),
            };
            self.parent.insert(u, acc.clone());
        }
        acc
    }
}

/// The eliminated variables of a mode, each with its value and derivative in terms of its
/// representative, and the equations that made it an alias; over an optional base it reads
/// but never changes (a mode's substitution over the model's invariant one).
#[derive(Debug, Default)]
struct Substitution<'b> {
    of: HashMap<VarId, Substitute>,
    base: Option<&'b HashMap<VarId, Substitute>>,
}

#[derive(Clone, Debug)]
struct Substitute {
    value: Expr,
    der: Expr,
    /// The representative (`None` for a parametric constant).
    rep: Option<VarId>,
    origins: Provenance,
}

impl Substitute {
    /// `v` in terms of its representative in `aliases`.
    fn of(aliases: &mut AliasSet<'_>, v: VarId) -> Substitute {
        let a = aliases.resolve(v);
        let (value, der) = match a.rep {
            Some(r) => (
                &a.factor * Expr::var(r) + &a.offset,
                &a.factor * Expr::der_of(r),
            ),
            None => (a.offset.clone(), Expr::zero()),
        };
        Substitute {
            value,
            der,
            rep: a.rep,
            origins: a.origins,
        }
    }
}

impl<'b> Substitution<'b> {
    /// Resolves every variable `aliases` eliminated to its class representative.
    fn new(aliases: &mut AliasSet<'_>, n_vars: usize) -> Substitution<'b> {
        let eliminated: Vec<VarId> = (0..n_vars as u32)
            .map(VarId)
            .filter(|&v| aliases.eliminates(v))
            .collect();
        let of = eliminated
            .into_iter()
            .map(|v| (v, Substitute::of(aliases, v)))
            .collect();
        Substitution { of, base: None }
    }

    /// An empty substitution over `base`.
    fn over(base: &'b Substitution<'_>) -> Substitution<'b> {
        debug_assert!(base.base.is_none(), "a base over a base");
        Substitution {
            of: HashMap::default(),
            base: Some(&base.of),
        }
    }

    fn get(&self, v: VarId) -> Option<&Substitute> {
        self.of
            .get(&v)
            .or_else(|| self.base.and_then(|b| b.get(&v)))
    }

    /// Every eliminated variable with its substitute, in no particular order.
    fn iter(&self) -> impl Iterator<Item = (&VarId, &Substitute)> {
        let shadowed = |v: &VarId| self.of.contains_key(v);
        self.of.iter().chain(
            self.base
                .into_iter()
                .flatten()
                .filter(move |(v, _)| !shadowed(v)),
        )
    }

    /// `residual = 0` in representatives, its origins extended by the aliases it used.
    fn apply(&self, residual: &Expr, release: Option<Release>, origin: Origin) -> FlatEquation {
        let mut used: Vec<&Provenance> = Vec::new();
        let residual = residual.map_leaves(&mut |n| match n {
            Node::Var(v) => self.get(*v).map(|s| {
                used.push(&s.origins);
                s.value.clone()
            }),
            Node::Der(v) => self.get(*v).map(|s| {
                used.push(&s.origins);
                s.der.clone()
            }),
            _ => None,
        });
        FlatEquation {
            ders: residual.ders().into(),
            vars: residual.vars().into(),
            residual,
            stated: None,
            origins: Provenance::joining(Some(origin), used),
            release,
        }
    }

    /// The eliminated variables, in variable order.
    fn aliases(&self) -> Vec<Alias> {
        let mut list: Vec<Alias> = self
            .iter()
            .map(|(v, s)| Alias {
                var: *v,
                value: s.value.clone(),
                origins: s.origins.clone(),
            })
            .collect();
        list.sort_by_key(|a| a.var);
        list
    }
}

/// An equation active in a mode, its mode selects resolved: residual, release, origin.
type ActiveEquation = (Expr, Option<Release>, Origin);

/// Flattens the model in the mode `d` (one value per discrete variable).
pub(crate) fn flatten(
    model: &Model,
    equations: &Equations,
    d: &[u32],
    level: AliasLevel,
) -> FlatMode {
    // 1. The equations active in this mode (by source index), with mode selects resolved.
    let sources = &equations.sources;
    let active: Vec<usize> = (0..sources.len())
        .filter(|&i| match &sources[i].when {
            None => true,
            Some(set) => set.values.contains(&d[set.discrete.index()]),
        })
        .collect();
    let resolved = |i: usize| {
        let e = &sources[i];
        (
            resolve_modes(&e.residual, model, d),
            e.release.clone(),
            e.origin,
        )
    };

    // 2. and 3. Alias elimination and substitution.
    let (substitution, flat) = match &equations.invariant {
        Some(inv) => substitute_from_invariant(model, inv, &active, &resolved, level, sources),
        None => {
            let eqs: Vec<_> = active.iter().map(|&i| resolved(i)).collect();
            let always: Vec<bool> = active.iter().map(|&i| sources[i].when.is_none()).collect();
            let (mut aliases, consumed) = aliases_of(model, &eqs, &always, level);
            let substitution = Substitution::new(&mut aliases, model.vars().len());
            let flat = eqs
                .into_iter()
                .zip(consumed)
                .filter(|(_, used)| !used)
                .map(|((r, release, origin), _)| substitution.apply(&r, release, origin))
                .collect();
            (substitution, flat)
        }
    };

    // 3b. A holding constraint that another component's already imposes (it came out
    // `0 = 0` through that component's equations) holds nothing: its force is zero, and the
    // other carries the holding. Which one holds is undetermined (two stuck elements on one
    // shaft); this is the choice, and when the holder breaks away the other holds by itself
    // in the next mode. One that says nothing by its own connections (a clutch connected to
    // itself) stays an error.
    let params = model.param_values();
    let mut flat: Vec<FlatEquation> = flat
        .into_iter()
        .map(|e| match &e.release {
            Some(release)
                if e.vars.is_empty()
                    && e.ders.is_empty()
                    && parametric_value(&e.residual, &params) == Some(0.0)
                    && held_by_another(model, &e, release) =>
            {
                // It keeps its release, so that an impulse's row is still its force's impulse
                // = 0; the impulse's check of the constraint then reads this equation, the
                // force, which is zero: it never gives way by itself, the other's check does.
                let origin = e.origins.list()[0];
                substitution.apply(&Expr::var(release.force), Some(release.clone()), origin)
            }
            _ => e,
        })
        .collect();

    // 4. States, then differentiate equations that bind states only (hidden constraints).
    let mut states: BTreeSet<VarId> = BTreeSet::new();
    // The equations without derivatives, with the variables they bind: the candidates.
    let mut velocity_level: Vec<(usize, Arc<[VarId]>)> = Vec::new();
    for (i, e) in flat.iter().enumerate() {
        if e.ders.is_empty() {
            velocity_level.push((i, e.vars.clone()));
        }
        states.extend(e.ders.iter().copied());
    }
    loop {
        let before = velocity_level.len();
        velocity_level.retain(|(i, vars)| {
            if vars.is_empty() || !vars.iter().all(|v| states.contains(v)) {
                return true;
            }
            let e = &mut flat[*i];
            let dg = time_derivative(&e.residual);
            e.ders = dg.ders().into();
            e.vars = dg.vars().into();
            states.extend(e.ders.iter().copied());
            e.stated = Some(std::mem::replace(&mut e.residual, dg));
            false
        });
        if velocity_level.len() == before {
            break;
        }
    }

    let algebraics: Vec<VarId> = (0..model.vars().len() as u32)
        .map(VarId)
        .filter(|&v| {
            substitution.get(v).is_none()
                && !states.contains(&v)
                && model.vars()[v.index()].observed.is_none()
        })
        .collect();
    FlatMode {
        discretes: d.to_vec(),
        states: states.into_iter().collect(),
        algebraics,
        equations: flat,
        aliases: substitution.aliases(),
    }
}

/// Whether the equation, a holding constraint of the component owning `release.force`,
/// was rewritten with the equations of another holding component (not only its own and
/// connections').
fn held_by_another(model: &Model, e: &FlatEquation, release: &Release) -> bool {
    let owner = model.vars()[release.force.index()].owner;
    let holders: BTreeSet<InstanceId> = model
        .equations()
        .iter()
        .filter(|q| q.release.is_some())
        .filter_map(|q| q.owner)
        .collect();
    e.origins.iter().any(|o| match o {
        Origin::Component(i) => *i != owner && holders.contains(i),
        _ => false,
    })
}

/// The substitution of a mode and its equations in representatives, from the model's
/// invariant aliases: the mode's own equations (at [`AliasLevel::Mode`]) extend them, and
/// only the equations that read a variable whose substitution changes are rewritten.
fn substitute_from_invariant<'a>(
    model: &Model,
    inv: &'a InvariantAliases,
    active: &[usize],
    resolved: &dyn Fn(usize) -> ActiveEquation,
    level: AliasLevel,
    sources: &[SourceEquation],
) -> (Substitution<'a>, Vec<FlatEquation>) {
    // The mode's own equations, by position among the active ones.
    let own: Vec<(usize, ActiveEquation)> = active
        .iter()
        .enumerate()
        .filter(|(_, &i)| sources[i].when.is_some())
        .map(|(k, &i)| (k, resolved(i)))
        .collect();
    let mut consumed: Vec<bool> = active.iter().map(|&i| inv.consumed[i]).collect();
    let mut substitution = Substitution::over(&inv.substitution);
    let mut changed = rustc_hash::FxHashSet::default();
    if level == AliasLevel::Mode && !own.is_empty() {
        let mut aliases = AliasSet::over(&inv.alias_set);
        let mut position = vec![usize::MAX; sources.len()];
        for (k, &i) in active.iter().enumerate() {
            position[i] = k;
        }
        // The invariant aliases are a fixed point for the equations active in every mode;
        // the mode's own equations may extend them (and so let some of the remaining ones
        // through), in the order the equations were stated.
        let own_forms = affine_candidates(own.iter().map(|(k, (r, ..))| (*k, r)));
        let mut candidates: Vec<Candidate> = own_forms.iter().map(Candidate::new).collect();
        candidates.extend(inv.remaining.iter().map(|(i, form, reps)| Candidate {
            at: position[*i],
            form,
            base_reps: Some(reps),
        }));
        candidates.sort_by_key(|c| c.at);
        let mut differentiated = inv.differentiated.clone();
        for (_, (r, ..)) in &own {
            differentiated.extend(r.ders());
        }
        let origins: Vec<Origin> = active.iter().map(|&i| sources[i].origin).collect();
        eliminate_all(
            &mut aliases,
            candidates,
            &origins,
            &mut consumed,
            &differentiated,
            model,
        );
        changed = inv.changed_by(&aliases.linked);
        for &v in &changed {
            substitution.of.insert(v, Substitute::of(&mut aliases, v));
        }
    }
    let mut own = own.into_iter().peekable();
    let mut flat = Vec::with_capacity(active.len());
    for (k, &i) in active.iter().enumerate() {
        let own_equation = own.next_if(|(j, _)| *j == k).map(|(_, eq)| eq);
        if consumed[k] {
            continue;
        }
        flat.push(match (own_equation, &inv.substituted[i]) {
            (Some((r, release, origin)), _) => substitution.apply(&r, release, origin),
            (None, Some((eq, reads))) if !reads.iter().any(|v| changed.contains(v)) => eq.clone(),
            (None, _) => {
                let e = &sources[i];
                substitution.apply(&e.residual, e.release.clone(), e.origin)
            }
        });
    }
    (substitution, flat)
}

/// The aliases of a mode whose active equations are `eqs` (without the model's invariant
/// aliases), and which of those equations they used up. `always[k]`: whether equation `k` is
/// active in every mode (only those may be used at [`AliasLevel::Invariant`]).
fn aliases_of(
    model: &Model,
    eqs: &[ActiveEquation],
    always: &[bool],
    level: AliasLevel,
) -> (AliasSet<'static>, Vec<bool>) {
    // Variables that appear differentiated are preferred as representatives.
    let mut differentiated: BTreeSet<VarId> = BTreeSet::new();
    for (r, ..) in eqs {
        differentiated.extend(r.ders());
    }
    let origins: Vec<Origin> = eqs.iter().map(|(_, _, o)| *o).collect();
    let mut consumed = vec![false; eqs.len()];
    let mut aliases = AliasSet::default();
    let forms = affine_candidates(
        (0..eqs.len())
            .filter(|&k| always[k] || level == AliasLevel::Mode)
            .map(|k| (k, &eqs[k].0)),
    );
    eliminate_all(
        &mut aliases,
        forms.iter().map(Candidate::new).collect(),
        &origins,
        &mut consumed,
        &differentiated,
        model,
    );
    (aliases, consumed)
}

/// Uses `Σ a_i·v_i + c = 0` (an equation's affine form) to eliminate a variable if, in
/// representatives, it relates at most two variables. Returns whether it was consumed.
fn eliminate(
    aliases: &mut AliasSet<'_>,
    (terms, constant): &LinearForm,
    origin: Origin,
    differentiated: &BTreeSet<VarId>,
    model: &Model,
    params: &[f64],
) -> bool {
    // Rewrite every term in representatives: Σ a_i (f_i r_i + o_i) + c = 0.
    let mut reps: Vec<(VarId, Expr)> = Vec::new();
    // Where each representative is in `reps`, for equations of many terms.
    let mut index: HashMap<VarId, usize> = HashMap::default();
    let indexed = terms.len() > INDEXED_ABOVE;
    let mut c = constant.clone();
    let mut used: Vec<Provenance> = Vec::with_capacity(terms.len());
    for (v, a) in terms {
        let r = aliases.resolve(*v);
        used.push(r.origins);
        c = c + a * &r.offset;
        if let Some(rep) = r.rep {
            let k = a * &r.factor;
            let at = if indexed {
                index.get(&rep).copied()
            } else {
                reps.iter().position(|(u, _)| *u == rep)
            };
            match at {
                Some(i) => reps[i].1 = &reps[i].1 + k,
                None => {
                    if indexed {
                        index.insert(rep, reps.len());
                    }
                    reps.push((rep, k));
                }
            }
        }
    }
    reps.retain(|(_, k)| !k.is_const(0.0));
    // A parametric coefficient that is zero at the parameters' values cannot be divided by:
    // such an equation stays, and the mode's analysis reports the loop it makes singular.
    let divisible = |k: &Expr| match k.as_const() {
        Some(c) => c != 0.0,
        None => crate::compile::eval::parametric_value(k, params) != Some(0.0),
    };
    // The root stays; the other is divided by its coefficient, best a non-zero constant.
    let prefer = |v: VarId, k_other: &Expr| {
        (
            !divisible(k_other),
            !differentiated.contains(&v),
            start_rank(model, v),
            k_other.as_const().is_none_or(|k| k == 0.0),
            v,
        )
    };
    if reps.iter().all(|(_, k)| !divisible(k)) {
        return false;
    }
    match reps.as_slice() {
        // k·r + c = 0 ⇒ r = −c/k
        [(r, k)] => {
            aliases.insert(
                *r,
                Affine {
                    rep: None,
                    factor: Expr::zero(),
                    offset: -(c / k),
                    origins: Provenance::joining(Some(origin), &used),
                },
            );
            true
        }
        // k1·r1 + k2·r2 + c = 0: keep the preferred one as the root.
        [(r1, k1), (r2, k2)] => {
            let (root, kr, gone, kg) = if prefer(*r1, k2) <= prefer(*r2, k1) {
                (*r1, k1, *r2, k2)
            } else {
                (*r2, k2, *r1, k1)
            };
            // gone = −(kr/kg)·root − c/kg
            aliases.insert(
                gone,
                Affine {
                    rep: Some(root),
                    factor: -(kr / kg),
                    offset: -(&c / kg),
                    origins: Provenance::joining(Some(origin), &used),
                },
            );
            true
        }
        // The relation collapsed (both sides in one class, or constants): keep the equation.
        _ => false,
    }
}

/// How much `v`'s start value asks it to stay a root: an initial value most (it must not be
/// dropped), then a guess (a loop's iteration begins there), then none.
fn start_rank(model: &Model, v: VarId) -> u8 {
    let info = &model.vars()[v.index()];
    match (&info.start, info.start_is_guess) {
        (Some(_), false) => 0,
        (Some(_), true) => 1,
        (None, _) => 2,
    }
}

/// The domain of a connector variable, if it belongs to one (for hints in errors).
pub(crate) fn var_domain(model: &Model, v: VarId) -> Option<Domain> {
    model
        .connectors()
        .iter()
        .find(|c| c.across == v || c.through == Some(v))
        .map(|c| c.domain)
}
