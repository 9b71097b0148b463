//! Errors of the network crate.

use std::path::PathBuf;

/// An error while preparing inputs, training or running the network.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The input point clouds cannot be voxelised (empty, or too much of them outside the grid).
    #[error("network input: {0}")]
    Input(String),
    /// A weights or run file is unreadable, from another configuration, or corrupt.
    #[error("{path}: {msg}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        msg: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What failed.
        msg: String,
    },
    /// Training data could not be built.
    #[error("training data: {0}")]
    Data(String),
    /// An error from the geometry kernel.
    #[error(transparent)]
    Geom(#[from] behave_geom::GeomError),
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, NetError>;
