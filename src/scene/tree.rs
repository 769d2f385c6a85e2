//! A generic TOML tree that keeps the byte span of every key and value.
//!
//! `toml::Spanned<T>` cannot wrap a table that has no span of its own (an
//! implicit parent table such as `materials` in `[materials.glass]`, or a
//! dotted-key table such as `transform` in `transform.scale = 2`): it fails
//! on them. [`Node`] asks the TOML deserializer for a span the same way
//! `Spanned` does, but falls back to "no span" where there is none, so any
//! document that parses gives a tree. The parser uses it to find the key
//! path and the position of everything it reports on.
//!
//! The names below are the ones `serde_spanned` 0.6 and `toml_datetime` 0.6
//! (what `toml` 0.8 uses) recognise. Should they ever change, spans are
//! simply absent and messages lose their line and column, nothing worse;
//! the tests check that spans are present.

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::ops::Range;

const SPANNED_NAME: &str = "$__serde_spanned_private_Spanned";
const SPANNED_START: &str = "$__serde_spanned_private_start";
const SPANNED_END: &str = "$__serde_spanned_private_end";
const SPANNED_VALUE: &str = "$__serde_spanned_private_value";
static SPANNED_FIELDS: [&str; 3] = [SPANNED_START, SPANNED_END, SPANNED_VALUE];
/// The key under which the TOML deserializer presents a date-time.
pub(crate) const DATETIME_FIELD: &str = "$__toml_private_datetime";

/// A TOML value and, where the document gives one, its byte span.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Node {
    pub span: Option<Range<usize>>,
    pub value: Value,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Value {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
    Datetime(String),
    Array(Vec<Node>),
    Table(Table),
}

/// A table's entries in document order, with an index by name: the parser
/// looks up every key it reads, and a table may have 10^5 of them (one per
/// material).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Table {
    pub entries: Vec<(Key, Node)>,
    index: std::collections::HashMap<String, usize>,
}

impl Table {
    fn new(entries: Vec<(Key, Node)>) -> Self {
        let index = entries
            .iter()
            .enumerate()
            .map(|(i, (k, _))| (k.name.clone(), i))
            .collect();
        Table { entries, index }
    }
}

/// A table key and its byte span.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Key {
    pub span: Option<Range<usize>>,
    pub name: String,
}

impl Node {
    fn bare(value: Value) -> Self {
        Node { span: None, value }
    }

    /// The entries of a table, or none.
    pub fn entries(&self) -> &[(Key, Node)] {
        match &self.value {
            Value::Table(t) => &t.entries,
            _ => &[],
        }
    }

    pub fn get(&self, key: &str) -> Option<(&Key, &Node)> {
        let Value::Table(t) = &self.value else {
            return None;
        };
        let (k, v) = &t.entries[*t.index.get(key)?];
        Some((k, v))
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct(SPANNED_NAME, &SPANNED_FIELDS, NodeVisitor)
    }
}

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct(SPANNED_NAME, &SPANNED_FIELDS, KeyVisitor)
    }
}

/// A value without a span of its own (its children have theirs).
struct Bare(Value);

impl<'de> Deserialize<'de> for Bare {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(BareVisitor).map(Bare)
    }
}

struct KeyVisitor;

impl<'de> Visitor<'de> for KeyVisitor {
    type Value = Key;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a key")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Key, E> {
        Ok(Key {
            span: None,
            name: v.to_owned(),
        })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Key, A::Error> {
        let mut start = None;
        let mut end = None;
        let mut name = None;
        while let Some(field) = map.next_key::<String>()? {
            match field.as_str() {
                SPANNED_START => start = Some(map.next_value::<usize>()?),
                SPANNED_END => end = Some(map.next_value::<usize>()?),
                SPANNED_VALUE => name = Some(map.next_value::<String>()?),
                _ => return Err(de::Error::custom("unexpected table in a key")),
            }
        }
        let name = name.ok_or_else(|| de::Error::custom("key without a name"))?;
        let span = match (start, end) {
            (Some(s), Some(e)) if s <= e => Some(s..e),
            _ => None,
        };
        Ok(Key { span, name })
    }
}

/// Visits the scalar and array cases shared by [`NodeVisitor`] and
/// [`BareVisitor`].
macro_rules! scalar_visits {
    ($wrap:expr) => {
        fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
            Ok($wrap(Value::Bool(v)))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
            Ok($wrap(Value::Int(v)))
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
            match i64::try_from(v) {
                Ok(i) => Ok($wrap(Value::Int(i))),
                Err(_) => Ok($wrap(Value::Float(v as f64))),
            }
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
            Ok($wrap(Value::Float(v)))
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
            Ok($wrap(Value::Str(v.to_owned())))
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut items = Vec::new();
            while let Some(item) = seq.next_element::<Node>()? {
                items.push(item);
            }
            Ok($wrap(Value::Array(items)))
        }
    };
}

/// Reads the rest of a table (or a date-time) whose first key is `first`.
fn rest_of_table<'de, A: MapAccess<'de>>(
    first: Option<Key>,
    mut map: A,
) -> Result<Value, A::Error> {
    let Some(first) = first else {
        return Ok(Value::Table(Table::default()));
    };
    if first.span.is_none() && first.name == DATETIME_FIELD {
        return Ok(Value::Datetime(map.next_value::<String>()?));
    }
    let mut entries = vec![(first, map.next_value::<Node>()?)];
    while let Some(key) = map.next_key::<Key>()? {
        let value = map.next_value::<Node>()?;
        entries.push((key, value));
    }
    Ok(Value::Table(Table::new(entries)))
}

struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a TOML value")
    }

    scalar_visits!(Node::bare);

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let first = map.next_key::<Key>()?;
        match first {
            // The deserializer gave the span triple: start, end, value.
            Some(k) if k.span.is_none() && k.name == SPANNED_START => {
                let start = map.next_value::<usize>()?;
                let mut end = None;
                let mut value = None;
                while let Some(field) = map.next_key::<Key>()? {
                    match field.name.as_str() {
                        SPANNED_END => end = Some(map.next_value::<usize>()?),
                        SPANNED_VALUE => value = Some(map.next_value::<Bare>()?.0),
                        _ => return Err(de::Error::custom("unexpected field in a span")),
                    }
                }
                let value = value.ok_or_else(|| de::Error::custom("span without a value"))?;
                let span = end.filter(|&e| start <= e).map(|e| start..e);
                Ok(Node { span, value })
            }
            // A table without a span of its own.
            first => Ok(Node::bare(rest_of_table(first, map)?)),
        }
    }
}

struct BareVisitor;

impl<'de> Visitor<'de> for BareVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a TOML value")
    }

    scalar_visits!(std::convert::identity);

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let first = map.next_key::<Key>()?;
        rest_of_table(first, map)
    }
}

// ------------------------------------------------------------ key paths ----

#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Seg {
    Key(String),
    Index(usize),
}

/// A dotted key path such as `shapes[2].transform.rotate.axis`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct KeyPath(pub Vec<Seg>);

impl KeyPath {
    pub fn root() -> Self {
        KeyPath(Vec::new())
    }

    pub fn key(&self, k: &str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(k.to_owned()));
        p
    }

    pub fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(i));
        p
    }
}

fn is_bare_key(k: &str) -> bool {
    !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.0.iter().enumerate() {
            match seg {
                Seg::Key(k) => {
                    if i > 0 {
                        f.write_str(".")?;
                    }
                    if is_bare_key(k) {
                        f.write_str(k)?;
                    } else {
                        write!(f, "{k:?}")?;
                    }
                }
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

// -------------------------------------------------------------- lookups ----

/// Where the thing at `path` starts: the deepest part of `path` present in
/// the tree, at its value's span or, for a value without one, its key's.
pub(crate) fn locate(root: &Node, path: &KeyPath) -> Option<usize> {
    let mut node = root;
    let mut best = root.span.as_ref().map(|s| s.start);
    for seg in &path.0 {
        let (key_span, next) = match seg {
            Seg::Key(k) => match node.get(k) {
                Some((key, value)) => (key.span.clone(), value),
                None => break,
            },
            Seg::Index(i) => match &node.value {
                Value::Array(items) => match items.get(*i) {
                    Some(item) => (None, item),
                    None => break,
                },
                _ => break,
            },
        };
        node = next;
        if let Some(at) = node.span.as_ref().or(key_span.as_ref()).map(|s| s.start) {
            best = Some(at);
        }
    }
    best
}

fn contains(span: &Option<Range<usize>>, offset: usize) -> bool {
    match span {
        Some(s) if s.is_empty() => s.start == offset,
        Some(s) => s.start <= offset && offset < s.end,
        None => false,
    }
}

/// The key path of the key whose span holds `offset`, else of the deepest
/// value whose span holds it.
pub(crate) fn path_at(root: &Node, offset: usize) -> Option<KeyPath> {
    /// Best match so far: (is a key, depth, path).
    type Best = Option<(bool, usize, KeyPath)>;
    fn consider(best: &mut Best, is_key: bool, path: &KeyPath) {
        let better = match best {
            None => true,
            Some((k, d, _)) => (is_key, path.0.len()) > (*k, *d),
        };
        if better {
            *best = Some((is_key, path.0.len(), path.clone()));
        }
    }
    fn walk(node: &Node, path: &mut KeyPath, offset: usize, best: &mut Best) {
        match &node.value {
            Value::Table(t) => {
                for (key, value) in &t.entries {
                    path.0.push(Seg::Key(key.name.clone()));
                    if contains(&key.span, offset) {
                        consider(best, true, path);
                    } else if contains(&value.span, offset) {
                        consider(best, false, path);
                    }
                    // Sub-tables defined under their own header lie outside
                    // their parent's span, so look everywhere.
                    walk(value, path, offset, best);
                    path.0.pop();
                }
            }
            Value::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    path.0.push(Seg::Index(i));
                    if contains(&item.span, offset) {
                        consider(best, false, path);
                    }
                    walk(item, path, offset, best);
                    path.0.pop();
                }
            }
            _ => {}
        }
    }
    let mut best = None;
    walk(root, &mut KeyPath::root(), offset, &mut best);
    best.map(|(_, _, path)| path)
}

/// 1-based line and column (in characters) of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// The node at `path`, if the tree has it.
pub(crate) fn get<'t>(root: &'t Node, path: &KeyPath) -> Option<&'t Node> {
    let mut node = root;
    for seg in &path.0 {
        node = match seg {
            Seg::Key(k) => node.get(k)?.1,
            Seg::Index(i) => match &node.value {
                Value::Array(items) => items.get(*i)?,
                _ => return None,
            },
        };
    }
    Some(node)
}

/// The span of the last key of `path`, if it ends in a key the tree has.
pub(crate) fn key_span(root: &Node, path: &KeyPath) -> Option<Range<usize>> {
    let (last, parent) = path.0.split_last()?;
    let Seg::Key(name) = last else {
        return None;
    };
    let parent = get(root, &KeyPath(parent.to_vec()))?;
    parent.get(name)?.0.span.clone()
}

/// The key path of the outermost value whose span is exactly `span`.
pub(crate) fn path_of_span(root: &Node, span: &Range<usize>) -> Option<KeyPath> {
    fn walk(node: &Node, path: &mut KeyPath, span: &Range<usize>) -> Option<KeyPath> {
        if node.span.as_ref() == Some(span) && !path.0.is_empty() {
            return Some(path.clone());
        }
        let found = match &node.value {
            Value::Table(t) => t.entries.iter().find_map(|(key, value)| {
                path.0.push(Seg::Key(key.name.clone()));
                let found = walk(value, path, span);
                path.0.pop();
                found
            }),
            Value::Array(items) => items.iter().enumerate().find_map(|(i, item)| {
                path.0.push(Seg::Index(i));
                let found = walk(item, path, span);
                path.0.pop();
                found
            }),
            _ => None,
        };
        found
    }
    walk(root, &mut KeyPath::root(), span)
}
