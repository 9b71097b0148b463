//! # behave-eval
//!
//! Evaluation: the BEHAVE / CHORE / VisTracker protocols (Procrustes v2v, Chamfer, contacts,
//! windows), reports (JSON, markdown), overlays and plots.
//!
//! - [`metrics`]: v2v, Chamfer, alignment (per frame or per window), acceleration error, contact P/R/F1;
//! - [`evaluate`]: scoring a prediction folder in BEHAVE's layout against a dataset ([`evaluate::evaluate`]);
//! - [`report`]: the markdown table.

pub mod evaluate;
pub mod metrics;
pub mod report;

pub use evaluate::{EvalConfig, EvalError, Protocol, Report, evaluate};
