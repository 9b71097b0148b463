//! # behave-fit
//!
//! Fitting and tracking: a robust Levenberg–Marquardt solver, body and object energies,
//! initialisation and the per-frame tracker (the paper's "fit to input" baseline, §4/§5).
//!
//! Overview:
//! - [`solver`]: damped Gauss–Newton / LM over pluggable [`solver::Term`]s with robust losses
//!   ([`robust`]), frozen parameter blocks ([`params`]) and per-term energy reports;
//! - [`model`]: the [`model::BodyModel`] trait the solver poses, and one shared evaluation
//!   ([`model::Eval`]) with exact Jacobians;
//! - [`terms`]: the energies (priors, point targets, scan terms, network-guided terms);
//! - [`prior`]: the pose prior learned from the simulator's training motions;
//! - [`config`]: weights, losses and caps from TOML/JSON with documented defaults;
//! - [`guidance`]: the network's per-frame guidance (`behave` method) and its exact-field oracle;
//! - [`init`]: keypoint triangulation, torso Procrustes, object principal-axis hypotheses;
//! - [`frame`]: fitting one frame (cold or warm start, re-initialisation, missing inputs);
//! - [`track`]: the resumable, sharded tracker writing BEHAVE-layout outputs.

pub mod config;
pub mod error;
pub mod frame;
pub mod geometry;
pub mod guidance;
pub mod init;
pub mod model;
pub mod params;
pub mod prior;
pub mod robust;
pub mod sanity;
pub mod solver;
pub mod terms;
pub mod track;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_frame;
#[cfg(test)]
mod tests_network;
#[cfg(test)]
mod tests_terms;
#[cfg(test)]
mod tests_track;
#[cfg(test)]
mod testutil;

pub use config::FitConfig;
pub use error::{FitError, Result};
pub use params::{Blocks, Layout, State};
