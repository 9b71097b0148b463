//! # behave-synth
//!
//! Capture simulator: BEHAVE-format multi-view RGB-D captures of people handling objects, with exact ground truth.
//!
//! Overview:
//! - [`objects`]: the 20 BEHAVE objects as procedural part meshes (simplified template + full mesh);
//! - [`rig`]: the 4-Kinect rig per date (real BEHAVE extrinsics for Date03/04) and the stage (floor) frame;
//! - more modules land as they are built.

pub mod error;
pub mod objects;

pub use error::{Result, SynthError};
pub mod rig;
pub mod capsule;
pub mod skeleton;
pub mod motion;
pub mod render;
pub mod sensor;
pub mod keypoints;
pub mod generate;

pub use generate::{BodyChoice, Summary, SynthConfig, generate};
