//! Kinect sensor effects on the rendered depth and masks. Each is switchable (`behave synth
//! --sensor-off <effect,...>`, names in [`EFFECTS`]); all are on by default and `--clean` turns
//! them all off.
//!
//! Defaults, from the Azure Kinect DK depth specification (systematic error < 11 mm + 0.1 % of
//! the distance, random error σ ≤ 17 mm):
//! - random depth noise: Gaussian with σ = 1 mm + 1.5 mm per metre of depth (4.3 mm at 2.2 m),
//!   truncated at 3.67 σ ([`standard_normal`]);
//! - systematic error: one offset per camera and frame, uniform in ±(1 mm + 0.1 % of depth);
//! - millimetre quantisation (always: the files store whole mm);
//! - missing depth where the surface is seen at a grazing angle (cos < 0.12, ~83°) and random
//!   dropouts of 0.3 % of the pixels;
//! - flying pixels: at depth edges (a 4-neighbour more than 5 cm away), 50 % of the pixels take
//!   a depth between the two surfaces;
//! - mask boundary errors: each mask is dilated or eroded by 1–2 px (random per camera; 1–3 px
//!   at `real`);
//! - mask container ([`SensorOptions::jpeg_masks`]): by default the person and occluded-object
//!   masks are written as BEHAVE releases them, `k{k}.person_mask.jpg` and
//!   `k{k}.obj_rend_mask.jpg`, whose JPEG compression blurs the 0/255 edges (readers threshold at
//!   127, so a boundary pixel can flip). Off (`--png-masks`, and implied by `--clean`), they are
//!   written losslessly as `k{k}.person_mask.png` and `k{k}.obj_rend_mask.png`, a behave-rs
//!   extension: `behave_data` and the official `frame_data.get_mask_file` try `.png` first, but the
//!   official `get_person_mask` and CHORE's `get_mask` open only `.jpg`. The full object mask is
//!   always `k{k}.obj_rend_full.jpg` (the name CHORE's evaluation opens).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Geometric};
use std::sync::OnceLock;

/// The names of the effects, for [`SensorOptions::set`] and [`SensorOptions::disable`].
pub const EFFECTS: [&str; 13] = [
    "depth-noise",
    "dropouts",
    "flying-pixels",
    "dark-missing",
    "mask-errors",
    "mask-confusion",
    "mask-thin",
    "jpeg-masks",
    "keypoint-noise",
    "keypoint-miss",
    "keypoint-swaps",
    "keypoint-object",
    "clothing",
];

/// The strength of every sensor effect (0 = off). Lengths in pixels are at 640×480 and scale
/// with the image width; presets [`SensorOptions::clean`], [`SensorOptions::realistic`]
/// (`default`) and [`SensorOptions::real`] (`behave synth --sensor clean|default|real`), and
/// per-effect values with [`SensorOptions::set`] (`--sensor-set depth-noise=1.5`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorOptions {
    /// Scale of the random and systematic depth error (1 = the Azure Kinect model below).
    pub depth_noise: f64,
    /// Scale of the random dropout rate ([`DROPOUT_RATE`] × value); > 0 also drops grazing
    /// pixels (cos < 0.12).
    pub dropouts: f64,
    /// Flying pixels at depth edges: probability min(1, ½ × value) per edge pixel; above 1.5 the
    /// band is two pixels wide (multipath along the edge).
    pub flying_pixels: f64,
    /// Missing returns on dark (low-albedo, low-IR) surfaces: probability value × (1 − L/0.3)
    /// for a pixel whose shaded colour luminance L (0..1) is below 0.3.
    pub dark_missing: f64,
    /// Mask boundary errors: dilation or erosion by 1..=round(3 × value) px.
    pub mask_errors: f64,
    /// Person/object confusion near contacts: the pixels of one instance within
    /// round(4 × value) px of the other go to the other (which way is drawn per view).
    pub mask_confusion: f64,
    /// Missed thin parts: a morphological opening of radius round(2 × value) px removes mask
    /// parts thinner than twice that (fingers, wrists, chair legs).
    pub mask_thin: f64,
    /// Person and object masks as the release's lossy `.jpg` (true) or lossless `.png` (false).
    pub jpeg_masks: bool,
    /// Pixel noise (σ, px) of the 2-D keypoints, scaled per joint ([`crate::keypoints`]);
    /// 0 = exact projections.
    pub keypoint_sigma: f64,
    /// Probability that a body joint is missed (`[0, 0, 0]`); three times as high when occluded.
    pub keypoint_miss: f64,
    /// Probability of a left/right swap of the 2-D keypoints per view.
    pub keypoint_swap: f64,
    /// Probability per view that a hand-side joint (wrist or elbow) is detected on the object.
    pub keypoint_object: f64,
    /// Clothing and hair on the subjects ([`crate::clothing`]): 1 = the outfit's offsets,
    /// 0 = unclothed body.
    pub clothing: f64,
}

impl SensorOptions {
    /// The default level (`--sensor default`): the Azure Kinect specification's depth model,
    /// mild mask and keypoint errors, and clothing.
    pub fn realistic() -> Self {
        SensorOptions {
            depth_noise: 1.0,
            dropouts: 1.0,
            flying_pixels: 1.0,
            dark_missing: 0.3,
            mask_errors: 0.5,
            mask_confusion: 0.5,
            mask_thin: 0.5,
            jpeg_masks: true,
            keypoint_sigma: 2.0,
            keypoint_miss: 0.02,
            keypoint_swap: 0.03,
            keypoint_object: 0.02,
            clothing: 1.0,
        }
    }

    /// The level of a real BEHAVE capture (`--sensor real`; see docs/simulator.md for the
    /// published figures each value follows).
    pub fn real() -> Self {
        SensorOptions {
            depth_noise: 1.5,
            dropouts: 3.0,
            flying_pixels: 2.0,
            dark_missing: 0.8,
            mask_errors: 1.0,
            mask_confusion: 1.0,
            mask_thin: 1.0,
            jpeg_masks: true,
            keypoint_sigma: 5.0,
            keypoint_miss: 0.08,
            keypoint_swap: 0.08,
            keypoint_object: 0.15,
            clothing: 1.5,
        }
    }

    /// Everything off (`--sensor clean`, `--clean`), masks lossless, no clothing.
    pub fn clean() -> Self {
        SensorOptions {
            depth_noise: 0.0,
            dropouts: 0.0,
            flying_pixels: 0.0,
            dark_missing: 0.0,
            mask_errors: 0.0,
            mask_confusion: 0.0,
            mask_thin: 0.0,
            jpeg_masks: false,
            keypoint_sigma: 0.0,
            keypoint_miss: 0.0,
            keypoint_swap: 0.0,
            keypoint_object: 0.0,
            clothing: 0.0,
        }
    }

    /// A preset by name: `clean`, `default` or `real`.
    pub fn preset(name: &str) -> Result<Self, String> {
        match name {
            "clean" => Ok(Self::clean()),
            "default" => Ok(Self::realistic()),
            "real" => Ok(Self::real()),
            other => Err(format!("unknown sensor preset `{other}`; known: clean, default, real")),
        }
    }

    /// Sets one effect by its name in [`EFFECTS`] to `value` (`jpeg-masks`: 0 = png, else jpg;
    /// `keypoint-noise` in px). Errors name the effect and list the known ones.
    pub fn set(&mut self, effect: &str, value: f64) -> Result<(), String> {
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!("sensor effect `{effect}`: value {value} must be ≥ 0"));
        }
        match effect {
            "depth-noise" => self.depth_noise = value,
            "dropouts" => self.dropouts = value,
            "flying-pixels" => self.flying_pixels = value,
            "dark-missing" => self.dark_missing = value,
            "mask-errors" => self.mask_errors = value,
            "mask-confusion" => self.mask_confusion = value,
            "mask-thin" => self.mask_thin = value,
            "jpeg-masks" => self.jpeg_masks = value > 0.0,
            "keypoint-noise" => self.keypoint_sigma = value,
            "keypoint-miss" => self.keypoint_miss = value.min(1.0),
            "keypoint-swaps" | "keypoint-swap" => self.keypoint_swap = value.min(1.0),
            "keypoint-object" => self.keypoint_object = value.min(1.0),
            "clothing" => self.clothing = value,
            other => {
                return Err(format!(
                    "unknown sensor effect `{other}`; known: {}",
                    EFFECTS.join(", ")
                ));
            }
        }
        Ok(())
    }

    /// Parses and applies `name=value` (`--sensor-set`).
    pub fn set_str(&mut self, s: &str) -> Result<(), String> {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected effect=value, e.g. depth-noise=1.5"))?;
        let v: f64 =
            value.trim().parse().map_err(|_| format!("`{s}`: `{value}` is not a number"))?;
        self.set(name.trim(), v)
    }

    /// Turns off one effect by its name in [`EFFECTS`] (`behave synth --sensor-off`); errors
    /// name the unknown effect and list the known ones.
    pub fn disable(&mut self, effect: &str) -> Result<(), String> {
        self.set(effect, 0.0)
    }

    /// The preset these options equal (`clean`, `default`, `real`), else `custom`.
    pub fn preset_name(&self) -> String {
        let eq = |o: SensorOptions| {
            // The mask container is not a strength (`--png-masks` keeps the preset's name).
            SensorOptions { jpeg_masks: self.jpeg_masks, ..o } == *self
        };
        let name = if eq(Self::clean()) {
            "clean"
        } else if eq(Self::realistic()) {
            "default"
        } else if eq(Self::real()) {
            "real"
        } else {
            "custom"
        };
        name.to_string()
    }

    /// Image-size scale of the pixel lengths (they are given at 640×480).
    pub fn px(width: usize, len: f64) -> i32 {
        (len * width as f64 / 640.0).round() as i32
    }
}

impl Default for SensorOptions {
    fn default() -> Self {
        Self::realistic()
    }
}

/// Quantiles of the standard normal at `(i + 0.5) / 4096`, `i = 0..4096` (Acklam's rational
/// approximation, relative error < 1.2e-9).
fn normal_quantiles() -> &'static [f32; 4096] {
    static TABLE: OnceLock<[f32; 4096]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0f32; 4096];
        for (i, q) in t.iter_mut().enumerate() {
            *q = inverse_normal_cdf((i as f64 + 0.5) / 4096.0) as f32;
        }
        t
    })
}

/// Φ⁻¹(p) for p in (0, 1) (P. J. Acklam's algorithm).
fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] =
        [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// A standard normal sample from one 32-bit draw: the inverse CDF interpolated linearly between
/// 4096 quantiles (so |x| < 3.67, a truncation that removes 2.4e-4 of the mass; the standard
/// deviation is 0.9993). Several times cheaper than a ziggurat on f64, which matters at one
/// sample per depth pixel.
#[inline(always)]
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f32 {
    normal_from_word(normal_quantiles(), rng.random())
}

/// [`standard_normal`] of a given 32-bit word `u` with the quantile table `t`: the top 12 bits
/// pick the quantile, the low 20 interpolate to the next.
#[inline(always)]
fn normal_from_word(t: &[f32; 4096], u: u32) -> f32 {
    let i = (u >> 20) as usize;
    let f = (u & 0xF_FFFF) as f32 * (1.0 / 1_048_576.0);
    let j = (i + 1).min(4095);
    t[i] + f * (t[j] - t[i])
}

/// Probability of a random depth dropout per pixel.
pub const DROPOUT_RATE: f64 = 0.003;

/// Applies depth effects to `depth` (metres, `INFINITY` = empty) and returns whole millimetres
/// (0 = missing). `cos_view` is the per-pixel cosine between normal and viewing ray; `rgb` the
/// shaded colour (`3 · W · H`, for the dark-surface dropouts; `None` skips them).
///
/// Four independent random streams are seeded from `rng`: the per-pixel noise (drawn in bulk,
/// one 32-bit word per pixel), the flying-pixel draws (in pixel order, edge pixels only), the
/// random dropouts (drawn as geometric gaps between dropped pixels: the same Bernoulli process
/// as one draw per pixel, with far fewer draws) and the dark-surface draws (dark pixels only).
/// The passes are row-wise and branch-light so the compiler vectorises them; the noise pass is
/// most of the work.
pub fn depth_to_sensor(
    depth: &[f32],
    cos_view: &[f32],
    rgb: Option<&[u8]>,
    width: usize,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<u16> {
    let n = depth.len();
    if width == 0 || n == 0 {
        return vec![0; n];
    }
    let h = n / width;
    let noise = opts.depth_noise as f32;
    let bias_unit: f32 = if noise > 0.0 { rng.random_range(-1.0..1.0) } else { 0.0 };
    let mut noise_rng = ChaCha8Rng::seed_from_u64(rng.random());
    let mut fly_rng = ChaCha8Rng::seed_from_u64(rng.random());
    let mut drop_rng = ChaCha8Rng::seed_from_u64(rng.random());
    let mut dark_rng = ChaCha8Rng::seed_from_u64(rng.random());
    // Metres, 0 = missing.
    let mut d: Vec<f32> =
        depth.iter().map(|&x| if x.is_finite() && x > 0.0 { x } else { 0.0 }).collect();
    if opts.flying_pixels > 0.0 {
        let p = (0.5 * opts.flying_pixels).min(1.0) as f32;
        fly(&mut d, width, h, p, &mut fly_rng);
        if opts.flying_pixels > 1.5 {
            fly(&mut d, width, h, p * 0.5, &mut fly_rng);
        }
    }
    if noise > 0.0 {
        let mut words = vec![0u32; width];
        let t = normal_quantiles();
        let (s0, s1) = (0.001 * noise, 0.0015 * noise);
        let (b0, b1) = (bias_unit * 0.001 * noise, bias_unit * 0.001 * noise);
        for row in d.chunks_mut(width) {
            noise_rng.fill(&mut words[..row.len()]);
            for (x, &u) in row.iter_mut().zip(&words) {
                let z = normal_from_word(t, u);
                let v = *x + (s0 + s1 * *x) * z + (b0 + b1 * *x);
                // Missing stays missing.
                *x = if *x > 0.0 { v } else { 0.0 };
            }
        }
    }
    // Round half up (values are positive); the cast saturates at 65535.
    let mut out: Vec<u16> =
        d.iter().map(|&x| if x > 0.0 { (x * 1000.0 + 0.5) as u16 } else { 0 }).collect();
    if opts.dropouts > 0.0 {
        for (o, &c) in out.iter_mut().zip(cos_view) {
            if c < 0.12 {
                *o = 0;
            }
        }
        if let Ok(gap) = Geometric::new((DROPOUT_RATE * opts.dropouts).min(0.5)) {
            let mut i = gap.sample(&mut drop_rng) as usize;
            while i < n {
                out[i] = 0;
                i = i.saturating_add(1 + gap.sample(&mut drop_rng) as usize);
            }
        }
    }
    if let (true, Some(rgb)) = (opts.dark_missing > 0.0, rgb) {
        let k = opts.dark_missing as f32;
        for (o, c) in out.iter_mut().zip(rgb.chunks_exact(3)) {
            // Rec. 601 luma in 0..1.
            let l = (0.299 * c[0] as f32 + 0.587 * c[1] as f32 + 0.114 * c[2] as f32) / 255.0;
            if l < DARK_LUMA && *o > 0 && dark_rng.random::<f32>() < k * (1.0 - l / DARK_LUMA) {
                *o = 0;
            }
        }
    }
    out
}

/// Luminance (0..1) below which a surface loses returns with [`SensorOptions::dark_missing`].
pub const DARK_LUMA: f32 = 0.3;

/// Flying pixels: a pixel whose farther 4-neighbour lies more than 5 cm behind it is, with
/// probability `p`, moved a uniform fraction of the way to that neighbour (the mixed returns of
/// a depth edge). Neighbours are read from the unmodified image.
fn fly(d: &mut [f32], width: usize, h: usize, p: f32, rng: &mut ChaCha8Rng) {
    let src = d.to_vec();
    // The farther 4-neighbour more than 5 cm behind each pixel of a row (0 = none; missing
    // neighbours are 0 and never qualify).
    let behind = |o: f32, x: f32| if o - x > 0.05 { o } else { 0.0 };
    let mut far = vec![0f32; width];
    for v in 0..h {
        let row = &src[v * width..(v + 1) * width];
        far[0] = 0.0;
        for u in 1..width {
            far[u] = behind(row[u - 1], row[u]);
        }
        for u in 0..width - 1 {
            far[u] = far[u].max(behind(row[u + 1], row[u]));
        }
        for other in [v.checked_sub(1), Some(v + 1).filter(|&x| x < h)].into_iter().flatten() {
            let o = &src[other * width..(other + 1) * width];
            for ((f, &a), &x) in far.iter_mut().zip(o).zip(row) {
                *f = f.max(behind(a, x));
            }
        }
        let out = &mut d[v * width..(v + 1) * width];
        for ((x, &f), &r) in out.iter_mut().zip(&far).zip(row) {
            if f > 0.0 && r > 0.0 && rng.random::<f32>() < p {
                let a: f32 = rng.random();
                *x = r + a * (f - r);
            }
        }
    }
}

/// Dilates (`r > 0`) or erodes (`r < 0`) a mask by `|r|` pixels (square structuring element);
/// pixels outside the image count as background. Works on the bounding box of the mask only,
/// separably with running counts: O(box pixels) whatever the radius.
pub fn morph(mask: &[bool], width: usize, r: i32) -> Vec<bool> {
    if r == 0 || width == 0 {
        return mask.to_vec();
    }
    let h = mask.len() / width;
    let mut out = vec![false; mask.len()];
    // Only the bounding box of the set pixels (grown by r when dilating) can be set.
    let Some((u0, u1, v0, v1)) = bounding_box(mask, width) else { return out };
    let ru = r.unsigned_abs() as usize;
    let (u0, v0) = if r > 0 { (u0.saturating_sub(ru), v0.saturating_sub(ru)) } else { (u0, v0) };
    let (u1, v1) = if r > 0 { ((u1 + ru).min(width - 1), (v1 + ru).min(h - 1)) } else { (u1, v1) };
    let (bw, bh) = (u1 + 1 - u0, v1 + 1 - v0);
    let sub: Vec<bool> =
        (v0..=v1).flat_map(|v| mask[v * width + u0..=v * width + u1].iter().copied()).collect();
    // Pixels outside the box are background, like pixels outside the image.
    let m = morph_box(&sub, bw, bh, r);
    for (v, row) in m.chunks(bw).enumerate() {
        out[(v0 + v) * width + u0..][..bw].copy_from_slice(row);
    }
    out
}

/// Inclusive `(u0, u1, v0, v1)` of the set pixels; `None` when none is set.
fn bounding_box(mask: &[bool], width: usize) -> Option<(usize, usize, usize, usize)> {
    let mut b: Option<(usize, usize, usize, usize)> = None;
    for (v, row) in mask.chunks(width).enumerate() {
        let Some(first) = row.iter().position(|&x| x) else { continue };
        let last = row.iter().rposition(|&x| x).unwrap_or(first);
        b = Some(match b {
            None => (first, last, v, v),
            Some((a, c, v0, _)) => (a.min(first), c.max(last), v0, v),
        });
    }
    b
}

/// [`morph`] of a whole `w × h` image: separable, with running counts (O(pixels) whatever
/// the radius).
fn morph_box(mask: &[bool], width: usize, h: usize, r: i32) -> Vec<bool> {
    let grow = r > 0;
    let r = r.unsigned_abs() as usize;
    let full = 2 * r + 1;
    // A window of `cnt` set pixels out of `len` in-image pixels passes when...
    let pass = |cnt: usize, len: usize| if grow { cnt > 0 } else { len == full && cnt == full };
    // Rows: prefix counts per row.
    let mut rows = vec![false; mask.len()];
    let mut prefix = vec![0usize; width + 1];
    for v in 0..h {
        let src = &mask[v * width..(v + 1) * width];
        for u in 0..width {
            prefix[u + 1] = prefix[u] + src[u] as usize;
        }
        let dst = &mut rows[v * width..(v + 1) * width];
        for (u, o) in dst.iter_mut().enumerate() {
            let (a, b) = (u.saturating_sub(r), (u + r).min(width - 1));
            *o = pass(prefix[b + 1] - prefix[a], b - a + 1);
        }
    }
    // Columns: a running count per column over rows v − r ..= v + r.
    let mut out = vec![false; mask.len()];
    let mut count = vec![0usize; width];
    for row in rows.chunks(width).take(r.min(h)) {
        for (c, &b) in count.iter_mut().zip(row) {
            *c += b as usize;
        }
    }
    for v in 0..h {
        if v + r < h {
            for (c, &b) in count.iter_mut().zip(&rows[(v + r) * width..(v + r + 1) * width]) {
                *c += b as usize;
            }
        }
        if v > r {
            let old = v - r - 1;
            for (c, &b) in count.iter_mut().zip(&rows[old * width..(old + 1) * width]) {
                *c -= b as usize;
            }
        }
        let len = (v + r).min(h - 1) + 1 - v.saturating_sub(r);
        for (o, &c) in out[v * width..(v + 1) * width].iter_mut().zip(&count) {
            *o = pass(c, len);
        }
    }
    out
}

/// The mask as the sensor pipeline delivers it: dilated or eroded by 1..=round(3 × level) px
/// when [`SensorOptions::mask_errors`] > 0, then opened (thin parts lost) by
/// [`SensorOptions::mask_thin`].
pub fn mask_with_errors(
    mask: &[bool],
    width: usize,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<bool> {
    let mut m = mask.to_vec();
    if opts.mask_errors > 0.0 {
        let rmax = SensorOptions::px(width, 3.0 * opts.mask_errors).max(1);
        let r: i32 = rng.random_range(1..=rmax);
        let sign = if rng.random::<bool>() { 1 } else { -1 };
        m = morph(&m, width, r * sign);
    }
    let rt = SensorOptions::px(width, 2.0 * opts.mask_thin);
    if rt > 0 {
        m = morph(&morph(&m, width, -rt), width, rt);
    }
    m
}

/// Person/object confusion near contacts, as a segmentation network makes it: the pixels of one
/// mask within `r` = round(4 × [`SensorOptions::mask_confusion`]) px of the other mask are
/// given to the other (the person takes object pixels next to it or the reverse, drawn per
/// view). Returns the new `(person, object)` masks.
pub fn confuse_masks(
    person: Vec<bool>,
    object: Vec<bool>,
    width: usize,
    opts: &SensorOptions,
    rng: &mut ChaCha8Rng,
) -> (Vec<bool>, Vec<bool>) {
    let r = SensorOptions::px(width, 4.0 * opts.mask_confusion);
    if r <= 0 {
        return (person, object);
    }
    let (mut person, mut object) = (person, object);
    let person_takes = rng.random::<bool>();
    let (from, to) =
        if person_takes { (&mut object, &mut person) } else { (&mut person, &mut object) };
    let near = morph(to, width, r);
    for ((f, t), &nb) in from.iter_mut().zip(to.iter_mut()).zip(&near) {
        if *f && nb {
            *f = false;
            *t = true;
        }
    }
    (person, object)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn fields(o: &SensorOptions) -> [f64; 13] {
        [
            o.depth_noise,
            o.dropouts,
            o.flying_pixels,
            o.dark_missing,
            o.mask_errors,
            o.mask_confusion,
            o.mask_thin,
            o.jpeg_masks as u8 as f64,
            o.keypoint_sigma,
            o.keypoint_miss,
            o.keypoint_swap,
            o.keypoint_object,
            o.clothing,
        ]
    }

    #[test]
    fn presets_and_values_are_set_by_name() {
        let mut o = SensorOptions::preset("real").unwrap();
        assert_eq!(o, SensorOptions::real());
        o.set_str("depth-noise=0.25").unwrap();
        assert_eq!(o.depth_noise, 0.25);
        assert!(o.set_str("depth-noise").is_err() && o.set_str("depth-noise=-1").is_err());
        assert!(SensorOptions::preset("foggy").unwrap_err().contains("real"));
        // Every effect is weaker in `default` than in `real`, and 0 in `clean`.
        let (c, d, r) = (
            fields(&SensorOptions::clean()),
            fields(&SensorOptions::realistic()),
            fields(&SensorOptions::real()),
        );
        for i in 0..13 {
            assert!(c[i] == 0.0 && d[i] > 0.0 && r[i] >= d[i], "{}", EFFECTS[i]);
        }
    }

    #[test]
    fn dark_surfaces_lose_returns_and_stronger_noise_is_wider() {
        let n = 40_000;
        let depth = vec![2.0f32; n];
        let cosv = vec![1.0f32; n];
        let mut rgb = vec![200u8; 3 * n];
        rgb[..3 * n / 2].iter_mut().for_each(|c| *c = 10);
        let o = SensorOptions { dark_missing: 0.8, ..SensorOptions::clean() };
        let out =
            depth_to_sensor(&depth, &cosv, Some(&rgb), 200, &o, &mut ChaCha8Rng::seed_from_u64(4));
        let dark = out[..n / 2].iter().filter(|&&d| d == 0).count() as f64 / (n / 2) as f64;
        let l = 10.0 / 255.0 / DARK_LUMA as f64;
        assert!((dark - 0.8 * (1.0 - l)).abs() < 0.02, "dark dropouts {dark}");
        assert!(out[n / 2..].iter().all(|&d| d == 2000));
        let sd = |level: f64| {
            let o = SensorOptions { depth_noise: level, ..SensorOptions::clean() };
            let v =
                depth_to_sensor(&depth, &cosv, None, 200, &o, &mut ChaCha8Rng::seed_from_u64(5));
            let m = v.iter().map(|&d| d as f64).sum::<f64>() / n as f64;
            (v.iter().map(|&d| (d as f64 - m).powi(2)).sum::<f64>() / n as f64).sqrt()
        };
        // σ = level × (1 mm + 1.5 mm/m × 2 m) = 4 mm × level.
        assert!((sd(1.0) - 4.0).abs() < 0.3 && (sd(2.0) - 8.0).abs() < 0.5);
    }

    #[test]
    fn confusion_moves_pixels_near_the_other_mask_and_opening_drops_thin_parts() {
        // 640 × 64: the pixel lengths are given at 640 wide.
        let w = 640;
        let mut person = vec![false; w * 64];
        let mut object = vec![false; w * 64];
        for v in 10..50 {
            for u in 10..30 {
                person[v * w + u] = true;
            }
            for u in 30..50 {
                object[v * w + u] = true;
            }
        }
        // A 2-px wide "finger" on the person.
        for u in 2..10 {
            person[30 * w + u] = true;
            person[31 * w + u] = true;
        }
        let o = SensorOptions { mask_confusion: 1.0, ..SensorOptions::clean() };
        let (p, q) = confuse_masks(
            person.clone(),
            object.clone(),
            640,
            &o,
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        let count = |m: &[bool]| m.iter().filter(|&&b| b).count();
        let moved = count(&p) as i64 - count(&person) as i64;
        // A 4-px band (40 rows) went one way or the other; nothing was lost.
        assert_eq!(moved.abs(), 4 * 40, "moved {moved}");
        assert_eq!(count(&p) + count(&q), count(&person) + count(&object));
        let o = SensorOptions { mask_thin: 1.0, ..SensorOptions::clean() };
        let m = mask_with_errors(&person, w, &o, &mut ChaCha8Rng::seed_from_u64(1));
        assert!(!m[30 * w + 5], "the thin part survived");
        assert!(m[30 * w + 20] && count(&m) >= 20 * 40 - 4, "the body was eaten");
    }

    #[test]
    fn each_effect_switches_off_alone() {
        for name in EFFECTS {
            let mut o = SensorOptions::realistic();
            o.disable(name).unwrap();
            assert_ne!(o, SensorOptions::realistic(), "{name} changed nothing");
            // Exactly one field differs from the default.
            let (c, d) = (fields(&SensorOptions::clean()), fields(&o));
            let off: Vec<bool> = c.iter().zip(&d).map(|(a, b)| a == b).collect();
            assert_eq!(off.iter().filter(|&&x| x).count(), 1, "{name}");
        }
        let mut all = SensorOptions::realistic();
        EFFECTS.iter().for_each(|e| all.disable(e).unwrap());
        assert_eq!(all, SensorOptions::clean());
        let e = SensorOptions::realistic().disable("rain").unwrap_err();
        assert!(e.contains("rain") && e.contains("flying-pixels"), "{e}");
    }

    #[test]
    fn clean_depth_is_exact_mm_and_noise_is_as_documented() {
        let depth = vec![2.2f32; 10_000];
        let cosv = vec![1.0f32; 10_000];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let clean = depth_to_sensor(&depth, &cosv, None, 100, &SensorOptions::clean(), &mut rng);
        assert!(clean.iter().all(|&d| d == 2200));
        let noisy =
            depth_to_sensor(&depth, &cosv, None, 100, &SensorOptions::realistic(), &mut rng);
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
    fn table_normal_has_unit_variance_and_gaussian_quantiles() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut v: Vec<f64> = (0..400_000).map(|_| standard_normal(&mut rng) as f64).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(mean.abs() < 0.005 && (sd - 1.0).abs() < 0.005, "mean {mean} sd {sd}");
        v.sort_by(f64::total_cmp);
        // Quantiles of N(0, 1): 2.5 % → −1.95996, 84.13 % → 1.0, 99.5 % → 2.5758.
        for (p, z) in [(0.025, -1.959_964), (0.841_345, 1.0), (0.995, 2.575_829)] {
            let q = v[(p * n) as usize];
            assert!((q - z).abs() < 0.02, "quantile {p}: {q} vs {z}");
        }
        assert!((inverse_normal_cdf(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((inverse_normal_cdf(1e-5) + 4.264_890_794).abs() < 1e-7);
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
        let opts = SensorOptions { dropouts: 1.0, flying_pixels: 1.0, ..SensorOptions::clean() };
        let out = depth_to_sensor(&depth, &cosv, None, 10, &opts, &mut rng);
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

    /// The definition, pixel by pixel: any (dilation) or all (erosion) of the (2r+1)² square,
    /// pixels outside the image being background.
    fn morph_reference(mask: &[bool], w: usize, r: i32) -> Vec<bool> {
        let h = mask.len() / w;
        let k = r.abs() as i64;
        (0..mask.len())
            .map(|i| {
                let (u, v) = ((i % w) as i64, (i / w) as i64);
                let mut vals = (-k..=k).flat_map(|dv| (-k..=k).map(move |du| (u + du, v + dv)));
                let at = |(x, y): (i64, i64)| {
                    x >= 0
                        && y >= 0
                        && x < w as i64
                        && y < h as i64
                        && mask[y as usize * w + x as usize]
                };
                if r > 0 { vals.any(at) } else { vals.all(at) }
            })
            .collect()
    }

    #[test]
    fn fast_morphology_equals_the_definition() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for (w, h) in [(37usize, 23usize), (8, 3), (1, 9), (30, 30)] {
            // Blobs plus salt noise, touching the borders.
            let m: Vec<bool> = (0..w * h)
                .map(|i| {
                    let (u, v) = ((i % w) as f64, (i / w) as f64);
                    let blob = (u - 10.0).powi(2) + (v - 8.0).powi(2) < 40.0;
                    // The 30×30 case: one blob away from the borders (a small bounding box).
                    if w == 30 { blob } else { blob || rng.random::<f64>() < 0.1 }
                })
                .collect();
            for r in [-3, -2, -1, 1, 2, 3] {
                assert_eq!(morph(&m, w, r), morph_reference(&m, w, r), "{w}x{h} r={r}");
            }
            assert!(morph(&vec![false; w * h], w, 2).iter().all(|&b| !b));
        }
    }

    #[test]
    fn dropouts_are_the_documented_fraction() {
        let n = 400_000;
        let depth = vec![2.0f32; n];
        let cosv = vec![1.0f32; n];
        let opts = SensorOptions { dropouts: 1.0, ..SensorOptions::clean() };
        let out =
            depth_to_sensor(&depth, &cosv, None, 800, &opts, &mut ChaCha8Rng::seed_from_u64(9));
        let missing = out.iter().filter(|&&d| d == 0).count() as f64 / n as f64;
        // Binomial sd at n = 4e5 and p = 0.003: 8.7e-5.
        assert!((missing - DROPOUT_RATE).abs() < 4e-4, "dropout fraction {missing}");
        assert!(out.iter().all(|&d| d == 0 || d == 2000));
    }
}
