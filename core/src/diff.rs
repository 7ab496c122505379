//! Symbolic differentiation of expressions, with respect to a variable, a derivative or time.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::expr::{BinaryOp, Expr, LinearSystem, Node, NonlinearSystem, SparseMatrix, UnaryOp};
use crate::ids::VarId;

/// What to differentiate with respect to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrt {
    /// A variable `v` (its derivative `der(v)` counts as independent).
    Var(VarId),
    /// The derivative `der(v)` of a variable.
    Der(VarId),
    /// Time, treating variables as constants.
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
    es.iter().map(|e| d.run(e)).collect()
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
    Differentiator::new(&leaf).run(e)
}

/// Forward differentiation over the DAG with memoisation, for a given leaf rule.
struct Differentiator<'a> {
    leaf: &'a dyn Fn(&Node) -> Option<Expr>,
    memo: HashMap<usize, Expr>,
    systems: HashMap<usize, Option<Arc<LinearSystem>>>,
    loops: HashMap<usize, Option<Arc<LinearSystem>>>,
}

impl<'a> Differentiator<'a> {
    fn new(leaf: &'a dyn Fn(&Node) -> Option<Expr>) -> Self {
        Differentiator {
            leaf,
            memo: HashMap::default(),
            systems: HashMap::default(),
            loops: HashMap::default(),
        }
    }

    fn run(&mut self, e: &Expr) -> Expr {
        // A node held once is reached once; only shared ones are remembered.
        if !e.is_shared() {
            return self.node(e);
        }
        if let Some(d) = self.memo.get(&e.id()) {
            return d.clone();
        }
        let d = self.node(e);
        self.memo.insert(e.id(), d.clone());
        d
    }

    fn node(&mut self, e: &Expr) -> Expr {
        let zero = Expr::zero;
        match e.node() {
            Node::Const(_) | Node::Param(_) => zero(),
            Node::Time | Node::Var(_) | Node::Der(_) => (self.leaf)(e.node()).unwrap_or_else(zero),
            Node::Invalid(_) => e.clone(),
            // Inside a loop's residuals its unknowns are held fixed (see `loop_system`).
            Node::Unknown(_) => zero(),
            Node::Newton(sys, index) => match self.loop_system(sys) {
                Some(dsys) => Expr::solve(dsys, *index),
                None => zero(),
            },
            Node::Unary(op, a) => {
                let da = self.run(a);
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
                }
            }
            Node::Binary(op, a, b) => {
                let da = self.run(a);
                let db = self.run(b);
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
                        let mean = 0.5 * (&da + &db);
                        let half = 0.5 * ((a - b).sign() * (da - db));
                        if *op == BinaryOp::Min {
                            mean - half
                        } else {
                            mean + half
                        }
                    }
                }
            }
            Node::Select(d, cases) => {
                let ds: Vec<Expr> = cases.iter().map(|c| self.run(c)).collect();
                Expr::select(*d, ds)
            }
            Node::Interp(i) => {
                if i.slope {
                    return zero();
                }
                let darg = self.run(&i.arg);
                if darg.is_const(0.0) {
                    return zero();
                }
                Expr::interp_slope(i.table.clone(), i.arg.clone(), i.segment) * darg
            }
            Node::Solve(sys, index) => match self.system(sys) {
                Some(dsys) => Expr::solve(dsys, *index),
                None => zero(),
            },
        }
    }

    /// The linear system whose solution is `dz` for the nonlinear loop `F(z, ·) = 0`: by
    /// the implicit function theorem `J·dz = −∂F`, `∂F` holding the unknowns fixed and `J`
    /// at the solution. `None` if `dz = 0`.
    fn loop_system(&mut self, sys: &Arc<NonlinearSystem>) -> Option<Arc<LinearSystem>> {
        let key = Arc::as_ptr(sys) as usize;
        if let Some(done) = self.loops.get(&key) {
            return done.clone();
        }
        let partials: Vec<Expr> = sys.residuals.iter().map(|r| self.run(r)).collect();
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
        self.loops.insert(key, out.clone());
        out
    }

    /// The system whose solution is `dz` for `A z = b`: `A dz = db − dA z`
    /// (same matrix, so the factorisation is shared). `None` if `dz = 0`.
    fn system(&mut self, sys: &Arc<LinearSystem>) -> Option<Arc<LinearSystem>> {
        let key = Arc::as_ptr(sys) as usize;
        if let Some(done) = self.systems.get(&key) {
            return done.clone();
        }
        let mut rhs: Vec<Expr> = sys.rhs.iter().map(|b| self.run(b)).collect();
        for (r, c, a) in &sys.matrix.entries {
            let da = self.run(a);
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
        self.systems.insert(key, out.clone());
        out
    }
}
