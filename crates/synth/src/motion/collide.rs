//! Body–object geometry in the object's template frame, built once per sequence: the signed
//! distance of body vertices to the object (penetration), surface probes for contact points,
//! and the height field of the sitting surface.

use crate::error::{Result, SynthError};
use behave_geom::spatial::MeshIndex;
use behave_geom::{Rigid, TriMesh};
use nalgebra::Vector3;

/// The object's simplified mesh indexed in its template frame.
pub struct Collider {
    index: MeshIndex,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
}

/// The deepest body vertex inside the object.
#[derive(Debug, Clone, Copy)]
pub struct Deepest {
    /// Signed distance, metres (negative inside).
    pub depth: f64,
    /// Direction (frame of the query) that moves the object out of the vertex, unit.
    pub out: Vector3<f64>,
}

impl Collider {
    /// Indexes `mesh` (template frame).
    pub fn new(mesh: &TriMesh) -> Result<Collider> {
        let index =
            MeshIndex::new(mesh).map_err(|e| SynthError::Other(format!("object index: {e}")))?;
        let (lo, hi) = mesh.bounds();
        let v = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        Ok(Collider { index, lo: v(lo), hi: v(hi) })
    }

    /// The body vertex (`verts`, in the frame `object` maps the template into) deepest inside
    /// the object, if any lies closer than `margin` metres to its surface or inside it.
    pub fn deepest(&self, object: &Rigid, verts: &[[f64; 3]], margin: f64) -> Option<Deepest> {
        let inv = object.inverse();
        let m = margin + 1e-3;
        let (lo, hi) = (self.lo.add_scalar(-m), self.hi.add_scalar(m));
        let mut best: Option<(f32, Vector3<f64>)> = None;
        for v in verts {
            let q = inv.apply(&Vector3::from(*v));
            if (0..3).any(|k| q[k] < lo[k] || q[k] > hi[k]) {
                continue;
            }
            let p = [q.x as f32, q.y as f32, q.z as f32];
            let (cp, d) = self.index.closest_signed(p);
            if (d as f64) < margin && best.is_none_or(|b| d < b.0) {
                // Moving the object along `dir` moves its surface away from the vertex: from the
                // surface toward the vertex when inside, from the vertex toward it when outside.
                let to_surface = Vector3::new(
                    (cp.point[0] - p[0]) as f64,
                    (cp.point[1] - p[1]) as f64,
                    (cp.point[2] - p[2]) as f64,
                );
                let dir = if d < 0.0 { -to_surface } else { to_surface };
                best = Some((d, dir));
            }
        }
        best.map(|(d, dir)| {
            let n = dir.norm();
            let out = if n > 1e-9 { object.r * (dir / n) } else { object.r * Vector3::z() };
            Deepest { depth: d as f64, out }
        })
    }

    /// Signed distance (metres, negative inside) of `p` to the object at `object` (both in the
    /// same frame) and its gradient there (unit).
    pub fn sd_grad(&self, object: &Rigid, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        let q = object.r.transpose() * (p - object.t);
        let (cp, d) = self.index.closest_signed([q.x as f32, q.y as f32, q.z as f32]);
        let v = q - Vector3::new(cp.point[0] as f64, cp.point[1] as f64, cp.point[2] as f64);
        let n = v.norm();
        let g = if n > 1e-9 { v / n * (d as f64).signum() } else { Vector3::zeros() };
        (d as f64, object.r * g)
    }

    /// The surface point nearest to `probe` (template frame) and the unit direction from it to
    /// the probe (the outward normal there when the probe is outside).
    pub fn probe(&self, probe: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let p = [probe.x as f32, probe.y as f32, probe.z as f32];
        let cp = self.index.closest(p).point;
        let c = Vector3::new(cp[0] as f64, cp[1] as f64, cp[2] as f64);
        let d = probe - c;
        (c, if d.norm() > 1e-9 { d.normalize() } else { -Vector3::y() })
    }
}

/// Grid cell of the support height field, metres.
const CELL: f64 = 0.02;
/// Largest slope of the support field: heights fall off at most this fast away from the seat,
/// so a thigh sliding over the seat's edge is lifted gradually (no jump).
const SLOPE: f64 = 1.5;

/// Heights of the object's sitting surface over its template's x–z plane (template frame; the
/// object stands upright on the floor while it supports the body, so heights are the same in `L`).
pub struct Support {
    x0: f64,
    z0: f64,
    n: usize,
    h: Vec<f64>,
}

impl Support {
    /// Samples the faces of `mesh` between `seat_h − 0.12` and `seat_h + 0.01` metres height
    /// (only the sitting surface supports: not the backrest above it, nor the legs below it),
    /// then limits the slope to [`SLOPE`].
    pub fn new(mesh: &TriMesh, seat_h: f64) -> Support {
        let (lo, hi) = mesh.bounds();
        let margin = 0.3;
        let x0 = lo[0] as f64 - margin;
        let z0 = lo[2] as f64 - margin;
        let span = (hi[0] - lo[0]).max(hi[2] - lo[2]) as f64 + 2.0 * margin;
        let n = (span / CELL).ceil() as usize + 1;
        let mut s = Support { x0, z0, n, h: vec![0.0; n * n] };
        for f in &mesh.faces {
            let [a, b, c] = f.map(|i| {
                let v = mesh.vertices[i as usize];
                Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
            });
            let len = (b - a).norm().max((c - a).norm()).max((c - b).norm());
            let k = ((len / (CELL * 0.5)).ceil() as usize).clamp(1, 200);
            for i in 0..=k {
                for jj in 0..=(k - i) {
                    let p = a + (b - a) * (i as f64 / k as f64) + (c - a) * (jj as f64 / k as f64);
                    let hgt = -p.y;
                    if hgt > seat_h + 0.01 || hgt < seat_h - 0.12 {
                        continue;
                    }
                    if let Some(idx) = s.cell(p.x, p.z) {
                        s.h[idx] = s.h[idx].max(hgt);
                    }
                }
            }
        }
        // Slope limit: two chamfer passes (8 neighbours) of h(c) = max(h(c), h(c') − SLOPE |c − c'|).
        let (d1, d2) = (SLOPE * CELL, SLOPE * CELL * std::f64::consts::SQRT_2);
        let nn = n as i64;
        for pass in 0..2 {
            for step in 0..n * n {
                let idx = if pass == 0 { step } else { n * n - 1 - step };
                let (x, z) = ((idx % n) as i64, (idx / n) as i64);
                let sg = if pass == 0 { -1 } else { 1 };
                for (dx, dz, d) in [(sg, 0, d1), (0, sg, d1), (sg, sg, d2), (-sg, sg, d2)] {
                    let (xx, zz) = (x + dx, z + dz);
                    if xx >= 0 && zz >= 0 && xx < nn && zz < nn {
                        let v = s.h[(zz * nn + xx) as usize] - d;
                        if v > s.h[idx] {
                            s.h[idx] = v;
                        }
                    }
                }
            }
        }
        s
    }

    fn cell(&self, x: f64, z: f64) -> Option<usize> {
        let i = ((x - self.x0) / CELL).floor();
        let k = ((z - self.z0) / CELL).floor();
        (i >= 0.0 && k >= 0.0 && (i as usize) < self.n && (k as usize) < self.n)
            .then(|| k as usize * self.n + i as usize)
    }

    /// Support height at template `(x, z)` (bilinear between cell centres), metres.
    pub fn at(&self, x: f64, z: f64) -> f64 {
        let fx = (x - self.x0) / CELL - 0.5;
        let fz = (z - self.z0) / CELL - 0.5;
        let (ix, iz) = (fx.floor(), fz.floor());
        let (ax, az) = (fx - ix, fz - iz);
        let g = |i: f64, k: f64| {
            if i < 0.0 || k < 0.0 || i as usize >= self.n || k as usize >= self.n {
                0.0
            } else {
                self.h[k as usize * self.n + i as usize]
            }
        };
        let top = g(ix, iz) * (1.0 - ax) + g(ix + 1.0, iz) * ax;
        let bot = g(ix, iz + 1.0) * (1.0 - ax) + g(ix + 1.0, iz + 1.0) * ax;
        top * (1.0 - az) + bot * az
    }
}
