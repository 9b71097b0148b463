//! # behave-eval
//!
//! Evaluation: the BEHAVE / CHORE / VisTracker protocols (Procrustes v2v, Chamfer, contacts,
//! windows), reports (JSON, markdown), overlays and plots.
//!
//! - [`metrics`]: v2v, Chamfer, alignment (per frame or per window), acceleration error, contact P/R/F1;
//! - [`protocol`]: BEHAVE / CHORE / window / VisTracker frame windows;
//! - [`evaluate`]: scoring a prediction folder in BEHAVE's layout against a dataset ([`evaluate::evaluate`]);
//! - [`load`]: predicted / ground-truth meshes of a frame from BEHAVE's files;
//! - [`contact`]: contact precision / recall / F1 by 2 cm point matching;
//! - [`report`]: the markdown table;
//! - [`render`]: overlay primitives (shaded meshes, contours, contacts, headers, mosaics);
//! - [`view`]: labelled overlay panels of a frame and animated GIF previews of a sequence;
//! - [`glb`]: a sequence's meshes as one binary glTF file;
//! - `rrd` (feature `rerun`): a sequence as a rerun recording (cameras, images, keypoints,
//!   clouds, meshes, contacts per frame);
//! - [`plot`]: PNG figures of reports (plotters, embedded DejaVu font);
//! - [`interop`]: export to / import from the CHORE, VisTracker and BEHAVE-challenge layouts.
//! - [`stats`]: paired significance tests (Wilcoxon signed-rank, bootstrap intervals) between methods.

pub mod contact;
pub mod evaluate;
pub mod glb;
pub mod interop;
pub mod load;
pub mod metrics;
pub mod plot;
pub mod protocol;
pub mod render;
pub mod report;
#[cfg(feature = "rerun")]
pub mod rrd;
pub mod stats;
pub mod view;

pub use evaluate::{EvalConfig, EvalError, Protocol, Report, evaluate, evaluate_with};
