//! # behave-body
//!
//! Body models: SMPL / SMPL-H / SMPL-X loaders, the open CC0 default body, forward pass with exact Jacobians, and the diffused (volumetric) body.

pub mod model;

pub use model::{Body, BodyKind, Gender, KeypointSource};
