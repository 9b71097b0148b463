//! Errors of the open-body converter and loader.

use std::path::PathBuf;

/// Result alias for the open body.
pub type Result<T> = std::result::Result<T, OpenError>;

/// What can go wrong while building or decoding the open body.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The wheel is not a readable zip, or an entry is missing.
    #[error("wheel {path}: {msg}")]
    Wheel {
        /// The wheel file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// An asset inside the wheel is malformed (names the entry and the field).
    #[error("{entry}: {msg}")]
    Parse {
        /// The zip entry (e.g. `anny/data/mpfb2/3dobjs/base.obj`).
        entry: String,
        /// What is wrong, naming the line or field.
        msg: String,
    },
    /// The numeric build failed (degenerate PCA, singular regressor system, ...).
    #[error("build: {0}")]
    Build(String),
    /// The compact asset is corrupt or has the wrong version.
    #[error("open-body asset {name}: {msg}")]
    Asset {
        /// Asset name.
        name: String,
        /// What is wrong.
        msg: String,
    },
}
