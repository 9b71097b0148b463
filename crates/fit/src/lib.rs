//! # behave-fit
//!
//! Fitting and tracking: a robust Levenberg-Marquardt solver, body and object energies, initialisation and the per-frame tracker.
