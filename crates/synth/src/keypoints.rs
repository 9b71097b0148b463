//! Simulated OpenPose BODY_25 detections: ground-truth keypoints projected into each camera with
//! pixel noise, confidence lowered under occlusion (depth test against the scene render) and
//! occasional left/right swaps.

use crate::sensor::SensorOptions;
use behave_data::openpose::OpenPose;
use behave_geom::Camera;
use behave_geom::raster::RenderBuffers;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// BODY_25 left/right pairs swapped by a left/right confusion.
pub const LR_PAIRS: [(usize, usize); 11] = [
    (2, 5),
    (3, 6),
    (4, 7),
    (9, 12),
    (10, 13),
    (11, 14),
    (15, 16),
    (17, 18),
    (19, 22),
    (20, 23),
    (21, 24),
];

/// Detections of one camera from world keypoints `kp` (metres; `None` = not defined).
///
/// Visible keypoints (the render's depth at the pixel is not more than 4 cm in front of the
/// keypoint) get confidence 0.75–0.95; occluded ones 0.15–0.45; keypoints outside the image or
/// behind the camera are `[0, 0, 0]` like OpenPose's misses.
pub fn detect(
    kp: &[Option<[f64; 3]>],
    cam: &Camera,
    scene: &RenderBuffers,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> OpenPose {
    let mut out = OpenPose::empty();
    let noise = Normal::new(0.0, opts.keypoint_sigma.max(1e-12)).ok();
    let (w, h) = (cam.intrinsics.width as f64, cam.intrinsics.height as f64);
    for (i, p) in kp.iter().enumerate().take(out.body.len()) {
        let Some(p) = p else { continue };
        let pw = Vector3::from(*p);
        let z = cam.world_to_cam(&pw).z;
        let Some([u, v]) = cam.project_world(&pw) else { continue };
        if !(u >= 0.0 && v >= 0.0 && u <= w - 1.0 && v <= h - 1.0) {
            continue;
        }
        let idx = v.round() as usize * scene.width as usize + u.round() as usize;
        let seen = scene.depth.get(idx).is_none_or(|&d| !d.is_finite() || d as f64 >= z - 0.04);
        let conf: f64 =
            if seen { rng.random_range(0.75..0.95) } else { rng.random_range(0.15..0.45) };
        let (mut du, mut dv) = (0.0, 0.0);
        if opts.keypoint_sigma > 0.0 {
            if let Some(n) = &noise {
                du = n.sample(rng);
                dv = n.sample(rng);
            }
        }
        let uu = (u + du).clamp(0.0, w - 1.0);
        let vv = (v + dv).clamp(0.0, h - 1.0);
        out.body[i] = [uu as f32, vv as f32, conf as f32];
    }
    if opts.keypoint_swap > 0.0 && rng.random::<f64>() < opts.keypoint_swap {
        for (a, b) in LR_PAIRS {
            out.body.swap(a, b);
        }
    }
    out
}
