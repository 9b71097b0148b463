//! Kinect cameras: pinhole + OpenCV distortion, BEHAVE calibration files, per-pixel ray tables.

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
