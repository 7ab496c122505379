//! The diffsol view of one mode: `x' = g(t, x)` with its exact Jacobian, read from the
//! mode's tapes. No finite differences: diffsol calls [`NonLinearOpJacobian::jacobian_inplace`]
//! with the full matrix, written straight into its storage.

use std::cell::{Cell, RefCell};

use clutchwork_core::compile::mode::CompiledMode;
use clutchwork_core::compile::tape::{EvalError, TapeArgs, TapeWorkspace};
use diffsol::matrix::sparsity::MatrixSparsity;
use diffsol::op::OpStatistics;
use diffsol::{
    ConstantOp, FaerSparseMat, Matrix, MatrixCommon, NalgebraMat, NonLinearOp, NonLinearOpJacobian,
    OdeEquations, OdeEquationsRef, Op, UnitCallable, Vector, VectorIndex,
};

/// The matrix types the engine integrates with: dense nalgebra for small systems, faer
/// sparse above a size threshold.
pub trait EngineMatrix: Matrix<T = f64> {
    /// Builds an index vector (diffsol's generic bounds do not expose this directly).
    fn index_from_vec(v: Vec<usize>, ctx: Self::C) -> <Self::V as Vector>::Index;
}

impl EngineMatrix for NalgebraMat<f64> {
    fn index_from_vec(v: Vec<usize>, ctx: Self::C) -> <Self::V as Vector>::Index {
        <<Self as MatrixCommon>::V as Vector>::Index::from_vec(v, ctx)
    }
}

impl EngineMatrix for FaerSparseMat<f64> {
    fn index_from_vec(v: Vec<usize>, ctx: Self::C) -> <Self::V as Vector>::Index {
        <<Self as MatrixCommon>::V as Vector>::Index::from_vec(v, ctx)
    }
}

/// Evaluation counts (diffsol does not count evaluations of custom operators).
#[derive(Debug, Default)]
pub struct Counters {
    /// Right-hand-side evaluations.
    pub rhs: Cell<usize>,
    /// Full Jacobian evaluations.
    pub jacobian: Cell<usize>,
}

fn bump(c: &Cell<usize>) {
    c.set(c.get() + 1);
}

/// What went wrong inside an evaluation (the first such thing), reported if diffsol then
/// fails: a step it recovers from by a shorter one is no failure.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The mode could not be evaluated (a singular linear block).
    Eval(EvalError),
    /// The derivative of the state at this index in the mode's state order was not finite.
    NonFinite {
        /// The state's index.
        state: usize,
        /// When.
        time: f64,
    },
}

/// One mode's ODE, borrowing the compiled mode, the parameters and the discrete values.
pub struct ModeEquations<'m, M: EngineMatrix> {
    mode: &'m CompiledMode,
    p: &'m [f64],
    d: &'m [u32],
    ctx: M::C,
    params: M::V,
    y0: M::V,
    rhs_ws: RefCell<TapeWorkspace>,
    jac_ws: RefCell<TapeWorkspace>,
    jac_sparsity: Option<M::Sparsity>,
    jac_dst: <M::V as Vector>::Index,
    jac_src: <M::V as Vector>::Index,
    jac_vals: RefCell<M::V>,
    /// How often each operator ran.
    pub counters: &'m Counters,
    /// The first evaluation failure, reported after diffsol fails.
    pub failure: &'m RefCell<Option<Failure>>,
}

impl<'m, M: EngineMatrix> ModeEquations<'m, M> {
    /// The equations of `mode` at parameters `p` and discrete values `d`.
    pub fn new(
        mode: &'m CompiledMode,
        p: &'m [f64],
        d: &'m [u32],
        y0: &[f64],
        counters: &'m Counters,
        failure: &'m RefCell<Option<Failure>>,
    ) -> Self {
        let ctx = M::C::default();
        let n = mode.n_states();
        let pattern = mode.jacobian_pattern.clone();
        let (jac_sparsity, jac_dst) = match M::Sparsity::try_from_indices(n, n, pattern.clone()) {
            Ok(sp) => {
                let dst = sp.get_index(&pattern, ctx.clone());
                (M::is_sparse().then_some(sp), dst)
            }
            // The pattern comes from our own compiler and is always valid; an empty index
            // (no Jacobian entries written) is the safe fallback.
            Err(_) => (None, M::index_from_vec(Vec::new(), ctx.clone())),
        };
        let jac_src = M::index_from_vec((0..pattern.len()).collect(), ctx.clone());
        ModeEquations {
            mode,
            p,
            d,
            params: M::V::zeros(0, ctx.clone()),
            y0: M::V::from_slice(y0, ctx.clone()),
            jac_vals: RefCell::new(M::V::zeros(pattern.len(), ctx.clone())),
            ctx,
            rhs_ws: RefCell::new(mode.rhs.workspace()),
            jac_ws: RefCell::new(mode.jacobian.workspace()),
            jac_sparsity,
            jac_dst,
            jac_src,
            counters,
            failure,
        }
    }

    fn args<'a>(&'a self, t: f64, x: &'a [f64]) -> TapeArgs<'a> {
        TapeArgs {
            t,
            x,
            dx: &[],
            p: self.p,
            d: self.d,
        }
    }

    fn note(&self, f: Failure) {
        self.failure.borrow_mut().get_or_insert(f);
    }

    fn rhs_into(&self, t: f64, x: &[f64], y: &mut [f64]) {
        bump(&self.counters.rhs);
        let mut ws = self.rhs_ws.borrow_mut();
        if let Err(e) = self.mode.rhs.eval_into(&self.args(t, x), &mut ws, y) {
            self.note(Failure::Eval(e));
            y.iter_mut().for_each(|v| *v = f64::NAN);
        } else if let Some(state) = y.iter().position(|v| !v.is_finite()) {
            self.note(Failure::NonFinite { state, time: t });
        }
    }

    fn jacobian_values(&self, t: f64, x: &[f64], vals: &mut [f64]) {
        bump(&self.counters.jacobian);
        let mut ws = self.jac_ws.borrow_mut();
        if let Err(e) = self
            .mode
            .jacobian
            .eval_into(&self.args(t, x), &mut ws, vals)
        {
            self.note(Failure::Eval(e));
            vals.iter_mut().for_each(|v| *v = f64::NAN);
        }
    }
}

/// The right-hand side operator (a view on the equations).
pub struct Rhs<'a, 'm, M: EngineMatrix>(&'a ModeEquations<'m, M>);
/// The initial-value operator.
pub struct Init<'a, 'm, M: EngineMatrix>(&'a ModeEquations<'m, M>);

macro_rules! op {
    ($ty:ident) => {
        impl<M: EngineMatrix> Op for $ty<'_, '_, M> {
            type T = f64;
            type V = M::V;
            type M = M;
            type C = M::C;
            fn context(&self) -> &Self::C {
                &self.0.ctx
            }
            fn nstates(&self) -> usize {
                self.0.mode.n_states()
            }
            fn nout(&self) -> usize {
                self.0.mode.n_states()
            }
            fn nparams(&self) -> usize {
                0
            }
            fn statistics(&self) -> OpStatistics {
                OpStatistics {
                    number_of_calls: self.0.counters.rhs.get(),
                    number_of_jac_muls: 0,
                    number_of_matrix_evals: self.0.counters.jacobian.get(),
                    number_of_jac_adj_muls: 0,
                }
            }
        }
    };
}
op!(Rhs);
op!(Init);

impl<M: EngineMatrix> NonLinearOp for Rhs<'_, '_, M> {
    fn call_inplace(&self, x: &M::V, t: f64, y: &mut M::V) {
        let e = self.0;
        y.for_each_batch_host([x], |y, [x], _| e.rhs_into(t, x, y));
    }
}

impl<M: EngineMatrix> NonLinearOpJacobian for Rhs<'_, '_, M> {
    /// `J(x)·v` (used by diffsol only for sparse consistent initialisation, which we never
    /// request; kept exact anyway).
    fn jac_mul_inplace(&self, x: &M::V, t: f64, v: &M::V, y: &mut M::V) {
        let e = self.0;
        let pattern = &e.mode.jacobian_pattern;
        let mut vals = e.jac_vals.borrow_mut();
        vals.for_each_batch_host([x], |vals, [x], _| e.jacobian_values(t, x, vals));
        let vals: &M::V = &vals;
        M::V::for_each_batch_mut_host([y], [v, vals], |[y], [v, vals], _| {
            y.fill(0.0);
            for (k, &(i, j)) in pattern.iter().enumerate() {
                y[i] += vals[k] * v[j];
            }
        });
    }

    fn jacobian_inplace(&self, x: &M::V, t: f64, y: &mut M) {
        let e = self.0;
        let mut vals = e.jac_vals.borrow_mut();
        vals.for_each_batch_host([x], |vals, [x], _| e.jacobian_values(t, x, vals));
        y.set_data_with_indices(&e.jac_dst, &e.jac_src, &vals);
    }

    fn jacobian_sparsity(&self) -> Option<M::Sparsity> {
        self.0.jac_sparsity.clone()
    }
}

impl<M: EngineMatrix> ConstantOp for Init<'_, '_, M> {
    fn call_inplace(&self, _t: f64, y: &mut M::V) {
        y.copy_from(&self.0.y0);
    }
}

impl<M: EngineMatrix> Op for ModeEquations<'_, M> {
    type T = f64;
    type V = M::V;
    type M = M;
    type C = M::C;
    fn context(&self) -> &Self::C {
        &self.ctx
    }
    fn nstates(&self) -> usize {
        self.mode.n_states()
    }
    fn nout(&self) -> usize {
        self.mode.n_states()
    }
    fn nparams(&self) -> usize {
        0
    }
}

impl<'a, 'm, M: EngineMatrix> OdeEquationsRef<'a> for ModeEquations<'m, M> {
    type Mass = UnitCallable<M>;
    type Rhs = Rhs<'a, 'm, M>;
    type Root = UnitCallable<M>;
    type Init = Init<'a, 'm, M>;
    type Out = UnitCallable<M>;
    type Reset = UnitCallable<M>;
}

impl<'m, M: EngineMatrix> OdeEquations for ModeEquations<'m, M> {
    fn rhs(&self) -> Rhs<'_, 'm, M> {
        Rhs(self)
    }
    fn mass(&self) -> Option<UnitCallable<M>> {
        None
    }
    fn root(&self) -> Option<UnitCallable<M>> {
        None
    }
    fn init(&self) -> Init<'_, 'm, M> {
        Init(self)
    }
    /// Our parameters live in the model; diffsol's parameter vector is empty.
    fn set_params(&mut self, _p: &Self::V) {}
    fn get_params(&self, p: &mut Self::V) {
        p.copy_from(&self.params);
    }
}
