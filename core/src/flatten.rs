//! Flattening: from the component graph to the equations of one mode.
//!
//! For a mode (a value of every component's mode variable) the flattener collects the active
//! equations and the connection equations, eliminates aliases (`a = k·b + c` with parametric
//! `k`, `c`, from connections and simple component equations), finds the differentiated
//! variables, and differentiates kinematic constraints that bind states only (so that the
//! mode stays index 1: `w_a − w_b = 0` is used as `der(w_a) − der(w_b) = 0`, its original
//! kept as an invariant for impulses and consistent initialisation).

use std::collections::BTreeSet;

use rustc_hash::FxHashMap as HashMap;

use petgraph::unionfind::UnionFind;

use crate::connector::{Causality, Domain};
use crate::diff::time_derivative;
use crate::error::{ModelError, QuotedEquation};
use crate::expr::{Expr, Node};
use crate::ids::{DiscreteId, VarId};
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

/// The connection equations of a model: across equalities and through sums of every
/// connection set, zero through variables of unconnected connectors, signal aliases.
pub(crate) fn connection_equations(model: &Model) -> Result<Vec<SourceEquation>, ModelError> {
    let connectors = model.connectors();
    let mut uf = UnionFind::<usize>::new(connectors.len());
    for (a, b) in model.connections() {
        uf.union(a.0 as usize, b.0 as usize);
    }
    let mut sets: BTreeSetMap = BTreeSetMap::default();
    for i in 0..connectors.len() {
        sets.insert(uf.find(i), i);
    }
    let mut out = Vec::new();
    let eq = |residual: Expr, origin: Origin| SourceEquation {
        residual,
        when: None,
        origin,
        release: None,
    };
    for members in sets.0.values() {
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
        let a0 = Expr::var(first.across);
        let mut sum = Expr::zero();
        for &m in members {
            let c = &connectors[m];
            if m != members[0] && c.across != first.across {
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

#[derive(Default)]
struct BTreeSetMap(std::collections::BTreeMap<usize, Vec<usize>>);

impl BTreeSetMap {
    fn insert(&mut self, key: usize, v: usize) {
        self.0.entry(key).or_default().push(v);
    }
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
    pub origins: Vec<Origin>,
}

/// An equation of a flattened mode.
#[derive(Clone, Debug)]
pub struct FlatEquation {
    /// The residual used in the DAE (`= 0`).
    pub residual: Expr,
    /// The velocity-level form, if the residual is its time derivative.
    pub stated: Option<Expr>,
    /// The component or connection stating it, and those whose aliases it was rewritten with.
    pub origins: Vec<Origin>,
    /// For a holding constraint, how it gives way under an impulse.
    pub release: Option<Release>,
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
    /// The equations that were differentiated from velocity-level constraints, in their
    /// velocity-level form.
    pub fn invariants(&self) -> impl Iterator<Item = (&Expr, &FlatEquation)> {
        self.equations
            .iter()
            .filter_map(|e| e.stated.as_ref().map(|s| (s, e)))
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
    let mut memo: HashMap<usize, Expr> = HashMap::default();
    rewrite_rec(e, value, &mut memo)
}

fn rewrite_rec(
    e: &Expr,
    value: &dyn Fn(DiscreteId) -> Option<u32>,
    memo: &mut HashMap<usize, Expr>,
) -> Expr {
    if let Some(r) = memo.get(&e.id()) {
        return r.clone();
    }
    let out = match e.node() {
        Node::Select(d, cases) => match value(*d) {
            Some(v) => {
                let k = (v as usize).min(cases.len() - 1);
                rewrite_rec(&cases[k], value, memo)
            }
            None => Expr::select(
                *d,
                cases.iter().map(|c| rewrite_rec(c, value, memo)).collect(),
            ),
        },
        Node::Unary(op, a) => Expr::unary(*op, rewrite_rec(a, value, memo)),
        Node::Binary(op, a, b) => Expr::binary(
            *op,
            rewrite_rec(a, value, memo),
            rewrite_rec(b, value, memo),
        ),
        Node::Interp(i) => {
            let arg = rewrite_rec(&i.arg, value, memo);
            if i.slope {
                Expr::interp_slope(i.table.clone(), arg, i.segment)
            } else {
                Expr::interp(i.table.clone(), arg, i.segment)
            }
        }
        _ => e.clone(),
    };
    memo.insert(e.id(), out.clone());
    out
}

/// `Σ coeff·var + constant` with parametric coefficients, if `e` has that form.
fn linear_form(e: &Expr) -> Option<(Vec<(VarId, Expr)>, Expr)> {
    if e.is_parametric() {
        return Some((Vec::new(), e.clone()));
    }
    match e.node() {
        Node::Var(v) => Some((vec![(*v, Expr::one())], Expr::zero())),
        Node::Unary(crate::expr::UnaryOp::Neg, a) => {
            let (t, c) = linear_form(a)?;
            Some((t.into_iter().map(|(v, k)| (v, -k)).collect(), -c))
        }
        Node::Binary(op, a, b) => {
            use crate::expr::BinaryOp::*;
            match op {
                Add | Sub => {
                    let (mut ta, ca) = linear_form(a)?;
                    let (tb, cb) = linear_form(b)?;
                    let sub = *op == Sub;
                    for (v, k) in tb {
                        let k = if sub { -k } else { k };
                        match ta.iter_mut().find(|(u, _)| *u == v) {
                            Some((_, acc)) => *acc = &*acc + k,
                            None => ta.push((v, k)),
                        }
                    }
                    let c = if sub { ca - cb } else { ca + cb };
                    ta.retain(|(_, k)| !k.is_const(0.0));
                    Some((ta, c))
                }
                Mul => {
                    let (scale, other) = if a.is_parametric() {
                        (a, b)
                    } else if b.is_parametric() {
                        (b, a)
                    } else {
                        return None;
                    };
                    let (t, c) = linear_form(other)?;
                    Some((
                        t.into_iter().map(|(v, k)| (v, scale * k)).collect(),
                        scale * c,
                    ))
                }
                Div if b.is_parametric() => {
                    let (t, c) = linear_form(a)?;
                    Some((t.into_iter().map(|(v, k)| (v, k / b)).collect(), c / b))
                }
                _ => None,
            }
        }
        _ => None,
    }
}

/// The value of a variable in terms of its class representative: `factor·rep + offset`,
/// or a constant (`rep == None`).
#[derive(Clone, Debug)]
struct Affine {
    rep: Option<VarId>,
    factor: Expr,
    offset: Expr,
    origins: BTreeSet<Origin>,
}

/// Weighted union-find over variables.
struct AliasSet {
    parent: HashMap<VarId, Affine>,
}

impl AliasSet {
    /// `v = factor·root + offset` (or a constant), following the chain to the root and
    /// compressing it, so that chains of aliases cost their length once.
    fn resolve(&mut self, v: VarId) -> Affine {
        let mut chain = Vec::new();
        let mut cur = v;
        while let Some(link) = self.parent.get(&cur) {
            chain.push(cur);
            match link.rep {
                Some(r) if r != cur => cur = r,
                _ => break,
            }
        }
        let Some(&last) = chain.last() else {
            return Affine {
                rep: Some(v),
                factor: Expr::one(),
                offset: Expr::zero(),
                origins: BTreeSet::new(),
            };
        };
        // The last link points at the root (or is a constant); compose back down the chain:
        // u = f·next + o and next = f2·root + o2  ⇒  u = f·f2·root + (f·o2 + o).
        let mut acc = self.parent[&last].clone();
        for &u in chain.iter().rev().skip(1) {
            let link = &self.parent[&u];
            acc = Affine {
                rep: acc.rep,
                factor: &link.factor * &acc.factor,
                offset: &link.factor * &acc.offset + &link.offset,
                origins: link.origins.union(&acc.origins).copied().collect(),
            };
            self.parent.insert(u, acc.clone());
        }
        acc
    }
}

/// Flattens the model in the mode `d` (one value per discrete variable).
pub(crate) fn flatten(
    model: &Model,
    sources: &[SourceEquation],
    d: &[u32],
    level: AliasLevel,
) -> FlatMode {
    // 1. The equations active in this mode, with mode selects resolved.
    let active: Vec<&SourceEquation> = sources
        .iter()
        .filter(|e| match &e.when {
            None => true,
            Some(set) => set.values.contains(&d[set.discrete.index()]),
        })
        .collect();
    let mut eqs: Vec<(Expr, Option<Release>, BTreeSet<Origin>, bool)> = active
        .iter()
        .map(|e| {
            (
                resolve_modes(&e.residual, model, d),
                e.release.clone(),
                BTreeSet::from([e.origin]),
                e.when.is_none(),
            )
        })
        .collect();

    // Variables that appear differentiated are preferred as representatives.
    let mut differentiated: BTreeSet<VarId> = BTreeSet::new();
    for (r, ..) in &eqs {
        differentiated.extend(r.ders());
    }

    // 2. Alias elimination.
    let mut aliases = AliasSet {
        parent: HashMap::default(),
    };
    // Repeat until no equation is consumed: an equation of three variables becomes an alias
    // once two of them are known to be one.
    loop {
        let before = eqs.len();
        eqs.retain(|(residual, _, origins, always)| {
            let eligible = (*always || level == AliasLevel::Mode) && residual.ders().is_empty();
            !(eligible && eliminate(&mut aliases, residual, origins, &differentiated, model))
        });
        if eqs.len() == before {
            break;
        }
    }
    let keep: Vec<(Expr, Option<Release>, BTreeSet<Origin>)> =
        eqs.into_iter().map(|(r, k, o, _)| (r, k, o)).collect();

    // 3. Substitute the aliases.
    let all_vars: Vec<VarId> = (0..model.vars().len() as u32).map(VarId).collect();
    let eliminated: Vec<VarId> = all_vars
        .iter()
        .copied()
        .filter(|v| aliases.parent.contains_key(v))
        .collect();
    let resolved: HashMap<VarId, Affine> = eliminated
        .into_iter()
        .map(|v| (v, aliases.resolve(v)))
        .collect();
    let value_of = |a: &Affine| match a.rep {
        Some(r) => &a.factor * Expr::var(r) + &a.offset,
        None => a.offset.clone(),
    };
    let substitutions: HashMap<VarId, (Expr, Expr)> = resolved
        .iter()
        .map(|(v, a)| {
            let der = match a.rep {
                Some(r) => &a.factor * Expr::der_of(r),
                None => Expr::zero(),
            };
            (*v, (value_of(a), der))
        })
        .collect();
    let mut equations: Vec<FlatEquation> = keep
        .into_iter()
        .map(|(residual, release, mut origins)| {
            let mut touched = BTreeSet::new();
            let residual = residual.map_leaves(&mut |n| match n {
                Node::Var(v) => substitutions.get(v).map(|(val, _)| {
                    touched.insert(*v);
                    val.clone()
                }),
                Node::Der(v) => substitutions.get(v).map(|(_, der)| {
                    touched.insert(*v);
                    der.clone()
                }),
                _ => None,
            });
            for v in touched {
                origins.extend(resolved[&v].origins.iter().copied());
            }
            FlatEquation {
                residual,
                stated: None,
                origins: origins.into_iter().collect(),
                release,
            }
        })
        .collect();

    // 4. States, then differentiate equations that bind states only (hidden constraints).
    let mut states: BTreeSet<VarId> = BTreeSet::new();
    for e in &equations {
        states.extend(e.residual.ders());
    }
    loop {
        let mut changed = false;
        for e in equations.iter_mut() {
            if e.stated.is_some() || !e.residual.ders().is_empty() {
                continue;
            }
            let vars = e.residual.vars();
            if vars.is_empty() || !vars.iter().all(|v| states.contains(v)) {
                continue;
            }
            let dg = time_derivative(&e.residual);
            states.extend(dg.ders());
            e.stated = Some(std::mem::replace(&mut e.residual, dg));
            changed = true;
        }
        if !changed {
            break;
        }
    }

    let algebraics: Vec<VarId> = all_vars
        .iter()
        .copied()
        .filter(|v| !resolved.contains_key(v) && !states.contains(v))
        .collect();
    let mut alias_list: Vec<Alias> = resolved
        .into_iter()
        .map(|(v, a)| Alias {
            var: v,
            value: value_of(&a),
            origins: a.origins.into_iter().collect(),
        })
        .collect();
    alias_list.sort_by_key(|a| a.var);
    FlatMode {
        discretes: d.to_vec(),
        states: states.into_iter().collect(),
        algebraics,
        equations,
        aliases: alias_list,
    }
}

/// Uses `residual = 0` to eliminate a variable if it is an affine relation between at most
/// two variables with parametric coefficients. Returns whether it was consumed.
fn eliminate(
    aliases: &mut AliasSet,
    residual: &Expr,
    origins: &BTreeSet<Origin>,
    differentiated: &BTreeSet<VarId>,
    model: &Model,
) -> bool {
    let Some((terms, constant)) = linear_form(residual) else {
        return false;
    };
    if terms.is_empty() {
        return false;
    }
    // Rewrite every term in representatives: Σ a_i (f_i r_i + o_i) + c = 0.
    let mut reps: Vec<(VarId, Expr)> = Vec::new();
    let mut c = constant;
    let mut all_origins = origins.clone();
    for (v, a) in &terms {
        let r = aliases.resolve(*v);
        all_origins.extend(r.origins.iter().copied());
        c = c + a * &r.offset;
        if let Some(rep) = r.rep {
            let k = a * &r.factor;
            match reps.iter_mut().find(|(u, _)| *u == rep) {
                Some((_, acc)) => *acc = &*acc + k,
                None => reps.push((rep, k)),
            }
        }
    }
    reps.retain(|(_, k)| !k.is_const(0.0));
    // The root stays; the other is divided by its coefficient, best a non-zero constant.
    let prefer = |v: VarId, k_other: &Expr| {
        (
            !differentiated.contains(&v),
            model.vars()[v.index()].start.is_none(),
            k_other.as_const().is_none_or(|k| k == 0.0),
            v,
        )
    };
    match reps.as_slice() {
        // k·r + c = 0 ⇒ r = −c/k
        [(r, k)] => {
            aliases.parent.insert(
                *r,
                Affine {
                    rep: None,
                    factor: Expr::zero(),
                    offset: -(c / k),
                    origins: all_origins,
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
            aliases.parent.insert(
                gone,
                Affine {
                    rep: Some(root),
                    factor: -(kr / kg),
                    offset: -(&c / kg),
                    origins: all_origins,
                },
            );
            true
        }
        // The relation collapsed (both sides in one class, or constants): keep the equation.
        _ => false,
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
