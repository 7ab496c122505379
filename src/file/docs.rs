//! What the library's types and keys mean, for `clutchwork list`: read from the doc comments
//! of the component library's sources, which are compiled in, so that the meaning a user reads
//! is the one the code documents, written once.
//!
//! A type's summary is the first paragraph of the doc comment on its `pub struct`; a key's
//! meaning, the doc comment on its field. Types that a macro declares (`…_block!(/// doc,
//! Name, …)`) take the summary of their invocation and the fields of the macro's struct.
//! `tests/library.rs` checks that every registered type and key has one.

use std::collections::HashMap;
use std::sync::OnceLock;

/// The sources of the component library.
const SOURCES: &[&str] = &[
    include_str!("../../components/src/continuous.rs"),
    include_str!("../../components/src/controllers.rs"),
    include_str!("../../components/src/electrical.rs"),
    include_str!("../../components/src/logical.rs"),
    include_str!("../../components/src/math.rs"),
    include_str!("../../components/src/periodic.rs"),
    include_str!("../../components/src/rotational.rs"),
    include_str!("../../components/src/signals.rs"),
    include_str!("../../components/src/thermal.rs"),
    include_str!("../../components/src/translational.rs"),
    include_str!("../../components/src/tyre.rs"),
    include_str!("../../components/src/vehicle.rs"),
    include_str!("../../components/src/friction/elements.rs"),
    include_str!("../../components/src/friction/gear.rs"),
    include_str!("../../components/src/friction/ideal.rs"),
    include_str!("../../components/src/friction/rolling.rs"),
    include_str!("../../components/src/friction/sliding.rs"),
];

/// A type's documentation: its summary and its keys' meanings.
#[derive(Clone, Debug, Default)]
pub struct TypeDocs {
    /// The first paragraph of the type's doc comment, on one line.
    pub summary: String,
    /// Each field's doc comment, on one line.
    pub keys: HashMap<String, String>,
    /// The old names a key still reads under, with the key.
    pub aliases: HashMap<String, String>,
}

/// The documentation of the type `name`, if its source documents it.
pub fn type_docs(name: &str) -> Option<&'static TypeDocs> {
    static DOCS: OnceLock<HashMap<String, TypeDocs>> = OnceLock::new();
    DOCS.get_or_init(|| SOURCES.iter().flat_map(|s| parse(s)).collect())
        .get(name)
}

/// A doc comment's text (`/// text`), if `line` is one.
fn doc_line(line: &str) -> Option<&str> {
    let rest = line.trim_start().strip_prefix("///")?;
    Some(rest.strip_prefix(' ').unwrap_or(rest))
}

/// The first paragraph of doc lines, joined with spaces.
fn first_paragraph(lines: &[&str]) -> String {
    let paragraph: Vec<&str> = lines
        .iter()
        .map(|l| l.trim())
        .take_while(|l| !l.is_empty())
        .collect();
    paragraph.join(" ")
}

/// The identifier `text` starts with.
fn ident(text: &str) -> &str {
    let end = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '$'))
        .unwrap_or(text.len());
    &text[..end]
}

/// The documented structs of one source file, by name (a macro's struct under
/// `$name@macro`), and the types each macro declares with their summaries.
fn parse(source: &str) -> Vec<(String, TypeDocs)> {
    let mut structs: Vec<(String, TypeDocs)> = Vec::new();
    let mut macro_name = String::new();
    let mut docs: Vec<&str> = Vec::new();
    let mut current: Option<(String, TypeDocs)> = None;
    // Each macro invocation: the type it declares, the macro, the type's summary.
    let mut invocations: Vec<(String, String, String)> = Vec::new();
    // A field's key when serde renames it (`#[serde(rename = "R")]`).
    let mut renamed: Option<&str> = None;
    // Other names of a field's key (`#[serde(alias = "min")]`).
    let mut aliases: Vec<&str> = Vec::new();
    let mut lines = source.lines().peekable();
    while let Some(line) = lines.next() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed.strip_prefix("macro_rules! ") {
            macro_name = ident(rest).to_string();
        }
        if let Some(text) = doc_line(line) {
            docs.push(text);
            continue;
        }
        if trimmed.starts_with("#[") || trimmed.starts_with("$(#[") {
            if let Some((_, rest)) = trimmed.split_once("rename = \"") {
                renamed = rest.split('"').next();
            }
            if let Some((_, rest)) = trimmed.split_once("alias = \"") {
                aliases.extend(rest.split('"').next());
            }
            continue;
        }
        if let Some((_, type_docs)) = current.as_mut() {
            if let Some(field) = trimmed.strip_prefix("pub ") {
                let field = renamed.take().unwrap_or(ident(field));
                if !field.is_empty() {
                    type_docs
                        .keys
                        .insert(field.to_string(), first_paragraph(&docs));
                    for alias in aliases.drain(..) {
                        (type_docs.aliases).insert(alias.to_string(), field.to_string());
                    }
                }
            } else if trimmed.starts_with('}') {
                structs.extend(current.take());
            }
        } else if let Some(rest) = trimmed.strip_prefix("pub struct ") {
            let name = ident(rest);
            let name = if name == "$name" {
                format!("$name@{macro_name}")
            } else {
                name.to_string()
            };
            let entry = (
                name,
                TypeDocs {
                    summary: first_paragraph(&docs),
                    ..TypeDocs::default()
                },
            );
            if rest.trim_end().ends_with('{') {
                current = Some(entry);
            } else {
                // A struct without fields (`pub struct Product;`).
                structs.push(entry);
            }
        } else if let Some(invoked) = line.strip_suffix("_block!(").filter(|m| ident(m) == *m) {
            // A macro invocation: its doc lines, then the type's name.
            let mut summary = Vec::new();
            while let Some(next) = lines.peek() {
                match doc_line(next) {
                    Some(text) => summary.push(text),
                    None => break,
                }
                lines.next();
            }
            if let Some(next) = lines.next() {
                let name = ident(next.trim_start()).to_string();
                invocations.push((name, format!("{invoked}_block"), first_paragraph(&summary)));
            }
        }
        // Doc lines and attributes belong to the item that follows them, or to none (an
        // enum's renamed fields are not the next struct's).
        docs.clear();
        renamed = None;
        aliases.clear();
    }
    let templates: HashMap<String, TypeDocs> = structs
        .iter()
        .filter(|(name, _)| name.starts_with("$name@"))
        .cloned()
        .collect();
    for (name, invoked, summary) in invocations {
        if let Some(template) = templates.get(&format!("$name@{invoked}")) {
            structs.push((
                name,
                TypeDocs {
                    summary,
                    ..template.clone()
                },
            ));
        }
    }
    structs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_struct_and_a_macro_are_read_with_their_fields() {
        let source = r#"
/// A thing (MSL `Thing`): it does
/// what it says.
///
/// More.
#[derive(Clone)]
pub struct Thing {
    /// Its mass (kg).
    pub m: f64,
    /// Its speed,
    /// at the start.
    #[serde(alias = "v")]
    pub v0: f64,
    /// Its resistance.
    #[serde(rename = "R")]
    pub r: f64,
}

macro_rules! twin_block {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        pub struct $name {
            /// The level.
            pub level: f64,
        }
    };
}

twin_block!(
    /// The first twin.
    First
);
"#;
        let docs: HashMap<String, TypeDocs> = parse(source).into_iter().collect();
        let thing = &docs["Thing"];
        assert_eq!(
            thing.summary,
            "A thing (MSL `Thing`): it does what it says."
        );
        assert_eq!(thing.keys["m"], "Its mass (kg).");
        assert_eq!(thing.keys["v0"], "Its speed, at the start.");
        assert_eq!(thing.aliases["v"], "v0");
        assert_eq!(thing.keys["R"], "Its resistance.");
        let first = &docs["First"];
        assert_eq!(first.summary, "The first twin.");
        assert_eq!(first.keys["level"], "The level.");
    }
}
