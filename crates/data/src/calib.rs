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
        Some(t)
    } else {
        None
    };
    Ok(KinectCalib { kinect: k, camera: Camera::new(intrinsics, cam_to_world), rays })
}
