//! A TOML tree that keeps the byte span of every key and value, and a
//! serde deserializer over it.
//!
//! The tree is built from `toml_edit`'s parse of the document, through its
//! public `span()` on keys, values and tables. Tables without a span of
//! their own (an implicit parent such as `materials` in `[materials.glass]`,
//! or a dotted-key table such as `transform` in `transform.scale = 2`) are
//! kept without one, so any document that parses gives a tree. The parser
//! uses it to find the key path and the position of everything it reports
//! on.
//!
//! The scene schema is then deserialized from the tree, not from the text:
//! its leaves are [`Node`]s, which receive their spans from
//! [`Deserializer`] under the private field names below (a protocol between
//! the two, as `toml::Spanned` has with `toml`). Errors carry the span of
//! the key or value they arose on, as `toml`'s own do.

use serde::de::value::BorrowedStrDeserializer;
use serde::de::{
    self, Deserialize, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Visitor,
};
use std::fmt;
use std::ops::Range;

const NODE_NAME: &str = "$__limn_tree_Node";
const KEY_NAME: &str = "$__limn_tree_Key";
const SPAN_START: &str = "$__limn_tree_start";
const SPAN_END: &str = "$__limn_tree_end";
const SPAN_VALUE: &str = "$__limn_tree_value";
static SPAN_FIELDS: [&str; 3] = [SPAN_START, SPAN_END, SPAN_VALUE];
/// The key under which [`Deserializer`] presents a date-time as a table,
/// so that a schema table given a date-time names it in its error.
pub(crate) const DATETIME_FIELD: &str = "$__limn_tree_datetime";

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

// -------------------------------------------------------------- parsing ----

/// The tree of a TOML document; the error is a syntax error.
pub(crate) fn parse(text: &str) -> Result<Node, toml_edit::TomlError> {
    let doc = toml_edit::ImDocument::parse(text)?;
    Ok(table_node(doc.as_table()))
}

fn table_node(t: &toml_edit::Table) -> Node {
    let entries = t
        .iter()
        .filter_map(|(name, item)| {
            let key = Key {
                span: t.key(name).and_then(|k| k.span()),
                name: name.to_owned(),
            };
            Some((key, item_node(item)?))
        })
        .collect();
    Node {
        span: t.span(),
        value: Value::Table(Table::new(entries)),
    }
}

fn item_node(item: &toml_edit::Item) -> Option<Node> {
    Some(match item {
        toml_edit::Item::None => return None,
        toml_edit::Item::Value(v) => value_node(v),
        toml_edit::Item::Table(t) => table_node(t),
        toml_edit::Item::ArrayOfTables(a) => Node {
            span: a.span(),
            value: Value::Array(a.iter().map(table_node).collect()),
        },
    })
}

fn value_node(v: &toml_edit::Value) -> Node {
    use toml_edit::Value as V;
    let value = match v {
        V::String(s) => Value::Str(s.value().clone()),
        V::Integer(i) => Value::Int(*i.value()),
        V::Float(f) => Value::Float(*f.value()),
        V::Boolean(b) => Value::Bool(*b.value()),
        V::Datetime(d) => Value::Datetime(d.value().to_string()),
        V::Array(a) => Value::Array(a.iter().map(value_node).collect()),
        V::InlineTable(t) => Value::Table(Table::new(
            t.iter()
                .map(|(name, v)| {
                    let key = Key {
                        span: t.key(name).and_then(|k| k.span()),
                        name: name.to_owned(),
                    };
                    (key, value_node(v))
                })
                .collect(),
        )),
    };
    Node {
        span: v.span(),
        value,
    }
}

// --------------------------------------------------------- deserializing ----

/// A schema error: its message and the span of the key or value it is
/// about, where that has one.
#[derive(Debug)]
pub(crate) struct DeError {
    pub message: String,
    pub span: Option<Range<usize>>,
}

impl DeError {
    /// This error, placed at `span` unless it is already placed deeper.
    fn at(mut self, span: Option<&Range<usize>>) -> Self {
        if self.span.is_none() {
            self.span = span.cloned();
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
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

/// Deserializes any serde type from a tree, the way `toml` deserializes
/// from text, with spans for [`Node`] and [`Key`].
#[derive(Clone, Copy)]
pub(crate) struct Deserializer<'t>(pub &'t Node);

impl<'de> de::Deserializer<'de> for Deserializer<'de> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let node = self.0;
        match &node.value {
            Value::Int(i) => visitor.visit_i64(*i),
            Value::Float(f) => visitor.visit_f64(*f),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Str(s) => visitor.visit_borrowed_str(s),
            Value::Datetime(d) => visitor.visit_map(DatetimeAccess(Some(d))),
            Value::Array(items) => visitor.visit_seq(ArrayAccess(items.iter())),
            Value::Table(t) => visitor.visit_map(TableAccess {
                entries: t.entries.iter(),
                value: None,
            }),
        }
        .map_err(|e| e.at(node.span.as_ref()))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor
            .visit_some(self)
            .map_err(|e| e.at(self.0.span.as_ref()))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        visitor
            .visit_newtype_struct(self)
            .map_err(|e| e.at(self.0.span.as_ref()))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        if name == NODE_NAME && fields == SPAN_FIELDS {
            let node = self.0;
            return visitor
                .visit_map(SpanAccess::new(node.span.clone(), self))
                .map_err(|e| e.at(node.span.as_ref()));
        }
        self.deserialize_any(visitor)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map enum
        identifier ignored_any
    }
}

/// A key, for the schema's field names and for [`Key`].
struct KeyDeserializer<'t>(&'t Key);

impl<'de> de::Deserializer<'de> for KeyDeserializer<'de> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_borrowed_str(&self.0.name)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        if name == KEY_NAME && fields == SPAN_FIELDS {
            let name: BorrowedStrDeserializer<'de, DeError> =
                BorrowedStrDeserializer::new(&self.0.name);
            return visitor.visit_map(SpanAccess::new(self.0.span.clone(), name));
        }
        self.deserialize_any(visitor)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

struct ArrayAccess<'t>(std::slice::Iter<'t, Node>);

impl<'de> SeqAccess<'de> for ArrayAccess<'de> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, DeError> {
        match self.0.next() {
            None => Ok(None),
            Some(item) => seed
                .deserialize(Deserializer(item))
                .map(Some)
                .map_err(|e| e.at(item.span.as_ref())),
        }
    }
}

struct TableAccess<'t> {
    entries: std::slice::Iter<'t, (Key, Node)>,
    value: Option<&'t (Key, Node)>,
}

impl<'de> MapAccess<'de> for TableAccess<'de> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        let Some(entry) = self.entries.next() else {
            return Ok(None);
        };
        self.value = Some(entry);
        seed.deserialize(KeyDeserializer(&entry.0))
            .map(Some)
            .map_err(|e| e.at(entry.0.span.as_ref()))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let (key, node) = self
            .value
            .take()
            .ok_or_else(|| de::Error::custom("a value asked for before its key"))?;
        seed.deserialize(Deserializer(node))
            .map_err(|e| e.at(node.span.as_ref().or(key.span.as_ref())))
    }
}

/// A date-time, as a table of one key.
struct DatetimeAccess<'t>(Option<&'t str>);

impl<'de> MapAccess<'de> for DatetimeAccess<'de> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        if self.0.is_none() {
            return Ok(None);
        }
        let key: BorrowedStrDeserializer<'de, DeError> =
            BorrowedStrDeserializer::new(DATETIME_FIELD);
        seed.deserialize(key).map(Some)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let d = self
            .0
            .take()
            .ok_or_else(|| de::Error::custom("a value asked for before its key"))?;
        let d: BorrowedStrDeserializer<'de, DeError> = BorrowedStrDeserializer::new(d);
        seed.deserialize(d)
    }
}

/// A span (where there is one) and the value it belongs to, as the three
/// fields [`Node`] and [`Key`] read.
struct SpanAccess<D> {
    span: Option<Range<usize>>,
    value: Option<D>,
    next: usize,
}

impl<D> SpanAccess<D> {
    fn new(span: Option<Range<usize>>, value: D) -> Self {
        let next = if span.is_some() { 0 } else { 2 };
        SpanAccess {
            span,
            value: Some(value),
            next,
        }
    }
}

impl<'de, D: de::Deserializer<'de, Error = DeError>> MapAccess<'de> for SpanAccess<D> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        let Some(&field) = SPAN_FIELDS.get(self.next) else {
            return Ok(None);
        };
        let key: BorrowedStrDeserializer<'de, DeError> = BorrowedStrDeserializer::new(field);
        seed.deserialize(key).map(Some)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let field = self.next;
        self.next += 1;
        let span = self.span.clone().unwrap_or_default();
        match field {
            0 => seed.deserialize(IntoDeserializer::<DeError>::into_deserializer(span.start)),
            1 => seed.deserialize(IntoDeserializer::<DeError>::into_deserializer(span.end)),
            _ => match self.value.take() {
                Some(value) => seed.deserialize(value),
                None => Err(de::Error::custom("a span's value read twice")),
            },
        }
    }
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct(NODE_NAME, &SPAN_FIELDS, NodeVisitor)
    }
}

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct(KEY_NAME, &SPAN_FIELDS, KeyVisitor)
    }
}

/// A value without a span of its own (its children have theirs).
struct Bare(Value);

impl<'de> Deserialize<'de> for Bare {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(BareVisitor).map(Bare)
    }
}

/// The span fields of a map, as [`SpanAccess`] gives them.
fn read_span<'de, A: MapAccess<'de>, T: Deserialize<'de>>(
    mut map: A,
) -> Result<(Option<Range<usize>>, T), A::Error> {
    let (mut start, mut end, mut value) = (None, None, None);
    while let Some(field) = map.next_key::<&str>()? {
        match field {
            SPAN_START => start = Some(map.next_value::<usize>()?),
            SPAN_END => end = Some(map.next_value::<usize>()?),
            SPAN_VALUE => value = Some(map.next_value::<T>()?),
            _ => return Err(de::Error::custom("unexpected field in a span")),
        }
    }
    let value = value.ok_or_else(|| de::Error::custom("a span without a value"))?;
    let span = match (start, end) {
        (Some(s), Some(e)) if s <= e => Some(s..e),
        _ => None,
    };
    Ok((span, value))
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

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Key, A::Error> {
        let (span, name) = read_span::<A, String>(map)?;
        Ok(Key { span, name })
    }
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

/// A node, through [`Deserializer`]'s span fields (its only way in).
struct NodeVisitor;

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a TOML value")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Node, A::Error> {
        let (span, Bare(value)) = read_span::<A, Bare>(map)?;
        Ok(Node { span, value })
    }
}

struct BareVisitor;

impl<'de> Visitor<'de> for BareVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a TOML value")
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Self::Value, E> {
        Ok(Value::Bool(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Ok(Value::Int(v))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Ok(Value::Float(v))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        Ok(Value::Str(v.to_owned()))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Node>()? {
            items.push(item);
        }
        Ok(Value::Array(items))
    }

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

#[cfg(test)]
mod tests {
    use super::*;

    const DOC: &str = r#"top = 1979-05-27T07:32:00Z
[materials.glass]
type = "dielectric"
transform.scale = [1, 2.5, -3]
[[shapes]]
inline = { a = true, "b c" = "x" }
[[shapes]]
"#;

    fn text_of<'a>(span: &Option<Range<usize>>) -> &'a str {
        &DOC[span.clone().expect("a span")]
    }

    #[test]
    fn spans_cover_their_source_and_implicit_tables_have_none() {
        let root = parse(DOC).unwrap();
        let (key, materials) = root.get("materials").unwrap();
        assert_eq!(text_of(&key.span), "materials");
        assert_eq!(materials.span, None, "an implicit parent table");
        let (_, glass) = materials.get("glass").unwrap();
        let (key, kind) = glass.get("type").unwrap();
        assert_eq!(text_of(&key.span), "type");
        assert_eq!(text_of(&kind.span), "\"dielectric\"");
        let (_, transform) = glass.get("transform").unwrap();
        assert_eq!(transform.span, None, "a dotted-key table");
        let (_, scale) = transform.get("scale").unwrap();
        assert_eq!(text_of(&scale.span), "[1, 2.5, -3]");
        let Value::Array(items) = &scale.value else {
            panic!("an array")
        };
        assert_eq!(items[1].value, Value::Float(2.5));
        assert_eq!(text_of(&items[2].span), "-3");
        let (_, shapes) = root.get("shapes").unwrap();
        let Value::Array(shapes) = &shapes.value else {
            panic!("an array of tables")
        };
        assert_eq!(shapes.len(), 2);
        let (key, _) = shapes[0].get("inline").unwrap().1.get("b c").unwrap();
        assert_eq!(text_of(&key.span), "\"b c\"");
        let (_, top) = root.get("top").unwrap();
        assert_eq!(top.value, Value::Datetime("1979-05-27T07:32:00Z".into()));
    }

    #[test]
    fn a_node_deserialized_from_the_tree_is_the_tree() {
        let root = parse(DOC).unwrap();
        assert_eq!(Node::deserialize(Deserializer(&root)).unwrap(), root);
    }

    #[test]
    fn errors_carry_the_span_of_their_key_or_value() {
        #[derive(serde::Deserialize, Debug)]
        #[serde(deny_unknown_fields)]
        #[allow(dead_code)]
        struct Glass {
            #[serde(rename = "type")]
            kind: Option<Node>,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Materials {
            glass: Glass,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Doc {
            materials: Materials,
        }
        let root = parse(DOC).unwrap();
        let e = Doc::deserialize(Deserializer(&root)).unwrap_err();
        assert!(e.message.starts_with("unknown field `transform`"), "{e}");
        assert_eq!(text_of(&e.span), "transform");

        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Top {
            top: i64,
        }
        let e = Top::deserialize(Deserializer(&root)).unwrap_err();
        assert_eq!(text_of(&e.span), "1979-05-27T07:32:00Z");
    }
}
