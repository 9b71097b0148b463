//! RGB-D lifting (reference §2.3): per camera the masked depth is back-projected through the ray
//! table (`X = (tx·Z, ty·Z, Z)`, `Z = depth / 1000`, 0 = missing), moved to the world with the
//! camera's `config.json` (`p_world = R p + t`), the views are concatenated with per-point
//! colours, and BEHAVE's per-class median-box filter removes stray points (a box of size `s`
//! centred at the per-axis median). Optional voxel downsampling averages points per voxel.
//!
//! Box sizes: the person box is BEHAVE's `[1.5, 2.5, 1.5]` m. Object boxes are BEHAVE's public
//! per-class cubes (behave-dataset `tools/pc_filter.py`, `object_dimensions`, looked up the way
//! `tools/rgbd2pclouds.py` does: with `get_obj_name(convert=True)`, so every category containing
//! `chair` uses `chair`'s box and every one containing `ball` uses `sports ball`'s) — see
//! [`official_object_box`]. An object outside that table gets a cube of side
//! `1.5 × the diagonal of its template's bounding box` ([`object_box`]); without a template the
//! box is `[1.5, 1.5, 1.5]` m.
use std::collections::HashMap;

use behave_geom::{RayTable, Rigid, TriMesh};
use rayon::prelude::*;

use crate::calib::KinectCalib;
use crate::capture::Frame;
use crate::error::{DataError, Result};
use crate::imageio::{ColorImage, DepthImage, Mask};

mod boxes;

pub use boxes::*;

/// A coloured point cloud in world coordinates (metres).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cloud {
    /// Points, metres.
    pub points: Vec<[f32; 3]>,
    /// One RGB colour per point.
    pub colors: Vec<[u8; 3]>,
}

impl Cloud {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// Whether the cloud has no point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Appends another cloud.
    pub fn extend(&mut self, other: Cloud) {
        self.points.extend(other.points);
        self.colors.extend(other.colors);
    }
    /// As a point-cloud mesh with colours (for PLY output).
    pub fn to_mesh(&self) -> TriMesh {
        TriMesh::point_cloud(self.points.clone(), Some(self.colors.clone()))
    }
}

/// Back-projects the depth pixels inside `mask` (depth 0 = missing, skipped) to world points,
/// in row-major pixel order (BEHAVE's order). Colours come from `color` (grey 128 without one).
/// All images must have the ray table's size.
pub fn backproject(
    rays: &RayTable,
    cam_to_world: &Rigid,
    depth: &DepthImage,
    mask: &Mask,
    color: Option<&ColorImage>,
) -> Result<Cloud> {
    let [a, _] = backproject_masks(rays, cam_to_world, depth, [mask, mask], color, [true, false])?;
    Ok(a)
}

/// Back-projects the pixels of two masks in one pass over the image (the person and the
/// object cloud of a view); `want[i] = false` skips mask `i`. Same conventions as [`backproject`].
pub fn backproject_masks(
    rays: &RayTable,
    cam_to_world: &Rigid,
    depth: &DepthImage,
    masks: [&Mask; 2],
    color: Option<&ColorImage>,
    want: [bool; 2],
) -> Result<[Cloud; 2]> {
    let (w, h) = (rays.width, rays.height);
    let size_ok = |iw: u32, ih: u32| iw == w && ih == h;
    let masks_ok = masks.iter().all(|m| size_ok(m.width, m.height));
    if !size_ok(depth.width, depth.height)
        || !masks_ok
        || color.is_some_and(|c| !size_ok(c.width, c.height))
    {
        return Err(DataError::Invalid(format!(
            "image sizes differ from the camera's {w}×{h}: depth {}×{}, masks {}×{} / {}×{}{}",
            depth.width,
            depth.height,
            masks[0].width,
            masks[0].height,
            masks[1].width,
            masks[1].height,
            color.map_or(String::new(), |c| format!(", colour {}×{}", c.width, c.height))
        )));
    }
    let r = cam_to_world.r.cast::<f32>();
    let t = cam_to_world.t.cast::<f32>();
    let mut out = [Cloud::default(), Cloud::default()];
    let (m0, m1) = (&masks[0].data, &masks[1].data);
    for (i, &d) in depth.data.iter().enumerate() {
        let (in0, in1) = (want[0] && m0[i], want[1] && m1[i]);
        if d == 0 || !(in0 || in1) {
            continue;
        }
        let [tx, ty] = rays.rays[i];
        if !(tx.is_finite() && ty.is_finite()) {
            continue;
        }
        let z = d as f32 * 1e-3;
        let p = r * behave_geom::nalgebra::Vector3::new(tx * z, ty * z, z) + t;
        let col = color.map_or([128; 3], |c| c.pixel(i));
        for (c, inside) in out.iter_mut().zip([in0, in1]) {
            if inside {
                c.points.push([p.x, p.y, p.z]);
                c.colors.push(col);
            }
        }
    }
    Ok(out)
}

/// numpy's median of a sample (mean of the two middle values for an even count).
fn median(values: &mut [f32]) -> f32 {
    let n = values.len();
    let (_, &mut hi, _) = values.select_nth_unstable_by(n / 2, f32::total_cmp);
    if n % 2 == 1 {
        hi
    } else {
        let lo = values[..n / 2].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        0.5 * (lo + hi)
    }
}

/// BEHAVE's `filter_pclouds`: keeps the points inside the axis-aligned box of size `size`
/// (metres) centred at the per-axis median. Empty clouds stay empty.
pub fn median_box_filter(cloud: &Cloud, size: [f32; 3]) -> Cloud {
    if cloud.is_empty() {
        return Cloud::default();
    }
    let mut c = [0.0f32; 3];
    for (a, ca) in c.iter_mut().enumerate() {
        let mut v: Vec<f32> = cloud.points.iter().map(|p| p[a]).collect();
        *ca = median(&mut v);
    }
    let mut out = Cloud::default();
    for (p, col) in cloud.points.iter().zip(&cloud.colors) {
        if (0..3).all(|a| (p[a] - c[a]).abs() <= 0.5 * size[a]) {
            out.points.push(*p);
            out.colors.push(*col);
        }
    }
    out
}

/// Averages points and colours per cubic voxel of side `voxel` metres; output sorted by voxel
/// (deterministic). `voxel <= 0` returns the cloud unchanged.
pub fn voxel_downsample(cloud: &Cloud, voxel: f32) -> Cloud {
    if voxel.is_nan() || voxel <= 0.0 || cloud.is_empty() {
        return cloud.clone();
    }
    let mut acc: HashMap<[i32; 3], ([f64; 3], [u32; 3], u32)> = HashMap::new();
    for (p, c) in cloud.points.iter().zip(&cloud.colors) {
        let key = p.map(|x| (x / voxel).floor() as i32);
        let e = acc.entry(key).or_insert(([0.0; 3], [0; 3], 0));
        for a in 0..3 {
            e.0[a] += p[a] as f64;
            e.1[a] += c[a] as u32;
        }
        e.2 += 1;
    }
    let mut cells: Vec<_> = acc.into_iter().collect();
    cells.sort_unstable_by_key(|(k, _)| *k);
    let mut out = Cloud::default();
    for (_, (s, c, n)) in cells {
        out.points.push(s.map(|x| (x / n as f64) as f32));
        out.colors.push(c.map(|x| ((x + n / 2) / n) as u8));
    }
    out
}

/// A camera ready for lifting: kinect id, extrinsics and the ray table used to back-project.
#[derive(Debug, Clone)]
pub struct LiftCamera {
    /// Kinect id.
    pub kinect: u32,
    /// Camera → world.
    pub cam_to_world: Rigid,
    /// Rays per pixel (the file's `pointcloud_table.npy`, else computed from the intrinsics).
    pub rays: RayTable,
}

impl LiftCamera {
    /// Prepares a kinect (computes the ray table when the file has none; do it once per sequence).
    pub fn new(calib: &KinectCalib) -> LiftCamera {
        LiftCamera {
            kinect: calib.kinect,
            cam_to_world: calib.camera.cam_to_world,
            rays: calib.ray_table(),
        }
    }
}

/// Lifting options.
#[derive(Debug, Clone, PartialEq)]
pub struct LiftOptions {
    /// Person filter box (metres), BEHAVE's `[1.5, 2.5, 1.5]`.
    pub person_box: [f32; 3],
    /// Object filter box (metres), see [`object_box`].
    pub object_box: [f32; 3],
    /// Skip the median-box filter.
    pub no_filter: bool,
    /// Voxel size for downsampling (metres); `None` keeps every point.
    pub voxel: Option<f32>,
}

impl Default for LiftOptions {
    fn default() -> Self {
        LiftOptions {
            person_box: PERSON_BOX,
            object_box: DEFAULT_OBJECT_BOX,
            no_filter: false,
            voxel: None,
        }
    }
}

/// Result of lifting one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiftedFrame {
    /// Fused, filtered person cloud.
    pub person: Cloud,
    /// Fused, filtered object cloud.
    pub object: Cloud,
    /// Cameras skipped because a file was missing, with the missing file.
    pub missing_cameras: Vec<(u32, String)>,
    /// Cameras whose person mask had no foreground pixel.
    pub empty_person_masks: Vec<u32>,
    /// Cameras whose object mask had no foreground pixel.
    pub empty_object_masks: Vec<u32>,
    /// Cameras skipped because a file could not be read or decoded (truncated, corrupt, wrong
    /// size), with the error: like a missing camera, the others still count.
    pub corrupt_cameras: Vec<(u32, String)>,
    /// Masks left out because they cover an implausible share of the image (more than
    /// [`MAX_MASK_SHARE`]: an all-white or inverted mask), as (camera, reason). Their points
    /// would be the whole scene.
    pub degenerate_masks: Vec<(u32, String)>,
}

/// Largest share of the image a person or object mask may cover before it is treated as
/// degenerate (an all-white, inverted or broken mask). At BEHAVE's 2–3 m a person covers well
/// under a quarter of a Kinect image.
pub const MAX_MASK_SHARE: f64 = 0.6;

impl LiftedFrame {
    /// Everything that makes this frame's input incomplete, one line each (missing, corrupt
    /// and skipped cameras, empty and degenerate masks); empty when every view was usable.
    pub fn problems(&self) -> Vec<String> {
        let mut out: Vec<String> =
            self.missing_cameras.iter().map(|(k, f)| format!("k{k}: missing {f}")).collect();
        out.extend(self.corrupt_cameras.iter().map(|(k, e)| format!("k{k}: skipped: {e}")));
        out.extend(self.degenerate_masks.iter().map(|(k, e)| format!("k{k}: {e}")));
        out.extend(self.empty_person_masks.iter().map(|k| format!("k{k}: empty person mask")));
        out.extend(self.empty_object_masks.iter().map(|k| format!("k{k}: empty object mask")));
        out
    }

    /// Cameras that contributed no usable view (missing or corrupt).
    pub fn skipped_cameras(&self) -> Vec<u32> {
        self.missing_cameras.iter().chain(&self.corrupt_cameras).map(|(k, _)| *k).collect()
    }
}

struct View {
    person: Cloud,
    object: Cloud,
    person_empty: bool,
    object_empty: bool,
    degenerate: Vec<String>,
}

/// `Some(reason)` when `mask` covers more than [`MAX_MASK_SHARE`] of the image.
fn degenerate_mask(mask: &crate::imageio::Mask, what: &str) -> Option<String> {
    let share = mask.count() as f64 / mask.data.len().max(1) as f64;
    (share > MAX_MASK_SHARE).then(|| {
        format!(
            "{what} mask covers {:.0}% of the image (more than {:.0}%: full or inverted), ignored",
            100.0 * share,
            100.0 * MAX_MASK_SHARE
        )
    })
}

fn lift_view(frame: &Frame, cam: &LiftCamera) -> Result<View> {
    let k = cam.kinect;
    let depth = frame.depth(k)?;
    let pm = frame.person_mask(k)?;
    let om = frame.object_mask(k)?;
    let color = frame.color(k)?;
    let named = |e: DataError, what: std::path::PathBuf| match e {
        DataError::Invalid(msg) => DataError::image(what, msg),
        other => other,
    };
    let bad = [degenerate_mask(&pm, "person"), degenerate_mask(&om, "object")];
    let [person, object] = backproject_masks(
        &cam.rays,
        &cam.cam_to_world,
        &depth,
        [&pm, &om],
        Some(&color),
        [bad[0].is_none(), bad[1].is_none()],
    )
    .map_err(|e| named(e, frame.depth_path(k)))?;
    Ok(View {
        person,
        object,
        person_empty: pm.count() == 0,
        object_empty: om.count() == 0,
        degenerate: bad.into_iter().flatten().collect(),
    })
}

/// The first file camera `k` of `frame` lacks, if any (colour, depth, person mask, object mask).
pub fn missing_camera_file(frame: &Frame, k: u32) -> Option<String> {
    if !frame.color_path(k).is_file() {
        return Some(crate::layout::color_file(k));
    }
    if !frame.depth_path(k).is_file() {
        return Some(crate::layout::depth_file(k));
    }
    if frame.person_mask_path(k).is_none() {
        return Some(crate::layout::person_mask_file(k));
    }
    if frame.object_mask_path(k).is_none() {
        return Some(crate::layout::object_mask_file(k));
    }
    None
}

/// Lifts one frame: decodes every available camera (in parallel), back-projects the person
/// and object masks, fuses the views, filters and optionally downsamples. A camera with a
/// missing file is skipped with a warning (listed in `missing_cameras`), and so is a camera
/// whose files cannot be decoded (`corrupt_cameras`, with the error naming the file); a mask
/// covering an implausible share of the image is left out (`degenerate_masks`). A frame with no
/// usable camera at all is an error.
pub fn lift_frame(
    frame: &Frame,
    cameras: &[LiftCamera],
    opts: &LiftOptions,
) -> Result<LiftedFrame> {
    if let Some(v) = opts.voxel
        && !(v.is_finite() && v > 0.0)
    {
        return Err(DataError::Invalid(format!(
            "lift: voxel size must be a finite length > 0 m, got {v}"
        )));
    }
    let mut out = LiftedFrame::default();
    let mut present = Vec::new();
    for cam in cameras {
        match missing_camera_file(frame, cam.kinect) {
            Some(f) => {
                tracing::warn!(
                    "{}: camera k{} skipped, missing {f}",
                    frame.paths.dir.display(),
                    cam.kinect
                );
                out.missing_cameras.push((cam.kinect, f));
            }
            None => present.push(cam),
        }
    }
    if present.is_empty() {
        return Err(DataError::missing(&frame.paths.dir, "every camera's images"));
    }
    let views: Vec<Result<View>> = present.par_iter().map(|c| lift_view(frame, c)).collect();
    let (mut person, mut object) = (Cloud::default(), Cloud::default());
    let mut first_error = None;
    let mut usable = 0;
    for (cam, v) in present.iter().zip(views) {
        let v = match v {
            Ok(v) => v,
            Err(e) => {
                tracing::warn!(
                    "{}: camera k{} skipped: {e}",
                    frame.paths.dir.display(),
                    cam.kinect
                );
                out.corrupt_cameras.push((cam.kinect, e.to_string()));
                first_error.get_or_insert(e);
                continue;
            }
        };
        usable += 1;
        out.degenerate_masks.extend(v.degenerate.iter().map(|d| (cam.kinect, d.clone())));
        if v.person_empty {
            out.empty_person_masks.push(cam.kinect);
        }
        if v.object_empty {
            out.empty_object_masks.push(cam.kinect);
        }
        person.extend(v.person);
        object.extend(v.object);
    }
    if usable == 0 {
        // Every camera is unreadable: the frame has no input; report the first camera's error.
        if let Some(e) = first_error {
            return Err(e);
        }
    }
    if !opts.no_filter {
        person = median_box_filter(&person, opts.person_box);
        object = median_box_filter(&object, opts.object_box);
    }
    if let Some(vx) = opts.voxel {
        person = voxel_downsample(&person, vx);
        object = voxel_downsample(&object, vx);
    }
    out.person = person;
    out.object = object;
    Ok(out)
}

/// Writes the release's fused clouds: `person/person.ply` and `<folder>/<folder>.ply` (binary
/// PLY with colours), atomically.
pub fn write_lifted(frame: &Frame, lifted: &LiftedFrame) -> Result<()> {
    let folder = frame.object_folder();
    crate::write::write_mesh(&frame.paths.person_cloud(), &lifted.person.to_mesh())?;
    crate::write::write_mesh(&frame.paths.object_cloud(&folder), &lifted.object.to_mesh())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `tools/pc_filter.py` + `rgbd2pclouds.py` restated: the label is `get_obj_name(convert=True)`
    /// and a point is kept iff `median − dim/2 ≤ p ≤ median + dim/2` on every axis.
    #[test]
    fn official_object_boxes_and_filter_semantics() {
        for (cat, side) in [
            ("chairwood", 1.0),
            ("chairblack", 1.0),
            ("boxmedium", 0.7),
            ("backpack", 0.8),
            ("basketball", 1.0), // 'ball' in the name → 'sports ball'
            ("yogaball", 1.0),
            ("tablesquare", 1.2),
            ("trashbin", 0.6),
            ("toolbox", 0.5),
        ] {
            assert_eq!(official_object_box(cat), Some([side; 3]), "{cat}");
        }
        assert_eq!(official_object_box("teapot"), None);
        let sphere =
            TriMesh { vertices: vec![[-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]], ..TriMesh::default() };
        assert_eq!(object_box("boxmedium", &sphere), [0.7; 3]);
        let d = 0.2 * 3f32.sqrt() * 1.5;
        assert!((object_box("teapot", &sphere)[0] - d).abs() < 1e-6);
        // A deterministic cloud around (0.2, -0.1, 2.0), spread ±0.6 m: the filter keeps exactly
        // the points the official mask keeps.
        let mut points = Vec::new();
        for i in 0..400u32 {
            let h =
                |m: u32| ((i.wrapping_mul(2654435761).wrapping_add(m * 97)) % 1000) as f32 / 1000.0;
            points.push([
                0.2 + 1.2 * (h(1) - 0.5),
                -0.1 + 1.2 * (h(2) - 0.5),
                2.0 + 1.2 * (h(3) - 0.5),
            ]);
        }
        let cloud = Cloud { colors: vec![[0; 3]; points.len()], points: points.clone() };
        let size = official_object_box("boxmedium").unwrap();
        let got = median_box_filter(&cloud, size);
        let med: Vec<f32> = (0..3)
            .map(|a| {
                let mut v: Vec<f32> = points.iter().map(|p| p[a]).collect();
                v.sort_by(f32::total_cmp);
                let n = v.len();
                if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
            })
            .collect();
        let want: Vec<[f32; 3]> = points
            .iter()
            .copied()
            .filter(|p| {
                (0..3).all(|a| p[a] >= med[a] - size[a] / 2.0 && p[a] <= med[a] + size[a] / 2.0)
            })
            .collect();
        assert!(want.len() < points.len() && !want.is_empty());
        assert_eq!(got.points, want);
    }

    #[test]
    fn median_matches_numpy() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [5.0]), 5.0);
    }

    #[test]
    fn median_box_drops_outliers_only() {
        let mut c = Cloud::default();
        for i in 0..101 {
            let x = i as f32 * 0.01 - 0.5;
            c.points.push([x, 1.0 + x, 2.0]);
            c.colors.push([i as u8, 0, 0]);
        }
        c.points.push([5.0, 1.0, 2.0]);
        c.colors.push([255, 255, 255]);
        c.points.push([0.0, 1.0, -3.0]);
        c.colors.push([255, 255, 255]);
        let f = median_box_filter(&c, PERSON_BOX);
        assert_eq!(f.len(), 101);
        assert!(f.colors.iter().all(|c| c[1] == 0));
        assert!(median_box_filter(&Cloud::default(), PERSON_BOX).is_empty());
    }

    #[test]
    fn voxel_downsample_averages() {
        let c = Cloud {
            points: vec![[0.01, 0.01, 0.01], [0.03, 0.03, 0.03], [0.11, 0.0, 0.0]],
            colors: vec![[10, 20, 30], [30, 40, 50], [1, 2, 3]],
        };
        let d = voxel_downsample(&c, 0.05);
        assert_eq!(d.len(), 2);
        assert!((d.points[0][0] - 0.02).abs() < 1e-6);
        assert_eq!(d.colors[0], [20, 30, 40]);
        assert_eq!(d.colors[1], [1, 2, 3]);
    }

    #[test]
    fn backprojection_is_exact_for_a_plane() {
        let k = behave_geom::Intrinsics::pinhole(8, 6, 5.0, 5.0, 3.5, 2.5);
        let rays = RayTable::from_intrinsics(&k);
        let pose = Rigid::from_axis_angle(
            &behave_geom::nalgebra::Vector3::new(0.0, 0.3, 0.0),
            [0.1, 0.2, 0.3].into(),
        );
        let depth = DepthImage {
            width: 8,
            height: 6,
            data: (0..48).map(|i| if i == 5 { 0 } else { 2000 }).collect(),
        };
        let mut m = vec![true; 48];
        m[7] = false;
        let mask = Mask { width: 8, height: 6, data: m };
        let c = backproject(&rays, &pose, &depth, &mask, None).unwrap();
        assert_eq!(c.len(), 46);
        // Pixel (0, 0): ray ((0 − 3.5)/5, (0 − 2.5)/5) at z = 2 m, then camera → world.
        let p_cam = behave_geom::nalgebra::Vector3::new(-0.7 * 2.0, -0.5 * 2.0, 2.0);
        let p = pose.apply(&p_cam);
        for a in 0..3 {
            assert!((c.points[0][a] as f64 - p[a]).abs() < 1e-5);
        }
        let small = Mask { width: 4, height: 3, data: vec![true; 12] };
        assert!(backproject(&rays, &pose, &depth, &small, None).is_err());
    }
}
