//! The leaves of a scene: numbers, strings, colours and file paths, each
//! checked with its key path at hand, and the errors that name it.

use super::Ctx;
use crate::error::{clip, Error, ErrorKind, Place, Result, MAX_QUOTED};
use crate::scene::description::Rgb;
use crate::scene::tree::{self, KeyPath, Node, Value};
use glam::{DMat4, DVec3};
use std::ops::Range;
use std::path::PathBuf;

/// What a colour's components must satisfy.
#[derive(Clone, Copy)]
pub(super) enum Bound {
    NonNegative,
    Unit,
}

impl Bound {
    pub(super) fn holds(self, x: f64) -> bool {
        match self {
            Bound::NonNegative => x >= 0.0,
            Bound::Unit => (0.0..=1.0).contains(&x),
        }
    }

    pub(super) fn describe(self) -> &'static str {
        match self {
            Bound::NonNegative => ">= 0",
            Bound::Unit => "in [0, 1]",
        }
    }
}

pub(super) const COLOUR: &str = "a colour [r, g, b] or a single number";
pub(super) const VECTOR: &str = "a vector [x, y, z]";

impl Ctx<'_> {
    // ----------------------------------------------------- errors ----

    pub(super) fn place(&self, path: &KeyPath, span: Option<&Range<usize>>) -> Place {
        let offset = span
            .map(|s| s.start)
            .or_else(|| tree::locate(&self.tree, path));
        let (line, column) = offset.map(|o| tree::line_col(self.text, o)).unzip();
        Place {
            file: Some(self.file.to_path_buf()),
            key: (!path.0.is_empty()).then(|| path.to_string()),
            line,
            column,
        }
    }

    /// An error at `path`; at `span` if given, else where the tree has
    /// `path` (or its deepest present part, for a missing key).
    pub(super) fn error(
        &self,
        path: &KeyPath,
        span: Option<&Range<usize>>,
        message: String,
    ) -> Error {
        Error {
            kind: ErrorKind::Input,
            place: self.place(path, span),
            message,
        }
    }

    pub(super) fn error_at(&self, node: &Node, path: &KeyPath, message: String) -> Error {
        self.error(path, node.span.as_ref(), message)
    }

    /// An error from the schema pass: an unknown key or a table of the
    /// wrong type. Its span gives the key path.
    pub(super) fn schema_error(&self, e: &tree::DeError) -> Error {
        let span = e.span.clone();
        // A value of the wrong type: the outermost value with that span (an
        // array of tables shares its span with its first table). Otherwise
        // (an unknown key) the innermost key or value at the position.
        let wrong_type = e.message.starts_with("invalid type");
        let path = span
            .as_ref()
            .and_then(|s| {
                wrong_type
                    .then(|| tree::path_of_span(&self.tree, s))
                    .flatten()
                    .or_else(|| tree::path_at(&self.tree, s.start))
            })
            .unwrap_or_default();
        let mut err = self.error(&path, span.as_ref(), rewrite_serde_message(&e.message));
        if span.is_none() {
            err.place.line = None;
            err.place.column = None;
        }
        err
    }

    /// How a value reads in a message: its source text where known.
    pub(super) fn show(&self, node: &Node) -> String {
        if let Value::Table(_) = node.value {
            return "a table".to_owned();
        }
        if let Some(src) = node.span.as_ref().and_then(|s| self.text.get(s.clone())) {
            return shorten(src);
        }
        match &node.value {
            Value::Int(i) => i.to_string(),
            Value::Float(f) => format!("{f:?}"),
            Value::Bool(b) => b.to_string(),
            Value::Str(s) => format!("{s:?}"),
            Value::Datetime(d) => d.clone(),
            Value::Array(items) => {
                let parts: Vec<String> = items.iter().map(|n| self.show(n)).collect();
                shorten(&format!("[{}]", parts.join(", ")))
            }
            Value::Table(_) => "a table".to_owned(),
        }
    }

    pub(super) fn required<'n, T>(
        &self,
        field: &'n Option<T>,
        path: &KeyPath,
        what: &str,
    ) -> Result<&'n T> {
        field.as_ref().ok_or_else(|| {
            let name = path.0.last().map_or(String::new(), |s| match s {
                tree::Seg::Key(k) => k.clone(),
                tree::Seg::Index(i) => i.to_string(),
            });
            self.error(
                path,
                None,
                format!("missing required key `{name}` (expected {what})"),
            )
        })
    }

    /// Rejects the keys of the table at `path` that `allowed` lacks (keys
    /// of another `type`), the first one in the file.
    pub(super) fn only_keys(&self, path: &KeyPath, what: &str, allowed: &[&str]) -> Result<()> {
        let Some(table) = tree::get(&self.tree, path) else {
            return Ok(());
        };
        for (key, _) in table.entries() {
            if !allowed.contains(&key.name.as_str()) {
                return Err(self.error(
                    &path.key(&key.name),
                    key.span.as_ref(),
                    format!(
                        "`{}` is not a key of {what}; its keys are: {}",
                        clip(&key.name, MAX_QUOTED),
                        allowed.join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }

    // ---------------------------------------------------- scalars ----

    pub(super) fn number(&self, node: &Node, path: &KeyPath) -> Result<f64> {
        match node.value {
            Value::Int(i) => Ok(i as f64),
            Value::Float(f) if f.is_finite() => Ok(f),
            Value::Float(_) => Err(self.error_at(
                node,
                path,
                format!("must be a finite number, got {}", self.show(node)),
            )),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected a number, got {}", self.show(node)),
            )),
        }
    }

    /// A number for which `ok` holds, `what` describing the condition.
    pub(super) fn number_where(
        &self,
        node: &Node,
        path: &KeyPath,
        ok: impl Fn(f64) -> bool,
        what: &str,
    ) -> Result<f64> {
        let x = self.number(node, path)?;
        if ok(x) {
            Ok(x)
        } else {
            Err(self.error_at(
                node,
                path,
                format!("must be {what}, got {}", self.show(node)),
            ))
        }
    }

    pub(super) fn integer(&self, node: &Node, path: &KeyPath) -> Result<i64> {
        match node.value {
            Value::Int(i) => Ok(i),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected an integer, got {}", self.show(node)),
            )),
        }
    }

    /// An integer in `min..=u32::MAX`.
    pub(super) fn count(&self, node: &Node, path: &KeyPath, min: i64) -> Result<u32> {
        let i = self.integer(node, path)?;
        crate::settings::ranges::count(i, min)
            .map_err(|m| self.error_at(node, path, format!("{m}, got {}", self.show(node))))
    }

    pub(super) fn string<'n>(&self, node: &'n Node, path: &KeyPath) -> Result<&'n str> {
        match &node.value {
            Value::Str(s) => Ok(s),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected a string, got {}", self.show(node)),
            )),
        }
    }

    pub(super) fn boolean(&self, node: &Node, path: &KeyPath) -> Result<bool> {
        match node.value {
            Value::Bool(b) => Ok(b),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected true or false, got {}", self.show(node)),
            )),
        }
    }

    pub(super) fn choice<T: Copy>(
        &self,
        node: &Node,
        path: &KeyPath,
        options: &[(&str, T)],
    ) -> Result<T> {
        if let Value::Str(s) = &node.value {
            if let Some((_, v)) = options.iter().find(|(name, _)| name == s) {
                return Ok(*v);
            }
        }
        Err(self.error_at(
            node,
            path,
            format!(
                "expected {}, got {}",
                one_of(options.iter().map(|(n, _)| *n)),
                self.show(node)
            ),
        ))
    }

    pub(super) fn optional_choice<T: Copy>(
        &self,
        node: &Option<Node>,
        path: &KeyPath,
        options: &[(&str, T)],
        default: T,
    ) -> Result<T> {
        match node {
            Some(n) => self.choice(n, path, options),
            None => Ok(default),
        }
    }

    // ----------------------------------------------------- arrays ----

    pub(super) fn array<'n>(
        &self,
        node: &'n Node,
        path: &KeyPath,
        what: &str,
    ) -> Result<&'n [Node]> {
        match &node.value {
            Value::Array(items) => Ok(items),
            _ => Err(self.error_at(
                node,
                path,
                format!("expected {what}, got {}", self.show(node)),
            )),
        }
    }

    /// Exactly `N` numbers.
    pub(super) fn numbers<const N: usize>(
        &self,
        node: &Node,
        path: &KeyPath,
        what: &str,
    ) -> Result<[f64; N]> {
        let items = self.array(node, path, what)?;
        if items.len() != N {
            return Err(self.error_at(
                node,
                path,
                format!(
                    "expected {what}, got {} ({} element{})",
                    self.show(node),
                    items.len(),
                    if items.len() == 1 { "" } else { "s" }
                ),
            ));
        }
        let mut out = [0.0; N];
        for (i, (slot, item)) in out.iter_mut().zip(items).enumerate() {
            *slot = self.number(item, &path.index(i))?;
        }
        Ok(out)
    }

    pub(super) fn vec3(&self, node: &Node, path: &KeyPath) -> Result<DVec3> {
        self.numbers::<3>(node, path, VECTOR).map(DVec3::from_array)
    }

    pub(super) fn colour(&self, node: &Node, path: &KeyPath, bound: Bound) -> Result<Rgb> {
        let check = |x: f64, n: &Node, p: &KeyPath| {
            if bound.holds(x) {
                Ok(x)
            } else {
                Err(self.error_at(
                    n,
                    p,
                    format!("must be {}, got {}", bound.describe(), self.show(n)),
                ))
            }
        };
        match &node.value {
            Value::Int(_) | Value::Float(_) => {
                let x = self.number(node, path)?;
                Ok(DVec3::splat(check(x, node, path)?))
            }
            Value::Array(items) if items.len() == 3 => {
                let mut c = [0.0; 3];
                for (i, (slot, item)) in c.iter_mut().zip(items).enumerate() {
                    let p = path.index(i);
                    *slot = check(self.number(item, &p)?, item, &p)?;
                }
                Ok(DVec3::from_array(c))
            }
            _ => Err(self.error_at(
                node,
                path,
                format!("expected {COLOUR}, got {}", self.show(node)),
            )),
        }
    }

    /// A relative path, resolved against the scene's folder, and the place
    /// of its key for later loading errors.
    pub(super) fn file_ref(&self, node: &Node, path: &KeyPath) -> Result<(PathBuf, Place)> {
        let s = self.string(node, path)?;
        if s.is_empty() {
            return Err(self.error_at(node, path, "expected a file path, got \"\"".to_owned()));
        }
        Ok((self.base.join(s), self.place(path, node.span.as_ref())))
    }
}

/// The first few of `names`, quoted and clipped, and how many more.
pub(super) fn listed(names: &[String]) -> String {
    const SHOWN: usize = 10;
    let mut s: Vec<String> = names
        .iter()
        .take(SHOWN)
        .map(|n| format!("{:?}", clip(n, MAX_QUOTED)))
        .collect();
    if names.len() > SHOWN {
        s.push(format!("and {} more", names.len() - SHOWN));
    }
    s.join(", ")
}

/// `"a"`, `"a" or "b"`, `one of "a", "b", "c"`.
pub(super) fn one_of<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let quoted: Vec<String> = names.map(|n| format!("{n:?}")).collect();
    match quoted.as_slice() {
        [one] => one.clone(),
        [a, b] => format!("{a} or {b}"),
        _ => format!("one of {}", quoted.join(", ")),
    }
}

/// One line, at most about 60 characters.
pub(super) fn shorten(src: &str) -> String {
    let one_line = src.split_whitespace().collect::<Vec<_>>().join(" ");
    if one_line.chars().count() > 60 {
        let head: String = one_line.chars().take(57).collect();
        format!("{head}...")
    } else {
        one_line
    }
}

/// Serde's wording, in the scene format's terms.
pub(super) fn rewrite_serde_message(m: &str) -> String {
    let m = m.trim();
    if m.contains(tree::DATETIME_FIELD) {
        return "expected a number, string, array or table, got a date-time".to_owned();
    }
    if let Some(rest) = m.strip_prefix("unknown field `") {
        let (name, expected) = rest.split_once("`, ").unwrap_or((rest, ""));
        let name = clip(name.trim_end_matches('`'), MAX_QUOTED);
        return format!("unknown key `{name}`, {expected}")
            .trim_end_matches(", ")
            .to_owned();
    }
    if let Some(rest) = m.strip_prefix("invalid type: ") {
        if let Some(i) = rest.rfind(", expected ") {
            let got = match &rest[..i] {
                "sequence" => "an array",
                "map" => "a table",
                other => other,
            };
            let expected = rest[i + ", expected ".len()..].replace("a sequence", "an array");
            return format!("expected {expected}, got {got}");
        }
    }
    m.to_owned()
}

/// The unit vector along `v`, computed without overflow or underflow;
/// `None` for the zero vector or a non-finite one.
pub(crate) fn direction(v: DVec3) -> Option<DVec3> {
    let m = v.abs().max_element();
    if !(m > 0.0 && m.is_finite()) {
        return None;
    }
    let w = v / m;
    Some(w / w.length())
}

/// Whether `m` can be inverted, independently of the scale of its rows
/// and columns (so a legitimately tiny or huge scale is not "singular").
pub(super) fn invertible(m: &DMat4) -> bool {
    let mut cols = m.to_cols_array_2d();
    for col in cols.iter_mut() {
        let s = col.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        col.iter_mut().for_each(|x| *x /= s);
    }
    for r in 0..4 {
        let s = cols.iter().fold(0.0f64, |a, c| a.max(c[r].abs()));
        // Entries are finite here, so `s` is a number >= 0.
        if s == 0.0 {
            return false;
        }
        cols.iter_mut().for_each(|c| c[r] /= s);
    }
    let det = DMat4::from_cols_array_2d(&cols).determinant();
    det.is_finite() && det.abs() > 1e-12
}
