//! Per-sequence calibration (reference §2): a [`Camera`] per kinect from
//! `<config>/<k>/config.json` (camera → world) and `<intrinsic>/<k>/calibration.json`, plus the
//! `pointcloud_table.npy` ray table when present (BEHAVE's own back-projection, preferred over
//! pinhole + distortion).

use std::path::{Path, PathBuf};

use behave_geom::{Camera, RayTable};

use crate::error::{DataError, Result};
use crate::layout;

/// One kinect of a sequence's rig.
#[derive(Debug, Clone, PartialEq)]
pub struct KinectCalib {
    /// Kinect id (`k` in `k{k}.color.jpg`).
    pub kinect: u32,
    /// Intrinsics and camera → world transform.
    pub camera: Camera,
    /// BEHAVE's per-pixel ray table, when `pointcloud_table.npy` exists.
    pub rays: Option<RayTable>,
}

impl KinectCalib {
    /// The ray table used to back-project: the file's when present, else one computed from the
    /// intrinsics (pinhole + iterative undistortion).
    pub fn ray_table(&self) -> RayTable {
        self.rays.clone().unwrap_or_else(|| RayTable::from_intrinsics(&self.camera.intrinsics))
    }
}

/// Reads a `(H, W, 2)` float `pointcloud_table.npy`.
pub fn read_ray_table(path: &Path) -> Result<RayTable> {
    let arr =
        behave_pyio::npy::read(path).map_err(|e| DataError::field(path, "<npy>", e.to_string()))?;
    if arr.shape.len() != 3 || arr.shape[2] != 2 {
        return Err(DataError::field(path, "shape", format!("{:?}, want (H, W, 2)", arr.shape)));
    }
    let data = arr.to_f32().map_err(|e| DataError::field(path, "dtype", e.to_string()))?;
    let (h, w) = (arr.shape[0], arr.shape[1]);
    let rays = data.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    RayTable::from_rays(w as u32, h as u32, rays)
        .map_err(|e| DataError::field(path, "shape", e.to_string()))
}

/// Largest share of pixels without a ray (NaN) a `pointcloud_table.npy` may have.
pub const MAX_RAY_TABLE_NAN_SHARE: f64 = 0.10;

/// Largest accepted difference (normalised image-plane units, ≈ 0.02 · f pixels) between a ray
/// of `pointcloud_table.npy` and the ray of the same pixel computed from `calibration.json`.
pub const RAY_TABLE_TOLERANCE: f64 = 0.02;

/// Checks that a ray table agrees with the intrinsics it is loaded with: at most
/// [`MAX_RAY_TABLE_NAN_SHARE`] of it undefined, and on a 16 × 12 grid of pixels every defined ray
/// within [`RAY_TABLE_TOLERANCE`] of the intrinsics' own. A table in other units, scaled, or
/// from another camera is an error naming the file (it would otherwise silently misplace or
/// drop that camera's points).
pub fn check_ray_table(path: &Path, table: &RayTable, k: &behave_geom::Intrinsics) -> Result<()> {
    let bad = table.rays.iter().filter(|r| !(r[0].is_finite() && r[1].is_finite())).count();
    let share = bad as f64 / table.rays.len().max(1) as f64;
    if share > MAX_RAY_TABLE_NAN_SHARE {
        return Err(DataError::field(
            path,
            "rays",
            format!(
                "{:.1}% of the rays are NaN or infinite (at most {:.0}%)",
                100.0 * share,
                100.0 * MAX_RAY_TABLE_NAN_SHARE
            ),
        ));
    }
    let mut worst = (0.0f64, 0u32, 0u32);
    for gv in 0..12u32 {
        for gu in 0..16u32 {
            let u = ((gu as f64 + 0.5) / 16.0 * table.width as f64) as u32;
            let v = ((gv as f64 + 0.5) / 12.0 * table.height as f64) as u32;
            let (Some(t), Some(c)) = (table.ray(u, v), k.pixel_ray([u as f64, v as f64])) else {
                continue;
            };
            let d = (t[0] - c[0]).abs().max((t[1] - c[1]).abs());
            if d > worst.0 {
                worst = (d, u, v);
            }
        }
    }
    if worst.0 > RAY_TABLE_TOLERANCE {
        return Err(DataError::field(
            path,
            "rays",
            format!(
                "ray at pixel ({}, {}) differs from calibration.json's by {:.3e} (tolerance {}): \
                 the table is scaled, in other units, or of another camera",
                worst.1, worst.2, worst.0, RAY_TABLE_TOLERANCE
            ),
        ));
    }
    Ok(())
}

/// Where a kinect's calibration files are, given the `info.json` folders.
pub fn kinect_files(config_dir: &Path, intrinsic_dir: &Path, k: u32) -> [PathBuf; 3] {
    let ks = k.to_string();
    [
        config_dir.join(&ks).join("config.json"),
        intrinsic_dir.join(&ks).join("calibration.json"),
        intrinsic_dir.join(&ks).join(layout::RAY_TABLE_FILE),
    ]
}

/// Loads kinect `k`: extrinsics, intrinsics and (optional) ray table. A ray table whose size
/// differs from the intrinsics' resolution is an error naming the file.
pub fn load_kinect(config_dir: &Path, intrinsic_dir: &Path, k: u32) -> Result<KinectCalib> {
    let [cfg, cal, tab] = kinect_files(config_dir, intrinsic_dir, k);
    if !cfg.is_file() {
        return Err(DataError::missing(&cfg, format!("extrinsics of kinect {k}")));
    }
    if !cal.is_file() {
        return Err(DataError::missing(&cal, format!("intrinsics of kinect {k}")));
    }
    let cam_to_world = behave_geom::camera::read_config_json(&cfg)?;
    let intrinsics = behave_geom::camera::read_calibration_json(&cal)?;
    let rays = if tab.is_file() {
        let t = read_ray_table(&tab)?;
        if (t.width, t.height) != (intrinsics.width, intrinsics.height) {
            return Err(DataError::field(
                &tab,
                "shape",
                format!(
                    "{}×{} table for a {}×{} camera",
                    t.width, t.height, intrinsics.width, intrinsics.height
                ),
            ));
        }
        check_ray_table(&tab, &t, &intrinsics)?;
        Some(t)
    } else {
        None
    };
    Ok(KinectCalib { kinect: k, camera: Camera::new(intrinsics, cam_to_world), rays })
}
