//! Procedural mesh primitives: subdivided boxes and surfaces of revolution (cylinders, cups,
//! tubes, spheres, tori), each a closed, consistently outward-oriented triangle surface.
//!
//! Every primitive is built in its own local frame, then placed with a rotation and a
//! translation into a [`PartBuilder`] that records one part id per face. Vertex order is a pure
//! function of the inputs (no hashing of floats), so meshes are bit-identical across runs.

use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

/// A closed surface in its local frame (metres).
#[derive(Debug, Clone, Default)]
pub struct Surface {
    /// Vertices, metres.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles, outward-oriented.
    pub faces: Vec<[u32; 3]>,
}

impl Surface {
    /// Signed volume (m³) by the divergence theorem; positive when faces point outward.
    pub fn signed_volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| {
                let a = Vector3::from(self.vertices[f[0] as usize]);
                let b = Vector3::from(self.vertices[f[1] as usize]);
                let c = Vector3::from(self.vertices[f[2] as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Flips the faces if the surface is inside-out, so normals always point outward.
    fn orient_outward(mut self) -> Self {
        if self.signed_volume() < 0.0 {
            for f in &mut self.faces {
                f.swap(1, 2);
            }
        }
        self
    }
}

/// An axis-aligned box `[-sx/2, sx/2] × [-sy/2, sy/2] × [-sz/2, sz/2]` whose faces are grids of
/// cells no longer than `edge` (metres). Shared edges are welded through integer lattice keys.
pub fn cuboid(size: [f64; 3], edge: f64) -> Surface {
    let n: [usize; 3] = [0, 1, 2].map(|a| ((size[a] / edge).ceil() as usize).clamp(1, 200));
    let mut index: HashMap<[usize; 3], u32> = HashMap::new();
    let mut s = Surface::default();
    let mut vid = |key: [usize; 3], s: &mut Surface| -> u32 {
        *index.entry(key).or_insert_with(|| {
            let p = [0, 1, 2].map(|a| size[a] * (key[a] as f64 / n[a] as f64 - 0.5));
            s.vertices.push(p);
            (s.vertices.len() - 1) as u32
        })
    };
    // For each axis `a` and side, a grid over the two other axes (u, v).
    for a in 0..3 {
        let (u, v) = ((a + 1) % 3, (a + 2) % 3);
        for side in [0usize, 1] {
            for i in 0..n[u] {
                for j in 0..n[v] {
                    let key = |di: usize, dj: usize| {
                        let mut k = [0usize; 3];
                        k[a] = side * n[a];
                        k[u] = i + di;
                        k[v] = j + dj;
                        k
                    };
                    let q = [key(0, 0), key(1, 0), key(1, 1), key(0, 1)];
                    let ids = q.map(|k| vid(k, &mut s));
                    // (u, v, a) is right-handed: u × v = a, so CCW in (u, v) points along +a.
                    if side == 1 {
                        s.faces.push([ids[0], ids[1], ids[2]]);
                        s.faces.push([ids[0], ids[2], ids[3]]);
                    } else {
                        s.faces.push([ids[0], ids[2], ids[1]]);
                        s.faces.push([ids[0], ids[3], ids[2]]);
                    }
                }
            }
        }
    }
    s
}

/// Resamples a polyline so that no piece is longer than `edge`; `closed` adds the last→first piece.
fn resample(profile: &[[f64; 2]], edge: f64, closed: bool) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let m = profile.len();
    let pieces = if closed { m } else { m - 1 };
    for i in 0..pieces {
        let a = profile[i];
        let b = profile[(i + 1) % m];
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let k = ((len / edge).ceil() as usize).clamp(1, 400);
        for s in 0..k {
            let t = s as f64 / k as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    if !closed {
        out.push(profile[m - 1]);
    }
    out
}

/// A surface of revolution about the local y axis from a profile of `(radius, y)` points.
///
/// An open profile must start and end on the axis (radius 0), which closes the surface with a
/// pole at each end (cylinders with caps, spheres, cups). A `closed` profile is a loop off the
/// axis (tori, tubes with thickness). Pieces are subdivided to at most `edge` metres; the number
/// of segments around the axis follows the largest radius (at least 8).
pub fn lathe(profile: &[[f64; 2]], edge: f64, closed: bool) -> Surface {
    let pts = resample(profile, edge, closed);
    let r_max = pts.iter().map(|p| p[0]).fold(0.0, f64::max);
    let segs = ((2.0 * std::f64::consts::PI * r_max / edge).ceil() as usize).clamp(8, 400);
    let mut s = Surface::default();
    // Ring start index per profile point; poles are single vertices.
    let mut rings: Vec<(u32, bool)> = Vec::with_capacity(pts.len());
    for p in &pts {
        let start = s.vertices.len() as u32;
        if p[0] <= 1e-12 {
            s.vertices.push([0.0, p[1], 0.0]);
            rings.push((start, true));
        } else {
            for k in 0..segs {
                let th = 2.0 * std::f64::consts::PI * k as f64 / segs as f64;
                s.vertices.push([p[0] * th.cos(), p[1], p[0] * th.sin()]);
            }
            rings.push((start, false));
        }
    }
    let n = pts.len();
    let links = if closed { n } else { n - 1 };
    for i in 0..links {
        let (a, pa) = rings[i];
        let (b, pb) = rings[(i + 1) % n];
        for k in 0..segs as u32 {
            let k1 = (k + 1) % segs as u32;
            match (pa, pb) {
                (true, true) => {}
                (true, false) => s.faces.push([a, b + k1, b + k]),
                (false, true) => s.faces.push([a + k, a + k1, b]),
                (false, false) => {
                    s.faces.push([a + k, a + k1, b + k1]);
                    s.faces.push([a + k, b + k1, b + k]);
                }
            }
        }
    }
    s.orient_outward()
}

/// A closed cylinder of radius `r` along local y from `y = 0` to `y = h`, with flat caps.
pub fn cylinder(r: f64, h: f64, edge: f64) -> Surface {
    lathe(&[[0.0, 0.0], [r, 0.0], [r, h], [0.0, h]], edge, false)
}

/// A sphere of radius `r` centred at the origin.
pub fn sphere(r: f64, edge: f64) -> Surface {
    let k = ((std::f64::consts::PI * r / edge).ceil() as usize).clamp(6, 200);
    let prof: Vec<[f64; 2]> = (0..=k)
        .map(|i| {
            let a = std::f64::consts::PI * i as f64 / k as f64;
            [r * a.sin(), -r * a.cos()]
        })
        .collect();
    // The arc points are already spaced by about `edge`; resampling keeps them.
    let mut prof = prof;
    prof[0][0] = 0.0;
    prof[k][0] = 0.0;
    lathe(&prof, edge, false)
}

/// A torus around local y: ring radius `big` (centre to tube centre), tube radius `small`.
pub fn torus(big: f64, small: f64, edge: f64) -> Surface {
    let k = ((2.0 * std::f64::consts::PI * small / edge).ceil() as usize).clamp(6, 100);
    let prof: Vec<[f64; 2]> = (0..k)
        .map(|i| {
            let a = 2.0 * std::f64::consts::PI * i as f64 / k as f64;
            [big + small * a.cos(), small * a.sin()]
        })
        .collect();
    lathe(&prof, edge, true)
}

/// A tube (annular solid) along local y from `y = 0` to `y = h`, radii `r_in < r_out`, open core.
pub fn tube(r_in: f64, r_out: f64, h: f64, edge: f64) -> Surface {
    lathe(&[[r_in, 0.0], [r_out, 0.0], [r_out, h], [r_in, h]], edge, true)
}

/// An open-topped cup along local y: outer radius `r`, height `h`, wall and bottom thickness `t`.
pub fn cup(r: f64, h: f64, t: f64, edge: f64) -> Surface {
    lathe(&[[0.0, 0.0], [r, 0.0], [r, h], [r - t, h], [r - t, t], [0.0, t]], edge, false)
}

/// Rotation taking the local y axis onto `axis` (unit, any direction), by the shortest arc.
pub fn y_to(axis: [f64; 3]) -> Matrix3<f64> {
    let y = Vector3::y();
    let d = Vector3::from(axis).normalize();
    let c = y.dot(&d);
    if c > 1.0 - 1e-12 {
        return Matrix3::identity();
    }
    if c < -1.0 + 1e-12 {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    }
    let v = y.cross(&d);
    let vx = v.cross_matrix();
    Matrix3::identity() + vx + vx * vx * (1.0 / (1.0 + c))
}

/// Accumulates placed primitives into one mesh with a part id per face.
#[derive(Debug, Clone, Default)]
pub struct PartBuilder {
    /// Vertices, metres (object frame).
    pub vertices: Vec<[f64; 3]>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
    /// Part id of each face (index into the object's part names).
    pub parts: Vec<u8>,
    /// Face range `[start, end)` of each added component (each is a closed surface).
    pub components: Vec<(usize, usize)>,
}

impl PartBuilder {
    /// Adds `s` rotated by `r` then translated by `t` (metres), with part id `part`.
    pub fn add(&mut self, part: u8, s: Surface, r: Matrix3<f64>, t: [f64; 3]) -> &mut Self {
        let base = self.vertices.len() as u32;
        let t = Vector3::from(t);
        for v in &s.vertices {
            let p = r * Vector3::from(*v) + t;
            self.vertices.push([p.x, p.y, p.z]);
        }
        let start = self.faces.len();
        for f in &s.faces {
            self.faces.push([f[0] + base, f[1] + base, f[2] + base]);
            self.parts.push(part);
        }
        self.components.push((start, self.faces.len()));
        self
    }

    /// Adds an axis-aligned box of `size` centred at `c`.
    pub fn cuboid(&mut self, part: u8, size: [f64; 3], c: [f64; 3], edge: f64) -> &mut Self {
        self.add(part, cuboid(size, edge), Matrix3::identity(), c)
    }

    /// Adds a cylinder of radius `r` from point `a` to point `b`.
    pub fn rod(&mut self, part: u8, r: f64, a: [f64; 3], b: [f64; 3], edge: f64) -> &mut Self {
        let d = Vector3::from(b) - Vector3::from(a);
        let h = d.norm();
        self.add(part, cylinder(r, h, edge), y_to([d.x, d.y, d.z]), a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every undirected edge is used by exactly two faces, in opposite directions.
    pub(crate) fn is_closed(faces: &[[u32; 3]]) -> bool {
        let mut count: HashMap<(u32, u32), i32> = HashMap::new();
        for f in faces {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                *count.entry((a, b)).or_default() += 1;
                if count[&(a, b)] > 1 {
                    return false;
                }
            }
        }
        count.keys().all(|&(a, b)| count.contains_key(&(b, a)))
    }

    #[test]
    fn primitives_are_closed_with_right_volume() {
        let pi = std::f64::consts::PI;
        let cases: Vec<(&str, Surface, f64, f64)> = vec![
            ("box", cuboid([0.3, 0.2, 0.1], 0.03), 0.006, 1e-9),
            ("cylinder", cylinder(0.1, 0.5, 0.01), pi * 0.01 * 0.5, 0.01),
            ("sphere", sphere(0.12, 0.01), 4.0 / 3.0 * pi * 0.12f64.powi(3), 0.01),
            ("torus", torus(0.2, 0.02, 0.005), 2.0 * pi * pi * 0.2 * 0.0004, 0.01),
            ("tube", tube(0.02, 0.075, 0.6, 0.01), pi * (0.075f64.powi(2) - 0.0004) * 0.6, 0.01),
            (
                "cup",
                cup(0.14, 0.35, 0.006, 0.01),
                pi * 0.0196 * 0.35 - pi * 0.134f64.powi(2) * 0.344,
                0.01,
            ),
        ];
        for (name, s, vol, tol) in cases {
            assert!(is_closed(&s.faces), "{name} not closed");
            let v = s.signed_volume();
            assert!((v - vol).abs() / vol < tol, "{name}: volume {v} vs {vol}");
        }
    }

    #[test]
    fn rod_spans_its_endpoints() {
        let mut b = PartBuilder::default();
        b.rod(3, 0.01, [0.1, 0.2, 0.3], [0.1, -0.3, 0.3], 0.01);
        let ys: Vec<f64> = b.vertices.iter().map(|v| v[1]).collect();
        let (lo, hi) = ys.iter().fold((f64::MAX, f64::MIN), |a, &y| (a.0.min(y), a.1.max(y)));
        assert!((lo + 0.3).abs() < 1e-12 && (hi - 0.2).abs() < 1e-12);
        assert!(b.parts.iter().all(|&p| p == 3));
        assert!(is_closed(&b.faces));
    }

    #[test]
    fn y_to_maps_y_onto_axis() {
        for axis in [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.3, 0.4, -0.5], [0.0, 1.0, 0.0]] {
            let r = y_to(axis);
            let d = Vector3::from(axis).normalize();
            assert!((r * Vector3::y() - d).norm() < 1e-12);
            assert!((r.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
