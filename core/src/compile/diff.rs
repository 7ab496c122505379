//! Symbolic differentiation of expressions, with respect to a variable, a derivative or time.

use rustc_hash::FxHashMap as HashMap;
use std::convert::Infallible;
use std::sync::Arc;

use crate::model::expr::{
    BinaryOp, Expr, LinearSystem, Node, NonlinearSystem, SparseMatrix, UnaryOp,
};
use crate::model::ids::VarId;
use crate::model::walk::{all_children, Memo, PostOrder, Walker};

/// What to differentiate with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrt {
    /// A variable `v` (its derivative `der(v)` counts as independent).
    Var(VarId),
    /// The derivative `der(v)` of a variable.
    Der(VarId),
    /// Time, treating variables as constants (for tools and tests, through
    /// `inspect`; the compiler differentiates in time with [`time_derivative`]).
    #[cfg_attr(not(feature = "inspect"), allow(dead_code))]
    Time,
}

/// `∂e/∂wrt`, simplified, sharing sub-expressions.
pub fn diff(e: &Expr, wrt: Wrt) -> Expr {
    diff_all(std::slice::from_ref(e), wrt).remove(0)
}

/// The sparse Jacobian `∂rows/∂unknowns`: its structurally non-zero entries as
/// `(row, column)` in column-major order, and their expressions. Each column differentiates
/// only the rows that read its unknown, so a large sparse system costs what its pattern costs.
pub fn jacobian(rows: &[Expr], unknowns: &[VarId]) -> (Vec<(usize, usize)>, Vec<Expr>) {
    let column: HashMap<VarId, usize> = unknowns.iter().enumerate().map(|(j, v)| (*v, j)).collect();
    let mut readers: Vec<Vec<usize>> = vec![Vec::new(); unknowns.len()];
    for (i, row) in rows.iter().enumerate() {
        for v in row.vars() {
            if let Some(&j) = column.get(&v) {
                readers[j].push(i);
            }
        }
    }
    let mut pattern = Vec::new();
    let mut entries = Vec::new();
    for (j, &y) in unknowns.iter().enumerate() {
        let read: Vec<Expr> = readers[j].iter().map(|&i| rows[i].clone()).collect();
        for (&i, e) in readers[j].iter().zip(diff_all(&read, Wrt::Var(y))) {
            if !e.is_const(0.0) {
                pattern.push((i, j));
                entries.push(e);
            }
        }
    }
    (pattern, entries)
}

/// `∂e/∂wrt` for several expressions in one pass: sub-expressions they share are
/// differentiated once.
pub fn diff_all(es: &[Expr], wrt: Wrt) -> Vec<Expr> {
    let leaf = |n: &Node| -> Option<Expr> {
        let hit = match (n, wrt) {
            (Node::Var(u), Wrt::Var(v)) => *u == v,
            (Node::Der(u), Wrt::Der(v)) => *u == v,
            (Node::Time, Wrt::Time) => true,
            _ => false,
        };
        hit.then(Expr::one)
    };
    let mut d = Differentiator::new(&leaf);
    let mut walker = Walker::new();
    es.iter().map(|e| walker.value(&mut d, e)).collect()
}

/// The total time derivative `de/dt = ∂e/∂t + Σ ∂e/∂v · der(v)`.
///
/// `e` must not contain derivatives: a second derivative cannot be stated, and yields an
/// invalid node that is reported when the equation is registered.
pub fn time_derivative(e: &Expr) -> Expr {
    let leaf = |n: &Node| -> Option<Expr> {
        match n {
            Node::Time => Some(Expr::one()),
            Node::Var(v) => Some(Expr::der_of(*v)),
            Node::Der(_) => Some(Expr::invalid(
                "the time derivative of an expression that contains der() (second derivatives are not supported)",
            )),
            _ => None,
        }
    };
    Walker::new().value(&mut Differentiator::new(&leaf), e)
}

/// Forward differentiation over the DAG with memoisation, for a given leaf rule.
struct Differentiator<'a> {
    leaf: &'a dyn Fn(&Node) -> Option<Expr>,
    memo: Memo<Expr>,
    systems: HashMap<usize, Option<Arc<LinearSystem>>>,
    loops: HashMap<usize, Option<Arc<LinearSystem>>>,
}

impl<'e> PostOrder<'e> for Differentiator<'_> {
    type Value = Expr;
    type Error = Infallible;

    fn enter(
        &mut self,
        e: &'e Expr,
        remember: bool,
        children: &mut Vec<&'e Expr>,
    ) -> Result<Option<Expr>, Infallible> {
        if let Some(d) = self.memo.recall(e, remember) {
            return Ok(Some(d));
        }
        match e.node() {
            // A system is differentiated once, for all of its nodes.
            Node::Solve(sys, _) if !self.systems.contains_key(&key(sys)) => {
                children.extend(&sys.rhs);
                children.extend(sys.matrix.entries.iter().map(|(_, _, a)| a));
            }
            Node::Newton(sys, _) if !self.loops.contains_key(&key(sys)) => {
                children.extend(&sys.residuals);
            }
            Node::Solve(..) | Node::Newton(..) => {}
            Node::Interp(i) if i.slope => {}
            _ => all_children(e, children),
        }
        Ok(None)
    }

    fn exit(&mut self, e: &'e Expr, remember: bool, kids: &mut [Expr]) -> Result<Expr, Infallible> {
        let d = self.node(e, kids);
        Ok(self.memo.keep(e, remember, d))
    }
}

fn key<T>(sys: &Arc<T>) -> usize {
    Arc::as_ptr(sys) as usize
}

impl<'a> Differentiator<'a> {
    fn new(leaf: &'a dyn Fn(&Node) -> Option<Expr>) -> Self {
        Differentiator {
            leaf,
            memo: Memo::new(),
            systems: HashMap::default(),
            loops: HashMap::default(),
        }
    }

    /// The derivative of `e` from its children's (in the order `enter` pushed them).
    fn node(&mut self, e: &Expr, kids: &[Expr]) -> Expr {
        let zero = Expr::zero;
        match e.node() {
            Node::Const(_) | Node::Param(_) => zero(),
            Node::Time | Node::Var(_) | Node::Der(_) => (self.leaf)(e.node()).unwrap_or_else(zero),
            Node::Invalid(_) => e.clone(),
            // Inside a loop's residuals its unknowns are held fixed (see `loop_system`).
            Node::Unknown(_) => zero(),
            Node::Newton(sys, index) => match self.loop_system(sys, kids) {
                Some(dsys) => Expr::solve(dsys, *index),
                None => zero(),
            },
            Node::Unary(op, a) => {
                let da = &kids[0];
                if da.is_const(0.0) {
                    return zero();
                }
                match op {
                    UnaryOp::Neg => -da,
                    UnaryOp::Sin => a.cos() * da,
                    UnaryOp::Cos => -(a.sin() * da),
                    UnaryOp::Exp => e * da,
                    UnaryOp::Ln => da / a,
                    UnaryOp::Sqrt => da / (2.0 * e),
                    UnaryOp::Abs => a.sign() * da,
                    UnaryOp::Sign => zero(),
                    UnaryOp::Tanh => (1.0 - e * e) * da,
                    UnaryOp::Atan => da / (1.0 + a * a),
                }
            }
            Node::Binary(op, a, b) => {
                let (da, db) = (&kids[0], &kids[1]);
                let (za, zb) = (da.is_const(0.0), db.is_const(0.0));
                if za && zb {
                    return zero();
                }
                match op {
                    BinaryOp::Add => da + db,
                    BinaryOp::Sub => da - db,
                    BinaryOp::Mul => da * b + a * db,
                    BinaryOp::Div => da / b - e * db / b,
                    BinaryOp::Pow => {
                        if zb {
                            b * a.pow(b - 1.0) * da
                        } else {
                            e * (db * a.ln() + b * da / a)
                        }
                    }
                    BinaryOp::Min | BinaryOp::Max => {
                        // ½(a' + b') ∓ ½ sign(a − b)(a' − b'): picks the active branch.
                        let mean = 0.5 * (da + db);
                        let half = 0.5 * ((a - b).sign() * (da - db));
                        if *op == BinaryOp::Min {
                            mean - half
                        } else {
                            mean + half
                        }
                    }
                }
            }
            Node::Select(d, _) => Expr::select(*d, kids.to_vec()),
            Node::Interp(i) => {
                if i.slope {
                    return zero();
                }
                let darg = &kids[0];
                if darg.is_const(0.0) {
                    return zero();
                }
                Expr::interp_slope(i.table.clone(), i.arg.clone(), i.segment) * darg
            }
            Node::Solve(sys, index) => match self.system(sys, kids) {
                Some(dsys) => Expr::solve(dsys, *index),
                None => zero(),
            },
        }
    }

    /// The linear system whose solution is `dz` for the nonlinear loop `F(z, ·) = 0`: by
    /// the implicit function theorem `J·dz = −∂F`, `∂F` (`partials`, unless done before)
    /// holding the unknowns fixed and `J` at the solution. `None` if `dz = 0`.
    fn loop_system(
        &mut self,
        sys: &Arc<NonlinearSystem>,
        partials: &[Expr],
    ) -> Option<Arc<LinearSystem>> {
        if let Some(done) = self.loops.get(&key(sys)) {
            return done.clone();
        }
        let out = if partials.iter().all(|d| d.is_const(0.0)) {
            None
        } else {
            let at_solution = |e: &Expr| {
                e.map_leaves(&mut |n| match n {
                    Node::Unknown(k) => Some(Expr::newton(sys.clone(), *k)),
                    _ => None,
                })
            };
            Some(Arc::new(LinearSystem {
                matrix: Arc::new(SparseMatrix {
                    label: sys.label.clone(),
                    n: sys.n(),
                    entries: sys
                        .jacobian
                        .iter()
                        .map(|(r, c, a)| (*r, *c, at_solution(a)))
                        .collect(),
                }),
                rhs: partials.iter().map(|d| -at_solution(d)).collect(),
            }))
        };
        self.loops.insert(key(sys), out.clone());
        out
    }

    /// The system whose solution is `dz` for `A z = b`: `A dz = db − dA z` (same matrix,
    /// so the factorisation is shared), from `kids`, the derivatives of `b` then of the
    /// entries of `A` (unless done before). `None` if `dz = 0`.
    fn system(&mut self, sys: &Arc<LinearSystem>, kids: &[Expr]) -> Option<Arc<LinearSystem>> {
        if let Some(done) = self.systems.get(&key(sys)) {
            return done.clone();
        }
        let (db, da) = kids.split_at(sys.rhs.len());
        let mut rhs = db.to_vec();
        for ((r, c, _), da) in sys.matrix.entries.iter().zip(da) {
            if !da.is_const(0.0) {
                rhs[*r] = &rhs[*r] - da * Expr::solve(sys.clone(), *c);
            }
        }
        let out = if rhs.iter().all(|b| b.is_const(0.0)) {
            None
        } else {
            Some(Arc::new(LinearSystem {
                matrix: sys.matrix.clone(),
                rhs,
            }))
        };
        self.systems.insert(key(sys), out.clone());
        out
    }
}
