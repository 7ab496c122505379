//! Reference evaluation of an expression by walking the DAG (memoised). Slower than a
//! [`crate::tape::Tape`]; used to check tapes and for one-off evaluations (a coefficient at
//! the parameters' values, when a mode is compiled).

use rustc_hash::FxHashMap as HashMap;

use crate::expr::{Expr, Node};
use crate::linalg::Lu;
use crate::tape::{EvalError, InputLayout, TapeArgs};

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
    let mut memo = HashMap::default();
    let mut solved: HashMap<usize, Vec<f64>> = HashMap::default();
    eval_rec(e, layout, args, &mut memo, &mut solved)
}

fn eval_rec(
    e: &Expr,
    layout: &InputLayout,
    a: &TapeArgs,
    memo: &mut HashMap<usize, f64>,
    solved: &mut HashMap<usize, Vec<f64>>,
) -> Result<f64, EvalError> {
    if let Some(v) = memo.get(&e.id()) {
        return Ok(*v);
    }
    let rec = |x: &Expr, memo: &mut HashMap<usize, f64>, solved: &mut HashMap<usize, Vec<f64>>| {
        eval_rec(x, layout, a, memo, solved)
    };
    let read = |values: &[f64], k: usize, what: &'static str| {
        values.get(k).copied().ok_or(EvalError::ShortInput {
            label: "an expression".into(),
            what,
            needed: k + 1,
            given: values.len(),
        })
    };
    let discrete = |k: usize| {
        a.d.get(k)
            .map(|&v| v as usize)
            .ok_or(EvalError::ShortInput {
                label: "an expression".into(),
                what: "discrete values",
                needed: k + 1,
                given: a.d.len(),
            })
    };
    let v = match e.node() {
        Node::Const(c) => *c,
        Node::Invalid(_) | Node::Unknown(_) => f64::NAN,
        // A nonlinear loop is solved by the program the tapes use, so that both agree.
        Node::Newton(..) => {
            let tape = crate::tape::Tape::compile(std::slice::from_ref(e), layout, "a loop")
                .map_err(|u| EvalError::Singular {
                    label: u.to_string(),
                })?;
            let mut ws = tape.workspace();
            tape.eval(a, &mut ws)?;
            tape.output(&ws, 0)
        }
        Node::Time => a.t,
        Node::Param(p) => read(a.p, p.index(), "parameters")?,
        Node::Var(v) => match layout.vars.get(v) {
            Some(&k) => read(a.x, k as usize, "inputs")?,
            None => f64::NAN,
        },
        Node::Der(v) => match layout.ders.get(v) {
            Some(&k) => read(a.dx, k as usize, "derivative inputs")?,
            None => f64::NAN,
        },
        Node::Unary(op, x) => op.apply(rec(x, memo, solved)?),
        Node::Binary(op, x, y) => {
            let xv = rec(x, memo, solved)?;
            op.apply(xv, rec(y, memo, solved)?)
        }
        Node::Select(d, cases) => {
            let k = discrete(d.index())?.min(cases.len().saturating_sub(1));
            rec(&cases[k], memo, solved)?
        }
        Node::Interp(i) => {
            let x = rec(&i.arg, memo, solved)?;
            let s = match i.segment {
                Some(d) => discrete(d.index())?,
                None => i.table.segment_of(x),
            };
            if i.slope {
                i.table.slope_on(s)
            } else {
                i.table.value_on(s, x)
            }
        }
        Node::Solve(sys, index) => {
            let key = std::sync::Arc::as_ptr(sys) as usize;
            if !solved.contains_key(&key) {
                let n = sys.matrix.n;
                // The factorisation the tape uses, so that both agree to the bit.
                let pattern: Vec<(usize, usize)> = sys
                    .matrix
                    .entries
                    .iter()
                    .map(|(r, c, _)| (*r, *c))
                    .collect();
                let mut lu = Lu::new(n, &pattern);
                for (r, c, v) in &sys.matrix.entries {
                    lu.set(*r, *c, rec(v, memo, solved)?);
                }
                let mut b = Vec::with_capacity(n);
                for r in &sys.rhs {
                    b.push(rec(r, memo, solved)?);
                }
                let singular = || EvalError::Singular {
                    label: format!("the linear system for {}", sys.matrix.label),
                };
                if !lu.factor() {
                    return Err(singular());
                }
                if !lu.solve_in_place(&mut b) {
                    return Err(singular());
                }
                solved.insert(key, b);
            }
            solved[&key][*index]
        }
    };
    memo.insert(e.id(), v);
    Ok(v)
}
