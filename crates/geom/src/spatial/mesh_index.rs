//! Closest point on a triangle mesh through parry3d's BVH, with refit and an inside/outside sign.

use parry3d::math::Vector;
use parry3d::partitioning::BvhNode;
use parry3d::shape::TriMesh as ParryMesh;
use rayon::prelude::*;
use std::collections::HashMap;

use super::triangle::{Feature, closest_on_triangle};
use crate::error::{GeomError, Result};
use crate::mesh::TriMesh;

/// The closest surface point of a mesh to a query point.
///
/// `point = bary[0] * v0 + bary[1] * v1 + bary[2] * v2` where `v0, v1, v2` are the vertices of
/// `faces[face]` in their stored order. A query that is not finite gives [`ClosestPoint::INVALID`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosestPoint {
    /// The closest point on the surface, metres (same frame as the mesh).
    pub point: [f32; 3],
    /// Euclidean distance from the query to `point`, metres (unsigned).
    pub distance: f32,
    /// Index of the face `point` lies on.
    pub face: u32,
    /// Barycentric coordinates of `point` in that face (non-negative, sum 1).
    pub bary: [f32; 3],
}

impl ClosestPoint {
    /// The answer to a query with NaN or infinite coordinates: NaN point and distance, `face = u32::MAX`.
    pub const INVALID: ClosestPoint = ClosestPoint {
        point: [f32::NAN; 3],
        distance: f32::NAN,
        face: u32::MAX,
        bary: [f32::NAN; 3],
    };

    /// False for [`ClosestPoint::INVALID`] (a non-finite query).
    pub fn is_valid(&self) -> bool {
        self.face != u32::MAX
    }
}

/// A BVH over a triangle mesh for exact closest-point queries.
///
/// Built once per topology; when only the vertices move (a posed body, a tracked object) call
/// [`MeshIndex::refit`], which refits the bounding boxes in place instead of rebuilding the tree.
///
/// Inside/outside ([`MeshIndex::signed_distance`], [`MeshIndex::contains`]) uses the sign of the
/// angle-weighted pseudo-normal at the closest feature (Bærentzen & Aanæs 2005): the face normal
/// when the closest point is inside a face, the sum of the adjacent face normals on an edge, and
/// the angle-weighted sum of the incident face normals at a vertex. The sign is exact for closed,
/// consistently oriented (outward counter-clockwise) meshes; see [`MeshIndex::is_closed`]. For meshes
/// with holes [`MeshIndex::winding_number`] is the robust (but O(faces)) alternative.
pub struct MeshIndex {
    mesh: ParryMesh,
    /// Per face, an id for each edge in the order of `Feature::Edge` (AB, BC, AC).
    face_edges: Vec<[u32; 3]>,
    /// Number of distinct edges.
    n_edges: usize,
    /// True when every edge is shared by exactly two faces.
    closed: bool,
    vertex_normals: Vec<Vector>,
    edge_normals: Vec<Vector>,
    /// Corner positions per face, contiguous for cache-friendly leaf tests.
    tris: Vec<[Vector; 3]>,
}

/// Checks that every vertex is finite and every face index is in range.
fn check_mesh(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Result<()> {
    if faces.is_empty() {
        return Err(GeomError::Invalid("MeshIndex: the mesh has no faces".into()));
    }
    if let Some(i) = vertices.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        return Err(GeomError::Invalid(format!("MeshIndex: vertex {i} is not finite")));
    }
    let n = vertices.len() as u64;
    if let Some(f) = faces.iter().position(|f| f.iter().any(|&i| u64::from(i) >= n)) {
        return Err(GeomError::Invalid(format!(
            "MeshIndex: face {f} indexes past the {n} vertices: {:?}",
            faces[f]
        )));
    }
    Ok(())
}

fn to_vec(p: [f32; 3]) -> Vector {
    Vector::new(p[0], p[1], p[2])
}

impl MeshIndex {
    /// Builds the BVH over `mesh`. Errors on a mesh without faces, with non-finite vertices or
    /// with out-of-range face indices. Degenerate (zero-area) faces are allowed.
    pub fn new(mesh: &TriMesh) -> Result<MeshIndex> {
        check_mesh(&mesh.vertices, &mesh.faces)?;
        let verts: Vec<Vector> = mesh.vertices.iter().map(|&v| to_vec(v)).collect();
        let pm = ParryMesh::new(verts, mesh.faces.clone()).map_err(|e| {
            GeomError::Invalid(format!("MeshIndex: parry3d rejected the mesh: {e:?}"))
        })?;
        // Edge ids per triangle in the order of `Feature::Edge`: AB, BC, AC.
        let mut ids: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.faces.len() * 2);
        let mut uses: Vec<u32> = Vec::new();
        let mut face_edges = Vec::with_capacity(mesh.faces.len());
        for f in &mesh.faces {
            let mut e3 = [0u32; 3];
            for (k, (a, b)) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])].into_iter().enumerate() {
                let key = (a.min(b), a.max(b));
                let next = ids.len() as u32;
                let id = *ids.entry(key).or_insert(next);
                if id as usize == uses.len() {
                    uses.push(0);
                }
                uses[id as usize] += 1;
                e3[k] = id;
            }
            face_edges.push(e3);
        }
        let closed = uses.iter().all(|&u| u == 2);
        let mut index = MeshIndex {
            mesh: pm,
            face_edges,
            n_edges: uses.len(),
            closed,
            vertex_normals: Vec::new(),
            tris: Vec::new(),
            edge_normals: Vec::new(),
        };
        index.compute_pseudo_normals();
        Ok(index)
    }

    /// Moves the vertices (same count, same faces) and refits the BVH in place; the pseudo-normals
    /// are recomputed. Errors (and leaves the index unchanged) on a wrong count or non-finite vertices.
    pub fn refit(&mut self, vertices: &[[f32; 3]]) -> Result<()> {
        let n = self.mesh.vertices().len();
        if vertices.len() != n {
            return Err(GeomError::Invalid(format!(
                "MeshIndex::refit: {} vertices given, the mesh has {n}",
                vertices.len()
            )));
        }
        if let Some(i) = vertices.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
            return Err(GeomError::Invalid(format!("MeshIndex::refit: vertex {i} is not finite")));
        }
        self.mesh.update_vertices(|vs| {
            for (d, s) in vs.iter_mut().zip(vertices) {
                *d = to_vec(*s);
            }
        });
        self.compute_pseudo_normals();
        Ok(())
    }

    fn compute_pseudo_normals(&mut self) {
        let verts = self.mesh.vertices();
        self.tris = self
            .mesh
            .indices()
            .iter()
            .map(|f| [verts[f[0] as usize], verts[f[1] as usize], verts[f[2] as usize]])
            .collect();
        let mut vn = vec![Vector::ZERO; verts.len()];
        let mut en = vec![Vector::ZERO; self.n_edges];
        for (f, e3) in self.mesh.indices().iter().zip(&self.face_edges) {
            let p = [verts[f[0] as usize], verts[f[1] as usize], verts[f[2] as usize]];
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            for k in 0..3 {
                let a = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
                let b = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
                let angle = a.dot(b).clamp(-1.0, 1.0).acos();
                vn[f[k] as usize] += n * angle;
                en[e3[k] as usize] += n;
            }
        }
        self.vertex_normals = vn;
        self.edge_normals = en;
    }

    /// Number of faces.
    pub fn num_faces(&self) -> usize {
        self.mesh.indices().len()
    }

    /// True when every edge is shared by exactly two faces (closed 2-manifold edges), which
    /// [`MeshIndex::signed_distance`] and [`MeshIndex::contains`] need to be meaningful.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Closest point and feature of `p`, searching only closer than `sqrt(max_d2)`; `None` when
    /// `p` is not finite or nothing is that close.
    fn project(&self, p: [f32; 3], max_d2: f32) -> Option<(ClosestPoint, Feature)> {
        if p.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let q = to_vec(p);
        let tris = &self.tris;
        let (face, (d2, (bary, feature))) = self.mesh.bvh().find_best(
            max_d2,
            |node: &BvhNode, _| {
                (node.mins() - q).max(q - node.maxs()).max(Vector::ZERO).length_squared()
            },
            |f, _| {
                let [a, b, c] = tris[f as usize];
                let (d2, bary, feature) = closest_on_triangle(q, a, b, c);
                Some((d2, (bary, feature)))
            },
        )?;
        let [a, b, c] = tris[face as usize];
        let pt = a * bary[0] + b * bary[1] + c * bary[2];
        Some((ClosestPoint { point: pt.to_array(), distance: d2.sqrt(), face, bary }, feature))
    }

    /// Squared distance from `p` to face `f` (an upper bound that warm-starts the next search).
    fn face_d2(&self, p: [f32; 3], f: u32) -> f32 {
        let [a, b, c] = self.tris[f as usize];
        closest_on_triangle(to_vec(p), a, b, c).0
    }

    /// The closest surface point to `p` (metres). [`ClosestPoint::INVALID`] if `p` is not finite.
    pub fn closest(&self, p: [f32; 3]) -> ClosestPoint {
        self.project(p, f32::INFINITY).map_or(ClosestPoint::INVALID, |(c, _)| c)
    }

    /// [`MeshIndex::closest`] for many queries, in parallel (rayon), in input order.
    ///
    /// Queries are processed in Morton (Z-curve) order so consecutive queries are close; each
    /// search starts with the distance to the previous answer's face as an upper bound, which
    /// prunes most of the tree. The answers equal those of [`MeshIndex::closest`] (up to ties).
    pub fn closest_many(&self, points: &[[f32; 3]]) -> Vec<ClosestPoint> {
        let order = morton_order(points);
        let mut out = vec![ClosestPoint::INVALID; points.len()];
        let chunks: Vec<Vec<(u32, ClosestPoint)>> = order
            .par_chunks(256)
            .map(|chunk| {
                let mut prev: Option<u32> = None;
                chunk
                    .iter()
                    .map(|&i| {
                        let p = points[i as usize];
                        let bound = prev.map_or(f32::INFINITY, |f| {
                            let d2 = self.face_d2(p, f);
                            // Strictly above the previous face's distance, so it is still found.
                            d2 * (1.0 + 1e-5) + 1e-12
                        });
                        let c = self
                            .project(p, bound)
                            .or_else(|| self.project(p, f32::INFINITY))
                            .map_or(ClosestPoint::INVALID, |(c, _)| c);
                        if c.is_valid() {
                            prev = Some(c.face);
                        }
                        (i, c)
                    })
                    .collect()
            })
            .collect();
        for (i, c) in chunks.into_iter().flatten() {
            out[i as usize] = c;
        }
        out
    }

    /// Closest point and signed distance: negative inside a closed mesh (pseudo-normal sign).
    pub fn closest_signed(&self, p: [f32; 3]) -> (ClosestPoint, f32) {
        let Some((cp, feature)) = self.project(p, f32::INFINITY) else {
            return (ClosestPoint::INVALID, f32::NAN);
        };
        let f = cp.face as usize;
        let idx = self.mesh.indices()[f];
        let normal = match feature {
            Feature::Vertex(i) => self.vertex_normals[idx[i as usize] as usize],
            Feature::Edge(i) => self.edge_normals[self.face_edges[f][i as usize] as usize],
            Feature::Face => {
                let v = self.mesh.vertices();
                let (a, b, c) = (v[idx[0] as usize], v[idx[1] as usize], v[idx[2] as usize]);
                (b - a).cross(c - a)
            }
        };
        let inside = (to_vec(p) - to_vec(cp.point)).dot(normal) < 0.0;
        (cp, if inside { -cp.distance } else { cp.distance })
    }

    /// Signed distance to the surface, metres: negative inside a closed mesh. NaN if `p` is not finite.
    pub fn signed_distance(&self, p: [f32; 3]) -> f32 {
        self.closest_signed(p).1
    }

    /// [`MeshIndex::signed_distance`] for many queries, in parallel.
    pub fn signed_distance_many(&self, points: &[[f32; 3]]) -> Vec<f32> {
        points.par_iter().with_min_len(256).map(|&p| self.signed_distance(p)).collect()
    }

    /// True when `p` is strictly inside the closed mesh (pseudo-normal sign; false for non-finite `p`).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        self.signed_distance(p) < 0.0
    }

    /// Generalised winding number of the surface around `p` (sum of signed solid angles / 4π,
    /// Van Oosterom & Strackee): ≈1 inside and ≈0 outside a closed outward-oriented mesh, and a
    /// graceful in-between value near holes. O(faces) per query: for checks, not inner loops.
    pub fn winding_number(&self, p: [f32; 3]) -> f64 {
        let v = self.mesh.vertices();
        let q = [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
        let rel = |i: u32| {
            let x = v[i as usize];
            [f64::from(x.x) - q[0], f64::from(x.y) - q[1], f64::from(x.z) - q[2]]
        };
        let mut total = 0.0;
        for f in self.mesh.indices() {
            let (a, b, c) = (rel(f[0]), rel(f[1]), rel(f[2]));
            let (la, lb, lc) = (norm(a), norm(b), norm(c));
            let det = dot(a, cross(b, c));
            let den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
            total += 2.0 * det.atan2(den);
        }
        total / (4.0 * std::f64::consts::PI)
    }
}

/// Query indices sorted along a Z-order curve over the queries' bounding box (non-finite queries last).
fn morton_order(points: &[[f32; 3]]) -> Vec<u32> {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points.iter().filter(|p| p.iter().all(|c| c.is_finite())) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    // Spread the low 10 bits of x to every third bit.
    fn spread(x: u32) -> u32 {
        let mut x = x & 0x3ff;
        x = (x | (x << 16)) & 0x0300_00ff;
        x = (x | (x << 8)) & 0x0300_f00f;
        x = (x | (x << 4)) & 0x030c_30c3;
        (x | (x << 2)) & 0x0924_9249
    }
    let key = |p: &[f32; 3]| -> u32 {
        if !p.iter().all(|c| c.is_finite()) {
            return u32::MAX;
        }
        let q = |k: usize| {
            let ext = hi[k] - lo[k];
            if ext > 0.0 { ((p[k] - lo[k]) / ext * 1023.0) as u32 } else { 0 }
        };
        spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2)
    };
    let mut keyed: Vec<(u32, u32)> =
        points.par_iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
