//! Errors of the simulator: bad arguments, failures of the crates it builds on, I/O.

use std::path::PathBuf;

/// An error while configuring or running the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A bad argument or configuration value (unknown object, zero frames, ...).
    #[error("{0}")]
    Arg(String),
    /// I/O failure on a path.
    #[error("{path}: {msg}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A failure inside another crate (geometry, body, data), with context.
    #[error("{0}")]
    Other(String),
}

impl SynthError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        SynthError::Io { path: path.into(), msg: e.to_string() }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, SynthError>;
