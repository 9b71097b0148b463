//! # behave-net
//!
//! The BEHAVE network: an IF-Net-style 3-D CNN on the voxelised human and object point clouds that
//! predicts, for any query point, its unsigned distance to the human and to the object surface,
//! its body part, its correspondence on the canonical body, and the object's orientation.
//! Runs on burn 0.22 with the pure-Rust `flex` CPU backend by default.

pub mod config;
pub mod grid;
pub mod model;

pub use config::NetConfig;
pub use model::{HoiNet, NetOutput};
pub mod error;
pub mod input;
pub mod targets;

pub use error::{NetError, Result};
pub use input::NetInput;
pub use targets::{GroundTruth, QuerySpec, TrainingSample};
pub mod batch;
pub mod loss;
pub mod plot;
pub mod train;
pub mod weights;

pub use train::{TrainConfig, train};
pub mod predict;

pub use predict::{Predictions, Predictor};
pub mod dataset;
pub mod metrics;
pub mod device;
pub mod shipped;
