//! Symbolic expressions: an immutable DAG of shared nodes.
//!
//! Components state their equations as [`Expr`]s. Nodes are reference counted, so a
//! sub-expression used twice is stored once; the smart constructors fold constants and drop
//! neutral and absorbing elements as the graph is built, so `0 * x` never reaches a tape.

use rustc_hash::FxHashMap as HashMap;
use std::convert::Infallible;
use std::fmt;
use std::ops;
use std::sync::Arc;

use crate::model::ids::{DiscreteId, ParamId, VarId};
use crate::model::table::Table1d;
use crate::model::walk::{all_children, Memo, PostOrder, Walker};

/// A symbolic scalar expression (cheap to clone: a shared pointer to a node).
#[derive(Clone)]
pub struct Expr(Arc<Node>);

/// One node of the expression DAG.
#[derive(Debug)]
pub enum Node {
    /// A numeric constant.
    Const(f64),
    /// The simulation time `t`.
    Time,
    /// A model parameter (its value is read at evaluation time, so sweeps need no rebuild).
    Param(ParamId),
    /// A model variable.
    Var(VarId),
    /// The time derivative `der(v)` of a model variable.
    Der(VarId),
    /// A function of one argument.
    Unary(UnaryOp, Expr),
    /// A function of two arguments.
    Binary(BinaryOp, Expr, Expr),
    /// `cases[d]` where `d` is the value of a discrete variable.
    Select(DiscreteId, Vec<Expr>),
    /// A piecewise-linear table of `arg` (its value or its slope).
    Interp(Interp),
    /// Component `index` of the solution `z` of the linear system `A z = b`.
    Solve(Arc<LinearSystem>, usize),
    /// Component `index` of the solution `z` of the nonlinear system `F(z) = 0`, found by
    /// Newton's method when evaluated.
    Newton(Arc<NonlinearSystem>, usize),
    /// Unknown `k` of the nonlinear system whose residuals, Jacobian or start this is part of.
    Unknown(usize),
    /// An expression that cannot be formed (e.g. a second derivative); rejected when an
    /// equation containing it is stated, with this reason.
    Invalid(Arc<str>),
}

/// Functions of one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    /// `−x`.
    Neg,
    /// `sin x` (radians).
    Sin,
    /// `cos x` (radians).
    Cos,
    /// `eˣ`.
    Exp,
    /// The natural logarithm (NaN for `x < 0`).
    Ln,
    /// The square root (NaN for `x < 0`).
    Sqrt,
    /// `|x|`.
    Abs,
    /// −1, 0 or 1.
    Sign,
    /// The hyperbolic tangent.
    Tanh,
    /// The arctangent (radians, within ±π/2).
    Atan,
}

/// Functions of two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    /// `x + y`.
    Add,
    /// `x − y`.
    Sub,
    /// `x · y`.
    Mul,
    /// `x / y`.
    Div,
    /// `xʸ`.
    Pow,
    /// The smaller of the two.
    Min,
    /// The larger of the two.
    Max,
}

/// A table lookup node.
#[derive(Debug, Clone)]
pub struct Interp {
    /// The breakpoints and values.
    pub table: Arc<Table1d>,
    /// The abscissa.
    pub arg: Expr,
    /// When set, the segment is this discrete variable's value (tables of time, whose
    /// breakpoints are time events); otherwise it is searched for at each evaluation.
    pub segment: Option<DiscreteId>,
    /// Evaluate the slope of the segment instead of the value.
    pub slope: bool,
}

/// A sparse square linear system `A z = b` whose entries are expressions.
#[derive(Debug)]
pub struct LinearSystem {
    /// The matrix, shared between systems that differ only in `b` (one factorisation).
    pub matrix: Arc<SparseMatrix>,
    /// The right-hand side, one entry per row.
    pub rhs: Vec<Expr>,
}

/// A square nonlinear system `F(z) = 0`: an algebraic loop that is not linear in its
/// unknowns. Its residuals and their Jacobian read the unknowns as [`Node::Unknown`]; it is
/// solved by damped Newton iterations from `start` (then from its last solution).
#[derive(Debug)]
pub struct NonlinearSystem {
    /// What the unknowns are, for error messages.
    pub label: Arc<str>,
    /// `F`, one residual per unknown.
    pub residuals: Vec<Expr>,
    /// `∂F_r/∂z_c` as `(r, c, value)`, each position at most once.
    pub jacobian: Vec<(usize, usize, Expr)>,
    /// The first guess of each unknown (of parameters only).
    pub start: Vec<Expr>,
}

impl NonlinearSystem {
    /// The number of unknowns.
    pub fn n(&self) -> usize {
        self.residuals.len()
    }
}

/// A square sparse matrix of expressions in triplet form.
#[derive(Debug)]
pub struct SparseMatrix {
    /// What the columns are (the unknowns solved for), for error messages.
    pub label: Arc<str>,
    /// The dimension.
    pub n: usize,
    /// `(row, column, value)`, each position at most once.
    pub entries: Vec<(usize, usize, Expr)>,
}

impl UnaryOp {
    /// Evaluates the function.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            UnaryOp::Neg => -x,
            UnaryOp::Sin => x.sin(),
            UnaryOp::Cos => x.cos(),
            UnaryOp::Exp => x.exp(),
            UnaryOp::Ln => x.ln(),
            UnaryOp::Sqrt => x.sqrt(),
            UnaryOp::Abs => x.abs(),
            UnaryOp::Sign => sign(x),
            UnaryOp::Tanh => x.tanh(),
            UnaryOp::Atan => x.atan(),
        }
    }

    /// The name used when printing.
    pub fn name(self) -> &'static str {
        match self {
            UnaryOp::Neg => "-",
            UnaryOp::Sin => "sin",
            UnaryOp::Cos => "cos",
            UnaryOp::Exp => "exp",
            UnaryOp::Ln => "ln",
            UnaryOp::Sqrt => "sqrt",
            UnaryOp::Abs => "abs",
            UnaryOp::Sign => "sign",
            UnaryOp::Tanh => "tanh",
            UnaryOp::Atan => "atan",
        }
    }
}

impl BinaryOp {
    /// Evaluates the function.
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            BinaryOp::Add => a + b,
            BinaryOp::Sub => a - b,
            BinaryOp::Mul => a * b,
            BinaryOp::Div => a / b,
            BinaryOp::Pow => pow(a, b),
            BinaryOp::Min => a.min(b),
            BinaryOp::Max => a.max(b),
        }
    }
}

/// `x^y`, exact for small integer exponents so that tape and tree agree bit for bit.
pub(crate) fn pow(x: f64, y: f64) -> f64 {
    if y == 2.0 {
        x * x
    } else if y == 1.0 {
        x
    } else if y == 0.5 {
        x.sqrt()
    } else if y.fract() == 0.0 && y.abs() <= 64.0 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    }
}

/// The sign function with `sign(0) = 0`.
pub(crate) fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Expr {
    fn new(node: Node) -> Expr {
        Expr(Arc::new(node))
    }

    /// The node this expression points to.
    pub fn node(&self) -> &Node {
        &self.0
    }

    /// A stable identity of the node (equal for clones of the same expression).
    pub fn id(&self) -> usize {
        Arc::as_ptr(&self.0) as usize
    }

    /// Whether anything else holds this node: a node held once is reached once in a walk
    /// from any root (through its single parent), so walks need not remember it.
    pub(crate) fn is_shared(&self) -> bool {
        Arc::strong_count(&self.0) > 1
    }

    /// Whether both point to the same node.
    pub fn ptr_eq(&self, other: &Expr) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }

    /// Whether both are the same node or equal leaves (so `x - x` folds even when the two
    /// `x` were created separately).
    pub fn same(&self, other: &Expr) -> bool {
        if self.ptr_eq(other) {
            return true;
        }
        match (self.node(), other.node()) {
            (Node::Var(a), Node::Var(b)) | (Node::Der(a), Node::Der(b)) => a == b,
            (Node::Param(a), Node::Param(b)) => a == b,
            (Node::Unknown(a), Node::Unknown(b)) => a == b,
            (Node::Time, Node::Time) => true,
            (Node::Const(a), Node::Const(b)) => a.to_bits() == b.to_bits(),
            _ => false,
        }
    }

    /// A constant.
    pub fn c(value: f64) -> Expr {
        Expr::new(Node::Const(value))
    }

    /// The constant zero (one shared node: simplifications produce it often).
    pub fn zero() -> Expr {
        static ZERO: std::sync::LazyLock<Expr> = std::sync::LazyLock::new(|| Expr::c(0.0));
        ZERO.clone()
    }

    /// The constant one (one shared node).
    pub fn one() -> Expr {
        static ONE: std::sync::LazyLock<Expr> = std::sync::LazyLock::new(|| Expr::c(1.0));
        ONE.clone()
    }

    /// The simulation time.
    pub fn time() -> Expr {
        Expr::new(Node::Time)
    }

    /// A reference to a variable.
    pub fn var(id: VarId) -> Expr {
        Expr::new(Node::Var(id))
    }

    /// A reference to a parameter.
    pub fn param(id: ParamId) -> Expr {
        Expr::new(Node::Param(id))
    }

    /// `der(v)` of a variable.
    pub fn der_of(id: VarId) -> Expr {
        Expr::new(Node::Der(id))
    }

    /// The value if this is a constant.
    pub fn as_const(&self) -> Option<f64> {
        match self.node() {
            Node::Const(c) => Some(*c),
            _ => None,
        }
    }

    /// Whether this is the constant `c`.
    pub fn is_const(&self, c: f64) -> bool {
        self.as_const() == Some(c)
    }

    /// The variable if this is a bare variable reference.
    pub fn as_var(&self) -> Option<VarId> {
        match self.node() {
            Node::Var(v) => Some(*v),
            _ => None,
        }
    }

    /// A function of one argument, simplified.
    pub fn unary(op: UnaryOp, a: Expr) -> Expr {
        if let Some(x) = a.as_const() {
            return Expr::c(op.apply(x));
        }
        match (op, a.node()) {
            (UnaryOp::Neg, Node::Unary(UnaryOp::Neg, inner)) => inner.clone(),
            (UnaryOp::Abs, Node::Unary(UnaryOp::Abs, _)) => a,
            (UnaryOp::Sign, Node::Unary(UnaryOp::Sign, _)) => a,
            _ => Expr::new(Node::Unary(op, a)),
        }
    }

    /// A function of two arguments, simplified.
    pub fn binary(op: BinaryOp, a: Expr, b: Expr) -> Expr {
        if let (Some(x), Some(y)) = (a.as_const(), b.as_const()) {
            return Expr::c(op.apply(x, y));
        }
        match op {
            BinaryOp::Add => {
                if a.is_const(0.0) {
                    return b;
                }
                if b.is_const(0.0) {
                    return a;
                }
                if let Node::Unary(UnaryOp::Neg, nb) = b.node() {
                    return Expr::binary(BinaryOp::Sub, a, nb.clone());
                }
                if let Node::Unary(UnaryOp::Neg, na) = a.node() {
                    return Expr::binary(BinaryOp::Sub, b, na.clone());
                }
            }
            BinaryOp::Sub => {
                if b.is_const(0.0) {
                    return a;
                }
                if a.is_const(0.0) {
                    return -b;
                }
                if a.same(&b) {
                    return Expr::zero();
                }
                if let Node::Unary(UnaryOp::Neg, nb) = b.node() {
                    return Expr::binary(BinaryOp::Add, a, nb.clone());
                }
            }
            BinaryOp::Mul => {
                if a.is_const(0.0) || b.is_const(0.0) {
                    return Expr::zero();
                }
                if a.is_const(1.0) {
                    return b;
                }
                if b.is_const(1.0) {
                    return a;
                }
                if a.is_const(-1.0) {
                    return -b;
                }
                if b.is_const(-1.0) {
                    return -a;
                }
                // Keep constants on the left so that `2 * (3 * x)` folds.
                if b.as_const().is_some() {
                    return Expr::binary(BinaryOp::Mul, b, a);
                }
                if let (Some(x), Node::Binary(BinaryOp::Mul, l, r)) = (a.as_const(), b.node()) {
                    if let Some(y) = l.as_const() {
                        return Expr::binary(BinaryOp::Mul, Expr::c(x * y), r.clone());
                    }
                }
                if let Node::Binary(BinaryOp::Div, one, x) = b.node() {
                    if one.is_const(1.0) {
                        return Expr::binary(BinaryOp::Div, a, x.clone());
                    }
                }
                // (n/d)·d = n
                if let Node::Binary(BinaryOp::Div, n, d) = a.node() {
                    if d.same(&b) {
                        return n.clone();
                    }
                }
                if let Node::Binary(BinaryOp::Div, n, d) = b.node() {
                    if d.same(&a) {
                        return n.clone();
                    }
                }
                match (a.node(), b.node()) {
                    (Node::Unary(UnaryOp::Neg, na), Node::Unary(UnaryOp::Neg, nb)) => {
                        return Expr::binary(BinaryOp::Mul, na.clone(), nb.clone());
                    }
                    (Node::Unary(UnaryOp::Neg, na), _) => {
                        return -Expr::binary(BinaryOp::Mul, na.clone(), b);
                    }
                    (_, Node::Unary(UnaryOp::Neg, nb)) => {
                        return -Expr::binary(BinaryOp::Mul, a, nb.clone());
                    }
                    _ => {}
                }
            }
            BinaryOp::Div => {
                if a.is_const(0.0) {
                    return Expr::zero();
                }
                if b.is_const(1.0) {
                    return a;
                }
                if b.is_const(-1.0) {
                    return -a;
                }
                if a.same(&b) {
                    return Expr::one();
                }
                if let Node::Unary(UnaryOp::Neg, na) = a.node() {
                    return -Expr::binary(BinaryOp::Div, na.clone(), b);
                }
                if let Node::Unary(UnaryOp::Neg, nb) = b.node() {
                    return -Expr::binary(BinaryOp::Div, a, nb.clone());
                }
                // a / (1/x) = a·x
                if let Node::Binary(BinaryOp::Div, one, x) = b.node() {
                    if one.is_const(1.0) {
                        return Expr::binary(BinaryOp::Mul, a, x.clone());
                    }
                }
            }
            BinaryOp::Pow => {
                if b.is_const(0.0) {
                    return Expr::one();
                }
                if b.is_const(1.0) {
                    return a;
                }
                if a.is_const(1.0) {
                    return Expr::one();
                }
            }
            BinaryOp::Min | BinaryOp::Max => {
                if a.same(&b) {
                    return a;
                }
            }
        }
        Expr::new(Node::Binary(op, a, b))
    }

    /// `cases[d]` for the discrete variable `d`; collapses when every case is the same node.
    pub fn select(d: DiscreteId, cases: Vec<Expr>) -> Expr {
        if cases.is_empty() {
            return Expr::invalid("a select needs at least one case");
        }
        if let Some(first) = cases.first() {
            if cases.iter().all(|c| c.same(first)) {
                return first.clone();
            }
        }
        Expr::new(Node::Select(d, cases))
    }

    /// The value of a piecewise-linear table at `arg`.
    pub fn interp(table: Arc<Table1d>, arg: Expr, segment: Option<DiscreteId>) -> Expr {
        Expr::interp_node(table, arg, segment, false)
    }

    /// The slope of a piecewise-linear table at `arg`.
    pub fn interp_slope(table: Arc<Table1d>, arg: Expr, segment: Option<DiscreteId>) -> Expr {
        Expr::interp_node(table, arg, segment, true)
    }

    fn interp_node(
        table: Arc<Table1d>,
        arg: Expr,
        segment: Option<DiscreteId>,
        slope: bool,
    ) -> Expr {
        if let Some(c) = table.as_constant() {
            return Expr::c(if slope { 0.0 } else { c });
        }
        if let (Some(x), None) = (arg.as_const(), segment) {
            return Expr::c(if slope {
                table.slope_at(x)
            } else {
                table.value_at(x)
            });
        }
        Expr::new(Node::Interp(Interp {
            table,
            arg,
            segment,
            slope,
        }))
    }

    /// An expression that cannot be formed, carrying the reason.
    pub fn invalid(reason: &str) -> Expr {
        Expr::new(Node::Invalid(reason.into()))
    }

    /// The first reason found if the expression contains an invalid node.
    pub fn invalid_reason(&self) -> Option<String> {
        let mut reason = None;
        self.visit(&mut |e| {
            if let Node::Invalid(why) = e.node() {
                reason.get_or_insert_with(|| why.to_string());
            }
        });
        reason
    }

    /// Component `index` of the solution of `system`.
    pub fn solve(system: Arc<LinearSystem>, index: usize) -> Expr {
        Expr::new(Node::Solve(system, index))
    }

    /// Component `index` of the solution of the nonlinear `system`.
    pub fn newton(system: Arc<NonlinearSystem>, index: usize) -> Expr {
        Expr::new(Node::Newton(system, index))
    }

    /// Unknown `k` of the enclosing nonlinear system (see [`NonlinearSystem`]).
    pub fn unknown(k: usize) -> Expr {
        Expr::new(Node::Unknown(k))
    }

    /// `sin(self)`.
    pub fn sin(&self) -> Expr {
        Expr::unary(UnaryOp::Sin, self.clone())
    }
    /// `cos(self)`.
    pub fn cos(&self) -> Expr {
        Expr::unary(UnaryOp::Cos, self.clone())
    }
    /// `exp(self)`.
    pub fn exp(&self) -> Expr {
        Expr::unary(UnaryOp::Exp, self.clone())
    }
    /// `ln(self)`.
    pub fn ln(&self) -> Expr {
        Expr::unary(UnaryOp::Ln, self.clone())
    }
    /// `sqrt(self)`.
    pub fn sqrt(&self) -> Expr {
        Expr::unary(UnaryOp::Sqrt, self.clone())
    }
    /// `abs(self)`.
    pub fn abs(&self) -> Expr {
        Expr::unary(UnaryOp::Abs, self.clone())
    }
    /// `sign(self)`.
    pub fn sign(&self) -> Expr {
        Expr::unary(UnaryOp::Sign, self.clone())
    }
    /// `tanh(self)`.
    pub fn tanh(&self) -> Expr {
        Expr::unary(UnaryOp::Tanh, self.clone())
    }
    /// `atan(self)`.
    pub fn atan(&self) -> Expr {
        Expr::unary(UnaryOp::Atan, self.clone())
    }
    /// `self ^ e`.
    pub fn pow(&self, e: impl Into<Expr>) -> Expr {
        Expr::binary(BinaryOp::Pow, self.clone(), e.into())
    }
    /// `min(self, other)`.
    pub fn min(&self, other: impl Into<Expr>) -> Expr {
        Expr::binary(BinaryOp::Min, self.clone(), other.into())
    }
    /// `max(self, other)`.
    pub fn max(&self, other: impl Into<Expr>) -> Expr {
        Expr::binary(BinaryOp::Max, self.clone(), other.into())
    }
    /// `self` limited to `[lo, hi]`.
    pub fn clamp(&self, lo: impl Into<Expr>, hi: impl Into<Expr>) -> Expr {
        self.max(lo).min(hi)
    }

    /// Calls `f` on every node once, children before parents.
    pub fn visit(&self, f: &mut dyn FnMut(&Expr)) {
        // A leaf, or an operation on leaves, needs no stack (a leaf both operands share is
        // visited once).
        match self.node() {
            _ if self.is_leaf() => return f(self),
            Node::Unary(_, a) if a.is_leaf() => {
                f(a);
                return f(self);
            }
            Node::Binary(_, a, b) if a.is_leaf() && b.is_leaf() => {
                f(a);
                if !b.ptr_eq(a) {
                    f(b);
                }
                return f(self);
            }
            _ => {}
        }
        // Only nodes that can be reached twice are remembered: shared ones, and the
        // expressions of a system (every node of the system reaches them).
        let mut seen = rustc_hash::FxHashSet::default();
        // (node, whether its children are done, whether it is an expression of a system)
        // Room for a typical equation's walk, so that the stack rarely grows.
        let mut stack: Vec<(&Expr, bool, bool)> = Vec::with_capacity(32);
        stack.push((self, false, false));
        while let Some((e, done, in_system)) = stack.pop() {
            if done {
                f(e);
                continue;
            }
            if (in_system || e.is_shared()) && !seen.insert(e.id()) {
                continue;
            }
            stack.push((e, true, in_system));
            let system = matches!(e.node(), Node::Solve(..) | Node::Newton(..));
            let first = stack.len();
            e.for_each_child(|c| stack.push((c, false, system)));
            stack[first..].reverse();
        }
    }

    /// An estimate of the heap bytes the distinct nodes reachable from `roots` take (each
    /// node once, however many roots share it): the budget of the compiled-mode cache counts
    /// a mode's expressions by it. Nodes the model itself also holds are counted too, so it
    /// is an upper bound of what dropping the expressions frees.
    pub(crate) fn dag_bytes<'a>(roots: impl IntoIterator<Item = &'a Expr>) -> usize {
        // An `Arc`'s two counters, then the node.
        const NODE: usize = 2 * std::mem::size_of::<usize>() + std::mem::size_of::<Node>();
        const EXPR: usize = std::mem::size_of::<Expr>();
        // As in `visit`, only nodes that can be reached twice are remembered: shared ones and
        // a system's expressions (a node held once is reached through its one parent).
        let mut seen = rustc_hash::FxHashSet::default();
        let mut stack: Vec<(&Expr, bool)> = roots.into_iter().map(|e| (e, false)).collect();
        let mut bytes = 0;
        while let Some((e, in_system)) = stack.pop() {
            if (in_system || e.is_shared()) && !seen.insert(e.id()) {
                continue;
            }
            bytes += NODE
                + match e.node() {
                    Node::Select(_, cases) => cases.len() * EXPR,
                    Node::Solve(sys, _) => {
                        sys.rhs.len() * EXPR + sys.matrix.entries.len() * (EXPR + 16)
                    }
                    Node::Newton(sys, _) => {
                        (sys.residuals.len() + sys.start.len()) * EXPR
                            + sys.jacobian.len() * (EXPR + 16)
                    }
                    _ => 0,
                };
            let system = matches!(e.node(), Node::Solve(..) | Node::Newton(..));
            e.for_each_child(|c| stack.push((c, system)));
        }
        bytes
    }

    /// Whether the node has no children.
    fn is_leaf(&self) -> bool {
        matches!(
            self.node(),
            Node::Const(_)
                | Node::Time
                | Node::Param(_)
                | Node::Var(_)
                | Node::Der(_)
                | Node::Unknown(_)
                | Node::Invalid(_)
        )
    }

    /// The variables this expression reads (`Var` nodes), without duplicates, in first-seen order.
    pub fn vars(&self) -> Vec<VarId> {
        let mut out = Vec::new();
        self.visit(&mut |e| {
            if let Node::Var(v) = e.node() {
                if !out.contains(v) {
                    out.push(*v);
                }
            }
        });
        out
    }

    /// The variables whose derivative this expression reads (`Der` nodes).
    pub fn ders(&self) -> Vec<VarId> {
        let mut out = Vec::new();
        self.visit(&mut |e| {
            if let Node::Der(v) = e.node() {
                if !out.contains(v) {
                    out.push(*v);
                }
            }
        });
        out
    }

    /// Whether any node satisfies `pred`: a walk that stops at the first that does.
    pub fn depends_on(&self, pred: &dyn Fn(&Node) -> bool) -> bool {
        if self.is_leaf() {
            return pred(self.node());
        }
        // As in `visit`: shared nodes and a system's expressions are looked at once.
        let mut seen = rustc_hash::FxHashSet::default();
        let mut stack: Vec<(&Expr, bool)> = Vec::with_capacity(32);
        stack.push((self, false));
        while let Some((e, in_system)) = stack.pop() {
            if (in_system || e.is_shared()) && !seen.insert(e.id()) {
                continue;
            }
            if pred(e.node()) {
                return true;
            }
            let system = matches!(e.node(), Node::Solve(..) | Node::Newton(..));
            e.for_each_child(|c| stack.push((c, system)));
        }
        false
    }

    /// Whether the expression is free of variables, derivatives and time (parameters allowed).
    pub fn is_parametric(&self) -> bool {
        !self.depends_on(&|n| {
            matches!(
                n,
                Node::Var(_)
                    | Node::Der(_)
                    | Node::Time
                    | Node::Interp(_)
                    | Node::Solve(..)
                    | Node::Newton(..)
                    | Node::Unknown(_)
            )
        })
    }

    /// Rebuilds the expression bottom-up, replacing each leaf for which `f` returns a value.
    /// Shared sub-expressions stay shared.
    pub fn map_leaves(&self, f: &mut dyn FnMut(&Node) -> Option<Expr>) -> Expr {
        let mut leaf = |e: &Expr| f(e.node()).unwrap_or_else(|| e.clone());
        // An operation on leaves (most aliases, many equations' terms) needs no walk.
        match self.node() {
            _ if self.is_leaf() => return leaf(self),
            Node::Unary(op, a) if a.is_leaf() => {
                let ma = leaf(a);
                return if ma.ptr_eq(a) {
                    self.clone()
                } else {
                    Expr::unary(*op, ma)
                };
            }
            Node::Binary(op, a, b) if a.is_leaf() && b.is_leaf() => {
                // A leaf both operands share is mapped once, as a walk maps a shared node.
                let ma = leaf(a);
                let mb = if b.ptr_eq(a) { ma.clone() } else { leaf(b) };
                return if ma.ptr_eq(a) && mb.ptr_eq(b) {
                    self.clone()
                } else {
                    Expr::binary(*op, ma, mb)
                };
            }
            _ => {}
        }
        let mut map = MapLeaves {
            f,
            memo: Memo::new(),
            systems: HashMap::default(),
            loops: HashMap::default(),
        };
        Walker::new().value(&mut map, self)
    }
}

/// Rebuilds an expression with leaves replaced by `f`, each node that can be reached again
/// (and each system) mapped once.
struct MapLeaves<'f> {
    f: &'f mut dyn FnMut(&Node) -> Option<Expr>,
    memo: Memo<Expr>,
    systems: HashMap<usize, Arc<LinearSystem>>,
    loops: HashMap<usize, Arc<NonlinearSystem>>,
}

impl<'a> PostOrder<'a> for MapLeaves<'_> {
    type Value = Expr;
    type Error = Infallible;

    fn enter(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<Expr>, Infallible> {
        if let Some(done) = self.memo.recall(e, remember) {
            return Ok(Some(done));
        }
        let mapped = match e.node() {
            Node::Solve(sys, _) => self.systems.contains_key(&(Arc::as_ptr(sys) as usize)),
            Node::Newton(sys, _) => self.loops.contains_key(&(Arc::as_ptr(sys) as usize)),
            _ => false,
        };
        if !mapped {
            all_children(e, children);
        }
        Ok(None)
    }

    fn exit(&mut self, e: &'a Expr, remember: bool, kids: &mut [Expr]) -> Result<Expr, Infallible> {
        let out = match e.node() {
            Node::Const(_)
            | Node::Time
            | Node::Param(_)
            | Node::Var(_)
            | Node::Der(_)
            | Node::Unknown(_)
            | Node::Invalid(_) => (self.f)(e.node()).unwrap_or_else(|| e.clone()),
            Node::Unary(op, a) => {
                if kids[0].ptr_eq(a) {
                    e.clone()
                } else {
                    Expr::unary(*op, kids[0].clone())
                }
            }
            Node::Binary(op, a, b) => {
                if kids[0].ptr_eq(a) && kids[1].ptr_eq(b) {
                    e.clone()
                } else {
                    Expr::binary(*op, kids[0].clone(), kids[1].clone())
                }
            }
            Node::Select(d, cases) => {
                if kids.iter().zip(cases).all(|(k, c)| k.ptr_eq(c)) {
                    e.clone()
                } else {
                    Expr::select(*d, kids.to_vec())
                }
            }
            Node::Interp(i) => {
                if kids[0].ptr_eq(&i.arg) {
                    e.clone()
                } else {
                    Expr::interp_node(i.table.clone(), kids[0].clone(), i.segment, i.slope)
                }
            }
            Node::Solve(sys, index) => {
                let key = Arc::as_ptr(sys) as usize;
                let mapped = match self.systems.get(&key) {
                    Some(done) => done.clone(),
                    None => {
                        let done = mapped_system(sys, kids);
                        self.systems.insert(key, done.clone());
                        done
                    }
                };
                if Arc::ptr_eq(&mapped, sys) {
                    e.clone()
                } else {
                    Expr::solve(mapped, *index)
                }
            }
            Node::Newton(sys, index) => {
                let key = Arc::as_ptr(sys) as usize;
                let mapped = match self.loops.get(&key) {
                    Some(done) => done.clone(),
                    None => {
                        let done = mapped_loop(sys, kids);
                        self.loops.insert(key, done.clone());
                        done
                    }
                };
                if Arc::ptr_eq(&mapped, sys) {
                    e.clone()
                } else {
                    Expr::newton(mapped, *index)
                }
            }
        };
        Ok(self.memo.keep(e, remember, out))
    }
}

/// `sys` with its matrix entries and right-hand side replaced by `kids` (in
/// [`Expr::for_each_child`] order): `sys` itself if none changed, its matrix if only the
/// right-hand side did.
fn mapped_system(sys: &Arc<LinearSystem>, kids: &[Expr]) -> Arc<LinearSystem> {
    let (entries, rhs) = kids.split_at(sys.matrix.entries.len());
    let same_matrix = entries
        .iter()
        .zip(&sys.matrix.entries)
        .all(|(a, b)| a.ptr_eq(&b.2));
    let same_rhs = rhs.iter().zip(&sys.rhs).all(|(a, b)| a.ptr_eq(b));
    if same_matrix && same_rhs {
        return sys.clone();
    }
    let matrix = if same_matrix {
        sys.matrix.clone()
    } else {
        Arc::new(SparseMatrix {
            label: sys.matrix.label.clone(),
            n: sys.matrix.n,
            entries: sys
                .matrix
                .entries
                .iter()
                .zip(entries)
                .map(|((r, c, _), v)| (*r, *c, v.clone()))
                .collect(),
        })
    };
    Arc::new(LinearSystem {
        matrix,
        rhs: rhs.to_vec(),
    })
}

/// `sys` with its residuals, Jacobian entries and starts replaced by `kids` (in
/// [`Expr::for_each_child`] order): `sys` itself if none changed.
fn mapped_loop(sys: &Arc<NonlinearSystem>, kids: &[Expr]) -> Arc<NonlinearSystem> {
    let old = sys
        .residuals
        .iter()
        .chain(sys.jacobian.iter().map(|(_, _, e)| e))
        .chain(&sys.start);
    if kids.iter().zip(old).all(|(k, c)| k.ptr_eq(c)) {
        return sys.clone();
    }
    let (residuals, rest) = kids.split_at(sys.residuals.len());
    let (jacobian, start) = rest.split_at(sys.jacobian.len());
    Arc::new(NonlinearSystem {
        label: sys.label.clone(),
        residuals: residuals.to_vec(),
        jacobian: sys
            .jacobian
            .iter()
            .zip(jacobian)
            .map(|((r, c, _), v)| (*r, *c, v.clone()))
            .collect(),
        start: start.to_vec(),
    })
}

impl Expr {
    /// Calls `f` on each direct child of this node (for a `Solve`, every matrix and
    /// right-hand-side entry; for a `Newton`, every residual, Jacobian entry and start),
    /// without collecting them.
    pub fn for_each_child<'a>(&'a self, mut f: impl FnMut(&'a Expr)) {
        match self.node() {
            Node::Const(_)
            | Node::Time
            | Node::Param(_)
            | Node::Var(_)
            | Node::Der(_)
            | Node::Unknown(_)
            | Node::Invalid(_) => {}
            Node::Unary(_, a) => f(a),
            Node::Binary(_, a, b) => {
                f(a);
                f(b);
            }
            Node::Select(_, cases) => cases.iter().for_each(f),
            Node::Interp(i) => f(&i.arg),
            Node::Newton(sys, _) => {
                sys.residuals.iter().for_each(&mut f);
                sys.jacobian.iter().for_each(|(_, _, e)| f(e));
                sys.start.iter().for_each(f);
            }
            Node::Solve(sys, _) => {
                sys.matrix.entries.iter().for_each(|(_, _, e)| f(e));
                sys.rhs.iter().for_each(f);
            }
        }
    }
}

impl From<f64> for Expr {
    fn from(v: f64) -> Expr {
        Expr::c(v)
    }
}

impl From<&Expr> for Expr {
    fn from(e: &Expr) -> Expr {
        e.clone()
    }
}

impl ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::unary(UnaryOp::Neg, self)
    }
}

impl ops::Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::unary(UnaryOp::Neg, self.clone())
    }
}

macro_rules! binop {
    ($trait:ident, $method:ident, $op:expr) => {
        impl<R: Into<Expr>> ops::$trait<R> for Expr {
            type Output = Expr;
            fn $method(self, rhs: R) -> Expr {
                Expr::binary($op, self, rhs.into())
            }
        }
        impl<R: Into<Expr>> ops::$trait<R> for &Expr {
            type Output = Expr;
            fn $method(self, rhs: R) -> Expr {
                Expr::binary($op, self.clone(), rhs.into())
            }
        }
        impl ops::$trait<Expr> for f64 {
            type Output = Expr;
            fn $method(self, rhs: Expr) -> Expr {
                Expr::binary($op, Expr::c(self), rhs)
            }
        }
        impl ops::$trait<&Expr> for f64 {
            type Output = Expr;
            fn $method(self, rhs: &Expr) -> Expr {
                Expr::binary($op, Expr::c(self), rhs.clone())
            }
        }
    };
}

binop!(Add, add, BinaryOp::Add);
binop!(Sub, sub, BinaryOp::Sub);
binop!(Mul, mul, BinaryOp::Mul);
binop!(Div, div, BinaryOp::Div);

/// Names the leaves of an expression when it is printed.
pub trait Names {
    /// The hierarchical name of a variable.
    fn var_name(&self, v: VarId) -> String;
    /// The hierarchical name of a parameter.
    fn param_name(&self, p: ParamId) -> String;
    /// The hierarchical name of a discrete variable.
    fn discrete_name(&self, d: DiscreteId) -> String;
}

/// Prints leaves by their numeric ids (for debugging without a model).
pub struct RawNames;

impl Names for RawNames {
    fn var_name(&self, v: VarId) -> String {
        format!("v{}", v.0)
    }
    fn param_name(&self, p: ParamId) -> String {
        format!("p{}", p.0)
    }
    fn discrete_name(&self, d: DiscreteId) -> String {
        format!("d{}", d.0)
    }
}

/// An expression bound to a naming scheme, for `Display`.
pub struct Printed<'a> {
    expr: &'a Expr,
    names: &'a dyn Names,
}

impl Expr {
    /// Displays the expression with hierarchical names.
    pub fn display<'a>(&'a self, names: &'a dyn Names) -> Printed<'a> {
        Printed { expr: self, names }
    }
}

impl fmt::Debug for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.display(&RawNames))
    }
}

fn precedence(e: &Expr) -> u8 {
    match e.node() {
        Node::Binary(BinaryOp::Add | BinaryOp::Sub, ..) => 1,
        Node::Binary(BinaryOp::Mul | BinaryOp::Div, ..) => 2,
        Node::Unary(UnaryOp::Neg, _) => 3,
        Node::Binary(BinaryOp::Pow, ..) => 4,
        Node::Const(c) if *c < 0.0 => 3,
        _ => 5,
    }
}

/// Formats a number compactly and exactly enough to read back (shortest round-trip form).
pub fn format_number(c: f64) -> String {
    if c.fract() == 0.0 && c.abs() < 1e15 {
        format!("{}", c as i64)
    } else {
        format!("{c}")
    }
}

/// A piece of a printed expression still to write.
enum Piece<'a> {
    /// An expression, in parentheses if it binds less tightly than the precedence given.
    Expr(&'a Expr, u8),
    Text(&'static str),
}

impl fmt::Display for Printed<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = self.names;
        // Pieces in reverse order of writing: however deep the expression, no recursion.
        let mut pending = vec![Piece::Expr(self.expr, 0)];
        while let Some(piece) = pending.pop() {
            let (e, min_prec) = match piece {
                Piece::Text(t) => {
                    f.write_str(t)?;
                    continue;
                }
                Piece::Expr(e, min_prec) => (e, min_prec),
            };
            if precedence(e) < min_prec {
                f.write_str("(")?;
                pending.push(Piece::Text(")"));
            }
            match e.node() {
                Node::Const(c) => write!(f, "{}", format_number(*c))?,
                Node::Time => write!(f, "time")?,
                Node::Param(p) => write!(f, "{}", names.param_name(*p))?,
                Node::Var(v) => write!(f, "{}", names.var_name(*v))?,
                Node::Der(v) => write!(f, "der({})", names.var_name(*v))?,
                Node::Unary(UnaryOp::Neg, a) => {
                    f.write_str("-")?;
                    pending.push(Piece::Expr(a, 4));
                }
                Node::Unary(op, a) => {
                    write!(f, "{}(", op.name())?;
                    pending.extend([Piece::Text(")"), Piece::Expr(a, 0)]);
                }
                Node::Binary(op @ (BinaryOp::Min | BinaryOp::Max), a, b) => {
                    let name = if *op == BinaryOp::Min { "min" } else { "max" };
                    write!(f, "{name}(")?;
                    pending.extend([
                        Piece::Text(")"),
                        Piece::Expr(b, 0),
                        Piece::Text(", "),
                        Piece::Expr(a, 0),
                    ]);
                }
                Node::Binary(op, a, b) => {
                    let (sym, p) = match op {
                        BinaryOp::Add => (" + ", 1),
                        BinaryOp::Sub => (" - ", 1),
                        BinaryOp::Mul => ("*", 2),
                        BinaryOp::Div => ("/", 2),
                        _ => ("^", 4),
                    };
                    // Right operands of non-associative operators need parentheses at equal
                    // precedence.
                    let right_min = if matches!(op, BinaryOp::Sub | BinaryOp::Div | BinaryOp::Pow) {
                        p + 1
                    } else {
                        p
                    };
                    pending.extend([
                        Piece::Expr(b, right_min),
                        Piece::Text(sym),
                        Piece::Expr(a, p),
                    ]);
                }
                Node::Select(d, cases) => {
                    write!(f, "select({}", names.discrete_name(*d))?;
                    pending.push(Piece::Text(")"));
                    for c in cases.iter().rev() {
                        pending.extend([Piece::Expr(c, 0), Piece::Text(", ")]);
                    }
                }
                Node::Interp(i) => {
                    let what = if i.slope { "slope" } else { "table" };
                    write!(f, "{what}[{}](", i.table.name)?;
                    pending.extend([Piece::Text(")"), Piece::Expr(&i.arg, 0)]);
                }
                Node::Solve(sys, index) => write!(f, "solve{}[{index}]", sys.matrix.n)?,
                Node::Newton(sys, index) => write!(f, "newton{}[{index}]", sys.n())?,
                Node::Unknown(k) => write!(f, "z{k}")?,
                Node::Invalid(why) => write!(f, "<invalid: {why}>")?,
            }
        }
        Ok(())
    }
}

/// Frees a chain of nodes without recursion: a node this is the last holder of gives its
/// children to a list that is freed in a loop, so however deep the expression, each drop
/// frees one node.
impl Drop for Expr {
    fn drop(&mut self) {
        if self.is_leaf() || Arc::strong_count(&self.0) != 1 {
            return;
        }
        let Some(node) = Arc::get_mut(&mut self.0) else {
            return;
        };
        let mut pending = Vec::new();
        take_children(node, &mut pending);
        while let Some(mut e) = pending.pop() {
            if let Some(node) = Arc::get_mut(&mut e.0) {
                take_children(node, &mut pending);
            }
        }
    }
}

/// Moves the children of `node` onto `pending`, leaving a constant in its place.
fn take_children(node: &mut Node, pending: &mut Vec<Expr>) {
    match std::mem::replace(node, Node::Const(0.0)) {
        Node::Const(_)
        | Node::Time
        | Node::Param(_)
        | Node::Var(_)
        | Node::Der(_)
        | Node::Unknown(_)
        | Node::Invalid(_) => {}
        Node::Unary(_, a) => pending.push(a),
        Node::Binary(_, a, b) => pending.extend([a, b]),
        Node::Select(_, cases) => pending.extend(cases),
        Node::Interp(i) => pending.push(i.arg),
        Node::Solve(sys, _) => {
            if let Some(sys) = Arc::into_inner(sys) {
                pending.extend(sys.rhs);
                if let Some(matrix) = Arc::into_inner(sys.matrix) {
                    pending.extend(matrix.entries.into_iter().map(|(_, _, e)| e));
                }
            }
        }
        Node::Newton(sys, _) => {
            if let Some(sys) = Arc::into_inner(sys) {
                pending.extend(sys.residuals);
                pending.extend(sys.jacobian.into_iter().map(|(_, _, e)| e));
                pending.extend(sys.start);
            }
        }
    }
}

/// The time derivative of an expression, by the chain rule:
/// `d/dt e = Σ ∂e/∂v · der(v) + ∂e/∂t`.
pub fn der(e: &Expr) -> Expr {
    crate::compile::diff::time_derivative(e)
}
