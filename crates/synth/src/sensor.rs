//! Kinect sensor effects on the rendered depth and masks. Each is switchable; all are on by
//! default and `--clean` turns them all off.
//!
//! Defaults, from the Azure Kinect DK depth specification (systematic error < 11 mm + 0.1 % of
//! the distance, random error σ ≤ 17 mm):
//! - random depth noise: Gaussian with σ = 1 mm + 1.5 mm per metre of depth (4.3 mm at 2.2 m);
//! - systematic error: one offset per camera and frame, uniform in ±(1 mm + 0.1 % of depth);
//! - millimetre quantisation (always: the files store whole mm);
//! - missing depth where the surface is seen at a grazing angle (cos < 0.12, ~83°) and random
//!   dropouts of 0.3 % of the pixels;
//! - flying pixels: at depth edges (a 4-neighbour more than 5 cm away), 50 % of the pixels take
//!   a depth between the two surfaces;
//! - mask boundary errors: each mask is dilated or eroded by 1–3 px (random per camera);
//! - JPEG artefacts in masks come from the `.jpg` container BEHAVE uses (always).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Which sensor effects are applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorOptions {
    /// Random and systematic depth noise.
    pub depth_noise: bool,
    /// Missing depth at grazing angles and random dropouts.
    pub dropouts: bool,
    /// Flying pixels at depth edges.
    pub flying_pixels: bool,
    /// Mask boundary errors of 1–3 px.
    pub mask_errors: bool,
    /// Pixel noise (σ, pixels) of the 2-D keypoints; 0 = exact projections.
    pub keypoint_sigma: f64,
    /// Probability of a left/right swap of the 2-D keypoints per view.
    pub keypoint_swap: f64,
}

impl SensorOptions {
    /// Everything on (the default).
    pub fn realistic() -> Self {
        SensorOptions {
            depth_noise: true,
            dropouts: true,
            flying_pixels: true,
            mask_errors: true,
            keypoint_sigma: 2.0,
            keypoint_swap: 0.03,
        }
    }
    /// Everything off (`--clean`).
    pub fn clean() -> Self {
        SensorOptions {
            depth_noise: false,
            dropouts: false,
            flying_pixels: false,
            mask_errors: false,
            keypoint_sigma: 0.0,
            keypoint_swap: 0.0,
        }
    }
}

impl Default for SensorOptions {
    fn default() -> Self {
        Self::realistic()
    }
}

/// Applies depth effects to `depth` (metres, `INFINITY` = empty) and returns whole millimetres
/// (0 = missing). `cos_view` is the per-pixel cosine between normal and viewing ray.
pub fn depth_to_sensor(
    depth: &[f32],
    cos_view: &[f32],
    width: usize,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<u16> {
    let n = depth.len();
    let mut z: Vec<f64> =
        depth.iter().map(|&d| if d.is_finite() { d as f64 } else { 0.0 }).collect();
    if opts.flying_pixels {
        let orig = z.clone();
        let h = n / width.max(1);
        for v in 0..h {
            for u in 0..width {
                let i = v * width + u;
                if orig[i] == 0.0 {
                    continue;
                }
                let mut far: f64 = 0.0;
                for (du, dv) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                    let (uu, vv) = (u as i64 + du, v as i64 + dv);
                    if uu < 0 || vv < 0 || uu >= width as i64 || vv >= h as i64 {
                        continue;
                    }
                    let o = orig[vv as usize * width + uu as usize];
                    if o > 0.0 && o - orig[i] > 0.05 {
                        far = far.max(o);
                    }
                }
                if far > 0.0 && rng.random::<f64>() < 0.5 {
                    let a: f64 = rng.random();
                    z[i] = orig[i] + a * (far - orig[i]);
                }
            }
        }
    }
    if opts.depth_noise {
        let unit = Normal::new(0.0, 1.0).unwrap_or_else(|_| unreachable_normal());
        let bias_unit: f64 = rng.random_range(-1.0..1.0);
        for d in z.iter_mut().filter(|d| **d > 0.0) {
            let sigma = 0.001 + 0.0015 * *d;
            *d += sigma * unit.sample(rng) + bias_unit * (0.001 + 0.001 * *d);
        }
    }
    if opts.dropouts {
        for i in 0..n {
            if z[i] > 0.0 && (cos_view[i] < 0.12 || rng.random::<f64>() < 0.003) {
                z[i] = 0.0;
            }
        }
    }
    z.iter()
        .map(|&d| if d > 0.0 { (d * 1000.0).round().clamp(0.0, 65535.0) as u16 } else { 0 })
        .collect()
}

fn unreachable_normal() -> Normal<f64> {
    // N(0, 1) is always constructible; this keeps library code free of unwrap.
    Normal::new(0.0, 1.0).unwrap_or_else(|_| unreachable_normal())
}

/// Dilates (`r > 0`) or erodes (`r < 0`) a mask by `|r|` pixels (square structuring element).
pub fn morph(mask: &[bool], width: usize, r: i32) -> Vec<bool> {
    if r == 0 || width == 0 {
        return mask.to_vec();
    }
    let h = mask.len() / width;
    let grow = r > 0;
    let r = r.unsigned_abs() as usize;
    // Separable: rows then columns.
    let pass = |src: &[bool], horizontal: bool| -> Vec<bool> {
        let mut out = vec![false; src.len()];
        for v in 0..h {
            for u in 0..width {
                let mut acc = !grow;
                for d in 0..=2 * r {
                    let o = d as i64 - r as i64;
                    let (uu, vv) = if horizontal {
                        (u as i64 + o, v as i64)
                    } else {
                        (u as i64, v as i64 + o)
                    };
                    let val = if uu < 0 || vv < 0 || uu >= width as i64 || vv >= h as i64 {
                        false
                    } else {
                        src[vv as usize * width + uu as usize]
                    };
                    if grow { acc |= val } else { acc &= val }
                }
                out[v * width + u] = acc;
            }
        }
        out
    };
    pass(&pass(mask, true), false)
}

/// The mask as the sensor pipeline delivers it: dilated or eroded by 1–3 px when enabled.
pub fn mask_with_errors(
    mask: &[bool],
    width: usize,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    if !opts.mask_errors {
        return mask.to_vec();
    }
    let r: i32 = rng.random_range(1..=3);
    let sign = if rng.random::<bool>() { 1 } else { -1 };
    morph(mask, width, r * sign)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn clean_depth_is_exact_mm_and_noise_is_as_documented() {
        let depth = vec![2.2f32; 10_000];
        let cosv = vec![1.0f32; 10_000];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let clean = depth_to_sensor(&depth, &cosv, 100, &SensorOptions::clean(), &mut rng);
        assert!(clean.iter().all(|&d| d == 2200));
        let noisy = depth_to_sensor(&depth, &cosv, 100, &SensorOptions::realistic(), &mut rng);
        let valid: Vec<f64> = noisy.iter().filter(|&&d| d > 0).map(|&d| d as f64).collect();
        let missing = 10_000 - valid.len();
        assert!(missing > 5 && missing < 80, "dropouts {missing}");
        let mean = valid.iter().sum::<f64>() / valid.len() as f64;
        let sd =
            (valid.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / valid.len() as f64).sqrt();
        assert!((sd - 4.3).abs() < 0.5, "sigma {sd} mm");
        assert!((mean - 2200.0).abs() < 1.0 + 2.2 + 0.5, "bias {mean}");
    }

    #[test]
    fn grazing_pixels_drop_and_edges_fly() {
        let mut depth = vec![1.0f32; 100];
        for d in depth.iter_mut().skip(50) {
            *d = 3.0;
        }
        let mut cosv = vec![1.0f32; 100];
        cosv[0] = 0.05;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let opts = SensorOptions {
            depth_noise: false,
            dropouts: true,
            flying_pixels: true,
            ..SensorOptions::clean()
        };
        let out = depth_to_sensor(&depth, &cosv, 10, &opts, &mut rng);
        assert_eq!(out[0], 0);
        let flying = (40..50).filter(|&i| out[i] > 1000 && out[i] < 3000).count();
        assert!(flying >= 1, "no flying pixel on the edge row");
    }

    #[test]
    fn morphology_grows_and_shrinks_by_radius() {
        let w = 20;
        let mut m = vec![false; w * w];
        for v in 5..15 {
            for u in 5..15 {
                m[v * w + u] = true;
            }
        }
        let count = |m: &[bool]| m.iter().filter(|&&b| b).count();
        assert_eq!(count(&morph(&m, w, 2)), 14 * 14);
        assert_eq!(count(&morph(&m, w, -3)), 4 * 4);
    }
}
