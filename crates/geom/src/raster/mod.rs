//! A multi-threaded z-buffer rasteriser: triangle meshes in world coordinates through a
//! [`Camera`] (pinhole + OpenCV distortion) to per-pixel depth, instance id, face id and
//! perspective-correct barycentrics.
//!
//! Conventions:
//! - Pixel `(u, v)` is sampled at its centre, the integer position `(u, v)` (OpenCV); buffers are
//!   row-major, index `v * width + u`.
//! - Depth is the camera-frame `z` in metres (what a Kinect depth map stores), not the ray length.
//! - Both triangle sides are drawn (no backface culling): BEHAVE masks need both.
//! - Near plane: triangles are clipped against `z = NEAR` ([`NEAR`], 1 mm) in the camera frame;
//!   the clipped parts carry barycentrics of the original face.
//! - Coverage: a pixel centre is inside when all three edge functions are `≥ 0` (edges shared by
//!   two triangles are evaluated bit-identically from both sides, so meshes have no cracks).
//!   Depth ties keep the triangle drawn first (scene order, then face order): the output is
//!   deterministic.
//! - Distortion: vertices are projected with the camera's distortion and triangles are filled with
//!   straight edges in the distorted image, interpolating `1/z` linearly there. This is exact for
//!   a pinhole camera. With distortion it is an approximation whose error grows with the square of
//!   a triangle's image size times the distortion's curvature: sub-pixel and sub-millimetre for
//!   body/object meshes (triangles of a few pixels); large triangles should be subdivided first.
//!   Triangles with a vertex outside the lens model's domain (normalised radius² > 16, where
//!   [`Intrinsics::project`](crate::Intrinsics::project) gives `None`) are dropped.
//!
//! Parallelism: triangles are set up in parallel, then the image is split into horizontal bands
//! that rayon rasterises independently.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::camera::Camera;
use crate::error::{GeomError, Result};
use crate::mesh::TriMesh;

#[cfg(test)]
mod tests;

/// Near clipping plane, metres (camera-frame `z`).
pub const NEAR: f64 = 1e-3;

/// Per-pixel render output, row-major (`v * width + u`).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderBuffers {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Camera-frame z of the visible surface, metres; `f32::INFINITY` where nothing is drawn.
    pub depth: Vec<f32>,
    /// Instance id (the `u32` given with each mesh) of the visible surface; `u32::MAX` where empty.
    pub instance: Vec<u32>,
    /// Face index (within its mesh) of the visible surface; `u32::MAX` where empty.
    pub face: Vec<u32>,
    /// Perspective-correct barycentrics of the pixel centre in that face (`[0; 3]` where empty):
    /// the surface point is `Σ bary[k] · vertex(face)[k]`.
    pub bary: Vec<[f32; 3]>,
}

impl RenderBuffers {
    /// Empty buffers of `width × height`.
    pub fn empty(width: u32, height: u32) -> RenderBuffers {
        let n = width as usize * height as usize;
        RenderBuffers {
            width,
            height,
            depth: vec![f32::INFINITY; n],
            instance: vec![u32::MAX; n],
            face: vec![u32::MAX; n],
            bary: vec![[0.0; 3]; n],
        }
    }

    /// Pixels whose visible surface belongs to `instance` (row-major).
    pub fn mask(&self, instance: u32) -> Vec<bool> {
        self.instance.iter().map(|&i| i == instance && i != u32::MAX).collect()
    }

    /// Pixels where anything was drawn.
    pub fn covered(&self) -> Vec<bool> {
        self.depth.iter().map(|d| d.is_finite()).collect()
    }

    /// Depth in whole millimetres as Kinect depth images store it: 0 where empty, rounded to the
    /// nearest mm, saturating at 65535 (65.5 m).
    pub fn depth_mm_u16(&self) -> Vec<u16> {
        self.depth
            .iter()
            .map(|&d| {
                if d.is_finite() {
                    (f64::from(d) * 1000.0).round().clamp(0.0, 65535.0) as u16
                } else {
                    0
                }
            })
            .collect()
    }
}

/// One screen-space triangle ready to fill.
struct Tri {
    /// Pixel positions of the three corners.
    p: [[f64; 2]; 3],
    /// `1 / z` at the corners.
    inv_z: [f64; 3],
    /// Barycentrics of each corner in the original face (identity unless near-clipped).
    src: [[f64; 3]; 3],
    /// Twice the signed area, pixels².
    area: f64,
    instance: u32,
    face: u32,
    /// Inclusive pixel bounds, clamped to the image.
    u0: u32,
    u1: u32,
    v0: u32,
    v1: u32,
}

/// Renders `scene` (meshes in world coordinates, each with its instance id) through `camera`.
///
/// Faces with out-of-range vertex indices or non-finite vertices are skipped; use
/// [`render_checked`] to get an error for them instead.
pub fn render(scene: &[(&TriMesh, u32)], camera: &Camera) -> RenderBuffers {
    let mut out = RenderBuffers::empty(0, 0);
    render_into(scene, camera, &mut out);
    out
}

/// [`render`] into existing buffers, reusing their allocations (they are resized to the camera's
/// image and cleared first). Saves the page faults of fresh full-resolution buffers when
/// rendering many frames.
pub fn render_into(scene: &[(&TriMesh, u32)], camera: &Camera, out: &mut RenderBuffers) {
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    reset(out, w, h);
    // Triangles in chunks (no concatenation copy), drawn in scene order then face order.
    let chunks: Vec<Vec<Tri>> =
        scene.iter().flat_map(|(m, id)| setup_mesh(m, *id, camera)).collect();
    let tris: Vec<&Tri> = chunks.iter().flatten().collect();
    if w == 0 || h == 0 || tris.is_empty() {
        return;
    }
    let band = band_height(h);
    let n = band * w as usize;
    let bins = bin_by_band(&tris, band, h);
    out.depth
        .par_chunks_mut(n)
        .zip(out.instance.par_chunks_mut(n))
        .zip(out.face.par_chunks_mut(n))
        .zip(out.bary.par_chunks_mut(n))
        .enumerate()
        .for_each(|(b, (((depth, inst), face), bary))| {
            let v_lo = (b * band) as u32;
            let v_hi = v_lo + (depth.len() / w as usize) as u32 - 1;
            let mut bufs = Band { w, v_lo, depth, inst, face, bary };
            for &ti in &bins.ids[bins.start[b]..bins.start[b + 1]] {
                fill(tris[ti as usize], &mut bufs, v_hi);
            }
        });
}

/// Resizes `out` to `w × h` and clears it to empty, writing every element once, in parallel.
fn reset(out: &mut RenderBuffers, w: u32, h: u32) {
    let n = w as usize * h as usize;
    out.width = w;
    out.height = h;
    refill(&mut out.depth, n, f32::INFINITY);
    refill(&mut out.instance, n, u32::MAX);
    refill(&mut out.face, n, u32::MAX);
    refill(&mut out.bary, n, [0.0; 3]);
}

/// Sets `v` to `n` copies of `x`: overwrites the kept part and appends the rest in parallel
/// (so fresh pages are also touched by all threads).
fn refill<T: Copy + Send + Sync>(v: &mut Vec<T>, n: usize, x: T) {
    v.truncate(n);
    v.par_iter_mut().with_min_len(1 << 14).for_each(|e| *e = x);
    let extra = n - v.len();
    v.par_extend(rayon::iter::repeat_n(x, extra));
}

/// [`render`] after validating the scene: errors on an empty image, out-of-range face indices or
/// non-finite vertices, naming the instance and the face or vertex.
pub fn render_checked(scene: &[(&TriMesh, u32)], camera: &Camera) -> Result<RenderBuffers> {
    let k = &camera.intrinsics;
    if k.width == 0 || k.height == 0 {
        return Err(GeomError::Invalid(format!("render: empty image {}×{}", k.width, k.height)));
    }
    if ![k.fx, k.fy, k.cx, k.cy].iter().all(|x| x.is_finite()) || k.fx == 0.0 || k.fy == 0.0 {
        return Err(GeomError::Invalid(
            "render: intrinsics are not finite or have a zero focal".into(),
        ));
    }
    for (mesh, instance) in scene {
        if let Some(i) = mesh.vertices.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return Err(GeomError::Invalid(format!(
                "render: instance {instance}: vertex {i} is not finite"
            )));
        }
        let nv = mesh.vertices.len() as u64;
        if let Some(f) = mesh.faces.iter().position(|f| f.iter().any(|&i| u64::from(i) >= nv)) {
            return Err(GeomError::Invalid(format!(
                "render: instance {instance}: face {f} indexes past the {nv} vertices"
            )));
        }
    }
    Ok(render(scene, camera))
}

/// Triangle ids per band, in drawing order (counting sort by the bands each triangle spans).
struct Bins {
    /// Band `b` owns `ids[start[b]..start[b + 1]]`.
    start: Vec<usize>,
    ids: Vec<u32>,
}

fn bin_by_band(tris: &[&Tri], band: usize, h: u32) -> Bins {
    let n_bands = (h as usize).div_ceil(band);
    let mut start = vec![0usize; n_bands + 1];
    for t in tris {
        for b in t.v0 as usize / band..=t.v1 as usize / band {
            start[b + 1] += 1;
        }
    }
    for b in 0..n_bands {
        start[b + 1] += start[b];
    }
    let mut next = start.clone();
    let mut ids = vec![0u32; start[n_bands]];
    for (i, t) in tris.iter().enumerate() {
        for b in t.v0 as usize / band..=t.v1 as usize / band {
            ids[next[b]] = i as u32;
            next[b] += 1;
        }
    }
    Bins { start, ids }
}

/// Rows per band: small enough for load balance, large enough to amortise the triangle scan.
fn band_height(h: u32) -> usize {
    (h as usize / 48).clamp(8, 64)
}

/// The output rows `v_lo..` of one band.
struct Band<'a> {
    w: u32,
    v_lo: u32,
    depth: &'a mut [f32],
    inst: &'a mut [u32],
    face: &'a mut [u32],
    bary: &'a mut [[f32; 3]],
}

/// Edge function of the directed edge `a → b` at `p`, evaluated in a canonical vertex order so
/// that the two triangles sharing an edge get exactly opposite values.
#[inline(always)]
fn edge(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    if (a[0], a[1]) <= (b[0], b[1]) {
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
    } else {
        -((a[0] - b[0]) * (p[1] - b[1]) - (a[1] - b[1]) * (p[0] - b[0]))
    }
}

fn fill(t: &Tri, out: &mut Band<'_>, v_hi: u32) {
    let inv_area = 1.0 / t.area;
    for v in t.v0.max(out.v_lo)..=t.v1.min(v_hi) {
        let row = ((v - out.v_lo) * out.w) as usize;
        for u in t.u0..=t.u1 {
            let p = [f64::from(u), f64::from(v)];
            let l = [
                edge(t.p[1], t.p[2], p) * inv_area,
                edge(t.p[2], t.p[0], p) * inv_area,
                edge(t.p[0], t.p[1], p) * inv_area,
            ];
            if l[0] < 0.0 || l[1] < 0.0 || l[2] < 0.0 {
                continue;
            }
            let iz = [l[0] * t.inv_z[0], l[1] * t.inv_z[1], l[2] * t.inv_z[2]];
            let inv_z = iz[0] + iz[1] + iz[2];
            let z = (1.0 / inv_z) as f32;
            let i = row + u as usize;
            if z.is_nan() || z >= out.depth[i] {
                continue;
            }
            out.depth[i] = z;
            out.inst[i] = t.instance;
            out.face[i] = t.face;
            let mut b = [0.0f64; 3];
            for (k, s) in t.src.iter().enumerate() {
                let wk = iz[k] / inv_z;
                b[0] += wk * s[0];
                b[1] += wk * s[1];
                b[2] += wk * s[2];
            }
            out.bary[i] = b.map(|x| x as f32);
        }
    }
}

/// Transforms a mesh to the camera frame, clips against the near plane and projects.
fn setup_mesh(mesh: &TriMesh, instance: u32, camera: &Camera) -> Vec<Vec<Tri>> {
    let rt = camera.cam_to_world.r.transpose();
    let t = camera.cam_to_world.t;
    let cam: Vec<Vector3<f64>> = mesh
        .vertices
        .par_iter()
        .with_min_len(1024)
        .map(|v| rt * (Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) - t))
        .collect();
    let k = &camera.intrinsics;
    let pinhole = k.is_pinhole();
    let project = |p: &Vector3<f64>| -> Option<[f64; 2]> {
        if pinhole {
            Some([k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy])
        } else {
            k.project(p)
        }
    };
    // Projected vertices, shared by all faces so shared edges are bit-identical.
    let screen: Vec<Option<[f64; 2]>> = cam
        .par_iter()
        .with_min_len(1024)
        .map(|p| if p.z > NEAR && p.iter().all(|c| c.is_finite()) { project(p) } else { None })
        .collect();
    let (w, h) = (k.width, k.height);
    let nv = cam.len();
    let face_tris = |(fi, f): (usize, &[u32; 3])| {
        // At most two triangles per face (a near-clipped quad), without a heap allocation.
        let mut out: [Option<Tri>; 2] = [None, None];
        if f.iter().any(|&i| i as usize >= nv) {
            return out.into_iter().flatten();
        }
        let id = [f[0] as usize, f[1] as usize, f[2] as usize];
        let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let zs = id.map(|i| cam[i].z);
        if zs.iter().all(|&z| z > NEAR) {
            if let (Some(a), Some(b), Some(c)) = (screen[id[0]], screen[id[1]], screen[id[2]]) {
                let corners = [(a, zs[0], eye[0]), (b, zs[1], eye[1]), (c, zs[2], eye[2])];
                out[0] = make_tri(corners, instance, fi as u32, w, h);
            }
            return out.into_iter().flatten();
        }
        if zs.iter().any(|z| !z.is_finite()) || zs.iter().all(|&z| z <= NEAR) {
            return out.into_iter().flatten();
        }
        // Sutherland–Hodgman against z = NEAR, carrying barycentrics of the original face.
        let mut poly: Vec<(Vector3<f64>, [f64; 3])> = Vec::with_capacity(4);
        for k in 0..3 {
            let (pa, pb) = (cam[id[k]], cam[id[(k + 1) % 3]]);
            let (ba, bb) = (eye[k], eye[(k + 1) % 3]);
            let (ina, inb) = (pa.z > NEAR, pb.z > NEAR);
            if ina {
                poly.push((pa, ba));
            }
            if ina != inb {
                let s = (NEAR - pa.z) / (pb.z - pa.z);
                let mut p = pa + (pb - pa) * s;
                p.z = NEAR;
                let b = [0, 1, 2].map(|j| ba[j] + s * (bb[j] - ba[j]));
                poly.push((p, b));
            }
        }
        let proj: Vec<Option<[f64; 2]>> = poly.iter().map(|(p, _)| project(p)).collect();
        for j in 1..poly.len().saturating_sub(1) {
            if let (Some(a), Some(b), Some(c)) = (proj[0], proj[j], proj[j + 1]) {
                let corners = [
                    (a, poly[0].0.z, poly[0].1),
                    (b, poly[j].0.z, poly[j].1),
                    (c, poly[j + 1].0.z, poly[j + 1].1),
                ];
                out[j - 1] = make_tri(corners, instance, fi as u32, w, h);
            }
        }
        out.into_iter().flatten()
    };
    const CHUNK: usize = 2048;
    mesh.faces
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, fs)| {
            let mut v = Vec::with_capacity(fs.len() + 8);
            v.extend(fs.iter().enumerate().flat_map(|(k, f)| face_tris((c * CHUNK + k, f))));
            v
        })
        .collect()
}

/// A screen triangle from `(pixel position, z, source barycentrics)` corners; `None` when it is
/// degenerate or misses every pixel centre of the image.
fn make_tri(
    c: [([f64; 2], f64, [f64; 3]); 3],
    instance: u32,
    face: u32,
    w: u32,
    h: u32,
) -> Option<Tri> {
    let p = [c[0].0, c[1].0, c[2].0];
    if p.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let area = edge(p[0], p[1], p[2]);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let lo = |k: usize| p[0][k].min(p[1][k]).min(p[2][k]);
    let hi = |k: usize| p[0][k].max(p[1][k]).max(p[2][k]);
    let (u0, u1) = (lo(0).ceil().max(0.0), hi(0).floor().min(f64::from(w) - 1.0));
    let (v0, v1) = (lo(1).ceil().max(0.0), hi(1).floor().min(f64::from(h) - 1.0));
    if u0 > u1 || v0 > v1 {
        return None;
    }
    Some(Tri {
        p,
        inv_z: [1.0 / c[0].1, 1.0 / c[1].1, 1.0 / c[2].1],
        src: [c[0].2, c[1].2, c[2].2],
        area,
        instance,
        face,
        u0: u0 as u32,
        u1: u1 as u32,
        v0: v0 as u32,
        v1: v1 as u32,
    })
}
