//! Compiled evaluation programs ("tapes").
//!
//! A [`Tape`] is a flat list of instructions in SSA form (instruction `i` writes register `i`)
//! compiled from a set of expressions, with common sub-expressions merged structurally.
//! Evaluating it walks the list once, reads the inputs from slices and allocates nothing:
//! every buffer lives in a reusable [`TapeWorkspace`]. Linear systems inside expressions
//! ([`Node::Solve`]) are factorised once per evaluation and shared by every right-hand side
//! that uses the same matrix.

use rustc_hash::FxHashMap as HashMap;
use std::sync::Arc;

use crate::compile::linalg::Lu;
use crate::model::expr::{pow, sign, BinaryOp, Expr, LinearSystem, Node, UnaryOp};
use crate::model::ids::VarId;
use crate::model::table::Table1d;
use crate::model::walk::{all_children, Memo, PostOrder, Walker};

mod cone;
mod newton;
mod series;
pub(crate) use cone::Cone;
pub use series::{constant as constant_series, side, Series, SERIES_LEN};
pub(crate) use series::{SeriesArgs, SeriesWorkspace};

/// Where the tape reads each variable and derivative from.
#[derive(Debug, Clone, Default)]
pub struct InputLayout {
    /// `Var(v)` is read from `args.x[slot]`.
    pub vars: HashMap<VarId, u32>,
    /// `Der(v)` is read from `args.dx[slot]`.
    pub ders: HashMap<VarId, u32>,
    /// In the program of a nonlinear loop, the slot of its unknown 0 ([`Node::Unknown`]).
    pub unknowns: Option<u32>,
}

impl InputLayout {
    /// A layout reading `vars[i]` from `x[i]`.
    pub fn from_vars(vars: &[VarId]) -> InputLayout {
        InputLayout {
            vars: vars
                .iter()
                .enumerate()
                .map(|(i, v)| (*v, i as u32))
                .collect(),
            ders: HashMap::default(),
            unknowns: None,
        }
    }
}

/// The values a tape reads.
#[derive(Debug, Clone, Copy)]
pub struct TapeArgs<'a> {
    /// Time.
    pub t: f64,
    /// Variable values, indexed by the layout.
    pub x: &'a [f64],
    /// Derivative values, indexed by the layout.
    pub dx: &'a [f64],
    /// Parameter values, indexed by [`crate::model::ids::ParamId`].
    pub p: &'a [f64],
    /// Discrete values, indexed by [`crate::model::ids::DiscreteId`].
    pub d: &'a [u32],
}

/// Where something is evaluated: the time, the parameter values and the discrete values.
#[derive(Debug, Clone, Copy)]
pub struct Instant<'a> {
    /// Time.
    pub t: f64,
    /// Parameter values, indexed by [`crate::model::ids::ParamId`].
    pub p: &'a [f64],
    /// Discrete values, indexed by [`crate::model::ids::DiscreteId`].
    pub d: &'a [u32],
}

impl<'a> Instant<'a> {
    /// The tape arguments reading variables from `x`.
    pub fn args(&self, x: &'a [f64]) -> TapeArgs<'a> {
        TapeArgs {
            t: self.t,
            x,
            dx: &[],
            p: self.p,
            d: self.d,
        }
    }
}

/// Why an evaluation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// A linear system of the program was singular at this point.
    #[error("{label} is singular at this point")]
    Singular {
        /// The label given to the system when the tape was compiled.
        label: String,
    },
    /// Fewer values were given than the program reads.
    #[error("{label} reads {needed} {what}, but {given} were given")]
    ShortInput {
        /// The program's label.
        label: String,
        /// Which of its inputs.
        what: &'static str,
        /// How many it reads.
        needed: usize,
        /// How many were given.
        given: usize,
    },
    /// The workspace was made for another program.
    #[error("{label} was given a workspace made for another program")]
    ForeignWorkspace {
        /// The program's label.
        label: String,
    },
    /// Newton's method did not solve a nonlinear algebraic loop.
    #[error("{label} did not converge (largest residual {residual:e})")]
    NotConverged {
        /// The loop, as the program names it.
        label: String,
        /// The largest residual left.
        residual: f64,
    },
}

#[derive(Debug, Clone, Copy)]
enum Op {
    Const(f64),
    Time,
    Param(u32),
    Input(u32),
    DerInput(u32),
    Neg(u32),
    Sin(u32),
    Cos(u32),
    Exp(u32),
    Ln(u32),
    Sqrt(u32),
    Abs(u32),
    Sign(u32),
    Tanh(u32),
    Atan(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Pow(u32, u32),
    Min(u32, u32),
    Max(u32, u32),
    /// `regs[cases[start + d[disc]]]`.
    Select {
        disc: u32,
        start: u32,
        count: u32,
    },
    /// A table lookup; `seg == NONE` searches the segment.
    Interp {
        table: u32,
        arg: u32,
        seg: u32,
        slope: bool,
    },
    /// Solves a linear system; the register holds nothing useful.
    Solve(u32),
    /// Reads component `index` of a solved system.
    SolveOut {
        plan: u32,
        index: u32,
    },
    /// Solves a nonlinear loop; the register holds nothing useful.
    Newton(u32),
    /// Reads unknown `index` of a solved nonlinear loop.
    NewtonOut {
        plan: u32,
        index: u32,
    },
}

const NONE: u32 = u32::MAX;

#[derive(Debug, Clone)]
struct MatrixPlan {
    label: Arc<str>,
    entries: Vec<(u32, u32, u32)>,
}

#[derive(Debug, Clone)]
struct SolvePlan {
    matrix: u32,
    rhs: Vec<u32>,
    /// The first plan of its matrix factorises it; later plans reuse the factors.
    factor: bool,
}

/// A compiled program evaluating a list of expressions.
#[derive(Debug, Clone)]
pub struct Tape {
    ops: Vec<Op>,
    cases: Vec<u32>,
    tables: Vec<Arc<Table1d>>,
    matrices: Vec<MatrixPlan>,
    /// One unfactorised LU per matrix (its pattern analysed once), copied into workspaces.
    lus: Vec<Lu>,
    solves: Vec<SolvePlan>,
    newtons: Vec<newton::NewtonPlan>,
    outputs: Vec<u32>,
    label: String,
    /// How many parameters, inputs, derivative inputs and discrete values it reads.
    needs: [usize; 4],
}

/// Reusable buffers for evaluating one tape.
#[derive(Debug, Clone)]
pub struct TapeWorkspace {
    regs: Vec<f64>,
    lus: Vec<Lu>,
    /// By matrix, the entries its factors in `lus` were computed from (empty if none are
    /// held): an evaluation whose entries are the same, bit for bit, reuses the factors (a
    /// locked group's matrix of inertias is the same at every step).
    factored: Vec<Vec<f64>>,
    solutions: Vec<Vec<f64>>,
    newtons: Vec<newton::NewtonWorkspace>,
}

#[derive(Hash, PartialEq, Eq)]
enum Key {
    Const(u64),
    Time,
    Param(u32),
    Input(u32),
    DerInput(u32),
    Unary(UnaryOp, u32),
    Binary(BinaryOp, u32, u32),
    Select(u32, Vec<u32>),
    Interp(u32, u32, u32, bool),
    SolveOut(u32, u32),
    NewtonOut(u32, u32),
}

/// A matrix's dimension and `(row, column, register)` entries.
type MatrixKey = (usize, Vec<(u32, u32, u32)>);

/// Factorises `lu` with the matrix `entries` (`(row, column, register)`, values by `value`),
/// unless `factored` holds those very values, bit for bit, from its last factorisation (then
/// its factors are those of this matrix already); `false` if the matrix is singular.
fn factor_unless_same(
    lu: &mut Lu,
    factored: &mut Vec<f64>,
    entries: &[(u32, u32, u32)],
    value: impl Fn(usize) -> f64,
) -> bool {
    let same = factored.len() == entries.len()
        && entries
            .iter()
            .zip(factored.iter())
            .all(|(&(_, _, reg), v)| value(reg as usize).to_bits() == v.to_bits());
    if same {
        return true;
    }
    factored.clear();
    lu.clear();
    for &(row, col, reg) in entries {
        lu.set(row as usize, col as usize, value(reg as usize));
    }
    if !lu.factor() {
        return false;
    }
    factored.extend(entries.iter().map(|&(_, _, reg)| value(reg as usize)));
    true
}

/// Builds a tape, merging structurally equal nodes.
struct Compiler<'a> {
    layout: &'a InputLayout,
    tape: Tape,
    /// The register of each node that can be reached again.
    regs: Memo<u32>,
    keys: HashMap<Key, u32>,
    tables: HashMap<usize, u32>,
    matrices: HashMap<MatrixKey, u32>,
    solves: HashMap<(u32, Vec<u32>), u32>,
    solve_ptrs: HashMap<usize, u32>,
    newton_ptrs: HashMap<usize, u32>,
    /// In a loop's program, the input slot of each loop it reads, by (system, index).
    hoisted: HashMap<(usize, usize), u32>,
}

/// A variable or derivative the layout does not provide.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the expression reads {what} {var:?}, which is not an input of this program")]
pub struct UnboundInput {
    /// `"variable"` or `"derivative"`.
    pub what: &'static str,
    /// The variable.
    pub var: VarId,
}

impl Tape {
    /// The heap bytes the program holds (its prototype factorisations included, the tables it
    /// shares with the model not): what the compiled-mode cache's budget counts.
    pub(crate) fn heap_bytes(&self) -> usize {
        fn vec<T>(v: &[T]) -> usize {
            std::mem::size_of_val(v)
        }
        vec(&self.ops)
            + vec(&self.cases)
            + vec(&self.tables)
            + self
                .matrices
                .iter()
                .map(|m| std::mem::size_of::<MatrixPlan>() + vec(&m.entries))
                .sum::<usize>()
            + self.lus.iter().map(Lu::heap_bytes).sum::<usize>()
            + self
                .solves
                .iter()
                .map(|s| std::mem::size_of::<SolvePlan>() + vec(&s.rhs))
                .sum::<usize>()
            + self
                .newtons
                .iter()
                .map(newton::NewtonPlan::heap_bytes)
                .sum::<usize>()
            + vec(&self.outputs)
            + self.label.len()
    }
    /// Compiles `outputs` against `layout`; `label` names the program in errors.
    pub fn compile(
        outputs: &[Expr],
        layout: &InputLayout,
        label: impl Into<String>,
    ) -> Result<Tape, UnboundInput> {
        Tape::compile_with(outputs, layout, HashMap::default(), label.into())
    }

    /// [`Tape::compile`], reading the loops in `hoisted` from input slots.
    fn compile_with(
        outputs: &[Expr],
        layout: &InputLayout,
        hoisted: HashMap<(usize, usize), u32>,
        label: String,
    ) -> Result<Tape, UnboundInput> {
        let mut c = Compiler {
            layout,
            tape: Tape {
                ops: Vec::new(),
                cases: Vec::new(),
                tables: Vec::new(),
                matrices: Vec::new(),
                lus: Vec::new(),
                solves: Vec::new(),
                newtons: Vec::new(),
                outputs: Vec::new(),
                label,
                needs: [0; 4],
            },
            regs: Memo::new(),
            keys: HashMap::default(),
            tables: HashMap::default(),
            matrices: HashMap::default(),
            solves: HashMap::default(),
            solve_ptrs: HashMap::default(),
            newton_ptrs: HashMap::default(),
            hoisted,
        };
        let mut walker = Walker::new();
        for e in outputs {
            let r = walker.run(&mut c, e)?;
            c.tape.outputs.push(r);
        }
        let mut needs = [0usize; 4];
        let mut need = |slot: usize, index: u32| needs[slot] = needs[slot].max(index as usize + 1);
        for op in &c.tape.ops {
            match *op {
                Op::Param(k) => need(0, k),
                Op::Input(k) => need(1, k),
                Op::DerInput(k) => need(2, k),
                Op::Select { disc, .. } => need(3, disc),
                Op::Interp { seg, .. } if seg != NONE => need(3, seg),
                _ => {}
            }
        }
        for plan in &c.tape.newtons {
            for (slot, inner) in plan.needs().into_iter().enumerate() {
                needs[slot] = needs[slot].max(inner);
            }
        }
        c.tape.needs = needs;
        Ok(c.tape)
    }

    /// The number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The name of the program in errors.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The number of instructions.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// Whether the tape has no instructions.
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// Fresh buffers for evaluating this tape.
    pub fn workspace(&self) -> TapeWorkspace {
        TapeWorkspace {
            regs: vec![0.0; self.ops.len()],
            lus: self.lus.clone(),
            factored: vec![Vec::new(); self.lus.len()],
            solutions: self.solves.iter().map(|s| vec![0.0; s.rhs.len()]).collect(),
            newtons: self
                .newtons
                .iter()
                .map(newton::NewtonPlan::workspace)
                .collect(),
        }
    }

    /// Evaluates every instruction.
    pub fn eval(&self, a: &TapeArgs, ws: &mut TapeWorkspace) -> Result<(), EvalError> {
        let given = [a.p.len(), a.x.len(), a.dx.len(), a.d.len()];
        const WHAT: [&str; 4] = [
            "parameters",
            "inputs",
            "derivative inputs",
            "discrete values",
        ];
        for k in 0..4 {
            if given[k] < self.needs[k] {
                return Err(EvalError::ShortInput {
                    label: self.label.clone(),
                    what: WHAT[k],
                    needed: self.needs[k],
                    given: given[k],
                });
            }
        }
        if ws.regs.len() != self.ops.len()
            || ws.lus.len() != self.matrices.len()
            || ws.solutions.len() != self.solves.len()
            || ws.newtons.len() != self.newtons.len()
        {
            return Err(EvalError::ForeignWorkspace {
                label: self.label.clone(),
            });
        }
        let r = &mut ws.regs;
        for (i, op) in self.ops.iter().enumerate() {
            let v = match *op {
                Op::Const(c) => c,
                Op::Time => a.t,
                Op::Param(k) => a.p[k as usize],
                Op::Input(k) => a.x[k as usize],
                Op::DerInput(k) => a.dx[k as usize],
                Op::Neg(x) => -r[x as usize],
                Op::Sin(x) => r[x as usize].sin(),
                Op::Cos(x) => r[x as usize].cos(),
                Op::Exp(x) => r[x as usize].exp(),
                Op::Ln(x) => r[x as usize].ln(),
                Op::Sqrt(x) => r[x as usize].sqrt(),
                Op::Abs(x) => r[x as usize].abs(),
                Op::Sign(x) => sign(r[x as usize]),
                Op::Tanh(x) => r[x as usize].tanh(),
                Op::Atan(x) => r[x as usize].atan(),
                Op::Add(x, y) => r[x as usize] + r[y as usize],
                Op::Sub(x, y) => r[x as usize] - r[y as usize],
                Op::Mul(x, y) => r[x as usize] * r[y as usize],
                Op::Div(x, y) => r[x as usize] / r[y as usize],
                Op::Pow(x, y) => pow(r[x as usize], r[y as usize]),
                Op::Min(x, y) => r[x as usize].min(r[y as usize]),
                Op::Max(x, y) => r[x as usize].max(r[y as usize]),
                Op::Select { disc, start, count } => {
                    let d = (a.d[disc as usize]).min(count - 1);
                    r[self.cases[(start + d) as usize] as usize]
                }
                Op::Interp {
                    table,
                    arg,
                    seg,
                    slope,
                } => {
                    let t = &self.tables[table as usize];
                    let x = r[arg as usize];
                    let s = if seg == NONE {
                        t.segment_of(x)
                    } else {
                        a.d[seg as usize] as usize
                    };
                    if slope {
                        t.slope_on(s)
                    } else {
                        t.value_on(s, x)
                    }
                }
                Op::Solve(plan) => {
                    let (lus, factored) = (&mut ws.lus, &mut ws.factored);
                    self.solve(plan as usize, r, lus, factored, &mut ws.solutions)?;
                    0.0
                }
                Op::SolveOut { plan, index } => ws.solutions[plan as usize][index as usize],
                Op::Newton(plan) => {
                    let plan = plan as usize;
                    self.newtons[plan].solve(a, r, &mut ws.newtons[plan])?;
                    0.0
                }
                Op::NewtonOut { plan, index } => ws.newtons[plan as usize].z[index as usize],
            };
            r[i] = v;
        }
        Ok(())
    }

    fn solve(
        &self,
        plan: usize,
        r: &[f64],
        lus: &mut [Lu],
        factored: &mut [Vec<f64>],
        solutions: &mut [Vec<f64>],
    ) -> Result<(), EvalError> {
        let sp = &self.solves[plan];
        let m = sp.matrix as usize;
        let singular = || EvalError::Singular {
            label: format!(
                "{}: the linear system for {}",
                self.label, self.matrices[m].label
            ),
        };
        // Plans are emitted in creation order, so the factorising plan of a matrix runs first.
        if sp.factor {
            let entries = &self.matrices[m].entries;
            if !factor_unless_same(&mut lus[m], &mut factored[m], entries, |reg| r[reg]) {
                return Err(singular());
            }
        }
        let out = &mut solutions[plan];
        for (o, &reg) in out.iter_mut().zip(&sp.rhs) {
            *o = r[reg as usize];
        }
        if !lus[m].solve_in_place(out) {
            return Err(singular());
        }
        Ok(())
    }

    /// Output `k` after [`Tape::eval`].
    pub fn output(&self, ws: &TapeWorkspace, k: usize) -> f64 {
        ws.regs[self.outputs[k] as usize]
    }

    /// Evaluates and copies every output into `out`.
    pub fn eval_into(
        &self,
        a: &TapeArgs,
        ws: &mut TapeWorkspace,
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.eval(a, ws)?;
        for (o, &reg) in out.iter_mut().zip(&self.outputs) {
            *o = ws.regs[reg as usize];
        }
        Ok(())
    }
}

impl Compiler<'_> {
    fn push(&mut self, key: Key, op: Op) -> u32 {
        if let Some(&r) = self.keys.get(&key) {
            return r;
        }
        let r = self.tape.ops.len() as u32;
        self.tape.ops.push(op);
        self.keys.insert(key, r);
        r
    }

    /// The register of a leaf, or of a node whose value needs no children compiled first
    /// (a solved system's component, a loop given as an input); `None` otherwise.
    fn leaf(&mut self, e: &Expr) -> Result<Option<u32>, UnboundInput> {
        let r = match e.node() {
            Node::Const(c) => self.push(Key::Const(c.to_bits()), Op::Const(*c)),
            Node::Invalid(_) => self.push(Key::Const(f64::NAN.to_bits()), Op::Const(f64::NAN)),
            // Unknowns are inputs of a nonlinear loop's own program, nothing outside it.
            Node::Unknown(k) => match self.layout.unknowns {
                Some(base) => {
                    let slot = base + *k as u32;
                    self.push(Key::Input(slot), Op::Input(slot))
                }
                None => self.push(Key::Const(f64::NAN.to_bits()), Op::Const(f64::NAN)),
            },
            Node::Time => self.push(Key::Time, Op::Time),
            Node::Param(p) => self.push(Key::Param(p.0), Op::Param(p.0)),
            Node::Var(v) => {
                let slot = *self.layout.vars.get(v).ok_or(UnboundInput {
                    what: "variable",
                    var: *v,
                })?;
                self.push(Key::Input(slot), Op::Input(slot))
            }
            Node::Der(v) => {
                let slot = *self.layout.ders.get(v).ok_or(UnboundInput {
                    what: "derivative",
                    var: *v,
                })?;
                self.push(Key::DerInput(slot), Op::DerInput(slot))
            }
            Node::Newton(sys, index) => {
                let key = (Arc::as_ptr(sys) as usize, *index);
                if let Some(&slot) = self.hoisted.get(&key) {
                    self.push(Key::Input(slot), Op::Input(slot))
                } else if let Some(&plan) = self.newton_ptrs.get(&key.0) {
                    self.newton_out(plan, *index)
                } else {
                    return Ok(None);
                }
            }
            Node::Solve(sys, index) => match self.solve_ptrs.get(&(Arc::as_ptr(sys) as usize)) {
                Some(&plan) => self.push(
                    Key::SolveOut(plan, *index as u32),
                    Op::SolveOut {
                        plan,
                        index: *index as u32,
                    },
                ),
                None => return Ok(None),
            },
            Node::Unary(..) | Node::Binary(..) | Node::Select(..) | Node::Interp(..) => {
                return Ok(None)
            }
        };
        Ok(Some(r))
    }

    fn newton_out(&mut self, plan: u32, index: usize) -> u32 {
        self.push(
            Key::NewtonOut(plan, index as u32),
            Op::NewtonOut {
                plan,
                index: index as u32,
            },
        )
    }

    /// The register of `e`, a node that is not a leaf, from its children's `kids` (in the
    /// order [`Compiler::enter`] pushed them).
    fn node(&mut self, e: &Expr, kids: &[u32]) -> Result<u32, UnboundInput> {
        Ok(match e.node() {
            Node::Unary(op, _) => {
                let x = kids[0];
                let ins = match op {
                    UnaryOp::Neg => Op::Neg(x),
                    UnaryOp::Sin => Op::Sin(x),
                    UnaryOp::Cos => Op::Cos(x),
                    UnaryOp::Exp => Op::Exp(x),
                    UnaryOp::Ln => Op::Ln(x),
                    UnaryOp::Sqrt => Op::Sqrt(x),
                    UnaryOp::Abs => Op::Abs(x),
                    UnaryOp::Sign => Op::Sign(x),
                    UnaryOp::Tanh => Op::Tanh(x),
                    UnaryOp::Atan => Op::Atan(x),
                };
                self.push(Key::Unary(*op, x), ins)
            }
            Node::Binary(op, _, _) => {
                let (x, y) = (kids[0], kids[1]);
                let ins = match op {
                    BinaryOp::Add => Op::Add(x, y),
                    BinaryOp::Sub => Op::Sub(x, y),
                    BinaryOp::Mul => Op::Mul(x, y),
                    BinaryOp::Div => Op::Div(x, y),
                    BinaryOp::Pow => Op::Pow(x, y),
                    BinaryOp::Min => Op::Min(x, y),
                    BinaryOp::Max => Op::Max(x, y),
                };
                self.push(Key::Binary(*op, x, y), ins)
            }
            Node::Select(d, _) => {
                let key = Key::Select(d.0, kids.to_vec());
                if let Some(&r) = self.keys.get(&key) {
                    r
                } else {
                    let start = self.tape.cases.len() as u32;
                    let count = kids.len() as u32;
                    self.tape.cases.extend(kids);
                    self.push(
                        key,
                        Op::Select {
                            disc: d.0,
                            start,
                            count,
                        },
                    )
                }
            }
            Node::Interp(i) => {
                let arg = kids[0];
                let ptr = Arc::as_ptr(&i.table) as usize;
                let table = match self.tables.get(&ptr) {
                    Some(&t) => t,
                    None => {
                        let t = self.tape.tables.len() as u32;
                        self.tape.tables.push(i.table.clone());
                        self.tables.insert(ptr, t);
                        t
                    }
                };
                let seg = i.segment.map_or(NONE, |d| d.0);
                self.push(
                    Key::Interp(table, arg, seg, i.slope),
                    Op::Interp {
                        table,
                        arg,
                        seg,
                        slope: i.slope,
                    },
                )
            }
            Node::Newton(sys, index) => {
                let plan = self.newton_plan(sys, kids)?;
                self.newton_out(plan, *index)
            }
            Node::Solve(sys, index) => {
                let plan = self.solve_plan(sys, kids);
                self.push(
                    Key::SolveOut(plan, *index as u32),
                    Op::SolveOut {
                        plan,
                        index: *index as u32,
                    },
                )
            }
            // Leaves are compiled when entered, by `leaf`, and never reach here.
            _ => self.leaf(e)?.unwrap_or(NONE),
        })
    }

    /// The plan of `sys` from the registers of its matrix entries, then of its right-hand
    /// side (`kids`).
    fn solve_plan(&mut self, sys: &Arc<LinearSystem>, kids: &[u32]) -> u32 {
        let (values, rhs) = kids.split_at(sys.matrix.entries.len());
        let entries: Vec<(u32, u32, u32)> = sys
            .matrix
            .entries
            .iter()
            .zip(values)
            .map(|((row, col, _), &reg)| (*row as u32, *col as u32, reg))
            .collect();
        let rhs = rhs.to_vec();
        let mkey = (sys.matrix.n, entries.clone());
        let matrix = match self.matrices.get(&mkey) {
            Some(&m) => m,
            None => {
                let m = self.tape.matrices.len() as u32;
                let pattern: Vec<(usize, usize)> = entries
                    .iter()
                    .map(|&(r, c, _)| (r as usize, c as usize))
                    .collect();
                self.tape.lus.push(Lu::new(sys.matrix.n, &pattern));
                self.tape.matrices.push(MatrixPlan {
                    label: sys.matrix.label.clone(),
                    entries,
                });
                self.matrices.insert(mkey, m);
                m
            }
        };
        let skey = (matrix, rhs.clone());
        let plan = match self.solves.get(&skey) {
            Some(&p) => p,
            None => {
                let p = self.tape.solves.len() as u32;
                let factor = self.tape.solves.iter().all(|s| s.matrix != matrix);
                self.tape.solves.push(SolvePlan {
                    matrix,
                    rhs,
                    factor,
                });
                self.solves.insert(skey, p);
                // The solve instruction itself: its register is a placeholder.
                self.tape.ops.push(Op::Solve(p));
                p
            }
        };
        self.solve_ptrs.insert(Arc::as_ptr(sys) as usize, plan);
        plan
    }
}

impl<'a> PostOrder<'a> for Compiler<'_> {
    type Value = u32;
    type Error = UnboundInput;

    fn enter(
        &mut self,
        e: &'a Expr,
        remember: bool,
        children: &mut Vec<&'a Expr>,
    ) -> Result<Option<u32>, UnboundInput> {
        // Only nodes that can be reached again are remembered (value numbering merges the
        // rest).
        if let Some(r) = self.regs.recall(e, remember) {
            return Ok(Some(r));
        }
        if let Some(r) = self.leaf(e)? {
            return Ok(Some(self.regs.keep(e, remember, r)));
        }
        match e.node() {
            Node::Solve(sys, _) => {
                children.extend(sys.matrix.entries.iter().map(|(_, _, v)| v));
                children.extend(&sys.rhs);
            }
            // The loops its program reads, computed here and given to it as inputs.
            Node::Newton(sys, _) => children.extend(newton::loops_read(sys)),
            _ => all_children(e, children),
        }
        Ok(None)
    }

    fn exit(&mut self, e: &'a Expr, remember: bool, kids: &mut [u32]) -> Result<u32, UnboundInput> {
        let r = self.node(e, kids)?;
        Ok(self.regs.keep(e, remember, r))
    }
}
