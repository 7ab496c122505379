//! Named parameters of a model file (`[parameters]`) and the expressions written with them.
//!
//! ```toml
//! [parameters]
//! M = "1000 kg"
//! r = "0.3 m"
//! Jv = "M * r^2"            # a moment of inertia, in kg.m2
//! w_idle = "30 rpm"
//!
//! [components]
//! body = { type = "Mass", m = "M" }
//! motor = { type = "DcPmMachine", w0 = "w_idle" }
//! ```
//!
//! Wherever a file writes a number (a component's key, `[initial]`, `[simulation]`, an
//! include's `set`, another parameter), it may write an expression of the file's
//! parameters: numbers with units (`"30 rpm"`, a unit written after its number without
//! spaces inside it), names, `+ - * / ^`, parentheses, the functions `sqrt`, `abs`, `min`,
//! `max`, `sin`, `cos`, `tan`, `atan`, `exp`, `ln` and the constants `pi` and `g_n` (the
//! standard gravity, 9.80665 m/s²). Each value carries its dimension, so `M * r^2` is a
//! moment of inertia and `M + r` an error; a parameter written as a bare number (`K =
//! 1.0115`) is SI in whatever it sets, as a bare number anywhere in a file is, and so is
//! anything computed from it. Parameters are scoped to their file: an including file passes
//! values down through `set` (`set = { M = "1200 kg" }` sets the included file's parameter
//! `M`), and `--set M=1200kg` sets one of the file a run starts from. A cycle of
//! definitions, an unknown name and a dimension that does not fit are errors at the value.

use std::collections::HashMap;
use std::sync::LazyLock;

use super::error::{did_you_mean, Diagnostic};
use super::node::{Key, Node, Value};
use super::units::{number_end, parse_quantity, parse_unit, Dimension, Quantity};

/// The most tokens an expression may have.
pub const MAX_TOKENS: usize = 1000;

/// The deepest nesting of parentheses, powers and calls in an expression.
pub const MAX_DEPTH: usize = 64;

/// The functions of expressions.
const FUNCTIONS: [&str; 10] = [
    "sqrt", "abs", "min", "max", "sin", "cos", "tan", "atan", "exp", "ln",
];

/// The constants of expressions: π and the standard gravity (m/s²).
const CONSTANTS: [(&str, f64, Dimension); 2] = [
    ("pi", std::f64::consts::PI, Dimension::NONE),
    (
        "g_n",
        clutchwork_components::G_N,
        Dimension([1, 0, -2, 0, 0, 0]),
    ),
];

/// A value in coherent SI and its dimension; `None` for a bare number, which is SI in
/// whatever it sets and is not checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measure {
    /// The value in coherent SI units.
    pub si: f64,
    /// The dimension, if known.
    pub dimension: Option<Dimension>,
}

/// A number a file writes as a string: a quantity as written (`"30 rpm"`) or the value of
/// an expression.
#[derive(Clone, Debug, PartialEq)]
pub enum Written {
    /// A number with an optional unit, as [`parse_quantity`] reads it.
    Quantity(Quantity),
    /// An expression of the file's parameters.
    Expression(Measure),
}

/// The parameters of one file, evaluated.
#[derive(Clone, Debug, Default)]
pub struct Parameters {
    values: HashMap<String, Measure>,
    /// The names in the order written.
    names: Vec<String>,
}

/// A file without parameters.
pub static NONE: LazyLock<Parameters> = LazyLock::new(Parameters::default);

impl Parameters {
    /// Reads a `[parameters]` table, each definition replaced by the override of its name
    /// in `overrides` if there is one (already in the units and scope of where it was
    /// written: an including file, the command line).
    pub fn read(table: &Node, overrides: &[(String, Node)]) -> Result<Parameters, Diagnostic> {
        let Some(entries) = table.entries() else {
            return Err(Diagnostic::at(
                &table.span,
                format!("'parameters' must be a table, not {}", table.value.kind()),
            ));
        };
        let mut defs: Vec<(&Key, &Node)> = Vec::with_capacity(entries.len());
        for (key, node) in entries {
            if !valid_name(&key.name) {
                return Err(Diagnostic::at(
                    &key.span,
                    format!(
                        "'{}' is not a parameter name: a letter or '_', then letters, digits \
                         or '_'",
                        key.name
                    ),
                ));
            }
            if FUNCTIONS.contains(&key.name.as_str())
                || CONSTANTS.iter().any(|(c, _, _)| *c == key.name)
            {
                return Err(Diagnostic::at(
                    &key.span,
                    format!(
                        "'{}' is a function or constant of expressions; name the parameter \
                         otherwise",
                        key.name
                    ),
                ));
            }
            let node = overrides
                .iter()
                .rev()
                .find(|(name, _)| *name == key.name)
                .map_or(node, |(_, n)| n);
            defs.push((key, node));
        }
        let index: HashMap<&str, usize> = defs
            .iter()
            .enumerate()
            .map(|(i, (k, _))| (k.name.as_str(), i))
            .collect();
        let names = || defs.iter().map(|(k, _)| k.name.as_str());
        // Parse each definition and find what it reads.
        let mut parsed: Vec<Option<Expr>> = Vec::with_capacity(defs.len());
        let mut reads: Vec<Vec<usize>> = Vec::with_capacity(defs.len());
        for (key, node) in &defs {
            let (expr, used) = match &node.value {
                Value::Integer(_) | Value::Float(_) => (None, Vec::new()),
                Value::String(text) => {
                    let expr = parse(text).map_err(|e| {
                        Diagnostic::at(&node.span, format!("parameter '{}': {e}", key.name))
                    })?;
                    let mut used = Vec::new();
                    for name in expr.names() {
                        if CONSTANTS.iter().any(|(c, _, _)| *c == name) {
                            continue;
                        }
                        let i = index.get(name).copied().ok_or_else(|| {
                            let hint = did_you_mean(name, names()).unwrap_or_default();
                            Diagnostic::at(
                                &node.span,
                                format!(
                                    "parameter '{}': unknown name '{name}' in '{text}'{hint}",
                                    key.name
                                ),
                            )
                        })?;
                        used.push(i);
                    }
                    (Some(expr), used)
                }
                v => {
                    return Err(Diagnostic::at(
                        &node.span,
                        format!(
                            "parameter '{}' must be a number or a string (\"1000 kg\", \"M * \
                             r^2\"), not {}",
                            key.name,
                            v.kind()
                        ),
                    ))
                }
            };
            parsed.push(expr);
            reads.push(used);
        }
        let order = evaluation_order(&reads).map_err(|cycle| {
            let chain: Vec<&str> = cycle.iter().map(|&i| defs[i].0.name.as_str()).collect();
            let (key, _) = defs[cycle[0]];
            Diagnostic::at(
                &key.span,
                format!(
                    "the parameters are defined in a cycle: {}",
                    chain.join(" -> ")
                ),
            )
        })?;
        let mut params = Parameters {
            values: HashMap::with_capacity(defs.len()),
            names: defs.iter().map(|(k, _)| k.name.clone()).collect(),
        };
        for i in order {
            let (key, node) = defs[i];
            let value = match (&node.value, &parsed[i]) {
                (Value::Integer(n), _) => Measure {
                    si: *n as f64,
                    dimension: None,
                },
                (Value::Float(x), _) => Measure {
                    si: *x,
                    dimension: None,
                },
                (Value::String(text), Some(expr)) => {
                    params.measure_of(text, expr).map_err(|e| {
                        Diagnostic::at(&node.span, format!("parameter '{}': {e}", key.name))
                    })?
                }
                _ => unreachable!("every definition is a number or a parsed string"),
            };
            params.values.insert(key.name.clone(), value);
        }
        Ok(params)
    }

    /// The parameter `name`, if the file defines it.
    pub fn get(&self, name: &str) -> Option<Measure> {
        self.values.get(name).copied()
    }

    /// The names, in the order written.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(String::as_str)
    }

    /// The value of `text`, a number written as a string: a quantity (`"30 rpm"`, which
    /// keeps the unit written) or an expression of these parameters.
    pub fn evaluate(&self, text: &str) -> Result<Written, String> {
        if let Some(q) = self.plain_quantity(text) {
            return Ok(Written::Quantity(q));
        }
        let value = self.expression(text);
        if value.is_err() && self.names.is_empty() {
            // Where a file has no parameters, a string that is no number is most likely a
            // quantity mistyped: say what a quantity is.
            parse_quantity(text).map_err(|e| e.to_string())?;
        }
        value
    }

    fn expression(&self, text: &str) -> Result<Written, String> {
        let expr = parse(text)?;
        for name in expr.names() {
            let known =
                self.values.contains_key(name) || CONSTANTS.iter().any(|(c, _, _)| *c == name);
            if !known {
                let hint = did_you_mean(name, self.names()).unwrap_or_else(|| {
                    if self.names.is_empty() {
                        " (the file has no [parameters])".into()
                    } else {
                        String::new()
                    }
                });
                return Err(format!("unknown name '{name}' in '{text}'{hint}"));
            }
        }
        self.measure_of(text, &expr).map(Written::Expression)
    }

    /// `text` as a plain quantity, if it is one: a number and a unit whose every part is a
    /// unit and none a parameter's name (so `"1 m t"` is a metre-tonne only where `t` is
    /// no parameter).
    fn plain_quantity(&self, text: &str) -> Option<Quantity> {
        let q = parse_quantity(text).ok()?;
        if let Some((unit, _)) = &q.unit {
            let plain = unit
                .split_whitespace()
                .all(|part| parse_unit(part).is_ok() && !self.values.contains_key(part));
            if !plain {
                return None;
            }
        }
        Some(q)
    }

    fn measure_of(&self, text: &str, expr: &Expr) -> Result<Measure, String> {
        let m = expr.eval(self)?;
        if !m.si.is_finite() {
            return Err(format!("'{text}' is not a finite number"));
        }
        Ok(m)
    }
}

/// The order in which definitions are evaluated, each after what it reads (`reads[i]`), or
/// a cycle (its members, the first again at the end). Depth-first, without recursion.
fn evaluation_order(reads: &[Vec<usize>]) -> Result<Vec<usize>, Vec<usize>> {
    #[derive(Clone, Copy, PartialEq)]
    enum State {
        New,
        Open,
        Done,
    }
    let mut state = vec![State::New; reads.len()];
    let mut order = Vec::with_capacity(reads.len());
    for root in 0..reads.len() {
        if state[root] != State::New {
            continue;
        }
        // (definition, how many of its reads are done)
        let mut stack = vec![(root, 0)];
        state[root] = State::Open;
        while let Some(&mut (i, ref mut next)) = stack.last_mut() {
            if let Some(&j) = reads[i].get(*next) {
                *next += 1;
                match state[j] {
                    State::Done => {}
                    State::Open => {
                        let from = stack.iter().position(|(k, _)| *k == j).unwrap_or(0);
                        let mut cycle: Vec<usize> = stack[from..].iter().map(|(k, _)| *k).collect();
                        cycle.push(j);
                        return Err(cycle);
                    }
                    State::New => {
                        state[j] = State::Open;
                        stack.push((j, 0));
                    }
                }
            } else {
                state[i] = State::Done;
                order.push(i);
                stack.pop();
            }
        }
    }
    Ok(order)
}

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// An expression, parsed.
#[derive(Clone, Debug)]
enum Expr {
    /// A number, with the dimension of its unit (none written: a pure number).
    Number(f64, Dimension),
    Name(String),
    Negate(Box<Expr>),
    Binary(char, Box<Expr>, Box<Expr>),
    Call(String, Vec<Expr>),
}

impl Expr {
    /// The names it reads (parameters and constants), each once, in order.
    fn names(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        let mut todo = vec![self];
        while let Some(e) = todo.pop() {
            match e {
                Expr::Number(..) => {}
                Expr::Name(n) => {
                    if !out.contains(&n.as_str()) {
                        out.push(n);
                    }
                }
                Expr::Negate(a) => todo.push(a),
                Expr::Binary(_, a, b) => todo.extend([b.as_ref(), a.as_ref()]),
                Expr::Call(_, args) => todo.extend(args.iter().rev()),
            }
        }
        out
    }

    /// Its value, with `params` for the names (each of which has a value).
    fn eval(&self, params: &Parameters) -> Result<Measure, String> {
        Ok(match self {
            Expr::Number(x, d) => Measure {
                si: *x,
                dimension: Some(*d),
            },
            Expr::Name(n) => match CONSTANTS.iter().find(|(c, _, _)| c == n) {
                Some((_, v, d)) => Measure {
                    si: *v,
                    dimension: Some(*d),
                },
                None => params.get(n).ok_or_else(|| format!("unknown name '{n}'"))?,
            },
            Expr::Negate(a) => {
                let m = a.eval(params)?;
                Measure { si: -m.si, ..m }
            }
            Expr::Binary(op, a, b) => binary(*op, a.eval(params)?, b.eval(params)?)?,
            Expr::Call(f, args) => {
                let values = args
                    .iter()
                    .map(|a| a.eval(params))
                    .collect::<Result<Vec<_>, _>>()?;
                call(f, &values)?
            }
        })
    }
}

fn describe(d: Option<Dimension>) -> String {
    d.map_or_else(|| "a bare number".into(), Dimension::describe)
}

fn binary(op: char, a: Measure, b: Measure) -> Result<Measure, String> {
    let both = |f: fn(Dimension, Dimension) -> Option<Dimension>| match (a.dimension, b.dimension) {
        (Some(x), Some(y)) => f(x, y).map(Some).ok_or("exponents out of range"),
        _ => Ok(None),
    };
    Ok(match op {
        '+' | '-' => {
            let dimension = match (a.dimension, b.dimension) {
                (Some(x), Some(y)) if x != y => {
                    return Err(format!(
                        "cannot {} {} and {}",
                        if op == '+' { "add" } else { "subtract" },
                        x.describe(),
                        y.describe()
                    ))
                }
                (Some(x), _) | (_, Some(x)) => Some(x),
                (None, None) => None,
            };
            let si = if op == '+' { a.si + b.si } else { a.si - b.si };
            Measure { si, dimension }
        }
        '*' => Measure {
            si: a.si * b.si,
            dimension: both(|x, y| x.times(y, 1))?,
        },
        '/' => Measure {
            si: a.si / b.si,
            dimension: both(|x, y| x.times(y, -1))?,
        },
        '^' => {
            if let Some(d) = b.dimension.filter(|d| *d != Dimension::NONE) {
                return Err(format!(
                    "an exponent must be a pure number, not {}",
                    d.describe()
                ));
            }
            let dimension = match a.dimension {
                Some(d) if d != Dimension::NONE => Some(d.power(b.si).ok_or_else(|| {
                    format!(
                        "{} to the power {} has no whole exponents",
                        d.describe(),
                        b.si
                    )
                })?),
                d => d,
            };
            Measure {
                si: a.si.powf(b.si),
                dimension,
            }
        }
        _ => unreachable!("the parser makes only + - * / ^"),
    })
}

fn call(f: &str, args: &[Measure]) -> Result<Measure, String> {
    let arity = if matches!(f, "min" | "max") { 2 } else { 1 };
    if args.len() != arity {
        return Err(format!(
            "{f} takes {arity} argument{}, not {}",
            if arity == 1 { "" } else { "s" },
            args.len()
        ));
    }
    let a = args[0];
    let pure = |name: &str| match a.dimension {
        Some(d) if d != Dimension::NONE => Err(format!(
            "{name} takes a pure number (an angle in rad), not {}",
            d.describe()
        )),
        _ => Ok(()),
    };
    let value = |si: f64| Measure {
        si,
        dimension: a.dimension,
    };
    let number = |si: f64| Measure {
        si,
        dimension: a.dimension.map(|_| Dimension::NONE),
    };
    Ok(match f {
        "sqrt" => Measure {
            si: a.si.sqrt(),
            dimension: match a.dimension {
                Some(d) => Some(d.power(0.5).ok_or_else(|| {
                    format!("the square root of {} has no whole exponents", d.describe())
                })?),
                None => None,
            },
        },
        "abs" => value(a.si.abs()),
        "min" | "max" => {
            let b = args[1];
            if let (Some(x), Some(y)) = (a.dimension, b.dimension) {
                if x != y {
                    return Err(format!(
                        "{f} of {} and {}",
                        describe(Some(x)),
                        describe(Some(y))
                    ));
                }
            }
            let si = if f == "min" {
                a.si.min(b.si)
            } else {
                a.si.max(b.si)
            };
            Measure {
                si,
                dimension: a.dimension.or(b.dimension),
            }
        }
        _ => {
            pure(f)?;
            let si = match f {
                "sin" => a.si.sin(),
                "cos" => a.si.cos(),
                "tan" => a.si.tan(),
                "atan" => a.si.atan(),
                "exp" => a.si.exp(),
                "ln" => a.si.ln(),
                _ => unreachable!("the parser takes only the functions listed"),
            };
            number(si)
        }
    })
}

#[derive(Clone, Debug, PartialEq)]
enum Token {
    Number(f64, Dimension),
    Name(String),
    Op(char),
}

/// Whether `c` can start a unit written after a number.
fn unit_start(c: char) -> bool {
    c.is_alphabetic() || matches!(c, '%' | '°' | 'µ' | 'μ' | 'Ω')
}

fn tokens(text: &str) -> Result<Vec<Token>, String> {
    let mut out = Vec::new();
    let mut rest = text.trim_start();
    while let Some(c) = rest.chars().next() {
        if out.len() >= MAX_TOKENS {
            return Err(format!("an expression has at most {MAX_TOKENS} tokens"));
        }
        if c.is_ascii_digit() || c == '.' {
            let end = number_end(rest);
            let number = &rest[..end];
            let after = rest[end..].trim_start();
            let unit_len = if after.starts_with(unit_start) {
                after
                    .find(|c: char| c.is_whitespace() || "()+,*".contains(c))
                    .unwrap_or(after.len())
            } else {
                0
            };
            let unit = &after[..unit_len];
            let q = parse_quantity(&format!("{number} {unit}")).map_err(|e| {
                let hint = if unit.contains('/') {
                    "; write operators with spaces around them ('5 m / r')"
                } else if !unit.is_empty() && parse_unit(unit).is_err() {
                    "; write '*' to multiply by a parameter ('2 * M')"
                } else {
                    ""
                };
                format!("{e}{hint}")
            })?;
            let dimension = q.unit.map_or(Dimension::NONE, |(_, u)| u.dimension);
            out.push(Token::Number(q.si, dimension));
            rest = &after[unit_len..];
        } else if c.is_ascii_alphabetic() || c == '_' {
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            out.push(Token::Name(rest[..end].to_string()));
            rest = &rest[end..];
        } else if "+-*/^(),".contains(c) {
            out.push(Token::Op(c));
            rest = &rest[1..];
        } else {
            return Err(format!("unexpected '{c}'"));
        }
        rest = rest.trim_start();
    }
    Ok(out)
}

/// Parses an expression (precedence climbing; nesting bounded by [`MAX_DEPTH`]).
fn parse(text: &str) -> Result<Expr, String> {
    let tokens = tokens(text).map_err(|e| format!("'{text}': {e}"))?;
    if tokens.is_empty() {
        return Err("an empty string is not a number".into());
    }
    let mut p = Parser {
        tokens: &tokens,
        at: 0,
        depth: 0,
    };
    let e = p.sum().map_err(|e| format!("'{text}': {e}"))?;
    match p.tokens.get(p.at) {
        None => Ok(e),
        Some(t) => Err(format!(
            "'{text}': unexpected {} (an operator is missing?)",
            show(t)
        )),
    }
}

fn show(t: &Token) -> String {
    match t {
        Token::Number(x, _) => format!("number {x}"),
        Token::Name(n) => format!("'{n}'"),
        Token::Op(c) => format!("'{c}'"),
    }
}

struct Parser<'t> {
    tokens: &'t [Token],
    at: usize,
    depth: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<&Token> {
        self.tokens.get(self.at)
    }

    fn eat(&mut self, op: char) -> bool {
        if self.peek() == Some(&Token::Op(op)) {
            self.at += 1;
            true
        } else {
            false
        }
    }

    fn deeper(&mut self) -> Result<(), String> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(format!("nested more than {MAX_DEPTH} deep"));
        }
        Ok(())
    }

    fn sum(&mut self) -> Result<Expr, String> {
        let mut e = self.product()?;
        loop {
            let op = if self.eat('+') {
                '+'
            } else if self.eat('-') {
                '-'
            } else {
                return Ok(e);
            };
            e = Expr::Binary(op, Box::new(e), Box::new(self.product()?));
        }
    }

    fn product(&mut self) -> Result<Expr, String> {
        let mut e = self.unary()?;
        loop {
            let op = if self.eat('*') {
                '*'
            } else if self.eat('/') {
                '/'
            } else {
                return Ok(e);
            };
            e = Expr::Binary(op, Box::new(e), Box::new(self.unary()?));
        }
    }

    fn unary(&mut self) -> Result<Expr, String> {
        self.deeper()?;
        let e = if self.eat('-') {
            Expr::Negate(Box::new(self.unary()?))
        } else if self.eat('+') {
            self.unary()?
        } else {
            self.power()?
        };
        self.depth -= 1;
        Ok(e)
    }

    /// `a ^ b`, right-associative, binding tighter than a sign (`-x^2` is `-(x^2)`).
    fn power(&mut self) -> Result<Expr, String> {
        let base = self.atom()?;
        if self.eat('^') {
            let exponent = self.unary()?;
            return Ok(Expr::Binary('^', Box::new(base), Box::new(exponent)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Expr, String> {
        let Some(t) = self.peek().cloned() else {
            return Err("it ends where a number or a name is expected".into());
        };
        self.at += 1;
        match t {
            Token::Number(x, d) => Ok(Expr::Number(x, d)),
            Token::Op('(') => {
                let e = self.sum()?;
                if !self.eat(')') {
                    return Err("a ')' is missing".into());
                }
                Ok(e)
            }
            Token::Name(n) if self.eat('(') => {
                if !FUNCTIONS.contains(&n.as_str()) {
                    return Err(format!(
                        "'{n}' is no function{}",
                        did_you_mean(&n, FUNCTIONS).unwrap_or_default()
                    ));
                }
                let mut args = vec![self.sum()?];
                while self.eat(',') {
                    args.push(self.sum()?);
                }
                if !self.eat(')') {
                    return Err(format!("a ')' is missing after the arguments of {n}"));
                }
                Ok(Expr::Call(n, args))
            }
            Token::Name(n) => Ok(Expr::Name(n)),
            t => Err(format!("unexpected {}", show(&t))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::file::node::{parse as parse_file, Format, Origin, Source};
    use std::sync::Arc;

    fn params(text: &str) -> Result<Parameters, Diagnostic> {
        let source = Arc::new(Source {
            origin: Origin::Argument("test".into()),
            text: text.to_string(),
        });
        let root = parse_file(&source, Format::Toml).unwrap();
        Parameters::read(&root, &[])
    }

    fn value(p: &Parameters, name: &str) -> Measure {
        p.get(name).unwrap()
    }

    #[test]
    fn definitions_in_any_order_with_their_dimensions() {
        let p = params(
            "Jv = \"M * r^2 / G^2\"\nM = \"1000 kg\"\nr = \"0.3 m\"\nG = 2\n\
             w = \"30 rpm\"\nK = 1.0115\nu = \"K * w\"\nt = \"2 * pi / w\"",
        )
        .unwrap();
        let jv = value(&p, "Jv");
        assert!((jv.si - 22.5).abs() < 1e-12);
        // G is a bare number, so Jv is unchecked; M * r^2 alone is a moment of inertia.
        assert_eq!(jv.dimension, None);
        let w = value(&p, "w");
        assert!((w.si - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(w.dimension, Some(parse_unit("rad/s").unwrap().dimension));
        assert!((value(&p, "u").si - 1.0115 * std::f64::consts::PI).abs() < 1e-12);
        let t = value(&p, "t");
        assert!((t.si - 2.0).abs() < 1e-12);
        assert_eq!(t.dimension, Some(parse_unit("s").unwrap().dimension));
        let e = p.evaluate("M * r^2").unwrap();
        let Written::Expression(m) = e else {
            panic!("{e:?}")
        };
        assert_eq!(m.dimension, Some(parse_unit("kg.m2").unwrap().dimension));
        assert!((m.si - 90.0).abs() < 1e-12);
    }

    #[test]
    fn quantities_stay_as_written() {
        let p = params("t = 5").unwrap();
        for text in [
            "30 rpm",
            "0.5 kg.m2",
            "36 km/h",
            "-1.5e-3 H",
            "5 kg m2",
            "7",
        ] {
            assert!(
                matches!(p.evaluate(text), Ok(Written::Quantity(_))),
                "{text}"
            );
        }
        // `t` is a parameter here, not a tonne.
        let Ok(Written::Expression(m)) = p.evaluate("2 m * t") else {
            panic!()
        };
        assert_eq!(m.si, 10.0);
    }

    #[test]
    fn operators_and_functions() {
        let p = params("a = \"3 m\"\nb = \"4 m\"").unwrap();
        let si = |t: &str| match p.evaluate(t).unwrap() {
            Written::Expression(m) => m.si,
            Written::Quantity(q) => q.si,
        };
        assert!((si("sqrt(a^2 + b^2)") - 5.0).abs() < 1e-12);
        assert!((si("-a^2") + 9.0).abs() < 1e-12);
        assert!((si("2^3^2") - 512.0).abs() < 1e-9);
        assert!((si("max(a, b) - min(a, b)") - 1.0).abs() < 1e-12);
        assert!((si("atan(a / b)") - (0.75f64).atan()).abs() < 1e-12);
        assert!((si("10 m/s2 * 2 s") - 20.0).abs() < 1e-12);
        assert!((si("g_n * 1000 kg") - 9806.65).abs() < 1e-9);
    }

    #[test]
    fn errors() {
        let p = params("a = \"3 m\"\nM = \"1 kg\"").unwrap();
        let err = |t: &str| p.evaluate(t).unwrap_err();
        assert!(
            err("a + M").contains("cannot add a length and a mass"),
            "{}",
            err("a + M")
        );
        assert!(err("aa * 2").contains("unknown name 'aa'"));
        assert!(err("aa * 2").contains("did you mean 'a'"));
        assert!(err("2 M").contains("write '*'"), "{}", err("2 M"));
        assert!(err("sin(a)").contains("pure number"));
        assert!(err("sqrt(a)").contains("no whole exponents"));
        assert!(err("a ^ a").contains("exponent must be a pure number"));
        assert!(err("(a").contains("')' is missing"));
        assert!(err("a a").contains("operator is missing"));
        assert!(err("a / 0").contains("not a finite number"));
        assert!(err("foo(a)").contains("no function"));
        assert!(err(&"(".repeat(100)).contains("nested more than"));
        assert!(err(&"1+".repeat(600)).contains("at most"));
        let cycle = params("a = \"b\"\nb = \"2 * c\"\nc = \"a\"").unwrap_err();
        assert!(
            cycle.message.contains("cycle: a -> b -> c -> a"),
            "{}",
            cycle.message
        );
        let unknown = params("a = \"bb\"\nb = 1").unwrap_err();
        assert!(
            unknown.message.contains("unknown name 'bb'"),
            "{}",
            unknown.message
        );
        assert!(params("pi = 3").unwrap_err().message.contains("constant"));
        assert!(params("a = true")
            .unwrap_err()
            .message
            .contains("not a boolean"));
    }

    #[test]
    fn a_long_chain_of_definitions_needs_no_recursion() {
        let mut text = String::from("p0 = \"1 m\"\n");
        for k in 1..20_000 {
            text.push_str(&format!("p{k} = \"p{} + 1 m\"\n", k - 1));
        }
        let p = params(&text).unwrap();
        assert_eq!(value(&p, "p19999").si, 20_000.0);
    }
}
