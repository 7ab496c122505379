//! Structural analysis of a flattened mode: a maximum matching of equations to unknowns
//! (Hopcroft–Karp) proves the mode square and structurally non-singular, or finds the
//! under- and over-determined parts (Dulmage–Mendelsohn); the strongly connected components
//! of the dependency graph (Tarjan's, without recursion) give the block lower-triangular
//! order.

use std::collections::{BTreeSet, VecDeque};

use rustc_hash::FxHashMap as HashMap;

use crate::compile::eval::parametric_value;
use crate::compile::flatten::{var_domain, FlatMode, Origin};
use crate::model::connector::Domain;
use crate::model::error::ModelError;
use crate::model::expr::Expr;
use crate::model::ids::VarId;
use crate::model::{InstanceId, Model};

/// An unknown of a mode's algebraic problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Unknown {
    /// `der(v)` of a state.
    Der(VarId),
    /// An algebraic variable.
    Var(VarId),
}

impl Unknown {
    /// The variable.
    pub fn var(self) -> VarId {
        match self {
            Unknown::Der(v) | Unknown::Var(v) => v,
        }
    }

    /// A printable name.
    pub fn describe(self, model: &Model) -> String {
        match self {
            Unknown::Der(v) => format!("der({})", model.vars()[v.index()].path),
            Unknown::Var(v) => model.vars()[v.index()].path.clone(),
        }
    }
}

/// The block lower-triangular form of a mode: blocks of equations solved in order.
#[derive(Clone, Debug)]
pub struct Blt {
    /// The unknowns, indexed as in `matching`.
    pub unknowns: Vec<Unknown>,
    /// `matching[e]` is the unknown equation `e` is solved for.
    pub matching: Vec<usize>,
    /// Blocks of equation indices in evaluation order.
    pub blocks: Vec<Vec<usize>>,
}

/// The unknowns equation `e` reads, as indices into `unknowns`.
fn incidence(flat: &FlatMode, index_of: &dyn Fn(Unknown) -> Option<usize>) -> Vec<Vec<usize>> {
    flat.equations
        .iter()
        .map(|e| {
            let ders = e.ders.iter().filter_map(|&v| index_of(Unknown::Der(v)));
            let vars = e.vars.iter().filter_map(|&v| index_of(Unknown::Var(v)));
            let mut row: Vec<usize> = ders.chain(vars).collect();
            row.sort_unstable();
            row.dedup();
            row
        })
        .collect()
}

/// Hopcroft–Karp maximum bipartite matching. `adj[e]` lists the unknowns of equation `e`.
/// Returns `(eq_to_unknown, unknown_to_eq)`.
fn hopcroft_karp(
    adj: &[Vec<usize>],
    n_unknowns: usize,
) -> (Vec<Option<usize>>, Vec<Option<usize>>) {
    let m = adj.len();
    let mut eq_of: Vec<Option<usize>> = vec![None; n_unknowns];
    let mut un_of: Vec<Option<usize>> = vec![None; m];
    let mut dist = vec![usize::MAX; m];
    loop {
        // BFS from free equations, layering by alternating paths.
        let mut queue = VecDeque::new();
        for e in 0..m {
            if un_of[e].is_none() {
                dist[e] = 0;
                queue.push_back(e);
            } else {
                dist[e] = usize::MAX;
            }
        }
        let mut found = false;
        while let Some(e) = queue.pop_front() {
            for &u in &adj[e] {
                match eq_of[u] {
                    None => found = true,
                    Some(e2) if dist[e2] == usize::MAX => {
                        dist[e2] = dist[e] + 1;
                        queue.push_back(e2);
                    }
                    _ => {}
                }
            }
        }
        if !found {
            break;
        }
        for e in 0..m {
            if un_of[e].is_none() {
                augment(e, adj, &mut eq_of, &mut un_of, &mut dist);
            }
        }
    }
    (un_of, eq_of)
}

/// Iterative DFS along the BFS layers; flips the path if it reaches a free unknown.
fn augment(
    start: usize,
    adj: &[Vec<usize>],
    eq_of: &mut [Option<usize>],
    un_of: &mut [Option<usize>],
    dist: &mut [usize],
) -> bool {
    // Stack of (equation, next edge index to try).
    let mut stack: Vec<(usize, usize)> = vec![(start, 0)];
    let mut path: Vec<(usize, usize)> = Vec::new();
    while let Some(&mut (e, ref mut next)) = stack.last_mut() {
        if *next >= adj[e].len() {
            dist[e] = usize::MAX;
            stack.pop();
            path.pop();
            continue;
        }
        let u = adj[e][*next];
        *next += 1;
        match eq_of[u] {
            None => {
                path.push((e, u));
                for &(pe, pu) in &path {
                    un_of[pe] = Some(pu);
                    eq_of[pu] = Some(pe);
                }
                return true;
            }
            Some(e2) if dist[e2] == dist[e] + 1 => {
                path.push((e, u));
                stack.push((e2, 0));
            }
            _ => {}
        }
    }
    false
}

/// The unknowns reachable from `free` by alternating paths (unknown → equation reading it →
/// that equation's matched unknown): the under-determined part (Dulmage–Mendelsohn).
fn reachable_unknowns(
    adj: &[Vec<usize>],
    eq_of: &[Option<usize>],
    free: &[usize],
    n_unknowns: usize,
) -> Vec<usize> {
    let mut readers: Vec<Vec<usize>> = vec![Vec::new(); n_unknowns];
    for (e, us) in adj.iter().enumerate() {
        for &u in us {
            readers[u].push(e);
        }
    }
    let mut matched: Vec<Option<usize>> = vec![None; adj.len()];
    for (u, e) in eq_of.iter().enumerate() {
        if let Some(e) = e {
            matched[*e] = Some(u);
        }
    }
    let mut seen = vec![false; n_unknowns];
    let mut queue: VecDeque<usize> = free.iter().copied().collect();
    let mut out = Vec::new();
    while let Some(u) = queue.pop_front() {
        if std::mem::replace(&mut seen[u], true) {
            continue;
        }
        out.push(u);
        for &e in &readers[u] {
            if let Some(next) = matched[e] {
                queue.push_back(next);
            }
        }
    }
    out.sort_unstable();
    out
}

/// A perfect matching of rows to columns, `matching[row] = column`, if the pattern has one.
/// `adj[row]` lists the columns of a row.
pub(crate) fn perfect_matching(
    adj: &[Vec<usize>],
    n_cols: usize,
) -> Option<(Vec<usize>, Vec<Option<usize>>)> {
    if adj.len() != n_cols {
        return None;
    }
    let (un_of, eq_of) = hopcroft_karp(adj, n_cols);
    let matching: Option<Vec<usize>> = un_of.into_iter().collect();
    matching.map(|m| (m, eq_of))
}

/// The block lower-triangular order of a matched pattern: row `e` depends on the row solving
/// each column it reads; the strongly connected components come out dependencies first.
/// Each block lists its rows, ascending.
pub(crate) fn block_order(adj: &[Vec<usize>], row_of: &[Option<usize>]) -> Vec<Vec<usize>> {
    // Each row's dependencies, latest first (the order petgraph's Tarjan visited them in,
    // which the block order of a model's modes has always followed).
    let deps: Vec<Vec<usize>> = adj
        .iter()
        .enumerate()
        .map(|(e, us)| {
            us.iter()
                .rev()
                .filter_map(|&u| row_of[u].filter(|&e2| e2 != e))
                .collect()
        })
        .collect();
    strongly_connected(&deps)
        .into_iter()
        .map(|mut b| {
            b.sort_unstable();
            b
        })
        .collect()
}

/// The strongly connected components of the graph with edges `e → deps[e]`, each after
/// those it reaches: Pearce's space-efficient Tarjan, with the depth-first search on a
/// stack of its own (a chain of 100,000 rows is 100,000 deep).
fn strongly_connected(deps: &[Vec<usize>]) -> Vec<Vec<usize>> {
    const UNVISITED: usize = 0;
    let n = deps.len();
    // The visit index of a row on the search, or (once its component is out) a number above
    // every visit index.
    let mut rindex = vec![UNVISITED; n];
    let mut index = 1;
    let mut component = usize::MAX;
    let mut stack: Vec<usize> = Vec::new();
    // The search: (row, its next dependency, whether it is still the root of its component).
    let mut frames: Vec<(usize, usize, bool)> = Vec::new();
    let mut out = Vec::new();
    for start in 0..n {
        if rindex[start] != UNVISITED {
            continue;
        }
        rindex[start] = index;
        index += 1;
        frames.push((start, 0, true));
        while let Some(&mut (v, ref mut next, ref mut root)) = frames.last_mut() {
            if let Some(&w) = deps[v].get(*next) {
                if rindex[w] == UNVISITED {
                    // Descend; `w` is compared with `v` when the search comes back.
                    rindex[w] = index;
                    index += 1;
                    frames.push((w, 0, true));
                    continue;
                }
                *next += 1;
                if rindex[w] < rindex[v] {
                    rindex[v] = rindex[w];
                    *root = false;
                }
                continue;
            }
            let is_root = *root;
            frames.pop();
            if is_root {
                let mut adjustment = 1;
                let start = stack
                    .iter()
                    .rposition(|&w| {
                        if rindex[v] > rindex[w] {
                            true
                        } else {
                            rindex[w] = component;
                            adjustment += 1;
                            false
                        }
                    })
                    .map_or(0, |x| x + 1);
                rindex[v] = component;
                stack.push(v);
                out.push(stack.split_off(start));
                index -= adjustment;
                component -= 1;
            } else {
                stack.push(v);
            }
        }
    }
    out
}

/// Whether `v` is an electrical potential (the across variable of a pin).
fn is_potential(model: &Model, v: VarId) -> bool {
    model.vars()[v.index()].kind == crate::model::VarKind::Across
        && var_domain(model, v) == Some(Domain::Electrical)
}

/// Whether an equation without unknowns holds (`0 = 0`) at the parameters' values.
fn holds_at_parameters(params: &[f64], residual: &Expr) -> bool {
    parametric_value(residual, params) == Some(0.0)
}

/// What an under-determined part suggests is missing or doubled: connections that join a
/// component to itself, and the redundant equations, with the connectors left unconnected
/// that made them say nothing (or, without such an equation, every unconnected connector of
/// the part's components).
fn missing_or_doubled(
    model: &Model,
    flat: &FlatMode,
    owners: &BTreeSet<InstanceId>,
    redundant: &[usize],
) -> Vec<String> {
    let mut open: BTreeSet<&str> = BTreeSet::new();
    for &e in redundant {
        for o in flat.equations[e].origins.iter() {
            if let Origin::Unconnected(c) = o {
                open.insert(&model.connectors()[c.0 as usize].path);
            }
        }
    }
    if redundant.is_empty() {
        let connected: BTreeSet<u32> = model
            .connections()
            .iter()
            .flat_map(|(a, b)| [a.0, b.0])
            .collect();
        open.extend(
            model
                .connectors()
                .iter()
                .enumerate()
                .filter(|(k, c)| {
                    owners.contains(&c.owner)
                        && c.through.is_some()
                        && !connected.contains(&(*k as u32))
                })
                .map(|(_, c)| c.path.as_str()),
        );
    }
    let mut hints = Vec::new();
    if !open.is_empty() {
        let open: Vec<&str> = open.into_iter().collect();
        hints.push(format!("nothing is connected to {}", open.join(", ")));
    }
    for (a, b) in model.connections() {
        let (ca, cb) = (
            &model.connectors()[a.0 as usize],
            &model.connectors()[b.0 as usize],
        );
        if ca.owner == cb.owner && owners.contains(&ca.owner) {
            hints.push(format!(
                "{} is connected to itself ({} to {})",
                model.instance_path(ca.owner),
                ca.path,
                cb.path
            ));
        }
    }
    for &e in redundant {
        let origins = &flat.equations[e].origins;
        let stated_by: BTreeSet<String> = origins
            .iter()
            .filter_map(|o| match o {
                Origin::Component(i) => Some(model.instance_path(*i)),
                _ => None,
            })
            .collect();
        let why = if origins.iter().any(|o| matches!(o, Origin::Unconnected(_))) {
            "a torque or current is forced to zero on every side of a part that nothing else holds"
                .to_string()
        } else if stated_by.len() >= 2 {
            let names: Vec<String> = stated_by.into_iter().collect();
            format!(
                "{} state the same constraint twice: keep one, or put something compliant between them",
                names.join(" and ")
            )
        } else {
            "it repeats what the others say".to_string()
        };
        let q = flat.quote(model, &flat.equations[e]);
        hints.push(format!(
            "the equation {} of {} says nothing: {why}",
            q.text, q.origin
        ));
    }
    hints
}

/// Proves the mode square and structurally non-singular and sorts it into blocks, or
/// returns the error naming the under- or over-determined part.
pub fn analyse(model: &Model, flat: &FlatMode) -> Result<Blt, ModelError> {
    let mut unknowns: Vec<Unknown> = flat.states.iter().map(|&v| Unknown::Der(v)).collect();
    unknowns.extend(flat.algebraics.iter().map(|&v| Unknown::Var(v)));
    let index: HashMap<Unknown, usize> =
        unknowns.iter().enumerate().map(|(i, u)| (*u, i)).collect();
    let adj = incidence(flat, &|u| index.get(&u).copied());
    let (un_of, eq_of) = hopcroft_karp(&adj, unknowns.len());
    let mode = model.describe_mode(&flat.discretes);

    let free_eqs: Vec<usize> = (0..adj.len()).filter(|&e| un_of[e].is_none()).collect();
    let free_unknowns: Vec<usize> = (0..unknowns.len())
        .filter(|&u| eq_of[u].is_none())
        .collect();
    // A circuit without ground has a free potential and a redundant current balance: report
    // the missing ground, the cause, rather than the redundancy, its consequence. The free
    // unknown the matching leaves may be any that the potential feeds (a coil's current, say),
    // so look at every unknown reachable from it by alternating paths.
    let under_set = reachable_unknowns(&adj, &eq_of, &free_unknowns, unknowns.len());
    let floating_circuit = !free_unknowns.is_empty()
        && under_set
            .iter()
            .any(|&u| is_potential(model, unknowns[u].var()));
    // Equations left without unknowns that hold at the parameters' values (`0 = 0`) are
    // redundant, not in conflict: a constraint stated twice, or torques forced to zero on
    // both sides of a part nothing else holds. The unknowns they leave free are the fault.
    let params = model.param_values();
    let redundant: Vec<usize> = free_eqs
        .iter()
        .copied()
        .filter(|&e| adj[e].is_empty() && holds_at_parameters(&params, &flat.equations[e].residual))
        .collect();
    let conflicting = free_eqs.len() > redundant.len();
    if conflicting && !floating_circuit {
        // Equations reachable from an unmatched one by alternating paths conflict.
        let mut seen = BTreeSet::new();
        let mut queue: VecDeque<usize> = free_eqs.iter().copied().collect();
        while let Some(e) = queue.pop_front() {
            if !seen.insert(e) {
                continue;
            }
            for &u in &adj[e] {
                if let Some(e2) = eq_of[u] {
                    queue.push_back(e2);
                }
            }
        }
        let equations: Vec<_> = seen
            .iter()
            .map(|&e| flat.quote(model, &flat.equations[e]))
            .collect();
        let mut components = BTreeSet::new();
        for &e in &seen {
            for o in flat.equations[e].origins.iter() {
                components.extend(o.component(model));
            }
        }
        return Err(ModelError::OverDetermined {
            mode,
            equations,
            components: components.into_iter().collect(),
        });
    }
    if !free_unknowns.is_empty() {
        let shown = if floating_circuit {
            &under_set
        } else {
            &free_unknowns
        };
        let mut names: Vec<String> = shown.iter().map(|&u| unknowns[u].describe(model)).collect();
        if floating_circuit {
            names.push("(an electrical circuit needs a Ground)".into());
        }
        let owners: BTreeSet<InstanceId> = free_unknowns
            .iter()
            .map(|&u| model.vars()[unknowns[u].var().index()].owner)
            .collect();
        // A floating circuit's redundant current balance is its consequence, not a fault.
        let hints = if floating_circuit {
            Vec::new()
        } else {
            missing_or_doubled(model, flat, &owners, &redundant)
        };
        return Err(ModelError::UnderDetermined {
            mode,
            unknowns: names,
            components: owners.iter().map(|&o| model.instance_path(o)).collect(),
            hints,
        });
    }

    let matching: Vec<usize> = un_of.iter().map(|u| u.unwrap_or(0)).collect();
    let blocks = block_order(&adj, &eq_of);
    Ok(Blt {
        unknowns,
        matching,
        blocks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use petgraph::graph::DiGraph;

    /// Pseudo-random sparse graphs: `n` rows, each depending on up to three others.
    fn graphs() -> impl Iterator<Item = Vec<Vec<usize>>> {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |m: usize| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % m as u64) as usize
        };
        (0..200).map(move |g| {
            let n = 1 + g % 40;
            (0..n)
                .map(|_| (0..next(4)).map(|_| next(n)).collect())
                .collect()
        })
    }

    #[test]
    fn blocks_come_in_the_order_of_petgraphs_recursive_tarjan() {
        for deps in graphs() {
            let mut g = DiGraph::<usize, ()>::new();
            let nodes: Vec<_> = (0..deps.len()).map(|e| g.add_node(e)).collect();
            for (e, ds) in deps.iter().enumerate() {
                // petgraph lists a node's edges latest first.
                for &d in ds.iter().rev() {
                    g.add_edge(nodes[e], nodes[d], ());
                }
            }
            let expected: Vec<Vec<usize>> = petgraph::algo::tarjan_scc(&g)
                .into_iter()
                .map(|scc| scc.into_iter().map(|n| g[n]).collect())
                .collect();
            assert_eq!(strongly_connected(&deps), expected, "{deps:?}");
        }
    }

    /// The matching is what the analysis of a mode rests on: one that is not maximum calls a
    /// solvable mode singular. On every pattern it is a matching of the pattern's entries and
    /// as large as petgraph's maximum matching of the same bipartite graph.
    #[test]
    fn hopcroft_karp_finds_a_maximum_matching() {
        for adj in graphs() {
            let n = adj.len();
            let (un_of, eq_of) = hopcroft_karp(&adj, n);
            for (e, u) in un_of.iter().enumerate() {
                if let Some(u) = *u {
                    assert!(adj[e].contains(&u) && eq_of[u] == Some(e), "{adj:?}");
                }
            }
            for (u, e) in eq_of.iter().enumerate() {
                if let Some(e) = *e {
                    assert_eq!(un_of[e], Some(u), "{adj:?}");
                }
            }
            let mut g = petgraph::graph::UnGraph::<(), ()>::new_undirected();
            let rows: Vec<_> = (0..n).map(|_| g.add_node(())).collect();
            let columns: Vec<_> = (0..n).map(|_| g.add_node(())).collect();
            for (e, us) in adj.iter().enumerate() {
                for &u in us {
                    g.update_edge(rows[e], columns[u], ());
                }
            }
            let maximum = petgraph::algo::maximum_matching(&g).len();
            assert_eq!(un_of.iter().flatten().count(), maximum, "{adj:?}");
            let perfect = perfect_matching(&adj, n);
            assert_eq!(perfect.is_some(), maximum == n, "{adj:?}");
        }
    }

    #[test]
    fn a_chain_of_a_million_rows_is_ordered_without_recursion() {
        let n = 1_000_000;
        let deps: Vec<Vec<usize>> = (0..n).map(|e| (e + 1..n).take(1).collect()).collect();
        let blocks = strongly_connected(&deps);
        assert_eq!(blocks.len(), 1_000_000);
        assert_eq!((blocks[0][0], blocks[999_999][0]), (999_999, 0));
    }
}
