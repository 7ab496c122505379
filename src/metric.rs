//! Metrics of a run: small expressions over the recorded variables that reduce to a number,
//! such as `max(abs(motor.la.i))`, `final(wheel.flange_a.w)` or `time_above(load.w, 1)`.
//!
//! An expression combines numbers, variables (their samples over time, event instants as
//! two samples) and functions with `+ - * / ^` and parentheses. Functions of a series:
//!
//! | function | value |
//! | --- | --- |
//! | `abs(s)` | the series of absolute values (also of a number) |
//! | `der(s)` | the backward difference quotient, a series (event instants dropped) |
//! | `max(s)`, `min(s)` | the largest / smallest sample |
//! | `argmax(s)`, `argmin(s)` | the time of the largest / smallest sample |
//! | `initial(s)`, `final(s)` | the first / last sample |
//! | `mean(s)` | the time average (trapezoidal) |
//! | `integral(s)` | the time integral (trapezoidal) |
//! | `at(s, t)` | the value at time `t` within the samples (the value after an event at an event instant) |
//! | `time_above(s, x)` | the total time during which `s > x` |
//! | `first_above(s, x)` | the first time `s > x` |
//!
//! A metric must reduce to a number: `max(abs(der(wheel.flange_a.w)))` is one, `abs(x)` is
//! not, and [`Metric::parse`] says so before any run. It has at most [`MAX_NODES`] numbers,
//! variables, operators and calls, nested at most [`MAX_NESTING`] parentheses, calls or
//! signs deep (which bounds the stack its parsing and evaluation use). Its value is a
//! finite number or an error that says why not (a division by zero, an overflow, `at`
//! outside the samples, `first_above` of a series that never rises above): never `inf` or
//! NaN.

use std::fmt;
use std::sync::Arc;

use clutchwork_core::model::error::number;
use clutchwork_solvers::SimResult;

use crate::file::units::Dimension;

/// The most numbers, variables, operators and function calls in one metric.
pub const MAX_NODES: usize = 256;

/// The deepest nesting of parentheses, calls and signs in one metric.
pub const MAX_NESTING: usize = 64;

/// A metric that could not be parsed or evaluated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("metric '{metric}': {message}")]
pub struct MetricError {
    /// The metric's text.
    pub metric: String,
    /// What is wrong.
    pub message: String,
}

/// A parsed metric.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// The text as given.
    pub text: String,
    expr: Expr,
}

#[derive(Clone, Debug, PartialEq)]
enum Expr {
    Number(f64),
    Var(String),
    Neg(Box<Expr>),
    Binary(char, Box<Expr>, Box<Expr>),
    Call(Function, Vec<Expr>),
}

/// The functions, with their arity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Function {
    Abs,
    Der,
    Max,
    Min,
    ArgMax,
    ArgMin,
    Initial,
    Final,
    Mean,
    Integral,
    At,
    TimeAbove,
    FirstAbove,
}

const FUNCTIONS: [(&str, Function, usize); 13] = [
    ("abs", Function::Abs, 1),
    ("der", Function::Der, 1),
    ("max", Function::Max, 1),
    ("min", Function::Min, 1),
    ("argmax", Function::ArgMax, 1),
    ("argmin", Function::ArgMin, 1),
    ("initial", Function::Initial, 1),
    ("final", Function::Final, 1),
    ("mean", Function::Mean, 1),
    ("integral", Function::Integral, 1),
    ("at", Function::At, 2),
    ("time_above", Function::TimeAbove, 2),
    ("first_above", Function::FirstAbove, 2),
];

impl Function {
    fn name(self) -> &'static str {
        FUNCTIONS
            .iter()
            .find(|(_, g, _)| *g == self)
            .map_or("?", |(n, _, _)| *n)
    }
}

/// What an expression is, known before any run: a number, or a series sampled at the
/// output times with `der` applied `ders` times (each drops a sample and the event
/// instants, so series of different `ders` are sampled at different times).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Number,
    Series { ders: usize },
}

/// Samples over time.
#[derive(Clone, Debug)]
struct Series {
    t: Arc<Vec<f64>>,
    y: Vec<f64>,
}

#[derive(Clone, Debug)]
enum Val {
    Num(f64),
    Series(Series),
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// An expression as text, parenthesised where its precedence needs it.
impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn precedence(e: &Expr) -> u8 {
            match e {
                Expr::Binary('+' | '-', ..) => 1,
                Expr::Binary('*' | '/', ..) => 2,
                Expr::Neg(_) => 3,
                Expr::Binary(..) => 4,
                _ => 5,
            }
        }
        let operand = |e: &Expr, least: u8, f: &mut fmt::Formatter<'_>| {
            if precedence(e) < least {
                write!(f, "({e})")
            } else {
                write!(f, "{e}")
            }
        };
        match self {
            Expr::Number(x) => f.write_str(&number(*x)),
            Expr::Var(v) => f.write_str(v),
            Expr::Neg(a) => {
                f.write_str("-")?;
                operand(a, 3, f)
            }
            Expr::Binary(op, a, b) => {
                let p = precedence(self);
                // Left-associative but for '^': the other side needs the stricter bound.
                let (left, right) = if *op == '^' { (p + 1, p) } else { (p, p + 1) };
                operand(a, left, f)?;
                write!(f, " {op} ")?;
                operand(b, right, f)
            }
            Expr::Call(g, args) => {
                write!(f, "{}(", g.name())?;
                for (k, a) in args.iter().enumerate() {
                    if k > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{a}")?;
                }
                f.write_str(")")
            }
        }
    }
}

impl Expr {
    /// Whether it reads no variable (its value is known before any run).
    fn is_constant(&self) -> bool {
        match self {
            Expr::Number(_) => true,
            Expr::Var(_) => false,
            Expr::Neg(a) => a.is_constant(),
            Expr::Binary(_, a, b) => a.is_constant() && b.is_constant(),
            Expr::Call(_, args) => args.iter().all(Expr::is_constant),
        }
    }
}

impl Metric {
    /// Parses a metric and checks that it reduces to a number (each function given what
    /// it takes, series combined only where sampled alike), and that its constant parts
    /// are finite.
    pub fn parse(text: &str) -> Result<Metric, MetricError> {
        let mut p = Parser {
            chars: text.char_indices().collect(),
            pos: 0,
            text,
            depth: 0,
            nodes: 0,
        };
        let expr = p.expr()?;
        p.skip_ws();
        if p.pos < p.chars.len() {
            return Err(p.error("unexpected text"));
        }
        let metric = Metric {
            text: text.to_string(),
            expr,
        };
        if metric.kind(&metric.expr)? != Kind::Number {
            return Err(metric.error(
                "it is a series, not a number: reduce it with max, min, final, mean, integral, …",
            ));
        }
        Ok(metric)
    }

    /// What `e` is, or why it is not well formed.
    fn kind(&self, e: &Expr) -> Result<Kind, MetricError> {
        let kind = match e {
            Expr::Number(_) => Kind::Number,
            Expr::Var(_) => Kind::Series { ders: 0 },
            Expr::Neg(a) => self.kind(a)?,
            Expr::Binary(_, a, b) => match (self.kind(a)?, self.kind(b)?) {
                (Kind::Number, k) | (k, Kind::Number) => k,
                (x, y) if x == y => x,
                _ => {
                    return Err(self.error(format!(
                        "{e}: the two series are sampled at different times (one went through \
                         der more often)"
                    )))
                }
            },
            Expr::Call(f, args) => {
                let kinds = args
                    .iter()
                    .map(|a| self.kind(a))
                    .collect::<Result<Vec<_>, _>>()?;
                if kinds.get(1).is_some_and(|k| *k != Kind::Number) {
                    return Err(self.error(format!(
                        "{e}: the second argument of {} must be a number, not a series",
                        f.name()
                    )));
                }
                match (f, kinds[0]) {
                    (Function::Abs, k) => k,
                    (Function::Der, Kind::Series { ders }) => Kind::Series { ders: ders + 1 },
                    (_, Kind::Series { .. }) => Kind::Number,
                    (_, Kind::Number) => {
                        return Err(self.error(format!(
                            "{e}: {} needs a variable's series, not a number",
                            f.name()
                        )))
                    }
                }
            }
        };
        if kind == Kind::Number && e.is_constant() {
            // Known now: a division by zero or an overflow is an error before any run.
            self.eval(e, &SimResult::default(), &Arc::new(Vec::new()))?;
        }
        Ok(kind)
    }

    /// The variables it reads.
    pub fn variables(&self) -> Vec<String> {
        fn walk(e: &Expr, out: &mut Vec<String>) {
            match e {
                Expr::Number(_) => {}
                Expr::Var(v) => {
                    if !out.contains(v) {
                        out.push(v.clone());
                    }
                }
                Expr::Neg(a) => walk(a, out),
                Expr::Binary(_, a, b) => {
                    walk(a, out);
                    walk(b, out);
                }
                Expr::Call(_, args) => args.iter().for_each(|a| walk(a, out)),
            }
        }
        let mut out = Vec::new();
        walk(&self.expr, &mut out);
        out
    }

    /// The dimension of its value, from the dimensions of the variables it reads
    /// (`dimension_of`): `max(motor.la.i)` is a current, `der(w)` an angular acceleration,
    /// `time_above(w, 1)` a time. `None` where it cannot be told: a variable of no known
    /// unit, a sum of unlike quantities, a power by a non-number.
    pub fn dimension(&self, dimension_of: &dyn Fn(&str) -> Option<Dimension>) -> Option<Dimension> {
        const TIME: Dimension = Dimension([0, 0, 1, 0, 0, 0]);
        fn walk(e: &Expr, of: &dyn Fn(&str) -> Option<Dimension>) -> Option<Dimension> {
            Some(match e {
                Expr::Number(_) => Dimension::NONE,
                Expr::Var(v) => of(v)?,
                Expr::Neg(a) => walk(a, of)?,
                Expr::Binary(op, a, b) => {
                    let (da, db) = (walk(a, of)?, walk(b, of)?);
                    match op {
                        '*' => da.times(db, 1)?,
                        '/' => da.times(db, -1)?,
                        '^' => match **b {
                            Expr::Number(n) => da.power(n)?,
                            _ if da == Dimension::NONE && db == Dimension::NONE => da,
                            _ => return None,
                        },
                        _ if da == db => da,
                        _ => return None,
                    }
                }
                Expr::Call(f, args) => {
                    let first = || walk(&args[0], of);
                    match f {
                        Function::Der => first()?.times(TIME, -1)?,
                        Function::Integral => first()?.times(TIME, 1)?,
                        Function::ArgMax
                        | Function::ArgMin
                        | Function::TimeAbove
                        | Function::FirstAbove => TIME,
                        Function::Abs
                        | Function::Max
                        | Function::Min
                        | Function::Initial
                        | Function::Final
                        | Function::Mean
                        | Function::At => first()?,
                    }
                }
            })
        }
        walk(&self.expr, dimension_of)
    }

    /// Checks that each `at(s, t)` whose time is a constant asks for a time within a run
    /// from `start` to `stop`, so that a time outside is an error before any run.
    pub fn check_times(&self, start: f64, stop: f64) -> Result<(), MetricError> {
        fn walk(m: &Metric, e: &Expr, range: (f64, f64)) -> Result<(), MetricError> {
            match e {
                Expr::Number(_) | Expr::Var(_) => Ok(()),
                Expr::Neg(a) => walk(m, a, range),
                Expr::Binary(_, a, b) => walk(m, a, range).and_then(|()| walk(m, b, range)),
                Expr::Call(f, args) => {
                    if let (Function::At, [_, t]) = (f, &args[..]) {
                        if t.is_constant() {
                            if let Val::Num(t) =
                                m.eval(t, &SimResult::default(), &Arc::default())?
                            {
                                if !(range.0..=range.1).contains(&t) {
                                    return Err(m.error(format!(
                                        "{e}: t = {} s is outside the run, from {} s to {} s",
                                        number(t),
                                        number(range.0),
                                        number(range.1)
                                    )));
                                }
                            }
                        }
                    }
                    args.iter().try_for_each(|a| walk(m, a, range))
                }
            }
        }
        walk(self, &self.expr, (start, stop))
    }

    /// Its value for a run (which must have recorded its variables): a finite number, or
    /// why there is none.
    pub fn evaluate(&self, result: &SimResult) -> Result<f64, MetricError> {
        let time = Arc::new(result.time.clone());
        match self.eval(&self.expr, result, &time)? {
            Val::Num(x) if x.is_finite() => Ok(x),
            Val::Num(x) => Err(self.error(format!("its value is {x}, not a finite number"))),
            Val::Series(_) => Err(self.error(
                "it is a series, not a number: reduce it with max, min, final, mean, integral, …",
            )),
        }
    }

    fn error(&self, message: impl Into<String>) -> MetricError {
        MetricError {
            metric: self.text.clone(),
            message: message.into(),
        }
    }

    fn eval(&self, e: &Expr, r: &SimResult, time: &Arc<Vec<f64>>) -> Result<Val, MetricError> {
        Ok(match e {
            Expr::Number(x) => Val::Num(*x),
            Expr::Var(v) => {
                let y = r
                    .column(v)
                    .ok_or_else(|| self.error(format!("the run did not record '{v}'")))?;
                if let Some(k) = y.iter().position(|x| !x.is_finite()) {
                    return Err(self.error(format!(
                        "the run recorded {} for '{v}' at t = {} s",
                        y[k],
                        number(time[k])
                    )));
                }
                Val::Series(Series {
                    t: time.clone(),
                    y: y.to_vec(),
                })
            }
            Expr::Neg(a) => match self.eval(a, r, time)? {
                Val::Num(x) => Val::Num(-x),
                Val::Series(s) => Val::Series(Series {
                    y: s.y.iter().map(|x| -x).collect(),
                    t: s.t,
                }),
            },
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.eval(a, r, time)?, self.eval(b, r, time)?);
                self.binary(e, *op, a, b)?
            }
            Expr::Call(f, args) => {
                let vals = args
                    .iter()
                    .map(|a| self.eval(a, r, time))
                    .collect::<Result<Vec<_>, _>>()?;
                self.call(e, *f, vals)?
            }
        })
    }

    /// Why `x op y` of finite operands is not finite.
    fn not_finite(&self, e: &Expr, op: char, x: f64, y: f64, at: Option<f64>) -> MetricError {
        let why = match op {
            '/' if y == 0.0 => "divides by zero",
            '^' if x == 0.0 && y < 0.0 => "divides by zero (zero to a negative power)",
            '^' if x < 0.0 && y.fract() != 0.0 => {
                "is not a number (a negative number to a fractional power)"
            }
            _ => "overflows",
        };
        let when = at.map_or(String::new(), |t| format!(" at t = {} s", number(t)));
        self.error(format!(
            "{e} {why}{when} ({} {op} {})",
            number(x),
            number(y)
        ))
    }

    fn binary(&self, e: &Expr, op: char, a: Val, b: Val) -> Result<Val, MetricError> {
        let f = |x: f64, y: f64| match op {
            '+' => x + y,
            '-' => x - y,
            '*' => x * y,
            '/' => x / y,
            _ => x.powf(y),
        };
        let series = |t: Arc<Vec<f64>>, pairs: &mut dyn Iterator<Item = (f64, f64)>| {
            let mut y = Vec::with_capacity(t.len());
            for (k, (a, b)) in pairs.enumerate() {
                let v = f(a, b);
                if !v.is_finite() {
                    return Err(self.not_finite(e, op, a, b, Some(t[k])));
                }
                y.push(v);
            }
            Ok(Val::Series(Series { t, y }))
        };
        match (a, b) {
            (Val::Num(x), Val::Num(y)) => match f(x, y) {
                v if v.is_finite() => Ok(Val::Num(v)),
                _ => Err(self.not_finite(e, op, x, y, None)),
            },
            (Val::Series(s), Val::Num(y)) => series(s.t, &mut s.y.iter().map(|&x| (x, y))),
            (Val::Num(x), Val::Series(s)) => series(s.t, &mut s.y.iter().map(|&y| (x, y))),
            (Val::Series(s), Val::Series(u)) => {
                if s.t.len() != u.t.len() || s.t.iter().zip(u.t.iter()).any(|(a, b)| a != b) {
                    return Err(self.error(format!(
                        "{e}: the two series are sampled at different times (one went through \
                         der more often)"
                    )));
                }
                series(s.t, &mut s.y.iter().copied().zip(u.y.iter().copied()))
            }
        }
    }

    fn call(&self, e: &Expr, f: Function, mut args: Vec<Val>) -> Result<Val, MetricError> {
        let name = f.name();
        let second = match args.len() {
            2 => match args.pop() {
                Some(Val::Num(x)) => Some(x),
                _ => {
                    return Err(
                        self.error(format!("the second argument of {name} must be a number"))
                    )
                }
            },
            _ => None,
        };
        let arg = args.pop().ok_or_else(|| self.error("missing argument"))?;
        let s = match arg {
            Val::Series(s) => s,
            Val::Num(x) if f == Function::Abs => return Ok(Val::Num(x.abs())),
            Val::Num(_) => {
                return Err(self.error(format!("{name} needs a variable's series, not a number")))
            }
        };
        if s.y.is_empty() {
            return Err(self.error(format!("{e}: there are no samples")));
        }
        let x = second.unwrap_or(0.0);
        let fold = |better: fn(f64, f64) -> bool| {
            let mut k = 0;
            for (i, &y) in s.y.iter().enumerate() {
                if better(y, s.y[k]) {
                    k = i;
                }
            }
            k
        };
        let finite = |v: f64| {
            if v.is_finite() {
                Ok(Val::Num(v))
            } else {
                Err(self.error(format!("{e} overflows")))
            }
        };
        let (first, last) = (s.t[0], s.t[s.t.len() - 1]);
        Ok(match f {
            Function::Der => {
                let (mut t, mut y) = (Vec::new(), Vec::new());
                for k in 1..s.t.len() {
                    let dt = s.t[k] - s.t[k - 1];
                    if dt > 0.0 {
                        let slope = (s.y[k] - s.y[k - 1]) / dt;
                        if !slope.is_finite() {
                            return Err(
                                self.error(format!("{e} overflows at t = {} s", number(s.t[k])))
                            );
                        }
                        t.push(s.t[k]);
                        y.push(slope);
                    }
                }
                Val::Series(Series { t: Arc::new(t), y })
            }
            Function::Max => Val::Num(s.y[fold(|a, b| a > b)]),
            Function::Min => Val::Num(s.y[fold(|a, b| a < b)]),
            Function::ArgMax => Val::Num(s.t[fold(|a, b| a > b)]),
            Function::ArgMin => Val::Num(s.t[fold(|a, b| a < b)]),
            Function::Initial => Val::Num(s.y[0]),
            Function::Final => Val::Num(s.y[s.y.len() - 1]),
            Function::Integral => finite(integral(&s))?,
            Function::Mean => {
                let span = last - first;
                finite(if span > 0.0 {
                    integral(&s) / span
                } else {
                    s.y[0]
                })?
            }
            Function::At => {
                if !(first..=last).contains(&x) {
                    return Err(self.error(format!(
                        "{e}: t = {} s is outside the samples, from {} s to {} s",
                        number(x),
                        number(first),
                        number(last)
                    )));
                }
                finite(at(&s, x))?
            }
            Function::TimeAbove => Val::Num(time_above(&s, x)),
            Function::FirstAbove => match first_above(&s, x) {
                Some(t) => Val::Num(t),
                None => {
                    return Err(
                        self.error(format!("{e}: the series never rises above {}", number(x)))
                    )
                }
            },
            Function::Abs => Val::Series(Series {
                y: s.y.iter().map(|y| y.abs()).collect(),
                t: s.t,
            }),
        })
    }
}

fn integral(s: &Series) -> f64 {
    (1..s.t.len())
        .map(|k| 0.5 * (s.y[k] + s.y[k - 1]) * (s.t[k] - s.t[k - 1]))
        .sum()
}

/// The value at `t`, which is within the samples.
fn at(s: &Series, t: f64) -> f64 {
    let k = s.t.partition_point(|&x| x <= t);
    if k == 0 {
        return s.y[0];
    }
    if k >= s.t.len() {
        return s.y[s.y.len() - 1];
    }
    let (t0, t1) = (s.t[k - 1], s.t[k]);
    if t1 == t0 {
        s.y[k]
    } else {
        s.y[k - 1] + (s.y[k] - s.y[k - 1]) * (t - t0) / (t1 - t0)
    }
}

/// The part of each sample interval where the linear interpolant is above `x`.
fn time_above(s: &Series, x: f64) -> f64 {
    let mut total = 0.0;
    for k in 1..s.t.len() {
        let (a, b, dt) = (s.y[k - 1] - x, s.y[k] - x, s.t[k] - s.t[k - 1]);
        total += match (a > 0.0, b > 0.0) {
            (true, true) => dt,
            (false, false) => 0.0,
            (true, false) => dt * (a / (a - b)),
            (false, true) => dt * (b / (b - a)),
        };
    }
    total
}

/// The first time the linear interpolant rises above `x`, if it does.
fn first_above(s: &Series, x: f64) -> Option<f64> {
    if s.y[0] > x {
        return Some(s.t[0]);
    }
    for k in 1..s.t.len() {
        let (a, b) = (s.y[k - 1] - x, s.y[k] - x);
        if b > 0.0 {
            let dt = s.t[k] - s.t[k - 1];
            return Some(s.t[k - 1] + if dt > 0.0 { dt * (-a / (b - a)) } else { 0.0 });
        }
    }
    None
}

struct Parser<'a> {
    chars: Vec<(usize, char)>,
    pos: usize,
    text: &'a str,
    depth: usize,
    nodes: usize,
}

impl Parser<'_> {
    fn error(&self, message: &str) -> MetricError {
        let column = self.pos + 1;
        MetricError {
            metric: self.text.to_string(),
            message: format!("{message} at column {column}"),
        }
    }

    /// Counts a node of the tree, refusing more than [`MAX_NODES`]: a long chain of `+` or
    /// `^` is as deep a tree as it is long.
    fn node(&mut self, e: Expr) -> Result<Expr, MetricError> {
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return Err(self.error(&format!(
                "the expression is too long (at most {MAX_NODES} numbers, variables, operators and functions)"
            )));
        }
        Ok(e)
    }

    /// Enters a nesting level (a parenthesis, a call's arguments, a sign).
    fn enter(&mut self) -> Result<(), MetricError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(self.error(&format!(
                "the expression is nested too deeply (at most {MAX_NESTING} levels)"
            )));
        }
        Ok(())
    }

    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).map(|(_, c)| *c)
    }

    fn skip_ws(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.pos += 1;
        }
    }

    fn eat(&mut self, c: char) -> bool {
        self.skip_ws();
        if self.peek() == Some(c) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn expr(&mut self) -> Result<Expr, MetricError> {
        self.enter()?;
        let mut e = self.term()?;
        loop {
            let op = if self.eat('+') {
                '+'
            } else if self.eat('-') {
                '-'
            } else {
                break;
            };
            let b = self.term()?;
            e = self.node(Expr::Binary(op, Box::new(e), Box::new(b)))?;
        }
        self.depth -= 1;
        Ok(e)
    }

    fn term(&mut self) -> Result<Expr, MetricError> {
        let mut e = self.unary()?;
        loop {
            let op = if self.eat('*') {
                '*'
            } else if self.eat('/') {
                '/'
            } else {
                break;
            };
            let b = self.unary()?;
            e = self.node(Expr::Binary(op, Box::new(e), Box::new(b)))?;
        }
        Ok(e)
    }

    fn unary(&mut self) -> Result<Expr, MetricError> {
        if self.eat('-') {
            self.enter()?;
            let a = self.unary()?;
            self.depth -= 1;
            return self.node(Expr::Neg(Box::new(a)));
        }
        let base = self.atom()?;
        if self.eat('^') {
            // Right-associative: the exponent is parsed first, its nodes counted (the base
            // is one already), so a long chain stops at MAX_NODES.
            let exponent = self.unary()?;
            return self.node(Expr::Binary('^', Box::new(base), Box::new(exponent)));
        }
        Ok(base)
    }

    fn atom(&mut self) -> Result<Expr, MetricError> {
        self.skip_ws();
        match self.peek() {
            Some('(') => {
                self.pos += 1;
                let e = self.expr()?;
                if !self.eat(')') {
                    return Err(self.error("expected ')'"));
                }
                Ok(e)
            }
            Some(c) if c.is_ascii_digit() || c == '.' => self.number(),
            Some(c) if c.is_alphabetic() || c == '_' => self.name(),
            Some(_) => Err(self.error("expected a number, a variable or a function")),
            None => Err(self.error("unexpected end")),
        }
    }

    fn number(&mut self) -> Result<Expr, MetricError> {
        let start = self.pos;
        while self.peek().is_some_and(|c| c.is_ascii_digit() || c == '.') {
            self.pos += 1;
        }
        if matches!(self.peek(), Some('e' | 'E')) {
            let save = self.pos;
            self.pos += 1;
            if matches!(self.peek(), Some('+' | '-')) {
                self.pos += 1;
            }
            if self.peek().is_some_and(|c| c.is_ascii_digit()) {
                while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                    self.pos += 1;
                }
            } else {
                self.pos = save;
            }
        }
        let text: String = self.chars[start..self.pos].iter().map(|(_, c)| c).collect();
        match text.parse() {
            Ok(x) => self.node(Expr::Number(x)),
            Err(_) => {
                self.pos = start;
                Err(self.error(&format!("'{text}' is not a number")))
            }
        }
    }

    fn name(&mut self) -> Result<Expr, MetricError> {
        let start = self.pos;
        while self
            .peek()
            .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '.')
        {
            self.pos += 1;
        }
        let name: String = self.chars[start..self.pos].iter().map(|(_, c)| c).collect();
        if !self.eat('(') {
            if name.ends_with('.') || name.contains("..") {
                return Err(self.error(&format!("'{name}' is not a variable path")));
            }
            return self.node(Expr::Var(name));
        }
        let (_, f, arity) = *FUNCTIONS
            .iter()
            .find(|(n, _, _)| *n == name)
            .ok_or_else(|| {
                let names = FUNCTIONS.iter().map(|(n, _, _)| *n);
                let hint = crate::file::error::did_you_mean(&name, names).unwrap_or_default();
                self.error(&format!("unknown function '{name}'{hint}"))
            })?;
        let mut args = vec![self.expr()?];
        while self.eat(',') {
            args.push(self.expr()?);
        }
        if !self.eat(')') {
            return Err(self.error("expected ')'"));
        }
        if args.len() != arity {
            return Err(self.error(&format!(
                "{name} takes {arity} argument{}, not {}",
                if arity == 1 { "" } else { "s" },
                args.len()
            )));
        }
        self.node(Expr::Call(f, args))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run() -> SimResult {
        // x = t on [0, 2] with an event at t = 1 where x jumps from 1 to 3.
        SimResult {
            variables: vec!["a.x".into()],
            time: vec![0.0, 0.5, 1.0, 1.0, 1.5, 2.0],
            columns: vec![vec![0.0, 0.5, 1.0, 3.0, 3.5, 4.0]],
            ..SimResult::default()
        }
    }

    fn eval(text: &str) -> f64 {
        Metric::parse(text).unwrap().evaluate(&run()).unwrap()
    }

    #[test]
    fn a_metric_has_the_dimension_its_variables_and_functions_give() {
        let of = |v: &str| match v {
            "i" => Some(Dimension([0, 0, 0, 1, 0, 0])),
            "w" => Some(Dimension([0, 0, -1, 0, 0, 0])),
            "u" => Some(Dimension([2, 1, -3, -1, 0, 0])),
            _ => None,
        };
        let unit = |text: &str| {
            let m = Metric::parse(text).unwrap();
            m.dimension(&of).map(Dimension::si_unit)
        };
        assert_eq!(unit("max(abs(i))").as_deref(), Some("A"));
        assert_eq!(unit("final(w) - initial(w)").as_deref(), Some("rad/s"));
        assert_eq!(unit("max(der(w))").as_deref(), Some("rad/s2"));
        assert_eq!(unit("integral(i)").as_deref(), Some("s.A"));
        assert_eq!(unit("mean(u) * max(i)").as_deref(), Some("W"));
        assert_eq!(unit("final(u) / final(i)").as_deref(), Some("Ohm"));
        assert_eq!(unit("max(i)^2").as_deref(), Some("A^2"));
        assert_eq!(unit("time_above(w, 1)").as_deref(), Some("s"));
        assert_eq!(
            unit("argmax(i) + 1").as_deref(),
            None,
            "a time plus a number"
        );
        assert_eq!(unit("final(i) + final(w)"), None, "unlike quantities");
        assert_eq!(unit("final(x)"), None, "a variable of no known unit");
        assert_eq!(unit("final(w) / final(w)").as_deref(), Some("1"));
    }

    #[test]
    fn reductions() {
        assert_eq!(eval("max(a.x)"), 4.0);
        assert_eq!(eval("min(a.x - 1)"), -1.0);
        assert_eq!(eval("final(a.x)"), 4.0);
        assert_eq!(eval("initial(a.x)"), 0.0);
        assert_eq!(eval("argmax(a.x)"), 2.0);
        assert_eq!(eval("at(a.x, 1)"), 3.0);
        assert_eq!(eval("at(a.x, 0.25)"), 0.25);
        // ∫ = 0.5 (first second) + 3.5 (second second).
        assert_eq!(eval("integral(a.x)"), 4.0);
        assert_eq!(eval("mean(a.x)"), 2.0);
        assert_eq!(eval("time_above(a.x, 0.5)"), 1.5);
        assert_eq!(eval("first_above(a.x, 0.75)"), 0.75);
        // The slope is 1 everywhere but at the event, which der drops.
        assert_eq!(eval("max(der(a.x))"), 1.0);
        assert_eq!(eval("-max(abs(-2 * a.x)) / 2 ^ 2 + 1"), -1.0);
    }

    #[test]
    fn a_value_that_is_not_a_finite_number_is_an_error_with_its_reason() {
        let err = |t: &str| match Metric::parse(t) {
            Err(e) => format!("parse: {}", e.message),
            Ok(m) => m.evaluate(&run()).unwrap_err().message,
        };
        assert_eq!(
            err("max(1 / (a.x - 0.5))"),
            "1 / (a.x - 0.5) divides by zero at t = 0.5 s (1 / 0)"
        );
        assert_eq!(
            err("max(a.x * 1e308)"),
            "a.x * 1e308 overflows at t = 1 s (3 * 1e308)"
        );
        assert_eq!(
            err("max((a.x - 2) ^ 0.5)"),
            "(a.x - 2) ^ 0.5 is not a number (a negative number to a fractional power) at t = 0 s \
             (-2 ^ 0.5)"
        );
        let long = SimResult {
            variables: vec!["a.x".into()],
            time: vec![0.0, 1e300],
            columns: vec![vec![1e300, 1e300]],
            ..SimResult::default()
        };
        let integral = Metric::parse("integral(a.x)").unwrap();
        assert_eq!(
            integral.evaluate(&long).unwrap_err().message,
            "integral(a.x) overflows"
        );
        assert_eq!(
            err("first_above(a.x, 10)"),
            "first_above(a.x, 10): the series never rises above 10"
        );
        assert_eq!(
            err("at(a.x, 2.5)"),
            "at(a.x, 2.5): t = 2.5 s is outside the samples, from 0 s to 2 s"
        );
        // Known before any run.
        assert_eq!(
            err("1 / 0 + max(a.x)"),
            "parse: 1 / 0 divides by zero (1 / 0)"
        );
        assert_eq!(
            err("final(a.x) + 2 ^ 2000"),
            "parse: 2 ^ 2000 overflows (2 ^ 2000)"
        );
        let at = Metric::parse("at(a.x, 30) + at(a.x, max(a.x))").unwrap();
        assert_eq!(
            at.check_times(0.0, 20.0).unwrap_err().message,
            "at(a.x, 30): t = 30 s is outside the run, from 0 s to 20 s"
        );
        assert!(at.check_times(0.0, 30.0).is_ok());
        let mut nan = run();
        nan.columns[0][2] = f64::NAN;
        assert_eq!(
            Metric::parse("max(a.x)")
                .unwrap()
                .evaluate(&nan)
                .unwrap_err()
                .message,
            "the run recorded NaN for 'a.x' at t = 1 s"
        );
    }

    #[test]
    fn the_longest_metric_evaluates_on_a_small_stack() {
        // 127 additions of 1 and a final(a.x): MAX_NODES nodes, a left-deep tree of 128 levels;
        // and 127 powers, right-deep.
        let sum = format!("{}final(a.x)", "1 + ".repeat(127));
        let power = format!("{}final(a.x) - 3", "1 ^ ".repeat(126));
        let small = std::thread::Builder::new().stack_size(256 * 1024);
        let values = small
            .spawn(move || (eval(&sum), eval(&power)))
            .unwrap()
            .join()
            .unwrap();
        assert_eq!(values, (131.0, -2.0));
    }

    #[test]
    fn errors() {
        let err = |t: &str| match Metric::parse(t) {
            Err(e) => e.message,
            Ok(m) => m.evaluate(&run()).unwrap_err().message,
        };
        assert_eq!(
            err("maxx(a.x)"),
            "unknown function 'maxx' (did you mean 'max'?) at column 6"
        );
        assert_eq!(err("max(a.x"), "expected ')' at column 8");
        assert_eq!(
            err("abs(a.x)"),
            "it is a series, not a number: reduce it with max, min, final, mean, integral, …"
        );
        assert_eq!(err("max(b.y)"), "the run did not record 'b.y'");
        assert_eq!(err("at(a.x)"), "at takes 2 arguments, not 1 at column 8");
        assert_eq!(
            err("max(der(a.x) + a.x)"),
            "der(a.x) + a.x: the two series are sampled at different times (one went through der \
             more often)"
        );
        assert_eq!(
            err("max(3)"),
            "max(3): max needs a variable's series, not a number"
        );
        assert_eq!(
            err("at(a.x, a.x)"),
            "at(a.x, a.x): the second argument of at must be a number, not a series"
        );
        let long = |op: &str, n: usize| format!("max({}a.x)", format!("1 {op} ").repeat(n));
        for op in ["+", "-", "*", "/", "^"] {
            let e = err(&long(op, 100_000));
            assert!(
                e.starts_with("the expression is too long (at most 256 numbers"),
                "{op}: {e}"
            );
        }
        let e = err(&format!("{}a.x", "-".repeat(100_000)));
        assert!(e.starts_with("the expression is nested too deeply"), "{e}");
        let e = err(&format!("{}a.x", "max(".repeat(100_000)));
        assert!(e.starts_with("the expression is nested too deeply"), "{e}");
        assert_eq!(
            Metric::parse("max(abs(m.la.i)) + final(w.w)")
                .unwrap()
                .variables(),
            ["m.la.i", "w.w"]
        );
    }
}
