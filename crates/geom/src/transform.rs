//! Rigid and similarity transforms (f64) and similarity Procrustes.

use nalgebra::{Matrix3, Vector3};

/// A rigid transform `p' = r p + t` (metres). Invariant: `r` is a rotation (orthonormal, det +1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Rotation matrix.
    pub r: Matrix3<f64>,
    /// Translation, metres.
    pub t: Vector3<f64>,
}

/// A similarity transform `p' = s r p + t`. Invariant: `r` is a rotation, `s > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Uniform scale (unitless).
    pub s: f64,
    /// Rotation matrix.
    pub r: Matrix3<f64>,
    /// Translation, metres.
    pub t: Vector3<f64>,
}
