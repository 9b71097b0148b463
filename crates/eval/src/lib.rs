//! # behave-eval
//!
//! Evaluation: BEHAVE / CHORE / VisTracker protocols (Procrustes v2v, Chamfer, contacts, windows), reports, overlays and plots.
