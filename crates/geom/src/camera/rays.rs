//! Per-pixel ray tables (BEHAVE's `pointcloud_table.npy`) as an alternative to iterative unprojection.

use rayon::prelude::*;

use super::Intrinsics;
use crate::error::{GeomError, Result};

/// BEHAVE's `pointcloud_table.npy`: per colour pixel the normalised ray `(x/z, y/z)`, row-major
/// `height × width`. NaN marks pixels without a ray.
#[derive(Debug, Clone, PartialEq)]
pub struct RayTable {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `(x/z, y/z)` per pixel, index `v * width + u`.
    pub rays: Vec<[f32; 2]>,
}

impl RayTable {
    /// Computes the table of `k`: for every pixel centre `(u, v)` the undistorted normalised ray
    /// ([`Intrinsics::pixel_ray`]); NaN where the distortion cannot be inverted. Parallel over rows.
    pub fn from_intrinsics(k: &Intrinsics) -> RayTable {
        let (w, h) = (k.width as usize, k.height as usize);
        let mut rays = vec![[f32::NAN; 2]; w * h];
        rays.par_chunks_mut(w.max(1)).enumerate().for_each(|(v, row)| {
            for (u, out) in row.iter_mut().enumerate() {
                if let Some([x, y]) = k.pixel_ray([u as f64, v as f64]) {
                    *out = [x as f32, y as f32];
                }
            }
        });
        RayTable { width: k.width, height: k.height, rays }
    }

    /// Wraps loaded table data (e.g. a `(H, W, 2)` `pointcloud_table.npy`, C order) after
    /// checking that it holds `width · height` rays.
    pub fn from_rays(width: u32, height: u32, rays: Vec<[f32; 2]>) -> Result<RayTable> {
        let n = width as usize * height as usize;
        if rays.len() != n {
            return Err(GeomError::Invalid(format!(
                "ray table: {} rays for a {width}×{height} image (need {n})",
                rays.len()
            )));
        }
        Ok(RayTable { width, height, rays })
    }

    /// The normalised ray at pixel `(u, v)`, `None` outside the image or where the table is NaN.
    pub fn ray(&self, u: u32, v: u32) -> Option<[f64; 2]> {
        if u >= self.width || v >= self.height {
            return None;
        }
        let [x, y] = self.rays[v as usize * self.width as usize + u as usize];
        (x.is_finite() && y.is_finite()).then_some([x as f64, y as f64])
    }

    /// Camera-frame point (metres) `(x·z, y·z, z)` for pixel `(u, v)` at depth `z` (metres, along
    /// the optical axis). `None` outside the image, where the ray is undefined, or when `z` is
    /// not a positive finite depth (Kinect depth 0 = no measurement).
    pub fn unproject(&self, u: u32, v: u32, z: f64) -> Option<[f64; 3]> {
        if !(z > 0.0 && z.is_finite()) {
            return None;
        }
        let [x, y] = self.ray(u, v)?;
        Some([x * z, y * z, z])
    }
}
