//! A small, owned YAML tree with a location on every node, built from `saphyr`'s marked nodes.

use crate::diag::{Code, Diagnostics, Span};
use saphyr::{LoadableYamlNode, MarkedYaml, Scalar, YamlData};

/// A YAML value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// `~`, `null` or empty.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A floating-point number (may be `.nan` / `.inf`).
    Float(f64),
    /// A string (plain or quoted).
    Str(String),
    /// A sequence.
    Seq(Vec<Node>),
    /// A mapping with string keys, in document order.
    Map(Vec<(Key, Node)>),
}

/// A mapping key with its location.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// The key text.
    pub name: String,
    /// Where the key is.
    pub span: Span,
}

/// A YAML node with its location.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    /// The value.
    pub value: Value,
    /// Where the node starts.
    pub span: Span,
}

impl Node {
    /// YAML type name for messages.
    pub fn type_name(&self) -> &'static str {
        match self.value {
            Value::Null => "null",
            Value::Bool(_) => "a boolean",
            Value::Int(_) => "an integer",
            Value::Float(_) => "a number",
            Value::Str(_) => "a string",
            Value::Seq(_) => "a list",
            Value::Map(_) => "a mapping",
        }
    }
    /// The entries, if a mapping.
    pub fn as_map(&self) -> Option<&[(Key, Node)]> {
        match &self.value {
            Value::Map(m) => Some(m),
            _ => None,
        }
    }
    /// The items, if a sequence.
    pub fn as_seq(&self) -> Option<&[Node]> {
        match &self.value {
            Value::Seq(s) => Some(s),
            _ => None,
        }
    }
    /// The text, if a string.
    pub fn as_str(&self) -> Option<&str> {
        match &self.value {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }
}

fn span_of(m: &MarkedYaml<'_>) -> Span {
    let s = m.span.start;
    Span::new(s.line() as u32, s.col() as u32 + 1)
}

fn convert(m: &MarkedYaml<'_>, diags: &mut Diagnostics) -> Node {
    let span = span_of(m);
    let value = match &m.data {
        YamlData::Value(s) => match s {
            Scalar::Null => Value::Null,
            Scalar::Boolean(b) => Value::Bool(*b),
            Scalar::Integer(i) => Value::Int(*i),
            Scalar::FloatingPoint(f) => Value::Float(f.into_inner()),
            Scalar::String(s) => Value::Str(s.to_string()),
        },
        YamlData::Representation(s, _, _) => Value::Str(s.to_string()),
        YamlData::Sequence(items) => Value::Seq(items.iter().map(|i| convert(i, diags)).collect()),
        YamlData::Mapping(map) => {
            let mut out = Vec::with_capacity(map.len());
            for (k, v) in map.iter() {
                let kspan = span_of(k);
                let name = match &k.data {
                    YamlData::Value(Scalar::String(s)) => s.to_string(),
                    YamlData::Value(Scalar::Integer(i)) => i.to_string(),
                    YamlData::Value(Scalar::Boolean(b)) => b.to_string(),
                    _ => {
                        diags.error(
                            Code::WrongType,
                            kspan,
                            "mapping keys must be plain names".to_string(),
                        );
                        continue;
                    }
                };
                out.push((Key { name, span: kspan }, convert(v, diags)));
            }
            Value::Map(out)
        }
        YamlData::Tagged(_, inner) => return convert(inner, diags),
        YamlData::Alias(_) => {
            diags.error(
                Code::Syntax,
                span,
                "YAML aliases are not supported in model files; write the value out",
            );
            Value::Null
        }
        YamlData::BadValue => {
            diags.error(Code::Syntax, span, "malformed YAML value");
            Value::Null
        }
    };
    Node { value, span }
}

/// Parse `source` as one YAML document. Syntax errors are recorded in `diags`.
pub fn parse(source: &str, diags: &mut Diagnostics) -> Option<Node> {
    match MarkedYaml::load_from_str(source) {
        Ok(docs) => {
            if docs.len() > 1 {
                diags.error(
                    Code::Syntax,
                    span_of(&docs[1]),
                    format!("a model file holds one YAML document, found {}", docs.len()),
                );
            }
            match docs.first() {
                Some(d) => Some(convert(d, diags)),
                None => {
                    diags.error(Code::Syntax, Span::new(1, 1), "the file is empty");
                    None
                }
            }
        }
        Err(e) => {
            let m = e.marker();
            diags.error(
                Code::Syntax,
                Span::new(m.line() as u32, m.col() as u32 + 1),
                format!("YAML syntax error: {}", e.info()),
            );
            None
        }
    }
}
