//! The pose prior: a Gaussian over the body pose (joints 1..J, axis-angle, radians) and soft joint
//! limits, both estimated from poses of the simulator's *training* motions (no licensed prior).
//!
//! [`PosePrior::estimate`] computes the mean, the covariance (with a small ridge so that it is
//! positive definite) and per-component limits (sample min/max widened by a margin). The table
//! committed as `assets/pose_prior.json` is built by `cargo run --release -p behave-fit --example
//! build_prior` and read by [`PosePrior::open_default`].

use serde::{Deserialize, Serialize};

use crate::error::{FitError, Result};

/// Margin added on both sides of the observed range to form the joint limits (radians).
pub const LIMIT_MARGIN: f64 = 0.25;
/// Ridge added to the covariance diagonal (radians²): keeps rarely moving components finite.
pub const COV_RIDGE: f64 = 1e-3;

/// The committed learned table (`assets/pose_prior.json`), when built.
const LEARNED: Option<&str> = Some(include_str!("../assets/pose_prior.json"));

/// A Gaussian pose prior with joint limits over `dim = 3(J−1)` pose components.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PosePrior {
    /// Where the numbers come from (e.g. "behave-synth training motions, 2000 poses, seed 0").
    pub source: String,
    /// Number of samples used.
    pub samples: usize,
    /// Mean pose (radians), length `dim`.
    pub mean: Vec<f64>,
    /// Covariance, row-major `dim × dim` (radians²).
    pub cov: Vec<f64>,
    /// Lower limit per component (radians).
    pub lower: Vec<f64>,
    /// Upper limit per component (radians).
    pub upper: Vec<f64>,
}

impl PosePrior {
    /// Number of pose components covered (`3(J−1)`).
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Estimates the prior from body poses (each `3J` long; the global orientation, components
    /// 0..3, is dropped). Needs at least 2 samples.
    pub fn estimate(poses: &[Vec<f64>], source: &str) -> Result<PosePrior> {
        let n = poses.len();
        let Some(first) = poses.first() else {
            return Err(FitError::Invalid("pose prior: no samples".into()));
        };
        if n < 2 || first.len() < 6 || first.len() % 3 != 0 {
            return Err(FitError::Invalid(format!(
                "pose prior: need >= 2 poses of length 3J >= 6, got {n} of length {}",
                first.len()
            )));
        }
        let dim = first.len() - 3;
        if let Some(bad) =
            poses.iter().position(|p| p.len() != dim + 3 || p.iter().any(|x| !x.is_finite()))
        {
            return Err(FitError::Invalid(format!(
                "pose prior: sample {bad} has a wrong length or NaN"
            )));
        }
        let mut mean = vec![0.0; dim];
        for p in poses {
            mean.iter_mut().zip(&p[3..]).for_each(|(m, x)| *m += x / n as f64);
        }
        let mut cov = vec![0.0; dim * dim];
        for p in poses {
            let d: Vec<f64> = p[3..].iter().zip(&mean).map(|(x, m)| x - m).collect();
            for i in 0..dim {
                for j in 0..dim {
                    cov[i * dim + j] += d[i] * d[j] / (n - 1) as f64;
                }
            }
        }
        for i in 0..dim {
            cov[i * dim + i] += COV_RIDGE;
        }
        let mut lower = vec![f64::INFINITY; dim];
        let mut upper = vec![f64::NEG_INFINITY; dim];
        for p in poses {
            for (i, &x) in p[3..].iter().enumerate() {
                lower[i] = lower[i].min(x);
                upper[i] = upper[i].max(x);
            }
        }
        lower.iter_mut().for_each(|x| *x -= LIMIT_MARGIN);
        upper.iter_mut().for_each(|x| *x += LIMIT_MARGIN);
        Ok(PosePrior { source: source.to_string(), samples: n, mean, cov, lower, upper })
    }

    /// A weak prior for bodies without a learned table: zero mean, 1 rad standard deviation,
    /// limits ±π. Used only when no table matches the body's joint count.
    pub fn weak(joints: usize) -> PosePrior {
        let dim = 3 * joints.saturating_sub(1);
        let mut cov = vec![0.0; dim * dim];
        (0..dim).for_each(|i| cov[i * dim + i] = 1.0);
        PosePrior {
            source: "weak fallback (zero mean, 1 rad std, limits ±π)".into(),
            samples: 0,
            mean: vec![0.0; dim],
            cov,
            lower: vec![-std::f64::consts::PI; dim],
            upper: vec![std::f64::consts::PI; dim],
        }
    }

    /// The committed table learned from the simulator's training motions when it matches
    /// `joints` (24, the open body and SMPL), else [`PosePrior::weak`].
    pub fn for_joints(joints: usize) -> PosePrior {
        match LEARNED.map(PosePrior::from_json) {
            Some(Ok(p)) if p.dim() == 3 * joints.saturating_sub(1) => p,
            _ => PosePrior::weak(joints),
        }
    }

    /// Parses and validates a prior table (JSON).
    pub fn from_json(text: &str) -> Result<PosePrior> {
        let p: PosePrior = serde_json::from_str(text)
            .map_err(|e| FitError::Invalid(format!("pose prior JSON: {e}")))?;
        let d = p.dim();
        if p.cov.len() != d * d || p.lower.len() != d || p.upper.len() != d {
            return Err(FitError::Invalid(format!(
                "pose prior JSON: inconsistent sizes for dim {d}"
            )));
        }
        if p.mean.iter().chain(&p.cov).chain(&p.lower).chain(&p.upper).any(|x| !x.is_finite()) {
            return Err(FitError::Invalid("pose prior JSON: non-finite value".into()));
        }
        Ok(p)
    }

    /// Serialises the table with values rounded to 6 significant digits (small, diff-friendly).
    pub fn to_json(&self) -> String {
        let r =
            |v: &[f64]| v.iter().map(|x| format!("{x:.6e}").parse::<f64>().unwrap_or(*x)).collect();
        let p = PosePrior {
            source: self.source.clone(),
            samples: self.samples,
            mean: r(&self.mean),
            cov: r(&self.cov),
            lower: r(&self.lower),
            upper: r(&self.upper),
        };
        serde_json::to_string(&p).unwrap_or_default()
    }

    /// The whitening matrix `A = C⁻¹` with `Σ = C Cᵀ` (row-major `dim × dim`), so that
    /// `‖A (θ − μ)‖² = (θ − μ)ᵀ Σ⁻¹ (θ − μ)`.
    pub fn whitening(&self) -> Result<Vec<f64>> {
        let d = self.dim();
        let cov = nalgebra::DMatrix::from_row_slice(d, d, &self.cov);
        let chol = cov.cholesky().ok_or_else(|| {
            FitError::Invalid("pose prior covariance is not positive definite".into())
        })?;
        let inv = chol
            .l()
            .try_inverse()
            .ok_or_else(|| FitError::Invalid("pose prior Cholesky factor is singular".into()))?;
        let mut out = Vec::with_capacity(d * d);
        for i in 0..d {
            for j in 0..d {
                out.push(inv[(i, j)]);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_matches_hand_computed_moments_and_whitens() {
        // 2 joints → 3 components; samples along a known line plus offsets.
        let poses: Vec<Vec<f64>> = (0..5)
            .map(|k| {
                let t = k as f64 - 2.0;
                vec![9.0, 9.0, 9.0, 0.1 * t, -0.2 * t + 0.5, 0.3 * (k % 2) as f64]
            })
            .collect();
        let p = PosePrior::estimate(&poses, "test").unwrap();
        assert!((p.mean[0]).abs() < 1e-12 && (p.mean[1] - 0.5).abs() < 1e-12);
        // var of 0.1·t for t in -2..=2 (sample variance 2.5) = 0.025, plus ridge.
        assert!((p.cov[0] - (0.025 + COV_RIDGE)).abs() < 1e-12);
        assert!((p.cov[1] - (-0.05)).abs() < 1e-12);
        assert!((p.lower[0] - (-0.2 - LIMIT_MARGIN)).abs() < 1e-12);
        let a = p.whitening().unwrap();
        let a = nalgebra::DMatrix::from_row_slice(3, 3, &a);
        let cov = nalgebra::DMatrix::from_row_slice(3, 3, &p.cov);
        let id = &a * cov * a.transpose();
        assert!((id - nalgebra::DMatrix::identity(3, 3)).norm() < 1e-9);
        let back = PosePrior::from_json(&p.to_json()).unwrap();
        assert!((back.cov[0] - p.cov[0]).abs() < 1e-8);
        assert!(PosePrior::estimate(&poses[..1], "x").is_err());
    }

    #[test]
    fn committed_table_is_learned_and_valid() {
        let p = PosePrior::for_joints(24);
        assert!(p.samples > 100 && p.source.contains("training"), "{}", p.source);
        assert!(p.whitening().is_ok());
        assert!(p.lower.iter().zip(&p.upper).all(|(l, u)| l < u));
        assert_eq!(PosePrior::for_joints(52).samples, 0, "no table for 52 joints: weak fallback");
    }
}
