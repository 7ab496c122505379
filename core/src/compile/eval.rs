//! Reference evaluation of an expression by walking the DAG (memoised). Slower than a
//! [`crate::compile::tape::Tape`]; used to check tapes and for one-off evaluations (a coefficient at
//! the parameters' values, when a mode is compiled).

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::compile::linalg::Lu;
use crate::compile::tape::{EvalError, InputLayout, TapeArgs};
use crate::model::expr::{Expr, Node};
use crate::model::walk::{all_children, PostOrder, Walker};

/// The value of a parametric expression (one of parameters and constants, modes resolved)
/// at the parameter values `p`; `None` if it reads anything else or cannot be evaluated.
pub fn parametric_value(e: &Expr, p: &[f64]) -> Option<f64> {
    if !e.is_parametric() {
        return None;
    }
    let args = TapeArgs {
        t: 0.0,
        x: &[],
        dx: &[],
        p,
        d: &[],
    };
    eval(e, &InputLayout::default(), &args).ok()
}

/// Evaluates `e` with the inputs of `args` read through `layout`.
pub fn eval(e: &Expr, layout: &InputLayout, args: &TapeArgs) -> Result<f64, EvalError> {
    let mut walk = TreeWalk {
        layout,
        a: args,
        memo: HashMap::default(),
        solved: HashMap::default(),
    };
    Walker::new().run(&mut walk, e)
}

/// The values of the nodes met so far (every node is remembered), and of the systems solved.
struct TreeWalk<'l> {
    layout: &'l InputLayout,
    a: &'l TapeArgs<'l>,
    memo: HashMap<usize, f64>,
    solved: HashMap<usize, Vec<f64>>,
}

impl TreeWalk<'_> {
    fn read(values: &[f64], k: usize, what: &'static str) -> Result<f64, EvalError> {
        values.get(k).copied().ok_or(EvalError::ShortInput {
            label: "an expression".into(),
            what,
            needed: k + 1,
            given: values.len(),
        })
    }

    fn discrete(&self, k: usize) -> Result<usize, EvalError> {
        self.a
            .d
            .get(k)
            .map(|&v| v as usize)
            .ok_or(EvalError::ShortInput {
                label: "an expression".into(),
                what: "discrete values",
                needed: k + 1,
                given: self.a.d.len(),
            })
    }

    /// The value of a leaf, or of a node whose value needs no children evaluated first;
    /// `None` otherwise.
    fn leaf(&self, e: &Expr) -> Result<Option<f64>, EvalError> {
        let (layout, a) = (self.layout, self.a);
        Ok(Some(match e.node() {
            Node::Const(c) => *c,
            Node::Invalid(_) | Node::Unknown(_) => f64::NAN,
            // A nonlinear loop is solved by the program the tapes use, so that both agree.
            Node::Newton(..) => {
                let tape =
                    crate::compile::tape::Tape::compile(std::slice::from_ref(e), layout, "a loop")
                        .map_err(|u| EvalError::Singular {
                            label: u.to_string(),
                        })?;
                let mut ws = tape.workspace();
                tape.eval(a, &mut ws)?;
                tape.output(&ws, 0)
            }
            Node::Time => a.t,
            Node::Param(p) => Self::read(a.p, p.index(), "parameters")?,
            Node::Var(v) => match layout.vars.get(v) {
                Some(&k) => Self::read(a.x, k as usize, "inputs")?,
                None => f64::NAN,
            },
            Node::Der(v) => match layout.ders.get(v) {
                Some(&k) => Self::read(a.dx, k as usize, "derivative inputs")?,
                None => f64::NAN,
            },
            Node::Solve(sys, index) => match self.solved.get(&(Arc::as_ptr(sys) as usize)) {
                Some(z) => z[*index],
                None => return Ok(None),
            },
            Node::Unary(..) | Node::Binary(..) | Node::Select(..) | Node::Interp(..) => {
                return Ok(None)
            }
        }))
    }
}

impl<'a> PostOrder<'a> for TreeWalk<'_> {
    type Value = f64;
    type Error = EvalError;

    fn enter(
        &mut self,
        e: &'a Expr,
        _: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<f64>, EvalError> {
        if let Some(v) = self.memo.get(&e.id()) {
            return Ok(Some(*v));
        }
        if let Some(v) = self.leaf(e)? {
            self.memo.insert(e.id(), v);
            return Ok(Some(v));
        }
        match e.node() {
            // Only the case selected is evaluated.
            Node::Select(d, cases) => {
                let k = self.discrete(d.index())?.min(cases.len().saturating_sub(1));
                children.push(&cases[k]);
            }
            Node::Solve(sys, _) => {
                children.extend(sys.matrix.entries.iter().map(|(_, _, v)| v));
                children.extend(&sys.rhs);
            }
            _ => all_children(e, children),
        }
        Ok(None)
    }

    fn exit(&mut self, e: &'a Expr, _: bool, kids: &mut [f64]) -> Result<f64, EvalError> {
        let v = match e.node() {
            Node::Unary(op, _) => op.apply(kids[0]),
            Node::Binary(op, _, _) => op.apply(kids[0], kids[1]),
            Node::Select(..) => kids[0],
            Node::Interp(i) => {
                let x = kids[0];
                let s = match i.segment {
                    Some(d) => self.discrete(d.index())?,
                    None => i.table.segment_of(x),
                };
                if i.slope {
                    i.table.slope_on(s)
                } else {
                    i.table.value_on(s, x)
                }
            }
            Node::Solve(sys, index) => {
                let n = sys.matrix.n;
                // The factorisation the tape uses, so that both agree to the bit.
                let pattern: Vec<(usize, usize)> = sys
                    .matrix
                    .entries
                    .iter()
                    .map(|(r, c, _)| (*r, *c))
                    .collect();
                let mut lu = Lu::new(n, &pattern);
                let (values, rhs) = kids.split_at(sys.matrix.entries.len());
                for ((r, c, _), &v) in sys.matrix.entries.iter().zip(values) {
                    lu.set(*r, *c, v);
                }
                let mut b = rhs.to_vec();
                let singular = || EvalError::Singular {
                    label: format!("the linear system for {}", sys.matrix.label),
                };
                if !lu.factor() {
                    return Err(singular());
                }
                if !lu.solve_in_place(&mut b) {
                    return Err(singular());
                }
                let z = b[*index];
                self.solved.insert(Arc::as_ptr(sys) as usize, b);
                z
            }
            // Leaves are evaluated when entered, by `leaf`, and never reach here.
            _ => self.leaf(e)?.unwrap_or(f64::NAN),
        };
        self.memo.insert(e.id(), v);
        Ok(v)
    }
}
