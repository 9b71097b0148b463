//! Typed writers for every file of the BEHAVE layout (used by the simulator and by `behave lift`
//! / `behave contacts`). Every writer is atomic (`behave_jobs::atomic_write`): a killed run never
//! leaves a half-written file, so a rerun may trust every file that exists.
//!
//! Paths follow [`crate::layout`]; the per-frame writers take the frame folder
//! ([`FramePaths`]) and the object *category folder* where BEHAVE uses one
//! ([`layout::object_folder`]: `chair`, `sports ball`, or the object name).

use std::path::Path;

use behave_body::{BodyParams, Gender};

use behave_geom::ply::{self, PlyFormat};
use behave_geom::{Intrinsics, Rigid, TriMesh};

use crate::error::{DataError, Result};
use crate::imageio::{self, MaskFormat};
use crate::info::{SeqInfo, Split};
use crate::layout::{self, CapturePaths};
use crate::openpose::OpenPose;

pub use crate::pywrite::{
    write_object_fit, write_object_fit_all, write_person_fit, write_ray_table, write_smpl_fit_all,
};

/// Writes `bytes` to `path` atomically (parent folders created).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    behave_jobs::atomic_write(path, bytes)?;
    Ok(())
}

/// Writes a sequence's `info.json` into `seq_dir`.
pub fn write_info(seq_dir: &Path, info: &SeqInfo) -> Result<()> {
    write_bytes(&seq_dir.join(layout::INFO_FILE), info.to_json().as_bytes())
}

/// Writes the dataset's `split.json` under `root`.
pub fn write_split(root: &Path, split: &Split) -> Result<()> {
    write_bytes(&CapturePaths::new(root).split_json(), split.to_json().as_bytes())
}

/// Writes `calibs/<date>/config/<k>/config.json` (camera k → world) under `root`.
pub fn write_camera_config(root: &Path, date: &str, k: u32, cam_to_world: &Rigid) -> Result<()> {
    let path = CapturePaths::new(root).config_json(date, k);
    write_bytes(&path, behave_geom::camera::config_json(cam_to_world).as_bytes())
}

/// Writes `calibs/intrinsics/<k>/calibration.json` under `root`.
pub fn write_intrinsics(root: &Path, k: u32, intrinsics: &Intrinsics) -> Result<()> {
    let path = CapturePaths::new(root).calibration_json(k);
    write_bytes(&path, behave_geom::camera::calibration_json(intrinsics).as_bytes())
}

/// Writes an object's simplified template `objects/<obj>/<template_file(obj)>` (binary PLY,
/// uncentred: readers centre it on its vertex mean like BEHAVE).
pub fn write_template(root: &Path, obj: &str, mesh: &TriMesh) -> Result<()> {
    write_mesh(&CapturePaths::new(root).template(obj), mesh)
}

/// Writes a mesh or point cloud (colours when present) as binary little-endian PLY.
pub fn write_mesh(path: &Path, mesh: &TriMesh) -> Result<()> {
    write_bytes(path, &ply::to_bytes(mesh, PlyFormat::BinaryLittleEndian))
}

/// Writes a registered depth map (millimetres, 0 = missing) as a 16-bit grayscale PNG.
pub fn write_depth(path: &Path, width: u32, height: u32, depth_mm: &[u16]) -> Result<()> {
    write_bytes(path, &imageio::encode_depth_png(width, height, depth_mm)?)
}

/// Converts metric depth (metres; non-finite or ≤ 0 = missing) to the release's uint16 mm,
/// rounding to the nearest millimetre and clamping at 65.535 m.
pub fn depth_to_mm(depth_m: &[f32]) -> Vec<u16> {
    depth_m
        .iter()
        .map(|&z| {
            if z.is_finite() && z > 0.0 {
                (z * 1000.0).round().clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect()
}

/// Writes a binary mask; the container follows the extension (`.png` lossless, else JPEG).
pub fn write_mask(path: &Path, width: u32, height: u32, mask: &[bool]) -> Result<()> {
    write_bytes(path, &imageio::encode_mask(width, height, mask, MaskFormat::from_path(path))?)
}

/// Writes interleaved RGB (`3 · W · H` bytes) as a JPEG.
pub fn write_color(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    write_bytes(path, &imageio::encode_color_jpeg(width, height, rgb)?)
}

/// Writes OpenPose keypoints (`k{k}.color.json`).
pub fn write_openpose(path: &Path, keypoints: &OpenPose) -> Result<()> {
    write_bytes(path, keypoints.to_json()?.as_bytes())
}

pub(crate) fn check_finite(what: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(DataError::Invalid(format!("{what}: value {i} is {}", v[i]))),
        None => Ok(()),
    }
}

/// An object's rigid pose in BEHAVE's convention: world vertices `V = (T − c) Rᵀ + trans`
/// with `R = exp(angle)` and `c` the simplified template's vertex mean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectPose {
    /// Axis-angle rotation, radians.
    pub angle: [f64; 3],
    /// Translation, metres (world = k1 colour camera frame).
    pub trans: [f64; 3],
}

/// A sequence's 30 fps SMPL-H parameters (`smpl_fit_all.npz`).
#[derive(Debug, Clone, PartialEq)]
pub struct SmplFitAll {
    /// Frame names (`t0003.000`, `t0003.033`, ...), one per row.
    pub frame_times: Vec<String>,
    /// Per-frame parameters: 156 pose values, up to 10 betas, translation.
    pub params: Vec<BodyParams>,
    /// The SMPL-H variant.
    pub gender: Gender,
}

/// A sequence's 30 fps object parameters (`object_fit_all.npz`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectFitAll {
    /// Frame names, one per row.
    pub frame_times: Vec<String>,
    /// Per-frame object poses.
    pub poses: Vec<ObjectPose>,
}
