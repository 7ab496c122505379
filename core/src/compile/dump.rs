//! A readable print of a flattened mode: states, algebraic variables, the aliases removed,
//! every equation with its origin, and the block order. Users debug models this way.

use std::fmt::Write;

use crate::compile::flatten::FlatMode;
use crate::compile::structure::Blt;
use crate::model::Model;

/// Prints a flattened mode and its block order.
pub(crate) fn dump(model: &Model, flat: &FlatMode, blt: &Blt) -> String {
    let mut s = String::new();
    let name = |v: &crate::model::ids::VarId| model.vars()[v.index()].path.clone();
    let mode = model.describe_mode(&flat.discretes);
    let _ = writeln!(s, "model {}, mode [{}]", model.name(), mode);
    let _ = writeln!(
        s,
        "states ({}): {}",
        flat.states.len(),
        flat.states.iter().map(name).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "algebraic variables ({}): {}",
        flat.algebraics.len(),
        flat.algebraics
            .iter()
            .map(name)
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(s, "aliases removed ({}):", flat.aliases.len());
    for a in &flat.aliases {
        let origins: Vec<String> = a.origins.iter().map(|o| o.describe(model)).collect();
        let _ = writeln!(
            s,
            "  {} = {}    [{}]",
            name(&a.var),
            a.value.display(model),
            origins.join("; ")
        );
    }
    let _ = writeln!(s, "equations ({}):", flat.equations.len());
    for (i, e) in flat.equations.iter().enumerate() {
        let q = flat.quote(model, e);
        let _ = write!(s, "  ({}) {}: {}", i + 1, q.origin, q.text);
        if let Some(g) = &e.stated {
            let _ = write!(s, "    [d/dt of 0 = {}]", g.display(model));
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "blocks in evaluation order ({}):", blt.blocks.len());
    for (k, b) in blt.blocks.iter().enumerate() {
        let unknowns: Vec<String> = b
            .iter()
            .map(|&e| blt.unknowns[blt.matching[e]].describe(model))
            .collect();
        let eqs: Vec<String> = b.iter().map(|e| format!("({})", e + 1)).collect();
        let _ = writeln!(
            s,
            "  {}: {} from {}",
            k + 1,
            unknowns.join(", "),
            eqs.join(" ")
        );
    }

    s
}
