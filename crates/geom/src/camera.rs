//! Kinect cameras: pinhole + OpenCV 8-coefficient (rational) distortion, BEHAVE calibration files
//! ([`read_config_json`], [`read_calibration_json`] and their writers), per-pixel ray tables.
//!
//! Pixel convention (OpenCV): pixel `(u, v)` covers `[u − ½, u + ½] × [v − ½, v + ½]` and has its
//! centre at the integer coordinates; `u` grows right, `v` grows down. Camera frame: x right,
//! y down, z forward (metres).

mod json;
mod rays;

pub use json::{
    MAX_CAMERA_DISTANCE_M, MAX_RADIAL_COEFF, MAX_TANGENTIAL_COEFF, calibration_json,
    check_plausible, config_json, parse_calibration_json, parse_config_json, read_calibration_json,
    read_config_json, write_calibration_json, write_config_json,
};
pub use rays::RayTable;

use nalgebra::{Matrix2, Vector2, Vector3};

use crate::transform::Rigid;

/// Colour-camera intrinsics at a given resolution (pixels).
///
/// `dist` holds the OpenCV coefficients in OpenCV order `[k1, k2, p1, p2, k3, k4, k5, k6]`
/// (BEHAVE's `calibration.json` `opencv[4..12]`). All zeros = pure pinhole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length x, pixels.
    pub fx: f64,
    /// Focal length y, pixels.
    pub fy: f64,
    /// Principal point x, pixels. OpenCV convention: pixel `(u, v)` has its centre at integer coordinates.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// OpenCV distortion `[k1, k2, p1, p2, k3, k4, k5, k6]`.
    pub dist: [f64; 8],
}

/// A calibrated camera: intrinsics plus the camera → world transform of its `config.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera → world (`p_world = r p_cam + t`).
    pub cam_to_world: Rigid,
}

/// Normalised image radius² beyond which distortion is not evaluated: the rational model of a
/// real lens is only fitted inside the field of view and folds back outside it.
const MAX_R2: f64 = 16.0;

impl Intrinsics {
    /// Pinhole intrinsics without distortion.
    pub fn pinhole(width: u32, height: u32, fx: f64, fy: f64, cx: f64, cy: f64) -> Intrinsics {
        Intrinsics { width, height, fx, fy, cx, cy, dist: [0.0; 8] }
    }

    /// BEHAVE's hard-coded Kinect k1 colour intrinsics at 2048×1536 (`fx = 979.784`,
    /// `fy = 979.840`, `cx = 1018.952`, `cy = 779.486`; bd `challenges/lib/config.py`, CHORE
    /// `model/camera.py`). No distortion: the released code that uses these values projects with
    /// a pure pinhole, and k1's distortion coefficients are not public.
    pub fn behave_k1() -> Intrinsics {
        Intrinsics::pinhole(2048, 1536, 979.784, 979.840, 1018.952, 779.486)
    }

    /// The same camera at another resolution `width × height` (e.g. 640×480 from 2048×1536).
    ///
    /// With pixel centres at integer coordinates, continuous position `u` maps to
    /// `(u + ½)·sx − ½` with `sx = width / self.width`, so `fx' = sx·fx`, `cx' = (cx + ½)·sx − ½`
    /// (likewise in y). Distortion lives in normalised coordinates and is unchanged. A pixel's
    /// footprint on the image plane is therefore identical at both resolutions.
    pub fn scaled(&self, width: u32, height: u32) -> Intrinsics {
        let sx = width as f64 / self.width.max(1) as f64;
        let sy = height as f64 / self.height.max(1) as f64;
        Intrinsics {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
            dist: self.dist,
        }
    }

    /// True when all distortion coefficients are zero.
    pub fn is_pinhole(&self) -> bool {
        self.dist.iter().all(|&d| d == 0.0)
    }

    /// OpenCV distortion of normalised coordinates `(x/z, y/z)` → distorted normalised coordinates.
    ///
    /// `r² = x² + y²`, radial `(1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)`,
    /// tangential `(2 p1 x y + p2 (r² + 2x²), p1 (r² + 2y²) + 2 p2 x y)`.
    pub fn distort(&self, xn: [f64; 2]) -> [f64; 2] {
        distort_jac(&self.dist, xn).0
    }

    /// Inverse of [`Intrinsics::distort`] by Newton iteration on the 2×2 distortion Jacobian,
    /// started at the distorted point. `None` when it does not converge to 1e-12 (outside the
    /// region where the lens model is invertible).
    pub fn undistort(&self, xd: [f64; 2]) -> Option<[f64; 2]> {
        if xd.iter().any(|x| !x.is_finite()) {
            return None;
        }
        if self.is_pinhole() {
            return Some(xd);
        }
        let target = Vector2::new(xd[0], xd[1]);
        let mut x = target;
        for _ in 0..50 {
            let (f, j) = distort_jac(&self.dist, [x.x, x.y]);
            let res = Vector2::new(f[0], f[1]) - target;
            if res.norm() < 1e-12 {
                return Some([x.x, x.y]);
            }
            let step = j.try_inverse()? * res;
            // Damp steps so the iterate stays inside the fitted region.
            let max_step = 0.25 * (1.0 + x.norm());
            let step = if step.norm() > max_step { step * (max_step / step.norm()) } else { step };
            x -= step;
            if !(x.x.is_finite() && x.y.is_finite()) || x.norm_squared() > MAX_R2 {
                return None;
            }
        }
        let (f, _) = distort_jac(&self.dist, [x.x, x.y]);
        let res = (Vector2::new(f[0], f[1]) - target).norm();
        (res < 1e-9).then_some([x.x, x.y])
    }

    /// Projects a camera-frame point (metres) to pixel coordinates `[u, v]`, with distortion
    /// (as OpenCV `projectPoints`). `None` if `z ≤ 0`, the point is not finite, or it lies so
    /// far off-axis (`r² > 16`) that the lens model does not apply.
    pub fn project(&self, p: &Vector3<f64>) -> Option<[f64; 2]> {
        if p.z.is_nan() || p.z <= 0.0 || !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        let xn = [p.x / p.z, p.y / p.z];
        if !self.is_pinhole() && xn[0] * xn[0] + xn[1] * xn[1] > MAX_R2 {
            return None;
        }
        let [xd, yd] = self.distort(xn);
        Some([self.fx * xd + self.cx, self.fy * yd + self.cy])
    }

    /// Projects without distortion (pure pinhole `u = fx x/z + cx`, as CHORE does).
    pub fn project_pinhole(&self, p: &Vector3<f64>) -> Option<[f64; 2]> {
        if p.z.is_nan() || p.z <= 0.0 || !p.iter().all(|c| c.is_finite()) {
            return None;
        }
        Some([self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy])
    }

    /// The undistorted normalised ray `(x/z, y/z)` through pixel position `[u, v]`, or `None`
    /// where the distortion cannot be inverted.
    pub fn pixel_ray(&self, uv: [f64; 2]) -> Option<[f64; 2]> {
        self.undistort([(uv[0] - self.cx) / self.fx, (uv[1] - self.cy) / self.fy])
    }

    /// The camera-frame point (metres) seen at pixel position `[u, v]` at depth `z` (along the
    /// optical axis, as Kinect depth maps store it), undoing distortion iteratively.
    /// Returns NaN coordinates where the distortion cannot be inverted.
    pub fn unproject(&self, uv: [f64; 2], z: f64) -> Vector3<f64> {
        match self.pixel_ray(uv) {
            Some([x, y]) => Vector3::new(x * z, y * z, z),
            None => Vector3::repeat(f64::NAN),
        }
    }

    /// The 3×3 camera matrix `K` (row-major `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`).
    pub fn k_matrix(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }
}

/// Distortion and its Jacobian with respect to the normalised input.
fn distort_jac(d: &[f64; 8], xn: [f64; 2]) -> ([f64; 2], Matrix2<f64>) {
    let [k1, k2, p1, p2, k3, k4, k5, k6] = *d;
    let [x, y] = xn;
    let r2 = x * x + y * y;
    let num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    let den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
    let dnum = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2); // d num / d r2
    let dden = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2);
    let rad = num / den;
    let drad = (dnum * den - num * dden) / (den * den); // d rad / d r2
    let xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    let yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    // d r2 / dx = 2x, d r2 / dy = 2y.
    let j00 = rad + x * drad * 2.0 * x + 2.0 * p1 * y + p2 * 6.0 * x;
    let j01 = x * drad * 2.0 * y + 2.0 * p1 * x + p2 * 2.0 * y;
    let j10 = y * drad * 2.0 * x + p1 * 2.0 * x + 2.0 * p2 * y;
    let j11 = rad + y * drad * 2.0 * y + p1 * 6.0 * y + 2.0 * p2 * x;
    ([xd, yd], Matrix2::new(j00, j01, j10, j11))
}

impl Camera {
    /// A camera from intrinsics and its camera → world transform.
    pub fn new(intrinsics: Intrinsics, cam_to_world: Rigid) -> Camera {
        Camera { intrinsics, cam_to_world }
    }

    /// World point → camera frame: `rᵀ (p − t)`.
    pub fn world_to_cam(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.cam_to_world.r.transpose() * (p - self.cam_to_world.t)
    }

    /// Camera-frame point → world: `r p + t`.
    pub fn cam_to_world_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.cam_to_world.apply(p)
    }

    /// Projects a world point (metres) to pixels, with distortion; `None` behind the camera.
    pub fn project_world(&self, p: &Vector3<f64>) -> Option<[f64; 2]> {
        self.intrinsics.project(&self.world_to_cam(p))
    }

    /// Camera centre in world coordinates (metres): `t`.
    pub fn centre(&self) -> Vector3<f64> {
        self.cam_to_world.t
    }

    /// Optical axis (unit, camera +z) in world coordinates: the third column of `r`.
    pub fn axis(&self) -> Vector3<f64> {
        self.cam_to_world.r.column(2).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distortion_jacobian_matches_central_differences() {
        let d = [0.4583, -2.7287, 0.000889, -0.000262, 1.6217, 0.3377, -2.5512, 1.5426];
        let h = 1e-6;
        for xn in [[0.0, 0.0], [0.41, -0.27], [-0.9, 0.6], [1.1, 0.05]] {
            let (_, j) = distort_jac(&d, xn);
            for c in 0..2 {
                let mut a = xn;
                let mut b = xn;
                a[c] += h;
                b[c] -= h;
                let (fa, _) = distort_jac(&d, a);
                let (fb, _) = distort_jac(&d, b);
                for r in 0..2 {
                    let fd = (fa[r] - fb[r]) / (2.0 * h);
                    assert!(
                        (j[(r, c)] - fd).abs() < 1e-7,
                        "{xn:?} ({r},{c}): {} vs {fd}",
                        j[(r, c)]
                    );
                }
            }
        }
    }
}
