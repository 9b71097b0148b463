//! PCA of sampled (T-posed) bodies and the sparse joint regressor fitted to the PCA space.

use super::error::{OpenError, Result};
use nalgebra::{DMatrix, DVector};

/// A PCA basis: the mean and `k` directions scaled by their standard deviations, so that
/// coefficients of the training population are unit-variance.
pub struct Pca {
    /// Mean sample, length `D`.
    pub mean: Vec<f64>,
    /// Directions `dirs[k]` (length `D`) already multiplied by `std[k]`.
    pub dirs: Vec<Vec<f64>>,
    /// Standard deviation of each component over the training samples.
    pub std: Vec<f64>,
    /// Fraction of the total variance each component explains.
    pub explained: Vec<f64>,
}

/// Fits `k` principal components to `samples` (each of length `D`), via the Gram matrix.
pub fn fit(samples: &[Vec<f64>], k: usize) -> Result<Pca> {
    let n = samples.len();
    if n < 2 || k == 0 || k >= n {
        return Err(OpenError::Build(format!("PCA needs k < n samples (k {k}, n {n})")));
    }
    let d = samples[0].len();
    if samples.iter().any(|s| s.len() != d) {
        return Err(OpenError::Build("PCA: samples of different lengths".into()));
    }
    let mut mean = vec![0.0; d];
    for s in samples {
        for (m, x) in mean.iter_mut().zip(s) {
            *m += x / n as f64;
        }
    }
    let x = DMatrix::from_fn(d, n, |r, c| samples[c][r] - mean[r]);
    let gram = x.tr_mul(&x);
    let eig = nalgebra::SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let total: f64 = eig.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let mut dirs = Vec::with_capacity(k);
    let mut std = Vec::with_capacity(k);
    let mut explained = Vec::with_capacity(k);
    for &i in order.iter().take(k) {
        let lambda = eig.eigenvalues[i];
        if lambda <= 0.0 {
            return Err(OpenError::Build("PCA: rank-deficient samples".into()));
        }
        // Unit direction u = X v / sqrt(λ); std = sqrt(λ / (n − 1)).
        let v = eig.eigenvectors.column(i);
        let u = &x * v / lambda.sqrt();
        let s = (lambda / (n - 1) as f64).sqrt();
        dirs.push(u.iter().map(|a| a * s).collect());
        std.push(s);
        explained.push(lambda / total);
    }
    Ok(Pca { mean, dirs, std, explained })
}

impl Pca {
    /// Coefficients (betas) of a sample: least squares on the scaled directions.
    pub fn project(&self, sample: &[f64]) -> Vec<f64> {
        // Directions are orthogonal with norm² = std² (n − 1) ... use the exact normal form.
        self.dirs
            .iter()
            .map(|dk| {
                let nn: f64 = dk.iter().map(|a| a * a).sum();
                let dot: f64 = dk
                    .iter()
                    .zip(sample.iter().zip(&self.mean))
                    .map(|(a, (s, m))| a * (s - m))
                    .sum();
                dot / nn
            })
            .collect()
    }

    /// Reconstruction of a sample from coefficients.
    pub fn reconstruct(&self, betas: &[f64]) -> Vec<f64> {
        let mut out = self.mean.clone();
        for (dk, b) in self.dirs.iter().zip(betas) {
            for (o, a) in out.iter_mut().zip(dk) {
                *o += b * a;
            }
        }
        out
    }
}

/// Solves the weights of one sparse joint regressor row over `cand` vertices such that, for
/// every "shape" `s` (template and each shape direction), `Σ_i w_i X_s[i] = J_s` exactly
/// (least-squares where impossible) and `Σ w_i = 1`, with the smallest deviation from uniform
/// weights. `xs[s][i]` is candidate `i`'s position (or offset) in shape `s`, `js[s]` the joint's.
pub fn regressor_row(xs: &[Vec<[f64; 3]>], js: &[[f64; 3]]) -> Result<Vec<f64>> {
    let n = xs.first().map_or(0, |x| x.len());
    let m = 3 * xs.len() + 1;
    if n == 0 || xs.len() != js.len() {
        return Err(OpenError::Build("regressor: empty candidate set".into()));
    }
    let mut a = DMatrix::zeros(m, n);
    let mut b = DVector::zeros(m);
    for (s, (x, j)) in xs.iter().zip(js).enumerate() {
        // Scale each shape's rows to unit magnitude for conditioning.
        let scale =
            x.iter().flat_map(|p| p.iter()).map(|v| v.abs()).fold(0.0f64, f64::max).max(1e-12);
        for c in 0..3 {
            for i in 0..n {
                a[(3 * s + c, i)] = x[i][c] / scale;
            }
            b[3 * s + c] = j[c] / scale;
        }
    }
    for i in 0..n {
        a[(m - 1, i)] = 1.0;
    }
    b[m - 1] = 1.0;
    let w0 = DVector::from_element(n, 1.0 / n as f64);
    let r = &b - &a * &w0;
    let svd = a.svd(true, true);
    let dw = svd
        .solve(&r, 1e-12 * svd.singular_values.max())
        .map_err(|e| OpenError::Build(format!("regressor solve: {e}")))?;
    Ok((w0 + dw).iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_recovers_a_planted_subspace() {
        // Samples = mean + 3·a·e0 + 1·b·e1 with a, b deterministic pseudo-random in [−1, 1].
        let d = 6;
        let mut samples = Vec::new();
        for t in 0..40 {
            let a = ((t * 37 % 17) as f64 / 8.0) - 1.0;
            let b = ((t * 11 % 13) as f64 / 6.0) - 1.0;
            let mut s = vec![1.0; d];
            s[0] += 3.0 * a;
            s[3] += b;
            samples.push(s);
        }
        let pca = fit(&samples, 2).unwrap();
        assert!(pca.std[0] > pca.std[1]);
        assert!(pca.dirs[0][0].abs() > 0.99 * pca.std[0]);
        assert!((pca.explained[0] + pca.explained[1] - 1.0).abs() < 1e-9);
        for s in &samples {
            let r = pca.reconstruct(&pca.project(s));
            for (x, y) in r.iter().zip(s) {
                assert!((x - y).abs() < 1e-9);
            }
        }
        assert!(fit(&samples[..2], 2).is_err());
    }

    #[test]
    fn regressor_reproduces_targets() {
        let cand: Vec<[f64; 3]> = (0..12)
            .map(|i| {
                let t = i as f64;
                [t.cos(), (1.3 * t).sin(), 0.1 * t - 0.5]
            })
            .collect();
        let dir: Vec<[f64; 3]> = cand.iter().map(|p| [p[1] * 0.01, 0.02, p[0] * 0.01]).collect();
        let js = [[0.1, 0.0, 0.05], [0.0, 0.02, 0.001]];
        let w = regressor_row(&[cand.clone(), dir.clone()], &js).unwrap();
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-10);
        for (x, j) in [(&cand, js[0]), (&dir, js[1])] {
            for c in 0..3 {
                let v: f64 = x.iter().zip(&w).map(|(p, w)| p[c] * w).sum();
                assert!((v - j[c]).abs() < 1e-10);
            }
        }
    }
}
