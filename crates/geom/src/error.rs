//! Errors of the geometry kernel: every variant names the file (when there is one) and the field.

use std::path::PathBuf;

/// An error while reading or validating geometric data.
#[derive(Debug, thiserror::Error)]
pub enum GeomError {
    /// I/O failure on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file that parses but holds a wrong or missing value; `field` names it (e.g. `rotation`, `vertex 17`).
    #[error("{path}: field `{field}`: {msg}")]
    Field {
        /// The file (`<memory>` for in-memory data).
        path: PathBuf,
        /// The field or element that is wrong.
        field: String,
        /// What is wrong with it.
        msg: String,
    },
    /// Invalid input without a file (e.g. wrong point counts passed to Procrustes).
    #[error("{0}")]
    Invalid(String),
}

impl GeomError {
    /// Shorthand for [`GeomError::Field`].
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        msg: impl Into<String>,
    ) -> Self {
        GeomError::Field { path: path.into(), field: field.into(), msg: msg.into() }
    }
    /// Shorthand for [`GeomError::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        GeomError::Io { path: path.into(), source }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, GeomError>;
