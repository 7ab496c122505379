//! What most programs using clutchwork need, in one import: `use clutchwork::prelude::*;`.
//!
//! The model API (a [`Model`] of [`Component`]s built in a [`Scope`], the [`HybridSystem`]
//! made of it and its [`Params`]), the runs ([`simulate`], [`simulate_with`] with their
//! [`SimOptions`], giving a [`SimResult`] or a [`SimError`]) and the errors. Components are
//! imported from [`crate::components`] by their module (`rotational`, `friction`, ...).

pub use clutchwork_core::{Component, HybridSystem, Model, ModelError, Params, Scope};
pub use clutchwork_solvers::{simulate, simulate_with, SimError, SimOptions, SimResult};
