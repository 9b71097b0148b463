//! # behave-synth
//!
//! Capture simulator: BEHAVE-format multi-view RGB-D captures of people handling objects, with exact ground truth.
