//! # behave-body
//!
//! Body models for behave-rs: one linear-blend-skinned [`Body`] type for SMPL, SMPL-H, SMPL-X and
//! the open CC0 default body, with the exact SMPL forward pass and its analytic Jacobians.
//!
//! Overview:
//! - [`model`]: [`Body`], [`BodyParams`], [`Posed`]; [`Body::validate`] checks the invariants.
//! - forward pass ([`Body::forward`], [`Body::forward_batch`], [`Body::mesh`]) exactly as SMPL
//!   (reference `body_models.md` §1.7, no root recentering), and exact analytic derivatives
//!   ([`Body::forward_jacobian`]) w.r.t. `[pose (3J), betas (K), trans (3)]`.
//! - [`load`](mod@load): SMPL / SMPL-H / SMPL-X `.npz` and `.pkl` loaders; [`resolve`] for `open*` or a path.
//! - [`export`]: a body as a standard SMPL `.npz`.
//! - [`smplh`]: BEHAVE's SMPL ↔ SMPL-H pose conversion and 24-joint subset.
//! - [`parts`]: BEHAVE's 14 body parts and labels from skinning weights; [`keypoints`](mod@keypoints): BODY_25.
//! - [`diffused`]: the diffused (volumetric) body of LoopReg / BEHAVE, with Jacobians.
//! - [`open`]: the committed open default body (CC0 MakeHuman assets).
//! - [`synthetic`]: a synthetic SMPL-like body for tests and benchmarks.
//! - [`error`]: the error type, [`BodyError`].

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
