//! Typed indices into a model's tables of variables, parameters and discrete variables.

use serde::{Deserialize, Serialize};

macro_rules! id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        pub struct $name(pub u32);

        impl $name {
            /// The index as a `usize`.
            pub fn index(self) -> usize {
                self.0 as usize
            }
        }
    };
}

id!(
    /// A model variable (an unknown of the equations).
    VarId
);
id!(
    /// A model parameter.
    ParamId
);
id!(
    /// A discrete variable: a component's mode or a signal's segment.
    DiscreteId
);
