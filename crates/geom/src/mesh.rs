//! Triangle meshes (f32 storage, metres): normals, areas, bounds, validation and seeded
//! area-weighted surface sampling.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{GeomError, Result};
use crate::transform::Rigid;

/// A triangle mesh or, with no faces, a point cloud.
///
/// Invariants: every face index is `< vertices.len()`; `colors`, when present, has one entry
/// per vertex. Coordinates are metres in whatever frame the owner documents.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, metres.
    pub vertices: Vec<[f32; 3]>,
    /// Triangles as counter-clockwise (outward normal by right-hand rule) vertex index triples.
    pub faces: Vec<[u32; 3]>,
    /// Optional per-vertex RGB colours.
    pub colors: Option<Vec<[u8; 3]>>,
}

/// Points sampled on a mesh surface by [`TriMesh::sample_surface`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceSamples {
    /// Sample positions, metres (`Σ barys[i][j] · vertex(faces[i])[j]`).
    pub points: Vec<[f32; 3]>,
    /// Index of the face each sample lies on.
    pub faces: Vec<u32>,
    /// Barycentric coordinates of each sample in its face (non-negative, summing to 1).
    pub barys: Vec<[f32; 3]>,
}

type V3 = [f64; 3];

fn up(p: &[f32; 3]) -> V3 {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}
fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

impl TriMesh {
    /// A mesh from vertices (metres) and triangles, without colours. Does not validate: call
    /// [`TriMesh::validate`] on data from outside.
    pub fn new(vertices: Vec<[f32; 3]>, faces: Vec<[u32; 3]>) -> TriMesh {
        TriMesh { vertices, faces, colors: None }
    }

    /// A point cloud (no faces).
    pub fn point_cloud(vertices: Vec<[f32; 3]>, colors: Option<Vec<[u8; 3]>>) -> TriMesh {
        TriMesh { vertices, faces: Vec::new(), colors }
    }

    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of faces.
    pub fn num_faces(&self) -> usize {
        self.faces.len()
    }

    /// Twice-area vector `(b − a) × (c − a)` of face `f` in f64 (assumes valid indices).
    fn face_cross(&self, f: &[u32; 3]) -> V3 {
        let a = up(&self.vertices[f[0] as usize]);
        let b = up(&self.vertices[f[1] as usize]);
        let c = up(&self.vertices[f[2] as usize]);
        cross(sub(b, a), sub(c, a))
    }

    /// Unit normal per face (right-hand rule over the vertex order); `[0, 0, 0]` for a degenerate face.
    /// Panics on out-of-range indices: validate external data first.
    pub fn face_normals(&self) -> Vec<[f32; 3]> {
        self.faces
            .iter()
            .map(|f| {
                let n = self.face_cross(f);
                let l = norm(n);
                if l > 0.0 {
                    [(n[0] / l) as f32, (n[1] / l) as f32, (n[2] / l) as f32]
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    }

    /// Unit normal per vertex: the area-weighted mean of the adjacent face normals;
    /// `[0, 0, 0]` for a vertex without (non-degenerate) faces.
    pub fn vertex_normals(&self) -> Vec<[f32; 3]> {
        let mut acc = vec![[0.0f64; 3]; self.vertices.len()];
        for f in &self.faces {
            let n = self.face_cross(f);
            for &i in f {
                for k in 0..3 {
                    acc[i as usize][k] += n[k];
                }
            }
        }
        acc.into_iter()
            .map(|n| {
                let l = norm(n);
                if l > 0.0 {
                    [(n[0] / l) as f32, (n[1] / l) as f32, (n[2] / l) as f32]
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    }

    /// Area of each face, square metres.
    pub fn face_areas(&self) -> Vec<f32> {
        self.faces.iter().map(|f| (0.5 * norm(self.face_cross(f))) as f32).collect()
    }

    /// Total surface area, square metres (summed in f64).
    pub fn area(&self) -> f64 {
        self.faces.iter().map(|f| 0.5 * norm(self.face_cross(f))).sum()
    }

    /// Axis-aligned bounding box `(min, max)`, metres. For an empty mesh `min = +∞`, `max = −∞`.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in &self.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    /// Mean of the vertices, metres (`[0, 0, 0]` for an empty mesh).
    pub fn centroid(&self) -> [f64; 3] {
        let n = self.vertices.len().max(1) as f64;
        let mut c = [0.0; 3];
        for v in &self.vertices {
            for k in 0..3 {
                c[k] += v[k] as f64 / n;
            }
        }
        c
    }

    /// Checks the invariants on data from outside: every coordinate finite (an error names the
    /// first bad vertex), every face index in range (names the face), `colors` of matching length.
    /// Degenerate triangles are allowed (see [`TriMesh::degenerate_faces`]).
    pub fn validate(&self) -> Result<()> {
        self.validate_named(std::path::Path::new("<memory>"))
    }

    /// [`TriMesh::validate`] with the file name to put into errors.
    pub fn validate_named(&self, name: &std::path::Path) -> Result<()> {
        if let Some(i) = self.vertices.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return Err(GeomError::field(
                name,
                format!("vertex {i}"),
                format!("non-finite coordinate {:?}", self.vertices[i]),
            ));
        }
        let n = self.vertices.len();
        if let Some(i) = self.faces.iter().position(|f| f.iter().any(|&k| k as usize >= n)) {
            return Err(GeomError::field(
                name,
                format!("face {i}"),
                format!("vertex index out of range in {:?} (mesh has {n} vertices)", self.faces[i]),
            ));
        }
        if let Some(c) = &self.colors
            && c.len() != n
        {
            return Err(GeomError::field(
                name,
                "colors",
                format!("{} colours for {n} vertices", c.len()),
            ));
        }
        Ok(())
    }

    /// Indices of faces with (numerically) zero area: repeated vertex indices or collinear
    /// corners (`|cross| ≤ 1e-12 ·` longest edge², i.e. relative to the face's size).
    pub fn degenerate_faces(&self) -> Vec<usize> {
        self.faces
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
                    return true;
                }
                let [a, b, c] = f.map(|i| up(&self.vertices[i as usize]));
                let e = [sub(b, a), sub(c, b), sub(a, c)].map(|e| norm(e).powi(2));
                let longest = e[0].max(e[1]).max(e[2]);
                norm(cross(sub(b, a), sub(c, a))) <= 1e-12 * longest
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// `n` points uniformly distributed over the surface (faces picked with probability
    /// proportional to area, then uniform barycentrics by the square-root method), from a
    /// ChaCha8 stream seeded with `seed`: the same mesh and seed give the same samples.
    /// A mesh with zero total area (no faces or all degenerate) yields no samples.
    pub fn sample_surface(&self, n: usize, seed: u64) -> SurfaceSamples {
        let mut cdf = Vec::with_capacity(self.faces.len());
        let mut total = 0.0f64;
        for f in &self.faces {
            total += 0.5 * norm(self.face_cross(f));
            cdf.push(total);
        }
        if !(total > 0.0 && total.is_finite()) {
            return SurfaceSamples::default();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = SurfaceSamples {
            points: Vec::with_capacity(n),
            faces: Vec::with_capacity(n),
            barys: Vec::with_capacity(n),
        };
        for _ in 0..n {
            let x = rng.random::<f64>() * total;
            // First face whose cumulative area exceeds x (zero-area faces are never chosen).
            let fi = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
            let (r1, r2): (f64, f64) = (rng.random(), rng.random());
            let s = r1.sqrt();
            let b = [1.0 - s, s * (1.0 - r2), s * r2];
            let f = self.faces[fi];
            let [a, bb, c] = f.map(|i| up(&self.vertices[i as usize]));
            let p: [f32; 3] =
                std::array::from_fn(|k| (b[0] * a[k] + b[1] * bb[k] + b[2] * c[k]) as f32);
            out.points.push(p);
            out.faces.push(fi as u32);
            out.barys.push(b.map(|x| x as f32));
        }
        out
    }

    /// A copy with every vertex transformed by `t` (computed in f64).
    pub fn transformed(&self, t: &Rigid) -> TriMesh {
        TriMesh {
            vertices: self.vertices.iter().map(|v| t.apply_f32(v)).collect(),
            faces: self.faces.clone(),
            colors: self.colors.clone(),
        }
    }
}
