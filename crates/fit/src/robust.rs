//! Robust losses applied to squared residual-group norms, Ceres-style: a residual group `r`
//! (1-D point-to-plane, 2-D reprojection, ...) costs `ρ(s)` with `s = ‖r‖²`. The solver uses
//! iteratively reweighted least squares: each group's rows get the weight `ρ'(s)` in the normal
//! equations, which makes a Gauss–Newton step on `Σ ρ(‖r‖²)` with the curvature of `ρ` dropped.

use serde::{Deserialize, Serialize};

/// A robust loss on the squared norm `s = ‖r‖²` of one residual group.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[derive(Default)]
pub enum Loss {
    /// Plain least squares, `ρ(s) = s`.
    #[default]
    L2,
    /// Huber with threshold `delta` (residual units, e.g. metres or pixels):
    /// `ρ(s) = s` for `√s ≤ δ`, else `2δ√s − δ²` (linear growth of the cost in `‖r‖`).
    Huber {
        /// Threshold δ > 0 where the loss turns linear.
        delta: f64,
    },
    /// Geman–McClure with scale `sigma`: `ρ(s) = σ² s / (s + σ²)`, which saturates at `σ²`
    /// (outliers far beyond σ stop pulling). Written `geman_mcclure` (as the docs and
    /// `--print-config` spell it); serde's own `geman_mc_clure` is accepted on read.
    #[serde(rename = "geman_mcclure", alias = "geman_mc_clure")]
    GemanMcClure {
        /// Scale σ > 0 (residual units).
        sigma: f64,
    },
}

impl Loss {
    /// The cost `ρ(s)` of a group with squared norm `s ≥ 0`.
    pub fn rho(&self, s: f64) -> f64 {
        match *self {
            Loss::L2 => s,
            Loss::Huber { delta } => {
                if s <= delta * delta {
                    s
                } else {
                    2.0 * delta * s.sqrt() - delta * delta
                }
            }
            Loss::GemanMcClure { sigma } => {
                let s2 = sigma * sigma;
                s2 * s / (s + s2)
            }
        }
    }

    /// The IRLS weight `ρ'(s)` of a group with squared norm `s ≥ 0` (1 for least squares).
    pub fn weight(&self, s: f64) -> f64 {
        match *self {
            Loss::L2 => 1.0,
            Loss::Huber { delta } => {
                if s <= delta * delta {
                    1.0
                } else {
                    delta / s.sqrt()
                }
            }
            Loss::GemanMcClure { sigma } => {
                let s2 = sigma * sigma;
                let d = s + s2;
                s2 * s2 / (d * d)
            }
        }
    }

    /// Checks that the parameters are positive and finite.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        match *self {
            Loss::L2 => Ok(()),
            Loss::Huber { delta } if ok(delta) => Ok(()),
            Loss::GemanMcClure { sigma } if ok(sigma) => Ok(()),
            other => Err(format!("loss parameter must be positive and finite: {other:?}")),
        }
    }
}

/// Weight and loss of one energy term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TermConfig {
    /// Weight `w_t ≥ 0` (0 disables the term).
    pub weight: f64,
    /// Robust loss on each residual group.
    #[serde(default)]
    pub loss: Loss,
}

impl TermConfig {
    pub(crate) fn new(weight: f64, loss: Loss) -> TermConfig {
        TermConfig { weight, loss }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ρ' must be the derivative of ρ (checked by central differences) for every loss.
    #[test]
    fn weight_is_derivative_of_rho() {
        for loss in [Loss::L2, Loss::Huber { delta: 0.3 }, Loss::GemanMcClure { sigma: 0.2 }] {
            for &s in &[0.001, 0.05, 0.09, 0.2, 1.0, 7.0] {
                let h = 1e-6 * s;
                let fd = (loss.rho(s + h) - loss.rho(s - h)) / (2.0 * h);
                assert!(
                    (fd - loss.weight(s)).abs() < 1e-6,
                    "{loss:?} at {s}: {fd} vs {}",
                    loss.weight(s)
                );
            }
        }
    }

    #[test]
    fn geman_mcclure_saturates_and_huber_is_linear() {
        let g = Loss::GemanMcClure { sigma: 0.1 };
        assert!(g.rho(1e6) < 0.01 + 1e-12 && g.rho(1e6) > 0.0099);
        let h = Loss::Huber { delta: 1.0 };
        assert!((h.rho(100.0) - 19.0).abs() < 1e-12); // 2·1·10 − 1
        assert!(Loss::Huber { delta: -1.0 }.validate().is_err());
    }
}
