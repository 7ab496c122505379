//! The document tree of a model file, the same for TOML and JSON: every key and value keeps
//! its place in the source, so that errors found long after parsing can point at it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where text came from: a file, or a command-line argument.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A model file.
    File(PathBuf),
    /// A command-line argument such as `--set motor.J=2`.
    Argument(String),
}

/// A text that nodes point into.
#[derive(Debug, PartialEq, Eq)]
pub struct Source {
    /// Where it came from.
    pub origin: Origin,
    /// Its text.
    pub text: String,
}

/// A byte range in a source.
#[derive(Clone, Debug)]
pub struct Span {
    /// The source.
    pub source: Arc<Source>,
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// The 1-based line and column (in characters) of the start.
    pub fn line_column(&self) -> (usize, usize) {
        let text = &self.source.text;
        let start = floor_char_boundary(text, self.start.min(text.len()));
        let before = &text[..start];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (line, before[line_start..].chars().count() + 1)
    }

    /// From the start of this span to the end of `other` (a later span of the same source),
    /// else this span.
    pub fn to(&self, other: &Span) -> Span {
        if Arc::ptr_eq(&self.source, &other.source) && other.end >= self.start {
            Span {
                source: self.source.clone(),
                start: self.start,
                end: other.end,
            }
        } else {
            self.clone()
        }
    }

    /// The source line of the start (a window of it, if long), with a caret line under the
    /// span. Unprintable characters are shown escaped, with the carets under their escapes,
    /// and a tab stays a tab in the caret line, so that the carets line up at any tab width.
    pub fn excerpt(&self) -> String {
        const BEFORE: usize = 40;
        const WIDTH: usize = 100;
        let text = &self.source.text;
        let start = floor_char_boundary(text, self.start.min(text.len()));
        let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
        // A CRLF file's line ends before its '\r'.
        let line_end = if text[..line_end].ends_with('\r') && line_end > start {
            line_end - 1
        } else {
            line_end
        };
        let end = floor_char_boundary(text, self.end.clamp(start, line_end));
        let before: Vec<char> = text[line_start..start].chars().collect();
        let long = text[line_start..line_end].chars().count() > WIDTH + BEFORE;
        let skip = if long {
            before.len().saturating_sub(BEFORE)
        } else {
            0
        };
        let room = if long { WIDTH } else { usize::MAX };
        let shown = room.saturating_sub(before.len() - skip);
        let rest: Vec<char> = text[start..line_end].chars().take(shown).collect();
        let cut_end = rest.len() < text[start..line_end].chars().count();
        let spanned = text[start..end].chars().count().clamp(1, rest.len().max(1));
        let mut line = String::from(if skip > 0 { "…" } else { "" });
        let mut carets = String::from(if skip > 0 { " " } else { "" });
        for &c in &before[skip..] {
            let (shown, under) = cell(c);
            line.push_str(&shown);
            carets.push_str(&under);
        }
        for (k, &c) in rest.iter().enumerate() {
            let (shown, _) = cell(c);
            line.push_str(&shown);
            if k < spanned {
                carets.push_str(&"^".repeat(shown.chars().count()));
            }
        }
        if rest.is_empty() {
            carets.push('^');
        }
        if cut_end {
            line.push('…');
        }
        format!("{line}\n{carets}")
    }
}

/// A character of an excerpt as shown, and what goes under it in the caret line.
fn cell(c: char) -> (String, String) {
    match c {
        '\t' => ("\t".into(), "\t".into()),
        c => match super::error::escaped(c) {
            Some(e) => {
                let under = " ".repeat(e.chars().count());
                (e, under)
            }
            None => (c.to_string(), " ".into()),
        },
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A key of a table, with its place.
#[derive(Clone, Debug)]
pub struct Key {
    /// The key.
    pub name: String,
    /// Where it is written.
    pub span: Span,
}

/// A value.
#[derive(Clone, Debug)]
pub enum Value {
    /// A string.
    String(String),
    /// An integer.
    Integer(i64),
    /// A floating-point number.
    Float(f64),
    /// A boolean.
    Bool(bool),
    /// An array.
    Array(Vec<Node>),
    /// A table, in the order written.
    Table(Vec<(Key, Node)>),
}

/// A value with its place.
#[derive(Clone, Debug)]
pub struct Node {
    /// The value.
    pub value: Value,
    /// Where it is written.
    pub span: Span,
}

impl Value {
    /// What kind of value this is, for messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Value::String(_) => "a string",
            Value::Integer(_) | Value::Float(_) => "a number",
            Value::Bool(_) => "a boolean",
            Value::Array(_) => "an array",
            Value::Table(_) => "a table",
        }
    }
}

impl Node {
    /// The entries, if this is a table.
    pub fn entries(&self) -> Option<&[(Key, Node)]> {
        match &self.value {
            Value::Table(t) => Some(t),
            _ => None,
        }
    }

    /// The entry `key`, if this is a table that has it.
    pub fn get(&self, key: &str) -> Option<&Node> {
        self.entries()?
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(_, v)| v)
    }

    /// The key of entry `key`, if this is a table that has it.
    pub fn key(&self, key: &str) -> Option<&Key> {
        self.entries()?
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(k, _)| k)
    }
}

/// A syntax error: its message and place.
#[derive(Clone, Debug)]
pub struct SyntaxError {
    /// What is wrong.
    pub message: String,
    /// Where.
    pub span: Span,
}

/// The file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TOML.
    Toml,
    /// JSON.
    Json,
}

impl Format {
    /// The format of a file by its extension (TOML unless it ends in `.json`).
    pub fn of(path: &Path) -> Format {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("json") => Format::Json,
            _ => Format::Toml,
        }
    }
}

/// Parses a source in a format into its tree.
pub fn parse(source: &Arc<Source>, format: Format) -> Result<Node, SyntaxError> {
    match format {
        Format::Toml => toml_tree(source),
        Format::Json => json::parse(source),
    }
}

/// Parses a TOML value (for command-line values such as `[1, 2]`).
pub fn parse_toml_value(source: &Arc<Source>) -> Result<Node, SyntaxError> {
    let text = source.text.as_str();
    let span = |r: std::ops::Range<usize>| Span {
        source: source.clone(),
        start: r.start,
        end: r.end,
    };
    match toml::de::DeValue::parse(text) {
        Ok(v) => convert_toml(v.span(), v.get_ref(), &span),
        Err(e) => Err(SyntaxError {
            message: e.message().to_string(),
            span: span(e.span().unwrap_or(0..0)),
        }),
    }
}

fn toml_tree(source: &Arc<Source>) -> Result<Node, SyntaxError> {
    let text = source.text.as_str();
    let span = |r: std::ops::Range<usize>| Span {
        source: source.clone(),
        start: r.start,
        end: r.end,
    };
    match toml::de::DeTable::parse(text) {
        Ok(t) => {
            let entries = convert_table(t.get_ref(), &span)?;
            Ok(Node {
                value: Value::Table(entries),
                span: span(0..text.len()),
            })
        }
        Err(e) => Err(SyntaxError {
            message: format!("TOML syntax: {}", first_line(e.message())),
            span: span(e.span().unwrap_or(0..0)),
        }),
    }
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

fn convert_table(
    t: &toml::de::DeTable<'_>,
    span: &dyn Fn(std::ops::Range<usize>) -> Span,
) -> Result<Vec<(Key, Node)>, SyntaxError> {
    let mut out = Vec::with_capacity(t.len());
    for (k, v) in t.iter() {
        let key = Key {
            name: k.get_ref().to_string(),
            span: span(k.span()),
        };
        out.push((key, convert_toml(v.span(), v.get_ref(), span)?));
    }
    // The parser keeps keys sorted; the file's order is the order of their places.
    out.sort_by_key(|(k, _)| k.span.start);
    Ok(out)
}

fn convert_toml(
    range: std::ops::Range<usize>,
    v: &toml::de::DeValue<'_>,
    span: &dyn Fn(std::ops::Range<usize>) -> Span,
) -> Result<Node, SyntaxError> {
    use toml::de::DeValue;
    let here = span(range.clone());
    let bad = |message: String| SyntaxError {
        message,
        span: span(range.clone()),
    };
    let value = match v {
        DeValue::String(s) => Value::String(s.to_string()),
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            let (neg, digits) = match digits.strip_prefix('-') {
                Some(d) => (true, d.to_string()),
                None => (false, digits.trim_start_matches('+').to_string()),
            };
            let magnitude = i64::from_str_radix(&digits, i.radix())
                .map_err(|_| bad(format!("the integer {} is out of range", i.as_str())))?;
            Value::Integer(if neg { -magnitude } else { magnitude })
        }
        DeValue::Float(f) => {
            let text = f.as_str().replace('_', "");
            let x: f64 = text
                .parse()
                .map_err(|_| bad(format!("'{}' is not a number", f.as_str())))?;
            Value::Float(x)
        }
        DeValue::Boolean(b) => Value::Bool(*b),
        DeValue::Datetime(_) => {
            return Err(bad(
                "dates and times are not used in model files (give times in seconds)".into(),
            ))
        }
        DeValue::Array(a) => Value::Array(
            a.iter()
                .map(|e| convert_toml(e.span(), e.get_ref(), span))
                .collect::<Result<_, _>>()?,
        ),
        DeValue::Table(t) => Value::Table(convert_table(t, span)?),
    };
    Ok(Node { value, span: here })
}

/// A small JSON reader that keeps the place of every key and value (RFC 8259; duplicate keys
/// are an error, as they are in TOML).
mod json {
    use super::*;

    /// Nesting deeper than this is rejected rather than risking the stack.
    const MAX_DEPTH: usize = 128;

    struct Parser<'a> {
        text: &'a str,
        bytes: &'a [u8],
        pos: usize,
        source: &'a Arc<Source>,
        depth: usize,
    }

    pub(super) fn parse(source: &Arc<Source>) -> Result<Node, SyntaxError> {
        let mut p = Parser {
            text: &source.text,
            bytes: source.text.as_bytes(),
            pos: 0,
            source,
            depth: 0,
        };
        p.skip_ws();
        let v = p.value()?;
        p.skip_ws();
        if p.pos < p.bytes.len() {
            return Err(p.error("unexpected text after the JSON value", p.pos, p.pos + 1));
        }
        Ok(v)
    }

    impl Parser<'_> {
        fn span(&self, start: usize, end: usize) -> Span {
            Span {
                source: self.source.clone(),
                start,
                end,
            }
        }

        fn error(&self, message: &str, start: usize, end: usize) -> SyntaxError {
            SyntaxError {
                message: format!("JSON syntax: {message}"),
                span: self.span(start, end.min(self.bytes.len())),
            }
        }

        fn skip_ws(&mut self) {
            while self.pos < self.bytes.len()
                && matches!(self.bytes[self.pos], b' ' | b'\t' | b'\n' | b'\r')
            {
                self.pos += 1;
            }
        }

        fn value(&mut self) -> Result<Node, SyntaxError> {
            let start = self.pos;
            let Some(&c) = self.bytes.get(self.pos) else {
                return Err(self.error("unexpected end of input, expected a value", start, start));
            };
            let value = match c {
                b'{' => return self.nested(|p| p.object()),
                b'[' => return self.nested(|p| p.array()),
                b'"' => Value::String(self.string()?),
                b't' => self.literal("true", Value::Bool(true))?,
                b'f' => self.literal("false", Value::Bool(false))?,
                b'n' => {
                    return Err(SyntaxError {
                        message: "null is not a value in model files (leave the key out instead)"
                            .into(),
                        span: self.span(start, (start + 4).min(self.bytes.len())),
                    })
                }
                b'-' | b'0'..=b'9' => self.number()?,
                _ => return Err(self.error("expected a value", start, start + 1)),
            };
            Ok(Node {
                value,
                span: self.span(start, self.pos),
            })
        }

        fn nested(
            &mut self,
            f: impl FnOnce(&mut Self) -> Result<Node, SyntaxError>,
        ) -> Result<Node, SyntaxError> {
            if self.depth >= MAX_DEPTH {
                return Err(self.error(
                    "the document is nested too deeply",
                    self.pos,
                    self.pos + 1,
                ));
            }
            self.depth += 1;
            let r = f(self);
            self.depth -= 1;
            r
        }

        fn literal(&mut self, word: &str, v: Value) -> Result<Value, SyntaxError> {
            if self.text[self.pos..].starts_with(word) {
                self.pos += word.len();
                Ok(v)
            } else {
                Err(self.error("expected a value", self.pos, self.pos + 1))
            }
        }

        fn number(&mut self) -> Result<Value, SyntaxError> {
            let start = self.pos;
            let b = self.bytes;
            let mut i = self.pos;
            if b.get(i) == Some(&b'-') {
                i += 1;
            }
            let digits = |i: &mut usize| {
                let s = *i;
                while b.get(*i).is_some_and(u8::is_ascii_digit) {
                    *i += 1;
                }
                *i > s
            };
            let integer = i;
            if !digits(&mut i) {
                return Err(self.error("expected digits", start, i + 1));
            }
            if b[integer] == b'0' && i > integer + 1 {
                let text = &self.text[start..i];
                return Err(self.error(
                    &format!("a number must not have a leading zero: '{text}'"),
                    start,
                    i,
                ));
            }
            let mut float = false;
            if b.get(i) == Some(&b'.') {
                i += 1;
                float = true;
                if !digits(&mut i) {
                    return Err(self.error("expected digits after '.'", start, i + 1));
                }
            }
            if matches!(b.get(i), Some(b'e' | b'E')) {
                i += 1;
                float = true;
                if matches!(b.get(i), Some(b'+' | b'-')) {
                    i += 1;
                }
                if !digits(&mut i) {
                    return Err(self.error("expected digits in the exponent", start, i + 1));
                }
            }
            self.pos = i;
            let text = &self.text[start..i];
            if !float {
                if let Ok(n) = text.parse::<i64>() {
                    return Ok(Value::Integer(n));
                }
            }
            text.parse::<f64>()
                .map(Value::Float)
                .map_err(|_| self.error("not a number", start, i))
        }

        fn string(&mut self) -> Result<String, SyntaxError> {
            let start = self.pos;
            self.pos += 1;
            let mut out = String::new();
            loop {
                let rest = &self.text[self.pos..];
                let Some(c) = rest.chars().next() else {
                    return Err(self.error("unterminated string", start, self.pos));
                };
                match c {
                    '"' => {
                        self.pos += 1;
                        return Ok(out);
                    }
                    '\\' => {
                        self.pos += 1;
                        let Some(e) = self.text[self.pos..].chars().next() else {
                            return Err(self.error("unterminated string", start, self.pos));
                        };
                        self.pos += e.len_utf8();
                        match e {
                            '"' => out.push('"'),
                            '\\' => out.push('\\'),
                            '/' => out.push('/'),
                            'b' => out.push('\u{8}'),
                            'f' => out.push('\u{c}'),
                            'n' => out.push('\n'),
                            'r' => out.push('\r'),
                            't' => out.push('\t'),
                            'u' => out.push(self.unicode_escape()?),
                            _ => {
                                return Err(self.error(
                                    "invalid escape in string",
                                    self.pos - 2,
                                    self.pos,
                                ))
                            }
                        }
                    }
                    c if (c as u32) < 0x20 => {
                        return Err(self.error(
                            "control character in string",
                            self.pos,
                            self.pos + 1,
                        ))
                    }
                    c => {
                        out.push(c);
                        self.pos += c.len_utf8();
                    }
                }
            }
        }

        fn hex4(&mut self) -> Result<u32, SyntaxError> {
            let s = self.text.get(self.pos..self.pos + 4);
            match s.and_then(|s| u32::from_str_radix(s, 16).ok()) {
                Some(v) if s.is_some_and(|s| s.bytes().all(|b| b.is_ascii_hexdigit())) => {
                    self.pos += 4;
                    Ok(v)
                }
                _ => Err(self.error("invalid \\u escape", self.pos, self.pos + 4)),
            }
        }

        fn unicode_escape(&mut self) -> Result<char, SyntaxError> {
            let start = self.pos;
            let hi = self.hex4()?;
            let code = if (0xD800..0xDC00).contains(&hi) {
                if !self.text[self.pos..].starts_with("\\u") {
                    return Err(self.error("unpaired surrogate in \\u escape", start, self.pos));
                }
                self.pos += 2;
                let lo = self.hex4()?;
                if !(0xDC00..0xE000).contains(&lo) {
                    return Err(self.error("unpaired surrogate in \\u escape", start, self.pos));
                }
                0x10000 + ((hi - 0xD800) << 10) + (lo - 0xDC00)
            } else {
                hi
            };
            char::from_u32(code).ok_or_else(|| self.error("invalid \\u escape", start, self.pos))
        }

        fn array(&mut self) -> Result<Node, SyntaxError> {
            let start = self.pos;
            self.pos += 1;
            let mut items = Vec::new();
            self.skip_ws();
            if self.bytes.get(self.pos) == Some(&b']') {
                self.pos += 1;
            } else {
                loop {
                    self.skip_ws();
                    items.push(self.value()?);
                    self.skip_ws();
                    match self.bytes.get(self.pos) {
                        Some(b',') => self.pos += 1,
                        Some(b']') => {
                            self.pos += 1;
                            break;
                        }
                        _ => return Err(self.error("expected ',' or ']'", self.pos, self.pos + 1)),
                    }
                }
            }
            Ok(Node {
                value: Value::Array(items),
                span: self.span(start, self.pos),
            })
        }

        fn object(&mut self) -> Result<Node, SyntaxError> {
            let start = self.pos;
            self.pos += 1;
            let mut entries: Vec<(Key, Node)> = Vec::new();
            self.skip_ws();
            if self.bytes.get(self.pos) == Some(&b'}') {
                self.pos += 1;
            } else {
                loop {
                    self.skip_ws();
                    let key_start = self.pos;
                    if self.bytes.get(self.pos) != Some(&b'"') {
                        return Err(self.error(
                            "expected a key in double quotes",
                            self.pos,
                            self.pos + 1,
                        ));
                    }
                    let name = self.string()?;
                    let key = Key {
                        name,
                        span: self.span(key_start, self.pos),
                    };
                    if entries.iter().any(|(k, _)| k.name == key.name) {
                        return Err(self.error(
                            &format!("duplicate key '{}'", key.name),
                            key_start,
                            self.pos,
                        ));
                    }
                    self.skip_ws();
                    if self.bytes.get(self.pos) != Some(&b':') {
                        return Err(self.error("expected ':'", self.pos, self.pos + 1));
                    }
                    self.pos += 1;
                    self.skip_ws();
                    let v = self.value()?;
                    entries.push((key, v));
                    self.skip_ws();
                    match self.bytes.get(self.pos) {
                        Some(b',') => self.pos += 1,
                        Some(b'}') => {
                            self.pos += 1;
                            break;
                        }
                        _ => return Err(self.error("expected ',' or '}'", self.pos, self.pos + 1)),
                    }
                }
            }
            Ok(Node {
                value: Value::Table(entries),
                span: self.span(start, self.pos),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn source(text: &str) -> Arc<Source> {
        Arc::new(Source {
            origin: Origin::Argument("test".into()),
            text: text.into(),
        })
    }

    #[test]
    fn toml_and_json_give_the_same_tree() {
        let t = parse(
            &source("a = 1\nb = \"x\"\n[c]\nd = [1.5, true]\n"),
            Format::Toml,
        )
        .unwrap();
        let j = parse(
            &source(r#"{"a": 1, "b": "x", "c": {"d": [1.5, true]}}"#),
            Format::Json,
        )
        .unwrap();
        assert_eq!(format!("{:?}", strip(&t)), format!("{:?}", strip(&j)));
        let d = t.get("c").and_then(|c| c.get("d")).unwrap();
        assert_eq!(d.span.line_column(), (4, 5));
    }

    /// The tree without places.
    fn strip(n: &Node) -> String {
        match &n.value {
            Value::Table(t) => t
                .iter()
                .map(|(k, v)| format!("{}={}", k.name, strip(v)))
                .collect::<Vec<_>>()
                .join(","),
            Value::Array(a) => a.iter().map(strip).collect::<Vec<_>>().join(";"),
            Value::String(s) => s.clone(),
            Value::Integer(i) => i.to_string(),
            Value::Float(f) => f.to_string(),
            Value::Bool(b) => b.to_string(),
        }
    }

    #[test]
    fn excerpts_show_a_window_of_long_lines() {
        let text = format!("x = {}!", "1 + ".repeat(100));
        let src = source(&text);
        let at = text.find('!').unwrap();
        let span = Span {
            source: src,
            start: at,
            end: at + 1,
        };
        let excerpt = span.excerpt();
        let (line, caret) = excerpt.split_once('\n').unwrap();
        assert!(line.starts_with('…') && line.ends_with('!'), "{line}");
        assert_eq!(caret.find('^'), line.chars().position(|c| c == '!'));
    }

    #[test]
    fn carets_line_up_under_tabs_and_escapes() {
        let text = "\ta =\t\u{1b}[2J \"bad\"\r\nnext";
        let at = text.find('"').unwrap();
        let span = Span {
            source: source(text),
            start: at,
            end: at + 5,
        };
        assert_eq!(
            span.excerpt(),
            "\ta =\t\\u{1b}[2J \"bad\"\n\t   \t          ^^^^^"
        );
    }

    #[test]
    fn json_errors_have_places() {
        let e = parse(&source("{\n  \"a\": 1,\n  \"a\": 2\n}"), Format::Json).unwrap_err();
        assert_eq!(e.message, "JSON syntax: duplicate key 'a'");
        assert_eq!(e.span.line_column(), (3, 3));
        let e = parse(&source("[1, 2"), Format::Json).unwrap_err();
        assert_eq!(e.message, "JSON syntax: expected ',' or ']'");
        let e = parse(&source(r#""\ud800""#), Format::Json).unwrap_err();
        assert!(e.message.contains("surrogate"), "{}", e.message);
        let e = parse(&source("{\"a\": 01}"), Format::Json).unwrap_err();
        assert_eq!(
            e.message,
            "JSON syntax: a number must not have a leading zero: '01'"
        );
        assert_eq!(e.span.line_column(), (1, 7));
        for bad in ["-01", "00", "012.5", "00e1"] {
            assert!(parse(&source(bad), Format::Json).is_err(), "{bad}");
        }
        for good in ["0", "-0", "0.5", "0e1", "10", "-0.0"] {
            assert!(parse(&source(good), Format::Json).is_ok(), "{good}");
        }
        let deep = "[".repeat(100_000);
        assert!(parse(&source(&deep), Format::Json).is_err());
    }
}
