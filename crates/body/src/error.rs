//! Errors of the body crate: invalid models, invalid parameters, unreadable model files.

use std::path::PathBuf;

/// Result alias for the body crate.
pub type Result<T> = std::result::Result<T, BodyError>;

/// What can go wrong with a body model, its parameters or its files.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// A [`crate::Body`] breaks one of its invariants (names the field).
    #[error("body model {body}: field `{field}`: {msg}")]
    InvalidModel {
        /// The model's name.
        body: String,
        /// The offending field.
        field: &'static str,
        /// What is wrong.
        msg: String,
    },
    /// A [`crate::BodyParams`] does not fit the model (names the field).
    #[error("body parameters: field `{field}`: {msg}")]
    InvalidParams {
        /// `pose`, `betas` or `trans`.
        field: &'static str,
        /// What is wrong.
        msg: String,
    },
    /// A model file is missing a key or holds a wrongly shaped / typed array.
    #[error("{}: key `{key}`: {msg}", path.display())]
    File {
        /// The model file.
        path: PathBuf,
        /// The key inside the file.
        key: String,
        /// What is wrong.
        msg: String,
    },
    /// A model file cannot be read or parsed at all.
    #[error("{}: {msg}", path.display())]
    Unreadable {
        /// The model file.
        path: PathBuf,
        /// What is wrong (I/O error, corrupt pickle or zip, unknown extension).
        msg: String,
    },
    /// The open default body failed to load.
    #[error("open body: {0}")]
    Open(String),
    /// Any other invalid argument (names it).
    #[error("{0}")]
    Invalid(String),
}

impl BodyError {
    /// Shorthand for [`BodyError::InvalidParams`].
    pub(crate) fn params(field: &'static str, msg: impl Into<String>) -> Self {
        BodyError::InvalidParams { field, msg: msg.into() }
    }
}
