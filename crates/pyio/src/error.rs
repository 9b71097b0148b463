//! The error type of this crate: every failure names what was being read (file, key, byte offset).

use std::path::PathBuf;

/// Errors of `behave-pyio`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// I/O failure on a path.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed, truncated or unsupported pickle data.
    #[error("pickle: {msg} (at byte {offset})")]
    Pickle {
        /// Byte offset of the opcode that failed.
        offset: usize,
        /// What went wrong.
        msg: String,
    },
    /// The pickle refers to a Python global that is not on the allow-list (nothing is executed).
    #[error(
        "pickle: unsupported global `{module}.{name}` (not on the allow-list; at byte {offset})"
    )]
    UnsupportedGlobal {
        /// Module, e.g. `os`.
        module: String,
        /// Attribute, e.g. `system`.
        name: String,
        /// Byte offset of the opcode that named it.
        offset: usize,
    },
    /// A malformed `.npy` payload or header.
    #[error("npy: {0}")]
    Npy(String),
    /// A malformed zip container (`.npz`).
    #[error("npz: {0}")]
    Zip(String),
    /// An array whose shape, dtype or content does not fit the request.
    #[error("array: {0}")]
    Array(String),
    /// A value of the wrong kind or a missing field, found while interpreting loaded data.
    #[error("{0}")]
    Format(String),
    /// An error with added context (a file name, a key).
    #[error("{context}: {source}")]
    Context {
        /// Where it happened, e.g. `person_fit.pkl: key \`pose\``.
        context: String,
        /// The underlying error.
        source: Box<Error>,
    },
}

impl Error {
    /// Wraps the error with a context prefix (a file name, a key).
    pub fn context(self, context: impl Into<String>) -> Error {
        Error::Context { context: context.into(), source: Box::new(self) }
    }
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Extension to add context to results.
pub trait ResultExt<T> {
    /// Adds a context prefix to the error, computed lazily.
    fn context_with(self, f: impl FnOnce() -> String) -> Result<T>;
}

impl<T> ResultExt<T> for Result<T> {
    fn context_with(self, f: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| e.context(f()))
    }
}
