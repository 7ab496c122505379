//! Internals for tools and tests (feature `inspect`): the linearly implicit DAE form
//! `M(t, y)·y' = f(t, y)` of a flattened mode over all its unknowns ([`Dae`]), symbolic
//! differentiation and a reference evaluator that walks an expression instead of compiling it.
//! The engine needs none of them: it integrates the causalised ODE of [`crate::compile::mode`].

pub use crate::compile::dae::Dae;
pub use crate::compile::diff::{diff, jacobian, time_derivative, Wrt};
pub use crate::compile::eval::eval;
pub use crate::compile::flatten::{Alias, FlatEquation, FlatMode};
pub use crate::compile::linalg::SPARSE_ABOVE;
