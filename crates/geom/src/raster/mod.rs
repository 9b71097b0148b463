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
//!
//! Filling: each row of a wide triangle is first narrowed to a conservative column span from its
//! edge lines, then every pixel centre in the span gets the exact edge test, so the coverage is
//! the same as testing the whole bounding box. [`render_ids_into`] skips the barycentrics for
//! callers that only need depth and ids.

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
    /// Edge `k` (opposite corner `k`) in canonical form: origin `o`, direction `d` with the sign
    /// of the canonical order folded in, so `e_k(p) = d.x·(p.y − o.y) − d.y·(p.x − o.x)` is
    /// bit-identical to [`edge`] (negation is exact in IEEE arithmetic).
    o: [[f64; 2]; 3],
    d: [[f64; 2]; 3],
    /// `1 / z` at the corners.
    inv_z: [f64; 3],
    /// Barycentrics of each corner in the original face; `None` (the identity) unless
    /// near-clipped.
    src: Option<Box<[[f64; 3]; 3]>>,
    /// `1 / (twice the signed area)`, 1/pixels².
    inv_area: f64,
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
    render_impl::<true>(scene, camera, out, true);
}

/// [`render_into`] without barycentrics: fills `depth`, `instance` and `face` exactly as
/// [`render_into`] does and leaves `bary` empty (length 0). For callers that only need
/// visibility (masks, depth, per-face shading): half the memory traffic of a full render.
pub fn render_ids_into(scene: &[(&TriMesh, u32)], camera: &Camera, out: &mut RenderBuffers) {
    render_impl::<false>(scene, camera, out, true);
}

/// Draws `scene` on top of what `out` already holds (depth, instance and face; `bary` is left
/// empty), as if those meshes had been appended to the scene that produced `out`: rendering a
/// static background once and each frame's meshes over a copy of it gives exactly the buffers of
/// [`render_ids_into`] with the background first. If `out` does not have the camera's image size
/// (or holds barycentrics) it is cleared first.
pub fn render_ids_over(scene: &[(&TriMesh, u32)], camera: &Camera, out: &mut RenderBuffers) {
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let n = w as usize * h as usize;
    let fits = out.width == w
        && out.height == h
        && out.depth.len() == n
        && out.instance.len() == n
        && out.face.len() == n
        && out.bary.is_empty();
    render_impl::<false>(scene, camera, out, !fits);
}

fn render_impl<const BARY: bool>(
    scene: &[(&TriMesh, u32)],
    camera: &Camera,
    out: &mut RenderBuffers,
    clear: bool,
) {
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    if clear {
        reset(out, w, h, BARY);
    }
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
    // Without barycentrics the bary buffer is empty: give every band an empty slice.
    let bary_chunks: Vec<&mut [[f32; 3]]> = if BARY {
        out.bary.chunks_mut(n).collect()
    } else {
        (0..h as usize).step_by(band).map(|_| <&mut [[f32; 3]]>::default()).collect()
    };
    out.depth
        .par_chunks_mut(n)
        .zip(out.instance.par_chunks_mut(n))
        .zip(out.face.par_chunks_mut(n))
        .zip(bary_chunks.into_par_iter())
        .enumerate()
        .for_each(|(b, (((depth, inst), face), bary))| {
            let v_lo = (b * band) as u32;
            let v_hi = v_lo + (depth.len() / w as usize) as u32 - 1;
            let mut bufs = Band { w, v_lo, depth, inst, face, bary };
            for &ti in &bins.ids[bins.start[b]..bins.start[b + 1]] {
                fill::<BARY>(tris[ti as usize], &mut bufs, v_hi);
            }
        });
}

/// Resizes `out` to `w × h` and clears it to empty (`bary` to length 0 unless `bary`), writing
/// every element once, in parallel.
fn reset(out: &mut RenderBuffers, w: u32, h: u32, bary: bool) {
    let n = w as usize * h as usize;
    out.width = w;
    out.height = h;
    refill(&mut out.depth, n, f32::INFINITY);
    refill(&mut out.instance, n, u32::MAX);
    refill(&mut out.face, n, u32::MAX);
    refill(&mut out.bary, if bary { n } else { 0 }, [0.0; 3]);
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

/// Fills the pixels of `t` in the band's rows `out.v_lo..=v_hi`.
///
/// Per row, each edge bounds the columns where it can be non-negative (a conservative span,
/// widened by a pixel against rounding); inside that span every pixel centre gets the exact
/// edge test, so coverage is bit-identical to testing the whole bounding box.
fn fill<const BARY: bool>(t: &Tri, out: &mut Band<'_>, v_hi: u32) {
    let inv_area = t.inv_area;
    let sign = inv_area.signum();
    for v in t.v0.max(out.v_lo)..=t.v1.min(v_hi) {
        let row = ((v - out.v_lo) * out.w) as usize;
        let py = f64::from(v);
        // e_k(u) = r[k] − d[k].y · (u − o[k].x)
        let r = [0, 1, 2].map(|k| t.d[k][0] * (py - t.o[k][1]));
        let (mut lo, mut hi) = (f64::from(t.u0), f64::from(t.u1));
        // Narrow triangles: testing every pixel is cheaper than three divisions.
        let edges = if t.u1 - t.u0 >= 8 { 0..3 } else { 0..0 };
        for k in edges {
            let b = t.d[k][1] * sign;
            if b == 0.0 {
                continue;
            }
            // sign · e_k ≥ 0  ⇔  u − o.x ≤ r/d.y (b > 0)  or  ≥ r/d.y (b < 0).
            let x = t.o[k][0] + r[k] / t.d[k][1];
            if !x.is_finite() {
                continue;
            }
            if b > 0.0 {
                hi = hi.min(floor_small(x.clamp(-2.0, 1e15)) + 1.0);
            } else {
                lo = lo.max(ceil_small(x.clamp(-1e15, 1e15)) - 1.0);
            }
        }
        if lo > hi {
            continue;
        }
        for u in lo as u32..=hi as u32 {
            let px = f64::from(u);
            let l = [
                (r[0] - t.d[0][1] * (px - t.o[0][0])) * inv_area,
                (r[1] - t.d[1][1] * (px - t.o[1][0])) * inv_area,
                (r[2] - t.d[2][1] * (px - t.o[2][0])) * inv_area,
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
            if BARY {
                let b = match &t.src {
                    None => iz.map(|x| x / inv_z),
                    Some(src) => {
                        let mut b = [0.0f64; 3];
                        for (k, s) in src.iter().enumerate() {
                            let wk = iz[k] / inv_z;
                            b[0] += wk * s[0];
                            b[1] += wk * s[1];
                            b[2] += wk * s[2];
                        }
                        b
                    }
                };
                out.bary[i] = b.map(|x| x as f32);
            }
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
    const EYE: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    // Appends the (at most two, for a near-clipped quad) screen triangles of face `fi`.
    let face_tris = |fi: usize, f: &[u32; 3], out: &mut Vec<Tri>| {
        if f.iter().any(|&i| i as usize >= nv) {
            return;
        }
        let id = [f[0] as usize, f[1] as usize, f[2] as usize];
        let zs = id.map(|i| cam[i].z);
        if zs.iter().all(|&z| z > NEAR) {
            if let (Some(a), Some(b), Some(c)) = (screen[id[0]], screen[id[1]], screen[id[2]]) {
                let corners = [(a, zs[0]), (b, zs[1]), (c, zs[2])];
                if let Some(t) = make_tri(corners, None, instance, fi as u32, w, h) {
                    out.push(t);
                }
            }
            return;
        }
        if zs.iter().any(|z| !z.is_finite()) || zs.iter().all(|&z| z <= NEAR) {
            return;
        }
        // Sutherland–Hodgman against z = NEAR, carrying barycentrics of the original face.
        let mut poly: Vec<(Vector3<f64>, [f64; 3])> = Vec::with_capacity(4);
        for k in 0..3 {
            let (pa, pb) = (cam[id[k]], cam[id[(k + 1) % 3]]);
            let (ba, bb) = (EYE[k], EYE[(k + 1) % 3]);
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
                let corners = [(a, poly[0].0.z), (b, poly[j].0.z), (c, poly[j + 1].0.z)];
                let src = [poly[0].1, poly[j].1, poly[j + 1].1];
                if let Some(t) = make_tri(corners, Some(src), instance, fi as u32, w, h) {
                    out.push(t);
                }
            }
        }
    };
    const CHUNK: usize = 2048;
    mesh.faces
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, fs)| {
            let mut v = Vec::new();
            for (k, f) in fs.iter().enumerate() {
                face_tris(c * CHUNK + k, f, &mut v);
            }
            v
        })
        .collect()
}

/// `ceil(x)` for `|x| < 2⁵²` without a libm call (baseline x86-64 has no `roundsd`).
#[inline(always)]
fn ceil_small(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x { t + 1.0 } else { t }
}

/// `floor(x)` for `|x| < 2⁵²`.
#[inline(always)]
fn floor_small(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// A screen triangle from `(pixel position, z)` corners and, for near-clipped pieces, the
/// barycentrics of each corner in the original face; `None` when it is degenerate or misses
/// every pixel centre of the image.
fn make_tri(
    c: [([f64; 2], f64); 3],
    src: Option<[[f64; 3]; 3]>,
    instance: u32,
    face: u32,
    w: u32,
    h: u32,
) -> Option<Tri> {
    let p = [c[0].0, c[1].0, c[2].0];
    let lo = |k: usize| p[0][k].min(p[1][k]).min(p[2][k]);
    let hi = |k: usize| p[0][k].max(p[1][k]).max(p[2][k]);
    // Bounds first (cheap, and most small triangles miss every pixel centre). Clamping before
    // rounding keeps the integer conversions in range; NaN fails the `>` tests below.
    let (wf, hf) = (f64::from(w) - 1.0, f64::from(h) - 1.0);
    let (u0, u1) = (ceil_small(lo(0).max(-1.0)).max(0.0), floor_small(hi(0).min(wf + 1.0)).min(wf));
    let (v0, v1) = (ceil_small(lo(1).max(-1.0)).max(0.0), floor_small(hi(1).min(hf + 1.0)).min(hf));
    if !(u0 <= u1 && v0 <= v1) || p.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let area = edge(p[0], p[1], p[2]);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    // Edge k runs from corner k+1 to corner k+2 (the barycentric order of `fill`).
    let canon = |a: [f64; 2], b: [f64; 2]| {
        if (a[0], a[1]) <= (b[0], b[1]) {
            (a, [b[0] - a[0], b[1] - a[1]])
        } else {
            (b, [-(a[0] - b[0]), -(a[1] - b[1])])
        }
    };
    let e = [canon(p[1], p[2]), canon(p[2], p[0]), canon(p[0], p[1])];
    Some(Tri {
        o: e.map(|x| x.0),
        d: e.map(|x| x.1),
        inv_z: [1.0 / c[0].1, 1.0 / c[1].1, 1.0 / c[2].1],
        src: src.map(Box::new),
        inv_area: 1.0 / area,
        instance,
        face,
        u0: u0 as u32,
        u1: u1 as u32,
        v0: v0 as u32,
        v1: v1 as u32,
    })
}
