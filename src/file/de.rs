//! A serde deserializer over the document tree, so that the library's components (which
//! derive `Deserialize`) read themselves from a model file.
//!
//! Numbers may be written as quantities with units (`"30 rpm"`): the deserializer converts
//! them to SI and notes each one with its key and place, and the reader then checks its
//! dimension against the unit of what it sets. Every error carries the place of the key or
//! value at fault, and unknown keys are rejected with the nearest valid one.

use std::cell::RefCell;
use std::fmt;

use serde::de::{self, DeserializeSeed, IntoDeserializer, Visitor};

use super::error::did_you_mean;
use super::node::{Key, Node, Span, Value};
use super::params::{Parameters, Written, NONE};
use super::units::Unit;

/// A deserialization error and where it happened.
#[derive(Debug, Clone)]
pub struct DeError {
    /// What is wrong.
    pub message: String,
    /// Where, once known.
    pub span: Option<Span>,
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for DeError {}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        DeError {
            message: msg.to_string(),
            span: None,
        }
    }
}

impl DeError {
    fn at(message: impl Into<String>, span: &Span) -> DeError {
        DeError {
            message: message.into(),
            span: Some(span.clone()),
        }
    }

    fn or_at(mut self, span: &Span) -> DeError {
        if self.span.is_none() {
            self.span = Some(span.clone());
            // serde's wording of a field left out, in the file's terms.
            if let Some(field) = self
                .message
                .strip_prefix("missing field `")
                .and_then(|r| r.strip_suffix('`'))
            {
                self.message = format!("missing key '{field}'");
            }
        }
        self
    }
}

/// A number written with a unit, noted while deserializing.
#[derive(Clone, Debug)]
pub struct Reading {
    /// The key it was written under (its field name).
    pub key: String,
    /// Where.
    pub span: Span,
    /// The quantity as written (`30 rpm`).
    pub text: String,
    /// The unit text and its meaning.
    pub unit: (String, Unit),
}

/// What the numbers of a table are read with (the file's parameters, for expressions) and
/// noted in (each written with a unit, or computed with one, for the reader to check).
pub struct Numbers<'p> {
    /// The parameters of the file the table is written in.
    pub params: &'p Parameters,
    /// The numbers read that have a dimension, in the order read.
    pub readings: RefCell<Vec<Reading>>,
}

impl<'p> Numbers<'p> {
    /// Numbers read with `params`.
    pub fn new(params: &'p Parameters) -> Numbers<'p> {
        Numbers {
            params,
            readings: RefCell::new(Vec::new()),
        }
    }

    /// Numbers of a file without parameters.
    pub fn plain() -> Numbers<'static> {
        Numbers::new(&NONE)
    }

    /// The numbers noted.
    pub fn into_readings(self) -> Vec<Reading> {
        self.readings.into_inner()
    }
}

/// Deserializes `T` from `node`, reading its numbers with `numbers`.
pub fn from_node<T: de::DeserializeOwned>(node: &Node, numbers: &Numbers) -> Result<T, DeError> {
    T::deserialize(NodeDe {
        node,
        key: None,
        numbers,
    })
}

/// The names of a struct's fields, as its derived `Deserialize` states them.
pub fn field_names<'de, T: de::Deserialize<'de>>() -> &'static [&'static str] {
    struct Fields(RefCell<&'static [&'static str]>);
    impl<'de> de::Deserializer<'de> for &Fields {
        type Error = DeError;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, DeError> {
            Err(de::Error::custom("not a struct"))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, DeError> {
            *self.0.borrow_mut() = fields;
            Err(de::Error::custom("fields read"))
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map enum identifier ignored_any
        }
    }
    let f = Fields(RefCell::new(&[]));
    let _ = T::deserialize(&f);
    f.0.into_inner()
}

/// The variants of an enum and the fields of each (struct) variant, as its derived
/// `Deserialize` states them.
pub fn enum_variants<'de, T: de::Deserialize<'de>>() -> Vec<(&'static str, &'static [&'static str])>
{
    #[derive(Default)]
    struct Probe {
        variant: Option<usize>,
        variants: RefCell<&'static [&'static str]>,
        fields: RefCell<&'static [&'static str]>,
    }
    impl<'de> de::Deserializer<'de> for &Probe {
        type Error = DeError;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, DeError> {
            Err(de::Error::custom("not an enum"))
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _: &'static str,
            variants: &'static [&'static str],
            visitor: V,
        ) -> Result<V::Value, DeError> {
            *self.variants.borrow_mut() = variants;
            match self.variant {
                Some(_) => visitor.visit_enum(self),
                None => Err(de::Error::custom("variants read")),
            }
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
            bytes byte_buf option unit unit_struct newtype_struct seq tuple
            tuple_struct map struct identifier ignored_any
        }
    }
    impl<'de> de::EnumAccess<'de> for &Probe {
        type Error = DeError;
        type Variant = Self;
        fn variant_seed<V: DeserializeSeed<'de>>(
            self,
            seed: V,
        ) -> Result<(V::Value, Self), DeError> {
            let name = self.variants.borrow()[self.variant.unwrap_or(0)];
            let key: de::value::StrDeserializer<'_, DeError> = name.into_deserializer();
            Ok((seed.deserialize(key)?, self))
        }
    }
    impl<'de> de::VariantAccess<'de> for &Probe {
        type Error = DeError;
        fn unit_variant(self) -> Result<(), DeError> {
            Err(de::Error::custom("unit"))
        }
        fn newtype_variant_seed<S: DeserializeSeed<'de>>(self, _: S) -> Result<S::Value, DeError> {
            Err(de::Error::custom("newtype"))
        }
        fn tuple_variant<V: Visitor<'de>>(self, _: usize, _: V) -> Result<V::Value, DeError> {
            Err(de::Error::custom("tuple"))
        }
        fn struct_variant<V: Visitor<'de>>(
            self,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, DeError> {
            *self.fields.borrow_mut() = fields;
            Err(de::Error::custom("fields read"))
        }
    }
    let names = {
        let p = Probe::default();
        let _ = T::deserialize(&p);
        p.variants.into_inner()
    };
    (0..names.len())
        .map(|i| {
            let p = Probe {
                variant: Some(i),
                ..Probe::default()
            };
            let _ = T::deserialize(&p);
            (names[i], p.fields.into_inner())
        })
        .collect()
}

/// The deserializer of one node.
struct NodeDe<'a> {
    node: &'a Node,
    /// The key this node is the value of (inherited by array elements).
    key: Option<&'a str>,
    numbers: &'a Numbers<'a>,
}

impl<'a> NodeDe<'a> {
    fn child(&self, node: &'a Node, key: Option<&'a str>) -> NodeDe<'a> {
        NodeDe {
            node,
            key: key.or(self.key),
            numbers: self.numbers,
        }
    }

    fn expected(&self, what: &str) -> DeError {
        let name = self.key.map(|k| format!("'{k}': ")).unwrap_or_default();
        DeError::at(
            format!("{name}expected {what}, found {}", self.node.value.kind()),
            &self.node.span,
        )
    }

    fn number(&self) -> Result<f64, DeError> {
        match &self.node.value {
            Value::Integer(i) => Ok(*i as f64),
            Value::Float(f) => Ok(*f),
            Value::String(s) => {
                let written = self.numbers.params.evaluate(s).map_err(|e| {
                    let name = self.key.map(|k| format!("'{k}': ")).unwrap_or_default();
                    DeError::at(format!("{name}{e}"), &self.node.span)
                })?;
                let (si, unit) = match written {
                    Written::Quantity(q) => (q.si, q.unit),
                    Written::Expression(m) => (
                        m.si,
                        m.dimension.map(|d| {
                            let unit = Unit {
                                dimension: d,
                                factor: 1.0,
                            };
                            (d.si_unit(), unit)
                        }),
                    ),
                };
                if let Some(unit) = unit {
                    self.numbers.readings.borrow_mut().push(Reading {
                        key: self.key.unwrap_or("").to_string(),
                        span: self.node.span.clone(),
                        text: s.trim().to_string(),
                        unit,
                    });
                }
                Ok(si)
            }
            _ => Err(self.expected("a number (or a quantity such as \"30 rpm\")")),
        }
    }

    fn table(&self) -> Result<&'a [(Key, Node)], DeError> {
        match &self.node.value {
            Value::Table(t) => Ok(t),
            _ => Err(self.expected("a table")),
        }
    }
}

/// The first key of `entries` that is not one of `fields`, and its message: the nearest
/// field, else the fields that `what` has.
pub fn unknown_key<'e>(
    entries: &'e [(Key, Node)],
    fields: &[&str],
    what: &str,
) -> Option<(&'e Key, String)> {
    let (k, _) = entries
        .iter()
        .find(|(k, _)| !fields.contains(&k.name.as_str()))?;
    let hint = did_you_mean(&k.name, fields.iter().copied()).unwrap_or_else(|| {
        if fields.is_empty() {
            format!("; {what} has none")
        } else {
            format!("; {what} has: {}", fields.join(", "))
        }
    });
    Some((k, format!("unknown key '{}'{hint}", k.name)))
}

/// Rejects a key that is not one of `fields`, naming the nearest.
fn check_keys(entries: &[(Key, Node)], fields: &[&str], what: &str) -> Result<(), DeError> {
    match unknown_key(entries, fields, what) {
        Some((k, message)) => Err(DeError::at(message, &k.span)),
        None => Ok(()),
    }
}

impl<'de, 'a> de::Deserializer<'de> for NodeDe<'a> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let span = self.node.span.clone();
        match &self.node.value {
            Value::String(s) => visitor.visit_str(s),
            Value::Integer(i) => visitor.visit_i64(*i),
            Value::Float(f) => visitor.visit_f64(*f),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Array(items) => visitor.visit_seq(Seq {
                de: &self,
                items: items.iter(),
            }),
            Value::Table(entries) => visitor.visit_map(Map {
                de: &self,
                entries: entries.iter(),
                value: None,
            }),
        }
        .map_err(|e| e.or_at(&span))
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let x = self.number()?;
        visitor
            .visit_f64(x)
            .map_err(|e: DeError| e.or_at(&self.node.span))
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_f64(visitor)
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.node.value {
            Value::Bool(b) => visitor.visit_bool(b),
            _ => Err(self.expected("true or false")),
        }
    }

    fn deserialize_i64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.node.value {
            Value::Integer(i) => visitor
                .visit_i64(i)
                .map_err(|e: DeError| e.or_at(&self.node.span)),
            _ => Err(self.expected("an integer")),
        }
    }

    fn deserialize_u64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_i64(visitor)
    }

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match &self.node.value {
            Value::String(s) => visitor
                .visit_str(s)
                .map_err(|e: DeError| e.or_at(&self.node.span)),
            _ => Err(self.expected("a string")),
        }
    }

    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_str(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_some(self)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match &self.node.value {
            Value::Array(items) => visitor
                .visit_seq(Seq {
                    de: &self,
                    items: items.iter(),
                })
                .map_err(|e: DeError| e.or_at(&self.node.span)),
            _ => Err(self.expected("an array")),
        }
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        _len: usize,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        self.deserialize_seq(visitor)
    }

    fn deserialize_map<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let entries = self.table()?;
        visitor
            .visit_map(Map {
                de: &self,
                entries: entries.iter(),
                value: None,
            })
            .map_err(|e: DeError| e.or_at(&self.node.span))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let entries = self.table()?;
        check_keys(entries, fields, name)?;
        self.deserialize_map(visitor)
    }

    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        check_keys(self.table()?, &[], name)?;
        visitor.visit_unit()
    }

    fn deserialize_unit<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_unit_struct("it", visitor)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let unknown = |name: &str, span: &Span| {
            let hint = did_you_mean(name, variants.iter().copied())
                .unwrap_or_else(|| format!("; use one of: {}", variants.join(", ")));
            DeError::at(format!("unknown kind '{name}'{hint}"), span)
        };
        if let Value::String(name) = &self.node.value {
            if !variants.contains(&name.as_str()) {
                return Err(unknown(name, &self.node.span));
            }
            let name: de::value::StrDeserializer<'_, DeError> = name.as_str().into_deserializer();
            return visitor
                .visit_enum(name)
                .map_err(|e: DeError| e.or_at(&self.node.span));
        }
        let entries = match &self.node.value {
            Value::Table(t) if t.len() == 1 => t,
            _ => {
                return Err(self.expected(&format!(
                    "one of {} (its name, or a table with it as the one key)",
                    variants.join(", ")
                )))
            }
        };
        let (key, value) = &entries[0];
        if !variants.contains(&key.name.as_str()) {
            return Err(unknown(&key.name, &key.span));
        }
        visitor
            .visit_enum(Enum {
                de: self.child(value, None),
                key,
            })
            .map_err(|e| e.or_at(&value.span))
    }

    fn deserialize_identifier<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_str(visitor)
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_unit()
    }

    serde::forward_to_deserialize_any! {
        i8 i16 i32 i128 u8 u16 u32 u128 char bytes byte_buf tuple_struct
    }
}

struct Seq<'b, 'a> {
    de: &'b NodeDe<'a>,
    items: std::slice::Iter<'a, Node>,
}

impl<'de> de::SeqAccess<'de> for Seq<'_, '_> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, DeError> {
        match self.items.next() {
            None => Ok(None),
            Some(item) => seed
                .deserialize(self.de.child(item, None))
                .map(Some)
                .map_err(|e| e.or_at(&item.span)),
        }
    }
}

struct Map<'b, 'a> {
    de: &'b NodeDe<'a>,
    entries: std::slice::Iter<'a, (Key, Node)>,
    value: Option<&'a (Key, Node)>,
}

impl<'de> de::MapAccess<'de> for Map<'_, '_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        match self.entries.next() {
            None => Ok(None),
            Some(entry) => {
                self.value = Some(entry);
                let key: de::value::StrDeserializer<'_, DeError> =
                    entry.0.name.as_str().into_deserializer();
                seed.deserialize(key)
                    .map(Some)
                    .map_err(|e| e.or_at(&entry.0.span))
            }
        }
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let (key, value) = self
            .value
            .take()
            .ok_or_else(|| <DeError as de::Error>::custom("a value without a key"))?;
        seed.deserialize(self.de.child(value, Some(&key.name)))
            .map_err(|e| e.or_at(&value.span))
    }
}

struct Enum<'a> {
    de: NodeDe<'a>,
    key: &'a Key,
}

impl<'de, 'a> de::EnumAccess<'de> for Enum<'a> {
    type Error = DeError;
    type Variant = NodeDe<'a>;

    fn variant_seed<V: DeserializeSeed<'de>>(
        self,
        seed: V,
    ) -> Result<(V::Value, NodeDe<'a>), DeError> {
        let name: de::value::StrDeserializer<'_, DeError> =
            self.key.name.as_str().into_deserializer();
        let v = seed
            .deserialize(name)
            .map_err(|e| e.or_at(&self.key.span))?;
        Ok((v, self.de))
    }
}

impl<'de> de::VariantAccess<'de> for NodeDe<'_> {
    type Error = DeError;

    fn unit_variant(self) -> Result<(), DeError> {
        check_keys(self.table()?, &[], "this kind")
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, DeError> {
        seed.deserialize(self)
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, DeError> {
        de::Deserializer::deserialize_seq(self, visitor)
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        de::Deserializer::deserialize_struct(self, "this kind", fields, visitor)
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use clutchwork_components::friction::FrictionLaw;
    use clutchwork_components::rotational::Inertia;

    use super::super::node::{parse, Format, Origin, Source};
    use super::*;

    fn tree(text: &str) -> Node {
        let s = Arc::new(Source {
            origin: Origin::Argument("test".into()),
            text: text.into(),
        });
        parse(&s, Format::Toml).unwrap()
    }

    #[test]
    fn quantities_are_converted_and_noted() {
        let numbers = Numbers::plain();
        let i: Inertia = from_node(&tree("J = 2\nw0 = \"30 rpm\""), &numbers).unwrap();
        assert_eq!(i.j, 2.0);
        assert!((i.w0 - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(i.phi0, 0.0);
        let r = numbers.into_readings();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].key, "w0");
        assert_eq!(r[0].span.line_column(), (2, 6));
    }

    #[test]
    fn unknown_keys_and_kinds_are_named() {
        let readings = Numbers::plain();
        let e = from_node::<Inertia>(&tree("Jj = 2"), &readings).unwrap_err();
        assert_eq!(e.message, "unknown key 'Jj' (did you mean 'J'?)");
        let e = from_node::<FrictionLaw>(&tree("columb = { mu = 1 }"), &readings).unwrap_err();
        assert_eq!(e.message, "unknown kind 'columb' (did you mean 'coulomb'?)");
        let e = from_node::<FrictionLaw>(&tree("coulomb = { }"), &readings).unwrap_err();
        assert_eq!(e.message, "missing key 'mu'");
        assert_eq!(field_names::<Inertia>(), &["J", "w0", "phi0"]);
    }
}
