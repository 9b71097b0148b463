//! Rigid and similarity transforms (f64) and their least-squares fits from point pairs:
//! [`Similarity::fit`] (Umeyama, exactly BEHAVE/CHORE `compute_similarity_transform`) and
//! [`Rigid::fit`] (Kabsch), both with the reflection fix.

use nalgebra::{Matrix3, Matrix4, Vector3};

use crate::error::{GeomError, Result};
use crate::rotation;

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

impl Default for Rigid {
    fn default() -> Self {
        Rigid::identity()
    }
}

impl Default for Similarity {
    fn default() -> Self {
        Similarity::identity()
    }
}

impl Rigid {
    /// The identity transform.
    pub fn identity() -> Rigid {
        Rigid { r: Matrix3::identity(), t: Vector3::zeros() }
    }

    /// Builds a transform from a rotation matrix and a translation (metres).
    pub fn new(r: Matrix3<f64>, t: Vector3<f64>) -> Rigid {
        Rigid { r, t }
    }

    /// Builds a transform from an axis-angle rotation (radians) and a translation (metres).
    pub fn from_axis_angle(w: &Vector3<f64>, t: Vector3<f64>) -> Rigid {
        Rigid { r: rotation::exp(w), t }
    }

    /// Applies the transform to a point: `r p + t`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * p + self.t
    }

    /// Applies only the rotation (for directions and normals).
    pub fn apply_vector(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.r * v
    }

    /// Applies the transform to an f32 point (computed in f64).
    pub fn apply_f32(&self, p: &[f32; 3]) -> [f32; 3] {
        let q = self.apply(&Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        [q.x as f32, q.y as f32, q.z as f32]
    }

    /// The inverse transform: `p = rᵀ (p' − t)`.
    pub fn inverse(&self) -> Rigid {
        let rt = self.r.transpose();
        Rigid { r: rt, t: -(rt * self.t) }
    }

    /// Composition `self ∘ other`: the transform that applies `other` first, then `self`.
    pub fn compose(&self, other: &Rigid) -> Rigid {
        Rigid { r: self.r * other.r, t: self.r * other.t + self.t }
    }

    /// The homogeneous 4×4 matrix `[r t; 0 1]`.
    pub fn to_matrix4(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.r);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.t);
        m
    }

    /// The axis-angle vector (radians) of the rotation.
    pub fn axis_angle(&self) -> Vector3<f64> {
        rotation::log(&self.r)
    }

    /// Least-squares rigid transform mapping `src[i]` onto `dst[i]` (Kabsch with the reflection
    /// fix): minimises `Σ |r src_i + t − dst_i|²`.
    ///
    /// Errors on mismatched lengths, fewer than 3 points, non-finite coordinates, or all source
    /// points coincident.
    pub fn fit(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Result<Rigid> {
        let f = fit_core(src, dst)?;
        Ok(Rigid { r: f.r, t: f.mu_dst - f.r * f.mu_src })
    }
}

impl Similarity {
    /// The identity transform.
    pub fn identity() -> Similarity {
        Similarity { s: 1.0, r: Matrix3::identity(), t: Vector3::zeros() }
    }

    /// Applies the transform to a point: `s r p + t`.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * p * self.s + self.t
    }

    /// Applies the transform to an f32 point (computed in f64).
    pub fn apply_f32(&self, p: &[f32; 3]) -> [f32; 3] {
        let q = self.apply(&Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        [q.x as f32, q.y as f32, q.z as f32]
    }

    /// The inverse transform `p = rᵀ (p' − t) / s`.
    pub fn inverse(&self) -> Similarity {
        let rt = self.r.transpose();
        Similarity { s: 1.0 / self.s, r: rt, t: -(rt * self.t) / self.s }
    }

    /// Composition `self ∘ other`: applies `other` first, then `self`.
    pub fn compose(&self, other: &Similarity) -> Similarity {
        Similarity {
            s: self.s * other.s,
            r: self.r * other.r,
            t: self.r * other.t * self.s + self.t,
        }
    }

    /// Applies the transform to every point (e.g. a reconstruction aligned onto ground truth).
    pub fn apply_all(&self, pts: &[[f64; 3]]) -> Vec<[f64; 3]> {
        pts.iter().map(|p| self.apply(&Vector3::new(p[0], p[1], p[2])).into()).collect()
    }

    /// The rigid part with scale 1 (the same `r` and `t`).
    pub fn rigid(&self) -> Rigid {
        Rigid { r: self.r, t: self.t }
    }

    /// The homogeneous 4×4 matrix `[s r t; 0 1]`.
    pub fn to_matrix4(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(self.r * self.s));
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.t);
        m
    }

    /// Least-squares similarity mapping `src[i]` onto `dst[i]`, with exactly the semantics of
    /// BEHAVE/CHORE `compute_similarity_transform(S1 = src, S2 = dst)`:
    /// `K = X1 X2ᵀ` of the centred points, `K = U Σ Vᵀ`, `R = V diag(1, 1, sign det(U Vᵀ)) Uᵀ`,
    /// `s = tr(R K) / Σ|X1|²`, `t = μ2 − s R μ1`; so `s R src_i + t ≈ dst_i`.
    ///
    /// Errors (never panics) on mismatched lengths, fewer than 3 points, non-finite
    /// coordinates, or all source points coincident (zero variance: the scale is undefined).
    pub fn fit(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Result<Similarity> {
        let f = fit_core(src, dst)?;
        let s = (f.r * f.k).trace() / f.var_src;
        if !(s.is_finite() && s > 0.0) {
            return Err(GeomError::Invalid(format!(
                "similarity fit: degenerate scale {s} (target points coincident or collinear with opposite orientation)"
            )));
        }
        Ok(Similarity { s, r: f.r, t: f.mu_dst - f.r * f.mu_src * s })
    }

    /// Like [`Similarity::fit`] for f32 points (the fit runs in f64).
    pub fn fit_f32(src: &[[f32; 3]], dst: &[[f32; 3]]) -> Result<Similarity> {
        let up = |p: &[[f32; 3]]| p.iter().map(|q| q.map(f64::from)).collect::<Vec<_>>();
        Similarity::fit(&up(src), &up(dst))
    }
}

/// Shared part of the Procrustes fits.
struct FitCore {
    r: Matrix3<f64>,
    k: Matrix3<f64>,
    mu_src: Vector3<f64>,
    mu_dst: Vector3<f64>,
    var_src: f64,
}

fn fit_core(src: &[[f64; 3]], dst: &[[f64; 3]]) -> Result<FitCore> {
    if src.len() != dst.len() {
        return Err(GeomError::Invalid(format!(
            "procrustes: {} source points but {} target points",
            src.len(),
            dst.len()
        )));
    }
    if src.len() < 3 {
        return Err(GeomError::Invalid(format!(
            "procrustes: need at least 3 point pairs, got {}",
            src.len()
        )));
    }
    for (name, pts) in [("source", src), ("target", dst)] {
        if let Some(i) = pts.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(GeomError::Invalid(format!(
                "procrustes: {name} point {i} is not finite: {:?}",
                pts[i]
            )));
        }
    }
    let n = src.len() as f64;
    let v = |p: &[f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let mu_src = src.iter().map(v).sum::<Vector3<f64>>() / n;
    let mu_dst = dst.iter().map(v).sum::<Vector3<f64>>() / n;
    let mut k = Matrix3::zeros();
    let mut var_src = 0.0;
    for (a, b) in src.iter().zip(dst) {
        let x1 = v(a) - mu_src;
        let x2 = v(b) - mu_dst;
        var_src += x1.norm_squared();
        k += x1 * x2.transpose();
    }
    if var_src.is_nan() || var_src <= 0.0 {
        return Err(GeomError::Invalid("procrustes: all source points coincide".into()));
    }
    let svd = nalgebra::SVD::try_new(k, true, true, f64::EPSILON, 1000)
        .ok_or_else(|| GeomError::Invalid("procrustes: SVD did not converge".into()))?;
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Err(GeomError::Invalid("procrustes: SVD did not converge".into()));
    };
    let vm = vt.transpose();
    let det = (u * vt).determinant();
    let z = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, if det < 0.0 { -1.0 } else { 1.0 }));
    let r = vm * z * u.transpose();
    Ok(FitCore { r, k, mu_src, mu_dst, var_src })
}
