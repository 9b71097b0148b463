//! # behave-body
//!
//! Body models for behave-rs: one linear-blend-skinned [`Body`] type for SMPL, SMPL-H, SMPL-X and
//! the open CC0 default body, with the exact SMPL forward pass and its analytic Jacobians.
//!
//! Overview:
//! - [`model`]: [`Body`], [`BodyParams`], [`Posed`]; [`Body::validate`] checks the invariants.
//! - forward pass ([`Body::forward`], [`Body::forward_batch`], [`Body::mesh`]) and exact
//!   derivatives ([`Body::forward_jacobian`]) w.r.t. `[pose (3J), betas (K), trans (3)]`.
//! - [`open`]: the committed open default body.
//! - [`error`]: [`BodyError`].

pub mod diffused;
pub mod error;
pub mod export;
mod forward;
mod jacobian;
pub mod keypoints;
pub mod load;
pub mod model;
pub mod open;
pub mod parts;
pub mod smpl_tree;
pub mod smplh;
pub mod synthetic;
mod validate;

pub use error::{BodyError, Result};
pub use keypoints::keypoints;
pub use load::{LoadOptions, load, load_with, resolve};
pub use model::{Body, BodyKind, BodyParams, Gender, KeypointSource, Posed};
