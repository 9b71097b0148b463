//! Rotations: Rodrigues exp/log (axis-angle ↔ matrix, stable near 0 and near π), the analytic
//! derivative of the rotation matrix with respect to the axis-angle, quaternions, projection of an
//! arbitrary 3×3 matrix onto SO(3), and row-major flattening.
//!
//! Axis-angle vectors `ω` are in radians: the rotation by `|ω|` about `ω / |ω|` (right-hand rule).
//! Quaternions are `[w, x, y, z]` (scalar first), unit norm, Hamilton convention.

use nalgebra::{Matrix3, Vector3};

/// Angles below this use Taylor series for the Rodrigues coefficients (radians).
const SERIES_THETA: f64 = 0.1;

/// Cross-product ("hat") matrix of `v`: `hat(v) * x == v.cross(&x)`.
pub fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Inverse of [`hat`] for the skew part of `m`: returns `vee((m - mᵀ) / 2)`.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        0.5 * (m[(2, 1)] - m[(1, 2)]),
        0.5 * (m[(0, 2)] - m[(2, 0)]),
        0.5 * (m[(1, 0)] - m[(0, 1)]),
    )
}

/// Sums the power series `Σ_n c(n) x^n` for `n = 0..8` (enough for `x = θ² ≤ 0.01`).
fn series(x: f64, c: impl Fn(u32) -> f64) -> f64 {
    let mut sum = 0.0;
    let mut p = 1.0;
    for n in 0..8 {
        sum += c(n) * p;
        p *= x;
    }
    sum
}

/// `n!` as f64.
fn fact(n: u32) -> f64 {
    (1..=n).fold(1.0, |a, k| a * k as f64)
}

/// Rodrigues coefficients `A = sin θ / θ`, `B = (1 − cos θ) / θ²` and their scaled derivatives
/// `C = A'(θ) / θ`, `D = B'(θ) / θ`, each evaluated without cancellation for every θ ≥ 0.
fn coefficients(theta: f64) -> (f64, f64, f64, f64) {
    let t2 = theta * theta;
    let sign = |n: u32| if n.is_multiple_of(2) { 1.0 } else { -1.0 };
    if theta < SERIES_THETA {
        let a = series(t2, |n| sign(n) / fact(2 * n + 1));
        let b = series(t2, |n| sign(n) / fact(2 * n + 2));
        // C = Σ_{n≥1} 2n (−1)^n / (2n+1)! θ^{2n−2}; D likewise with (2n+2)!.
        let c = series(t2, |m| {
            let n = m + 1;
            2.0 * n as f64 * sign(n) / fact(2 * n + 1)
        });
        let d = series(t2, |m| {
            let n = m + 1;
            2.0 * n as f64 * sign(n) / fact(2 * n + 2)
        });
        (a, b, c, d)
    } else {
        let (s, co) = theta.sin_cos();
        let half = (0.5 * theta).sin();
        let a = s / theta;
        let b = 2.0 * half * half / t2;
        let c = (theta * co - s) / (t2 * theta);
        let d = (theta * s - 4.0 * half * half) / (t2 * t2);
        (a, b, c, d)
    }
}

/// Rodrigues' formula: the rotation matrix of the axis-angle vector `w` (radians).
///
/// `R = I + A [ω]× + B [ω]×²` with `A = sin θ/θ`, `B = (1 − cos θ)/θ²`; series near θ = 0,
/// so the result is orthonormal to machine precision for every input, including `w = 0`.
pub fn exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b, _, _) = coefficients(w.norm());
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// Inverse of [`exp`]: the axis-angle vector (radians, angle in `[0, π]`) of the rotation `r`.
///
/// Stable everywhere: near θ = 0 it uses the skew part with a series for `θ / sin θ`; for
/// θ > 2π/3 it takes the axis from the symmetric part `(R + Rᵀ)/2 − cos θ I = (1 − cos θ) a aᵀ`
/// and the sign from the skew part, so angles within 1e-9 of π still round-trip. `r` is assumed
/// to be a rotation; for a general matrix call [`project_to_so3`] first.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = vee(r); // = sin θ · axis
    let s = v.norm();
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let theta = s.atan2(c);
    if c > -0.5 {
        // θ < 2π/3: θ / sin θ is well conditioned.
        let f = if theta < SERIES_THETA {
            // θ / sin θ = 1 + θ²/6 + 7θ⁴/360 + 31θ⁶/15120 + …
            let t2 = theta * theta;
            1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0 + 31.0 * t2 * t2 * t2 / 15120.0
        } else {
            theta / theta.sin()
        };
        return v * f;
    }
    // Near π: axis from the symmetric part.
    let sym = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let mut k = 0;
    for i in 1..3 {
        if sym[(i, i)] > sym[(k, k)] {
            k = i;
        }
    }
    let mut axis: Vector3<f64> = sym.column(k).into_owned();
    let n = axis.norm();
    if n == 0.0 || !n.is_finite() {
        return v; // not a rotation; best effort without panicking
    }
    axis /= n;
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// Analytic derivative of [`exp`]: `[∂R/∂ω_x, ∂R/∂ω_y, ∂R/∂ω_z]` at `w`.
///
/// Differentiates `R = I + A K + B K²` (`K = [ω]×`) term by term:
/// `∂R/∂ω_i = C ω_i K + A [e_i]× + D ω_i K² + B ([e_i]× K + K [e_i]×)`, with `C = A'/θ`, `D = B'/θ`
/// evaluated by series near 0. Valid for all `w` (at `w = 0` it is `[e_i]×`), no singularity at π.
pub fn exp_derivative(w: &Vector3<f64>) -> [Matrix3<f64>; 3] {
    let (a, b, c, d) = coefficients(w.norm());
    let k = hat(w);
    let k2 = k * k;
    std::array::from_fn(|i| {
        let e = hat(&Vector3::ith(i, 1.0));
        k * (c * w[i]) + e * a + k2 * (d * w[i]) + (e * k + k * e) * b
    })
}

/// The rotation nearest to `m` in the Frobenius norm: `U diag(1, 1, det(U Vᵀ)) Vᵀ` from the SVD
/// `m = U Σ Vᵀ` (the determinant fix turns a reflection into a proper rotation).
///
/// Returns the identity for a matrix with non-finite entries (there is no nearest rotation).
pub fn project_to_so3(m: &Matrix3<f64>) -> Matrix3<f64> {
    if m.iter().any(|x| !x.is_finite()) {
        return Matrix3::identity();
    }
    let Some(svd) = nalgebra::SVD::try_new(*m, true, true, f64::EPSILON, 1000) else {
        return Matrix3::identity();
    };
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return Matrix3::identity();
    };
    // Singular values are sorted in decreasing order, so the flip hits the smallest one.
    let det = (u * vt).determinant();
    let z = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, if det < 0.0 { -1.0 } else { 1.0 }));
    u * z * vt
}

/// Builds a matrix from 9 values in row-major order (BEHAVE `config.json` `rotation`).
pub fn from_row_major(a: &[f64; 9]) -> Matrix3<f64> {
    Matrix3::from_row_slice(a)
}

/// Flattens a matrix to 9 values in row-major order.
pub fn to_row_major(m: &Matrix3<f64>) -> [f64; 9] {
    std::array::from_fn(|i| m[(i / 3, i % 3)])
}

/// Rotation matrix of the quaternion `q = [w, x, y, z]`; `q` is normalised first
/// (a zero or non-finite quaternion gives the identity).
pub fn from_quaternion(q: &[f64; 4]) -> Matrix3<f64> {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return Matrix3::identity();
    }
    let [w, x, y, z] = q.map(|c| c / n);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Unit quaternion `[w, x, y, z]` (with `w ≥ 0`) of the rotation `r` (Shepperd's method: the
/// largest of the four squared components is computed first, so it is stable for every angle).
pub fn to_quaternion(r: &Matrix3<f64>) -> [f64; 4] {
    let tr = r.trace();
    let d = [tr, r[(0, 0)], r[(1, 1)], r[(2, 2)]];
    let mut k = 0;
    for i in 1..4 {
        if d[i] > d[k] {
            k = i;
        }
    }
    let q = match k {
        0 => {
            let s = 2.0 * (1.0 + tr).max(0.0).sqrt(); // 4w
            [
                0.25 * s,
                (r[(2, 1)] - r[(1, 2)]) / s,
                (r[(0, 2)] - r[(2, 0)]) / s,
                (r[(1, 0)] - r[(0, 1)]) / s,
            ]
        }
        1 => {
            let s = 2.0 * (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).max(0.0).sqrt(); // 4x
            [
                (r[(2, 1)] - r[(1, 2)]) / s,
                0.25 * s,
                (r[(0, 1)] + r[(1, 0)]) / s,
                (r[(0, 2)] + r[(2, 0)]) / s,
            ]
        }
        2 => {
            let s = 2.0 * (1.0 - r[(0, 0)] + r[(1, 1)] - r[(2, 2)]).max(0.0).sqrt(); // 4y
            [
                (r[(0, 2)] - r[(2, 0)]) / s,
                (r[(0, 1)] + r[(1, 0)]) / s,
                0.25 * s,
                (r[(1, 2)] + r[(2, 1)]) / s,
            ]
        }
        _ => {
            let s = 2.0 * (1.0 - r[(0, 0)] - r[(1, 1)] + r[(2, 2)]).max(0.0).sqrt(); // 4z
            [
                (r[(1, 0)] - r[(0, 1)]) / s,
                (r[(0, 2)] + r[(2, 0)]) / s,
                (r[(1, 2)] + r[(2, 1)]) / s,
                0.25 * s,
            ]
        }
    };
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    if !(n > 0.0 && n.is_finite()) {
        return [1.0, 0.0, 0.0, 0.0];
    }
    q.map(|c| sign * c / n)
}

/// Axis-angle (radians) of the quaternion `[w, x, y, z]` (normalised first).
pub fn quaternion_to_axis_angle(q: &[f64; 4]) -> Vector3<f64> {
    log(&from_quaternion(q))
}

/// Quaternion `[w, x, y, z]` (`w ≥ 0`) of the axis-angle vector `w` (radians).
pub fn axis_angle_to_quaternion(w: &Vector3<f64>) -> [f64; 4] {
    let theta = w.norm();
    let half = 0.5 * theta;
    // sin(θ/2)/θ, series near 0.
    let f = if theta < 1e-4 { 0.5 - theta * theta / 48.0 } else { half.sin() / theta };
    let q = [half.cos(), w.x * f, w.y * f, w.z * f];
    if q[0] < 0.0 { q.map(|c| -c) } else { q }
}

/// Geodesic angle between two rotations, radians in `[0, π]`: `|log(aᵀ b)|`.
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    log(&(a.transpose() * b)).norm()
}
