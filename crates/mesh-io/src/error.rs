//! The one error type of mesh-io: every variant names the file.

use std::fmt;

/// Where in a file a problem was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number (text formats).
    Line(usize),
    /// Byte offset (binary formats).
    Byte(usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Byte(b) => write!(f, "byte {b}"),
        }
    }
}

/// A mesh-io failure. `Display` is one line: `FILE: [line N: ]what`.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file's contents are malformed at a known place.
    #[error("{file}: {at}: {what}")]
    Parse {
        /// The file.
        file: String,
        /// Line or byte offset.
        at: Location,
        /// What was wrong.
        what: String,
    },
    /// The file (or mesh) is wrong as a whole.
    #[error("{file}: {what}")]
    Invalid {
        /// The file.
        file: String,
        /// What was wrong.
        what: String,
    },
}

impl MeshError {
    /// An I/O error on `file`.
    pub fn io(file: &str, source: std::io::Error) -> Self {
        MeshError::Io {
            file: file.to_string(),
            source,
        }
    }
    /// A parse error at `at` in `file`.
    pub fn parse(file: &str, at: Location, what: impl Into<String>) -> Self {
        MeshError::Parse {
            file: file.to_string(),
            at,
            what: what.into(),
        }
    }
    /// A whole-file problem.
    pub fn invalid(file: &str, what: impl Into<String>) -> Self {
        MeshError::Invalid {
            file: file.to_string(),
            what: what.into(),
        }
    }
}
