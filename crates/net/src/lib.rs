//! # behave-net
//!
//! The BEHAVE network: an IF-Net-style 3-D CNN on the voxelised human and object point clouds that
//! predicts, for any query point, its unsigned distance to the human and to the object surface,
//! its body part, its correspondence on the canonical body, and the object's orientation.
//! Runs on burn 0.22 with the pure-Rust `flex` CPU backend by default (`wgpu` behind a feature);
//! inference has its own SIMD host path; the trained `lite` weights ship in [`shipped`].

pub mod batch;
pub mod config;
pub mod dataset;
pub mod device;
pub mod engine;
pub mod error;
pub mod grid;
pub mod input;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod plot;
pub mod predict;
pub mod shipped;
pub mod targets;
pub mod train;
pub mod weights;

pub use config::{InputFrame, NetConfig};
pub use error::{NetError, Result};
pub use input::NetInput;
pub use model::{HoiNet, NetOutput};
pub use predict::{Predictions, Predictor};
pub use targets::{GroundTruth, QuerySpec, TrainingSample};
pub use train::{TrainConfig, train};
