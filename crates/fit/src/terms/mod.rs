//! Energy terms. Each implements [`crate::solver::Term`]; new terms (the network-guided ones)
//! are added the same way and need no change to the solver.

pub mod body_surface;
pub mod keypoints2d;
pub mod network;
pub mod object;
pub mod points;
pub mod priors;
