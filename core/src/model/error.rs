//! Errors of model construction and analysis. Each names the part of the model at fault.

use std::fmt;

/// An equation quoted in an error: the component that states it and its text.
#[derive(Debug, Clone, PartialEq)]
pub struct QuotedEquation {
    /// The hierarchical name of the component (or `connection set` for connection equations).
    pub origin: String,
    /// The equation, printed with hierarchical names.
    pub text: String,
}

impl fmt::Display for QuotedEquation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.origin, self.text)
    }
}

/// [`ModelError::ConflictingStart`]'s message.
fn conflicting_start(var: &str, start: f64, with: Option<&str>, implied: f64) -> String {
    let (start, implied) = (number(start), number(implied));
    match with {
        Some(with) => format!(
            "'{var}' starts at {start}, but it is tied to '{with}', whose start makes it {implied}: give them agreeing start values"
        ),
        None => format!(
            "'{var}' starts at {start}, but the equations tie it to {implied}: start it there, or change what fixes it"
        ),
    }
}

/// A number as messages print it: the shortest digits that read back to it, in e-notation
/// from a billion up and below 1e-5 (`1e12`, `2.5e-12`; never 300 digits), and integral
/// values as integers ([`crate::model::expr::format_number`]) otherwise. Every error message of
/// the workspace prints its numbers through this.
pub fn number(x: f64) -> String {
    let magnitude = x.abs();
    if magnitude.is_finite() && magnitude != 0.0 && !(1e-5..1e9).contains(&magnitude) {
        format!("{x:e}")
    } else {
        crate::model::expr::format_number(x)
    }
}

fn list(items: &[String]) -> String {
    items.join(", ")
}

fn quoted(items: &[QuotedEquation]) -> String {
    items
        .iter()
        .map(|q| format!("\n    {q}"))
        .collect::<String>()
}

/// What went wrong building or analysing a model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter value is out of its range.
    #[error("{component}: parameter '{parameter}' = {} is invalid: {reason}", number(*.value))]
    InvalidParameter {
        /// The component.
        component: String,
        /// The parameter.
        parameter: String,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        reason: String,
    },
    /// Two parameters of a component no longer keep the relation it states between them.
    #[error(
        "{component}: parameter '{parameter}' = {} is invalid: it must be {order} {other} = {}",
        number(*.value),
        number(*.other_value)
    )]
    RelationBroken {
        /// The component.
        component: String,
        /// The parameter the relation constrains.
        parameter: String,
        /// Its value.
        value: f64,
        /// How it must compare (`"at least"`, `"at most"`, `"below"`).
        order: &'static str,
        /// The parameter it is compared with.
        other: String,
        /// That one's value.
        other_value: f64,
    },
    /// A set of parameter values whose length is not the model's number of parameters.
    #[error("{given} parameter values given, the model has {expected}")]
    ParameterCount {
        /// How many values were given.
        given: usize,
        /// How many parameters the model has.
        expected: usize,
    },
    /// A parameter path that does not exist.
    #[error("no parameter '{path}' in the model{}", suggestion(.nearest))]
    UnknownParameter {
        /// The path asked for.
        path: String,
        /// The closest existing parameter, if any.
        nearest: Option<String>,
    },
    /// A variable path that does not exist.
    #[error("no variable '{path}' in the model{}", suggestion(.nearest))]
    UnknownVariable {
        /// The path asked for.
        path: String,
        /// The closest existing variable, if any.
        nearest: Option<String>,
    },
    /// Two things with the same hierarchical name.
    #[error("the name '{path}' is used twice")]
    DuplicateName {
        /// The clashing name.
        path: String,
    },
    /// A name that is empty or contains characters that break hierarchical paths.
    #[error(
        "'{name}' is not a valid name (use letters, digits and '_', starting with a letter or '_')"
    )]
    InvalidName {
        /// The rejected name.
        name: String,
    },
    /// A connector path that names no connector.
    #[error("no connector '{connector}'{}{}", on_component(.component), offered(.available))]
    UnknownConnector {
        /// The path asked for.
        connector: String,
        /// The component the path points into, if it exists.
        component: Option<String>,
        /// The connectors that component has.
        available: Vec<String>,
    },
    /// A connection between connectors of different domains.
    #[error("cannot connect '{a}' ({domain_a}) to '{b}' ({domain_b}): the domains differ")]
    DomainMismatch {
        /// First connector.
        a: String,
        /// Its domain.
        domain_a: String,
        /// Second connector.
        b: String,
        /// Its domain.
        domain_b: String,
    },
    /// A connector connected to itself.
    #[error("cannot connect '{connector}' to itself")]
    SelfConnection {
        /// The connector.
        connector: String,
    },
    /// Two signal outputs driven into the same connection set.
    #[error("signal outputs '{a}' and '{b}' are connected together: a signal has one source")]
    OutputsConnected {
        /// First output.
        a: String,
        /// Second output.
        b: String,
    },
    /// A signal input with nothing driving it.
    #[error("signal input '{connector}' is not connected to any output")]
    UnconnectedInput {
        /// The input.
        connector: String,
    },
    /// An equation that cannot be used.
    #[error("{component}: {reason} in equation {equation}")]
    InvalidEquation {
        /// The component stating it.
        component: String,
        /// The equation text.
        equation: String,
        /// What is wrong.
        reason: String,
    },
    /// A table with bad breakpoints.
    #[error("table '{table}': {reason}")]
    InvalidTable {
        /// The table's owner.
        table: String,
        /// What is wrong.
        reason: String,
    },
    /// A mode name or value that does not exist.
    #[error("{component}: {reason}")]
    InvalidMode {
        /// The component.
        component: String,
        /// What is wrong.
        reason: String,
    },
    /// More unknowns than equations (in a mode).
    #[error(
        "the model is under-determined in mode [{mode}]: no equation determines {}; components involved: {}{}",
        list(.unknowns), list(.components), semicolons(.hints)
    )]
    UnderDetermined {
        /// The mode, printed.
        mode: String,
        /// The unknowns left free.
        unknowns: Vec<String>,
        /// The components owning them.
        components: Vec<String>,
        /// What looks missing or doubled: connectors left unconnected, a component connected
        /// to itself, equations that say nothing (`0 = 0`) because a constraint is stated
        /// twice.
        hints: Vec<String>,
    },
    /// More equations than unknowns (in a mode), or equations that conflict.
    #[error(
        "the model is over-determined in mode [{mode}]: these equations conflict (components: {}):{}",
        list(.components), quoted(.equations)
    )]
    OverDetermined {
        /// The mode, printed.
        mode: String,
        /// The conflicting equations.
        equations: Vec<QuotedEquation>,
        /// The components stating them.
        components: Vec<String>,
    },
    /// The impulse equations of entering a mode have no unique solution.
    #[error(
        "mode [{mode}]: the impulse equations are singular (the new constraints cannot all be met, or an impulse would act on a massless part); unknowns: {}",
        list(.unknowns)
    )]
    SingularImpulse {
        /// The mode entered, printed.
        mode: String,
        /// The impulse problem's unknowns at fault: those of the singular block when the
        /// problem is singular at its values, every one when it is structurally.
        unknowns: Vec<String>,
    },
    /// A variable's start value disagrees with what it is rigidly tied to: another variable's
    /// start, or a value its equations fix (a capacitor across a voltage source).
    #[error("{}", conflicting_start(var, *.start, with.as_deref(), *.implied))]
    ConflictingStart {
        /// The variable whose start value would be dropped.
        var: String,
        /// Its start value.
        start: f64,
        /// The variable it is tied to; none if its equations fix its value.
        with: Option<String>,
        /// The value the tie implies for it.
        implied: f64,
    },
    /// The Newton iteration of nonlinear impulse constraints did not converge.
    #[error(
        "mode [{mode}]: the impulse equations did not converge (largest residual {residual:e})"
    )]
    ImpulseDiverged {
        /// The mode entered, printed.
        mode: String,
        /// The largest residual left.
        residual: f64,
    },
    /// An algebraic loop with no unique solution at the parameters' values (a signal fed
    /// back into itself through a unit gain): its equations contradict each other, or leave
    /// its unknowns free.
    #[error(
        "mode [{mode}]: the algebraic loop in {} is singular: {reason}; it is formed by {}; equations:{}",
        list(.unknowns), list(.parts), quoted(.equations)
    )]
    SingularLoop {
        /// The mode, printed.
        mode: String,
        /// The loop's unknowns.
        unknowns: Vec<String>,
        /// Why it has no unique solution.
        reason: &'static str,
        /// The components whose equations form it, then the connections in it (`connected at
        /// …`).
        parts: Vec<String>,
        /// The loop's equations.
        equations: Vec<QuotedEquation>,
    },
}

fn semicolons(items: &[String]) -> String {
    items.iter().map(|h| format!("; {h}")).collect()
}

fn suggestion(nearest: &Option<String>) -> String {
    nearest
        .as_ref()
        .map(|n| format!(" (did you mean '{n}'?)"))
        .unwrap_or_default()
}

fn on_component(component: &Option<String>) -> String {
    component
        .as_ref()
        .map(|c| format!(" on component '{c}'"))
        .unwrap_or_default()
}

fn offered(names: &[String]) -> String {
    if names.is_empty() {
        String::new()
    } else {
        format!(" (it has: {})", names.join(", "))
    }
}

/// The candidate closest to `name` by edit distance, if reasonably close.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = edit_distance(name, c);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    let limit = (name.chars().count() / 3).max(2);
    best.filter(|(d, _)| *d <= limit)
        .map(|(_, c)| c.to_string())
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_back_and_stay_short() {
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(-2.5e-12), "-2.5e-12");
        assert_eq!(number(0.1), "0.1");
        assert_eq!(number(3.0), "3");
        assert_eq!(number(-0.0), "0");
        assert_eq!(number(123456.75), "123456.75");
        assert_eq!(number(f64::INFINITY), "inf");
        for x in [
            1e308,
            5e-324,
            0.1 + 0.2,
            1e16,
            9.999e15,
            1e-5,
            123456789.125,
        ] {
            assert_eq!(number(x).parse::<f64>(), Ok(x));
            assert!(number(x).len() <= 24, "{}", number(x));
        }
    }

    #[test]
    fn nearest_name() {
        let names = ["Inertia", "IdealClutch", "Brake"];
        assert_eq!(nearest("Inertai", names), Some("Inertia".into()));
        assert_eq!(nearest("Zzzzzzzz", names), None);
    }
}
