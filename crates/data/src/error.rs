//! Errors of the dataset crate: every variant names the file and, where there is one, the field.

use std::path::{Path, PathBuf};

/// An error while reading, writing or processing BEHAVE-layout data.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// I/O failure on a path (missing file, permissions, full disk).
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file that parses but holds a wrong or missing value; `field` names it (e.g. `kinects`, `pose`).
    #[error("{path}: field `{field}`: {msg}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field or element that is wrong.
        field: String,
        /// What is wrong with it.
        msg: String,
    },
    /// An image that cannot be decoded or has the wrong size or pixel type.
    #[error("{path}: bad image: {msg}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// A required file that does not exist (after all of BEHAVE's fallbacks were tried).
    #[error("{path}: missing {what}")]
    Missing {
        /// The (first candidate) path.
        path: PathBuf,
        /// What it should hold.
        what: String,
    },
    /// Invalid input without a file (wrong array lengths handed to a writer, empty data).
    #[error("{0}")]
    Invalid(String),
    /// An error of the geometry kernel (PLY, calibration json), which names its file itself.
    #[error(transparent)]
    Geom(#[from] behave_geom::GeomError),
    /// An error of the Python interchange crate (pickle, npy), which names what it read.
    #[error(transparent)]
    Pyio(#[from] behave_pyio::Error),
    /// An error of the job plumbing (atomic writes).
    #[error(transparent)]
    Jobs(#[from] behave_jobs::JobError),
}

impl DataError {
    /// Shorthand for [`DataError::Field`].
    pub fn field(
        path: impl Into<PathBuf>,
        field: impl Into<String>,
        msg: impl Into<String>,
    ) -> Self {
        DataError::Field { path: path.into(), field: field.into(), msg: msg.into() }
    }
    /// Shorthand for [`DataError::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DataError::Io { path: path.into(), source }
    }
    /// Shorthand for [`DataError::Image`].
    pub fn image(path: impl Into<PathBuf>, msg: impl Into<String>) -> Self {
        DataError::Image { path: path.into(), msg: msg.into() }
    }
    /// Shorthand for [`DataError::Missing`].
    pub fn missing(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        DataError::Missing { path: path.into(), what: what.into() }
    }
    /// The file this error is about, when it names one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            DataError::Io { path, .. }
            | DataError::Field { path, .. }
            | DataError::Image { path, .. }
            | DataError::Missing { path, .. } => Some(path),
            _ => None,
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, DataError>;

/// Reads a whole file, mapping the error to [`DataError::Io`] naming the path.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| DataError::io(path, e))
}
