//! Errors of the fitting crate: every variant says what failed and, where there is one, which file.

use std::path::PathBuf;

/// An error while configuring, solving or writing a fit.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// A configuration file that cannot be read or parsed; `msg` names the field.
    #[error("config {path}: {msg}")]
    Config {
        /// The configuration file.
        path: PathBuf,
        /// What is wrong (parser message naming the field).
        msg: String,
    },
    /// Input data with a wrong shape, a NaN or a missing value; `what` names it.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The normal equations could not be solved (non-finite or singular system).
    #[error("solver: {0}")]
    Solver(String),
    /// An output or input file failed.
    #[error("{path}: {msg}")]
    File {
        /// The file.
        path: PathBuf,
        /// What failed.
        msg: String,
    },
}

impl FitError {
    /// Shorthand for [`FitError::File`] from any displayable cause.
    pub fn file(path: impl Into<PathBuf>, msg: impl std::fmt::Display) -> Self {
        FitError::File { path: path.into(), msg: msg.to_string() }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, FitError>;
