//! The error of reading or building a model file: a message and the place at fault.

use std::borrow::Cow;
use std::fmt;
use std::path::Path;

use super::node::{Origin, Span};

/// ` (did you mean 'x'?)` for the candidate nearest `name`, if one is near enough.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    clutchwork_core::model::error::nearest(name, candidates)
        .map(|n| format!(" (did you mean '{n}'?)"))
}

/// Whether `c` must not reach a terminal as it is: a control character (an ANSI escape
/// sequence starts with one) or a character that reorders text (bidirectional overrides).
fn unprintable(c: char) -> bool {
    c.is_control()
        || matches!(c, '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}')
}

/// How an unprintable character is shown: `\t`, `\r`, `\u{1b}`.
pub fn escaped(c: char) -> Option<String> {
    unprintable(c).then(|| match c {
        '\t' => "\\t".to_string(),
        '\r' => "\\r".to_string(),
        '\n' => "\\n".to_string(),
        c => format!("\\u{{{:x}}}", c as u32),
    })
}

/// `text` safe to print: each unprintable character written as an escape, so that a name
/// in a file cannot move the cursor, recolour or clear a terminal, nor break a message's
/// line. A line break that starts an indented line (four spaces, as messages lay out a
/// list) is kept.
pub fn printable(text: &str) -> Cow<'_, str> {
    let kept = |k: usize, c: char| c == '\n' && text[k + 1..].starts_with("    ");
    if !text
        .char_indices()
        .any(|(k, c)| unprintable(c) && !kept(k, c))
    {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for (k, c) in text.char_indices() {
        match escaped(c).filter(|_| !kept(k, c)) {
            Some(e) => out.push_str(&e),
            None => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// What is wrong with a model file, and where (`file:line:column`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub struct Diagnostic {
    /// The file or command-line argument at fault, if known.
    pub origin: Option<Origin>,
    /// The 1-based line and column, if known.
    pub position: Option<(usize, usize)>,
    /// What is wrong.
    pub message: String,
    /// The source line with a caret under the place, if known.
    pub excerpt: Option<String>,
}

impl Diagnostic {
    /// An error at a place in a source.
    pub fn at(span: &Span, message: impl Into<String>) -> Diagnostic {
        let (position, excerpt) = match span.source.origin {
            Origin::File(_) => (Some(span.line_column()), Some(span.excerpt())),
            Origin::Argument(_) => (None, None),
        };
        Diagnostic {
            origin: Some(span.source.origin.clone()),
            position,
            message: message.into(),
            excerpt,
        }
    }

    /// An error about a whole file.
    pub fn file(path: &Path, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            origin: Some(Origin::File(path.to_path_buf())),
            position: None,
            message: message.into(),
            excerpt: None,
        }
    }

    /// An error at a line and column of a file whose text cannot be shown (it is not
    /// UTF-8).
    pub fn file_at(
        path: &Path,
        position: (usize, usize),
        message: impl Into<String>,
    ) -> Diagnostic {
        Diagnostic {
            position: Some(position),
            ..Diagnostic::file(path, message)
        }
    }

    /// An error at `span` if known, else about `path`.
    pub fn at_or_file(span: Option<&Span>, path: &Path, message: impl Into<String>) -> Diagnostic {
        match span {
            Some(s) => Diagnostic::at(s, message),
            None => Diagnostic::file(path, message),
        }
    }

    /// An error of a command-line argument (`--plot wheel.ww`) that the model rejects.
    pub fn argument(argument: impl Into<String>, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            origin: Some(Origin::Argument(argument.into())),
            position: None,
            message: message.into(),
            excerpt: None,
        }
    }

    /// Whether the fault is in a command-line argument rather than in a file.
    pub fn is_argument(&self) -> bool {
        matches!(self.origin, Some(Origin::Argument(_)))
    }

    /// An error not tied to a file (a command-line usage error).
    pub fn plain(message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            origin: None,
            position: None,
            message: message.into(),
            excerpt: None,
        }
    }

    /// The message with its place and the source excerpt, as the command line prints it.
    pub fn report(&self) -> String {
        match &self.excerpt {
            Some(x) => {
                let indented: Vec<String> = x.lines().map(|l| format!("    {l}")).collect();
                format!("{self}\n{}", indented.join("\n"))
            }
            None => self.to_string(),
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let message = printable(&self.message);
        match (&self.origin, self.position) {
            (Some(Origin::File(p)), Some((l, c))) => {
                write!(
                    f,
                    "{}:{l}:{c}: {message}",
                    printable(&p.display().to_string())
                )
            }
            (Some(Origin::File(p)), None) => {
                write!(f, "{}: {message}", printable(&p.display().to_string()))
            }
            (Some(Origin::Argument(a)), _) => write!(f, "{}: {message}", printable(a)),
            (None, _) => f.write_str(&message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_characters_are_escaped_but_line_breaks_kept() {
        assert_eq!(printable("motor.J"), "motor.J");
        assert_eq!(
            printable("'\u{1b}[31mred'\tand\r\u{202e}\nnext:\n    kept"),
            "'\\u{1b}[31mred'\\tand\\r\\u{202e}\\nnext:\n    kept"
        );
    }
}
