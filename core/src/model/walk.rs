//! Walks over expression DAGs without recursion. However deep an expression (a connection
//! set of 100,000 flanges sums 100,000 torques in a chain of that depth), a walk keeps its
//! stack on the heap, never on the thread's stack.

use rustc_hash::FxHashMap as HashMap;
use std::convert::Infallible;

use crate::model::expr::{Expr, Node};

/// A computation of one value per node, children before parents, run by a [`Walker`].
pub(crate) trait PostOrder<'a> {
    /// What each node yields.
    type Value;
    /// What stops the walk.
    type Error;

    /// The value of `e` if it needs none of its children's (a leaf, a node done before);
    /// otherwise `None`, having pushed onto `children` the nodes whose values
    /// [`PostOrder::exit`] reads. `remember`: whether `e` can be reached again (it is
    /// shared, or an expression of a system, which each of the system's nodes reaches).
    fn enter(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<Self::Value>, Self::Error>;

    /// The value of `e` from its children's, in the order [`PostOrder::enter`] pushed them
    /// (the values may be taken).
    fn exit(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut [Self::Value],
    ) -> Result<Self::Value, Self::Error>;
}

enum Task<'a> {
    Enter(&'a Expr, bool),
    /// The node, whether to remember it, and its number of children.
    Exit(&'a Expr, bool, usize),
}

/// The stacks of a walk, reused from one root to the next.
pub(crate) struct Walker<'a, V> {
    tasks: Vec<Task<'a>>,
    values: Vec<V>,
    children: Vec<&'a Expr>,
}

impl<'a, V> Walker<'a, V> {
    /// Empty stacks, with room for a typical equation's walk (so that they rarely grow).
    pub(crate) fn new() -> Self {
        Walker {
            tasks: Vec::with_capacity(32),
            values: Vec::with_capacity(16),
            children: Vec::with_capacity(4),
        }
    }

    /// The value of `root`: children are entered in order, each finished before the next
    /// is entered, as a recursive walk would.
    pub(crate) fn run<P: PostOrder<'a, Value = V>>(
        &mut self,
        p: &mut P,
        root: &'a Expr,
    ) -> Result<V, P::Error> {
        self.tasks.clear();
        self.values.clear();
        self.tasks.push(Task::Enter(root, root.is_shared()));
        while let Some(task) = self.tasks.pop() {
            match task {
                Task::Enter(e, remember) => {
                    self.children.clear();
                    if let Some(v) = p.enter(e, remember, &mut self.children)? {
                        self.values.push(v);
                        continue;
                    }
                    let in_system = matches!(e.node(), Node::Solve(..) | Node::Newton(..));
                    self.tasks
                        .push(Task::Exit(e, remember, self.children.len()));
                    self.tasks.extend(
                        self.children
                            .drain(..)
                            .rev()
                            .map(|c| Task::Enter(c, in_system || c.is_shared())),
                    );
                }
                Task::Exit(e, remember, n) => {
                    let start = self.values.len() - n;
                    let v = p.exit(e, remember, &mut self.values[start..])?;
                    self.values.truncate(start);
                    self.values.push(v);
                }
            }
        }
        Ok(self.values.pop().expect("the root's value"))
    }
}

impl<'a, V> Walker<'a, V> {
    /// The value of `root` by a walk that cannot fail.
    pub(crate) fn value<P: PostOrder<'a, Value = V, Error = Infallible>>(
        &mut self,
        p: &mut P,
        root: &'a Expr,
    ) -> V {
        match self.run(p, root) {
            Ok(v) => v,
            Err(never) => match never {},
        }
    }
}

/// Pushes every direct child of `e` onto `children` (see [`Expr::for_each_child`]).
pub(crate) fn all_children<'a>(e: &'a Expr, children: &mut Vec<&'a Expr>) {
    e.for_each_child(|c| children.push(c));
}

/// The values of the nodes a walk may reach again, by node: what a [`PostOrder`] looks up in
/// `enter` and keeps in `exit`, for the nodes the walker says to `remember` (a node reached
/// only once is never looked up, so it is not kept).
pub(crate) struct Memo<V>(HashMap<usize, V>);

impl<V: Clone> Memo<V> {
    /// Nothing remembered.
    pub(crate) fn new() -> Self {
        Memo(HashMap::default())
    }

    /// The value kept for `e`, if it is to be remembered and was.
    pub(crate) fn recall(&self, e: &Expr, remember: bool) -> Option<V> {
        if remember {
            self.0.get(&e.id()).cloned()
        } else {
            None
        }
    }

    /// `v`, kept for `e` first if `e` is to be remembered.
    pub(crate) fn keep(&mut self, e: &Expr, remember: bool, v: V) -> V {
        if remember {
            self.0.insert(e.id(), v.clone());
        }
        v
    }
}
