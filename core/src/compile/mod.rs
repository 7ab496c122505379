//! The compiler: from a [`Model`](crate::Model) to what an integrator runs. For each discrete
//! mode the model is flattened (`flatten`: connection sets, aliases, the mode's equations),
//! checked structurally (`structure`: matching, index reduction, block order), solved block by
//! block into an explicit ODE over its states (`causal`, `blocks`, `linalg`) and compiled to
//! allocation-free tapes ([`tape`]) bundled as a [`mode::CompiledMode`]. Entering a mode with
//! new kinematic constraints applies the impulse equations ([`impulse`]); [`ledger`] compiles
//! what the components state about energy. Expressions are differentiated symbolically
//! (`diff`). Only what an integrator needs is public; the stages are crate-private, and tools
//! reach their internals through the `inspect` feature.

pub(crate) mod blocks;
pub(crate) mod cache;
pub(crate) mod causal;
#[cfg(feature = "inspect")]
pub(crate) mod dae;
pub(crate) mod diff;
pub(crate) mod dump;
pub(crate) mod eval;
pub(crate) mod flatten;
pub mod impulse;
pub mod ledger;
pub(crate) mod linalg;
pub mod mode;
pub(crate) mod provenance;
pub(crate) mod structure;
pub mod tape;
