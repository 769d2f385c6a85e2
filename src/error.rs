//! One error type for everything a user can get wrong, carrying the place it
//! happened (file, key path, line, column) where known.

use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of failure, which decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Bad scene, mesh, image or flags: exit code 2.
    Input,
    /// Anything else (I/O while writing, internal failures): exit code 1.
    Runtime,
    /// A render further from its reference than allowed
    /// (`--check-against`): exit code 3.
    CheckFailed,
}

/// Where in a file an error is. Lines and columns are 1-based.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Place {
    pub file: Option<PathBuf>,
    /// Dotted key path, e.g. `shapes[2].radius`.
    pub key: Option<String>,
    pub line: Option<usize>,
    pub column: Option<usize>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub place: Place,
    pub message: String,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn input(message: impl Into<String>) -> Self {
        Error {
            kind: ErrorKind::Input,
            place: Place::default(),
            message: message.into(),
        }
    }

    pub fn runtime(message: impl Into<String>) -> Self {
        Error {
            kind: ErrorKind::Runtime,
            place: Place::default(),
            message: message.into(),
        }
    }

    pub fn in_file(mut self, file: impl AsRef<Path>) -> Self {
        self.place.file = Some(file.as_ref().to_path_buf());
        self
    }

    pub fn at_key(mut self, key: impl Into<String>) -> Self {
        self.place.key = Some(key.into());
        self
    }

    pub fn at_line_col(mut self, line: usize, column: usize) -> Self {
        self.place.line = Some(line);
        self.place.column = Some(column);
        self
    }

    /// Attach a place, keeping any parts already set. A line and column
    /// belong to their file: an error that names a file but no line (a
    /// glTF or image that cannot be read) placed at a line of another file
    /// (the scene's key that refers to it) takes the scene's place and
    /// names its own file in the message.
    pub fn with_place(mut self, place: &Place) -> Self {
        if self.place.line.is_none() && place.line.is_some() && self.place.file != place.file {
            if let Some(inner) = self.place.file.take() {
                let name = inner.display().to_string();
                if !self.message.contains(&name) {
                    self.message = format!("{name}: {}", self.message);
                }
            }
        }
        if self.place.file.is_none() {
            self.place.file = place.file.clone();
        }
        if self.place.key.is_none() {
            self.place.key = place.key.clone();
        }
        if self.place.line.is_none() {
            self.place.line = place.line;
            self.place.column = place.column;
        }
        self
    }

    /// The process exit code this error maps to.
    pub fn exit_code(&self) -> i32 {
        match self.kind {
            ErrorKind::Input => 2,
            ErrorKind::Runtime => 1,
            ErrorKind::CheckFailed => 3,
        }
    }
}

/// The most bytes a message quotes of one name, key or value from a file,
/// and of a whole message: an input chooses their length, a message must
/// stay readable.
pub const MAX_QUOTED: usize = 200;
pub const MAX_MESSAGE: usize = 4096;

/// `s`, cut to at most `max` bytes (at a character boundary) with an
/// ellipsis and the full length if it was longer.
pub fn clip(s: &str, max: usize) -> std::borrow::Cow<'_, str> {
    if s.len() <= max {
        return s.into();
    }
    let mut end = max;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}... ({} bytes)", &s[..end], s.len()).into()
}

impl fmt::Display for Error {
    /// `file:line:column: key: message`, with the parts that are known.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.place;
        let mut wrote = false;
        if let Some(file) = &p.file {
            write!(f, "{}", file.display())?;
            if let Some(line) = p.line {
                write!(f, ":{line}")?;
                if let Some(col) = p.column {
                    write!(f, ":{col}")?;
                }
            }
            wrote = true;
        } else if let Some(line) = p.line {
            write!(f, "line {line}")?;
            if let Some(col) = p.column {
                write!(f, ", column {col}")?;
            }
            wrote = true;
        }
        if let Some(key) = &p.key {
            if wrote {
                write!(f, ": ")?;
            }
            write!(f, "{}", clip(key, MAX_QUOTED))?;
            wrote = true;
        }
        if wrote {
            write!(f, ": ")?;
        }
        write!(f, "{}", clip(&self.message, MAX_MESSAGE))
    }
}

impl std::error::Error for Error {}
