//! Provenance: the equations an alias or a flattened equation was made from. Alias
//! elimination joins the provenance of every alias it composes, so listing it at each link
//! would cost the size of the class joined (quadratic in a locked group of many inertias);
//! a provenance is instead a union of others made in constant time per link, listed (sorted,
//! each equation once) only when an error, a dump or a check asks for it.

use std::sync::{Arc, OnceLock};

use rustc_hash::FxHashSet as HashSet;

use crate::compile::flatten::Origin;

/// The equations something was made from ([`Provenance::list`]).
#[derive(Clone, Debug, Default)]
pub struct Provenance(Option<Arc<Node>>);

#[derive(Debug)]
struct Node {
    /// An equation of its own.
    own: Option<Origin>,
    /// The provenances it joins, none empty.
    parts: Vec<Provenance>,
    /// The list, once asked for.
    list: OnceLock<Box<[Origin]>>,
}

impl Provenance {
    /// `own`, and the equations of each of `parts`.
    pub(crate) fn joining<'p>(
        own: Option<Origin>,
        parts: impl IntoIterator<Item = &'p Provenance>,
    ) -> Provenance {
        let mut joined: Vec<Provenance> = parts
            .into_iter()
            .filter(|p| p.0.is_some())
            .cloned()
            .collect();
        // Each part once (by identity: equal lists made apart stay two parts).
        joined.sort_unstable_by_key(Provenance::address);
        joined.dedup_by_key(|p| p.address());
        match (own, joined.len()) {
            (None, 0) => Provenance::default(),
            (None, 1) => joined.pop().unwrap_or_default(),
            _ => Provenance(Some(Arc::new(Node {
                own,
                parts: joined,
                list: OnceLock::new(),
            }))),
        }
    }

    /// The equations of both.
    pub(crate) fn union(&self, other: &Provenance) -> Provenance {
        Provenance::joining(None, [self, other])
    }

    fn address(&self) -> *const Node {
        self.0.as_ref().map_or(std::ptr::null(), Arc::as_ptr)
    }

    /// The equations, sorted, each once.
    pub fn list(&self) -> &[Origin] {
        let Some(root) = &self.0 else { return &[] };
        root.list.get_or_init(|| {
            let mut seen: HashSet<*const Node> = HashSet::default();
            let mut stack: Vec<&Node> = vec![root];
            let mut list = Vec::new();
            while let Some(node) = stack.pop() {
                if !seen.insert(node) {
                    continue;
                }
                list.extend(node.own);
                match node.list.get() {
                    Some(done) => list.extend_from_slice(done),
                    None => stack.extend(node.parts.iter().filter_map(|p| p.0.as_deref())),
                }
            }
            list.sort_unstable();
            list.dedup();
            list.into()
        })
    }

    /// The equations, sorted, each once.
    pub fn iter(&self) -> std::slice::Iter<'_, Origin> {
        self.list().iter()
    }

    /// An estimate of the heap bytes it holds: its own node (the parts it joins are counted
    /// by their holders, the aliases it was made from).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.0.as_deref().map_or(0, |node| {
            std::mem::size_of::<Node>()
                + std::mem::size_of_val(node.parts.as_slice())
                + node.list.get().map_or(0, |l| std::mem::size_of_val(&**l))
        })
    }
}

impl Drop for Node {
    /// Drops the parts this node holds the last reference to without recursion (a chain of
    /// unions is as deep as the class it was made for).
    fn drop(&mut self) {
        let mut stack: Vec<Provenance> = std::mem::take(&mut self.parts);
        while let Some(p) = stack.pop() {
            if let Some(mut node) = p.0.and_then(Arc::into_inner) {
                stack.append(&mut node.parts);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::InstanceId;

    fn own(k: u32) -> Provenance {
        Provenance::joining(Some(Origin::Component(InstanceId(k))), [])
    }

    fn ids(p: &Provenance) -> Vec<u32> {
        p.iter()
            .map(|o| match o {
                Origin::Component(i) => i.0,
                _ => unreachable!(),
            })
            .collect()
    }

    #[test]
    fn a_union_lists_each_equation_once_sorted() {
        let (a, b, c) = (own(3), own(1), own(2));
        let ab = a.union(&b);
        let abc = Provenance::joining(Some(Origin::Component(InstanceId(1))), [&ab, &c, &a]);
        assert_eq!(ids(&abc), [1, 2, 3]);
        assert_eq!(ids(&ab.union(&ab)), [1, 3]);
        assert_eq!(ids(&Provenance::default().union(&c)), [2]);
        assert!(Provenance::default().list().is_empty());
        // A listed part is reused as listed.
        assert_eq!(
            ids(&Provenance::joining(None, [&abc, &own(0)])),
            [0, 1, 2, 3]
        );
    }

    #[test]
    fn a_union_of_one_is_that_one_and_of_none_nothing() {
        let a = own(4);
        let same = Provenance::joining(None, [&a, &Provenance::default(), &a]);
        assert_eq!(same.address(), a.address());
        assert!(Provenance::joining(None, [&Provenance::default()])
            .0
            .is_none());
        assert!(Provenance::default()
            .union(&Provenance::default())
            .0
            .is_none());
    }

    #[test]
    fn a_deep_chain_is_listed_and_dropped_without_recursion() {
        let mut chain = own(0);
        for k in 1..200_000 {
            chain = Provenance::joining(Some(Origin::Component(InstanceId(k % 7))), [&chain]);
        }
        assert_eq!(ids(&chain), [0, 1, 2, 3, 4, 5, 6]);
        drop(chain);
    }
}
