//! TOML syntax errors, placed on the key they belong to.

use crate::error::{clip, Error, ErrorKind, Place, MAX_QUOTED};
use crate::scene::tree::{self, KeyPath};
use std::ops::Range;
use std::path::Path;

/// A TOML syntax error. Where it sits on a value (an overflowing number,
/// a malformed literal), the key is found by blanking the value out and
/// parsing again.
pub(super) fn syntax_error(text: &str, file: &Path, e: &toml_edit::TomlError) -> Error {
    let raw = e.message().trim().replace('\n', "; ");
    let mut offset = e.span().map(|s| s.start);
    // The parser may stop inside a literal (`1.2.3` fails at `.3`): take the
    // whole word, and report at its start when it is a value.
    let word_start = offset.map(|o| word_start(text, o));
    let token = word_start.and_then(|o| bad_token(text, o));
    let key = match (word_start, token) {
        (Some(o), Some(t)) => key_of_token(text, o, t),
        _ => None,
    };
    if key.is_some() {
        offset = word_start;
    }
    let message = match token {
        Some(t) if is_overflowing_float(t) => {
            format!(
                "number {} is out of range: every number must be finite",
                clip(t, MAX_QUOTED)
            )
        }
        Some(t) if raw.contains("too large") => {
            format!(
                "integer {} is out of range: integers must fit in 64 bits",
                clip(t, MAX_QUOTED)
            )
        }
        _ => format!("invalid TOML: {raw}"),
    };
    let (line, column) = offset.map(|o| tree::line_col(text, o)).unzip();
    Error {
        kind: ErrorKind::Input,
        place: Place {
            file: Some(file.to_path_buf()),
            key: key.map(|k| k.to_string()),
            line,
            column,
        },
        message,
    }
}

pub(super) fn is_word_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "+-._:".contains(c)
}

/// Where the bare word holding byte `offset` starts.
pub(super) fn word_start(text: &str, offset: usize) -> usize {
    let Some(before) = text.get(..offset) else {
        return offset;
    };
    before
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_word_char(c))
        .last()
        .map_or(offset, |(i, _)| i)
}

/// The bare word (number, literal, key) starting at `offset`, if any.
pub(super) fn bad_token(text: &str, offset: usize) -> Option<&str> {
    let rest = text.get(offset..)?;
    let end = rest
        .find(|c: char| c.is_whitespace() || ",]}#=".contains(c))
        .unwrap_or(rest.len());
    let token = &rest[..end];
    let wordy = token.chars().all(is_word_char);
    (!token.is_empty() && wordy).then_some(token)
}

pub(super) fn is_overflowing_float(token: &str) -> bool {
    let digits = token.replace('_', "");
    // A decimal literal (not `inf`) too large for f64.
    digits
        .trim_start_matches(['+', '-'])
        .starts_with(|c: char| c.is_ascii_digit())
        && digits.parse::<f64>().is_ok_and(f64::is_infinite)
}

/// The key path of the value or key that `token` at `offset` is, found by
/// replacing it with `0` (same length) and parsing again.
pub(super) fn key_of_token(text: &str, offset: usize, token: &str) -> Option<KeyPath> {
    let end = offset + token.len();
    let mut patched = String::with_capacity(text.len());
    patched.push_str(text.get(..offset)?);
    patched.push('0');
    patched.push_str(&" ".repeat(token.len() - 1));
    patched.push_str(text.get(end..)?);
    let tree = tree::parse(&patched).ok()?;
    let path = tree::path_at(&tree, offset)?;
    let starts_here = |s: Option<Range<usize>>| s.is_some_and(|s| s.start == offset);
    if starts_here(tree::get(&tree, &path).and_then(|n| n.span.clone())) {
        return Some(path);
    }
    if !token.contains('.') && starts_here(tree::key_span(&tree, &path)) {
        // The token was the key itself (e.g. a duplicate key).
        let mut path = path;
        path.0.pop();
        return Some(path.key(token));
    }
    None
}
