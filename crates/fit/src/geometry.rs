//! Geometry helpers shared by the surface terms: f64 normals, the centred object template,
//! deterministic subsampling and the cheap visibility test.

use std::sync::Arc;

use behave_geom::symmetry::SymmetryGroup;
use behave_geom::{Camera, TriMesh};
use nalgebra::{Matrix3, Vector3};

use crate::error::{FitError, Result};

/// Minimum number of points for a cloud to count as present.
pub const MIN_POINTS: usize = 10;

/// Mean of the finite points of `p` (metres); `None` when none is finite.
pub fn finite_centroid(p: &[[f64; 3]]) -> Option<Vector3<f64>> {
    let (sum, n) = p
        .iter()
        .filter(|x| x.iter().all(|c| c.is_finite()))
        .fold((Vector3::zeros(), 0usize), |(s, n), x| (s + Vector3::from(*x), n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Converts f64 points to f32 (for the spatial indices).
pub fn to_f32(p: &[[f64; 3]]) -> Vec<[f32; 3]> {
    p.iter().map(|x| [x[0] as f32, x[1] as f32, x[2] as f32]).collect()
}

/// Unit face normals (counter-clockwise), zero for degenerate faces.
pub fn face_normals(v: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<[f64; 3]> {
    faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| Vector3::from(v[i as usize]));
            let n = (b - a).cross(&(c - a));
            let l = n.norm();
            if l > 0.0 { (n / l).into() } else { [0.0; 3] }
        })
        .collect()
}

/// Unit area-weighted vertex normals.
pub fn vertex_normals(v: &[[f64; 3]], faces: &[[u32; 3]]) -> Vec<[f64; 3]> {
    let mut acc = vec![Vector3::zeros(); v.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| Vector3::from(v[i as usize]));
        let n = (b - a).cross(&(c - a));
        for &i in f {
            acc[i as usize] += n;
        }
    }
    acc.iter().map(|n| if n.norm() > 0.0 { (n / n.norm()).into() } else { [0.0; 3] }).collect()
}

/// Every `ceil(n / max)`-th index of `0..n` (all when `n ≤ max`): deterministic subsampling.
pub fn stride_indices(n: usize, max: usize) -> Vec<usize> {
    let step = n.div_ceil(max.max(1)).max(1);
    (0..n).step_by(step).collect()
}

/// The solver's f64 copy of a centred object template (`behave_data::ObjectTemplate`; BEHAVE's
/// convention, reference `behave_format.md` §3.2): the pose `(R, t)` maps a centred vertex `x_c`
/// to `R x_c + t`.
#[derive(Debug, Clone)]
pub struct ObjectShape {
    /// Object name (e.g. `chairwood`).
    pub name: String,
    /// The centre subtracted from the template (mean vertex), metres.
    pub centre: [f64; 3],
    /// Centred vertices, metres.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
    /// The template's symmetry group in the centred frame (the tracker keeps, among the poses
    /// that place the template identically, the one nearest the previous frame).
    pub symmetry: SymmetryGroup,
}

impl ObjectShape {
    /// Centres a template mesh; fails on an empty or non-finite mesh.
    pub fn from_mesh(name: &str, mesh: &TriMesh) -> Result<Arc<ObjectShape>> {
        if mesh.vertices.is_empty() || mesh.faces.is_empty() {
            return Err(FitError::Invalid(format!("object template {name}: empty mesh")));
        }
        if mesh.vertices.iter().flatten().any(|x| !x.is_finite()) {
            return Err(FitError::Invalid(format!("object template {name}: non-finite vertex")));
        }
        let n = mesh.vertices.len() as f64;
        let mut c = [0.0; 3];
        for v in &mesh.vertices {
            (0..3).for_each(|k| c[k] += v[k] as f64 / n);
        }
        let vertices = mesh
            .vertices
            .iter()
            .map(|v| [v[0] as f64 - c[0], v[1] as f64 - c[1], v[2] as f64 - c[2]])
            .collect::<Vec<[f64; 3]>>();
        let centred = TriMesh::new(to_f32(&vertices), mesh.faces.clone());
        let symmetry = behave_geom::symmetry::detect(&centred, &Default::default());
        Ok(Arc::new(ObjectShape {
            name: name.to_string(),
            centre: c,
            vertices,
            faces: mesh.faces.clone(),
            symmetry,
        }))
    }

    /// From the data crate's centred template (keeps its centre).
    pub fn from_template(t: &behave_data::ObjectTemplate) -> Result<Arc<ObjectShape>> {
        // Validate through `from_mesh`, but keep the template's own (exact) centring.
        ObjectShape::from_mesh(&t.name, &t.mesh)?;
        let vertices = t.mesh.vertices.iter().map(|v| v.map(|x| x as f64)).collect();
        Ok(Arc::new(ObjectShape {
            name: t.name.clone(),
            centre: t.center,
            vertices,
            faces: t.mesh.faces.clone(),
            symmetry: t.symmetry.clone(),
        }))
    }

    /// Vertices posed by `(r, t)`, metres.
    pub fn posed(&self, r: &Matrix3<f64>, t: &Vector3<f64>) -> Vec<[f64; 3]> {
        self.vertices.iter().map(|x| (r * Vector3::from(*x) + t).into()).collect()
    }

    /// Among the poses that place the template identically (`(R S, t + R (I − S) c)` for the
    /// elements `S` of [`ObjectShape::symmetry`] about its centre `c`), the one whose rotation
    /// is nearest `target`.
    pub fn nearest_equivalent(
        &self,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
        target: &Matrix3<f64>,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        if !self.symmetry.is_symmetric() {
            return (*r, *t);
        }
        let s = self.symmetry.nearest(r, target);
        let c = Vector3::from(self.symmetry.center);
        (behave_geom::rotation::project_to_so3(&(r * s)), t + r * (c - s * c))
    }

    /// The posed mesh (f32) for writing.
    pub fn mesh(&self, r: &Matrix3<f64>, t: &Vector3<f64>) -> TriMesh {
        TriMesh::new(to_f32(&self.posed(r, t)), self.faces.clone())
    }
}

/// Cheap visibility of model points from a set of cameras.
///
/// A point is visible when, for at least one camera, (1) its normal faces the camera
/// (`n · (c − p) > 0`) and (2) it is not behind other geometry: every point of the model and of
/// the `occluders` is splatted into a coarse per-camera depth buffer (cells of `width / 80`
/// pixels), and the point must lie within `tol` metres of the nearest depth in its cell. This
/// is a point-splat approximation of a z-buffer, good enough to pick data-association targets.
pub fn visible(
    points: &[[f64; 3]],
    normals: &[[f64; 3]],
    occluders: &[[f64; 3]],
    cameras: &[Camera],
    tol: f64,
) -> Vec<bool> {
    let mut vis = vec![false; points.len()];
    for cam in cameras {
        let w = cam.intrinsics.width.max(1) as f64;
        let h = cam.intrinsics.height.max(1) as f64;
        let cell = (w / 80.0).max(1.0);
        let (gw, gh) = ((w / cell).ceil() as usize + 1, (h / cell).ceil() as usize + 1);
        let mut zbuf = vec![f64::INFINITY; gw * gh];
        let project = |p: &[f64; 3]| -> Option<(usize, f64)> {
            let pc = cam.world_to_cam(&Vector3::from(*p));
            if pc.z <= 0.0 {
                return None;
            }
            let uv = cam.intrinsics.project_pinhole(&pc)?;
            let (gu, gv) = (uv[0] / cell, uv[1] / cell);
            if gu < 0.0 || gv < 0.0 || gu >= gw as f64 || gv >= gh as f64 {
                return None;
            }
            Some((gv as usize * gw + gu as usize, pc.z))
        };
        let projected: Vec<Option<(usize, f64)>> = points.iter().map(project).collect();
        for (k, pr) in projected.iter().enumerate() {
            if let Some((i, z)) = pr {
                // Only camera-facing points occlude (back faces are behind the front ones).
                if facing(cam, &points[k], &normals[k]) && *z < zbuf[*i] {
                    zbuf[*i] = *z;
                }
            }
        }
        for o in occluders {
            if let Some((i, z)) = project(o) {
                zbuf[i] = zbuf[i].min(z);
            }
        }
        for (k, pr) in projected.iter().enumerate() {
            if let Some((i, z)) = pr
                && !vis[k]
                && facing(cam, &points[k], &normals[k])
                && *z <= zbuf[*i] + tol
            {
                vis[k] = true;
            }
        }
    }
    vis
}

fn facing(cam: &Camera, p: &[f64; 3], n: &[f64; 3]) -> bool {
    let c = cam.centre();
    (c - Vector3::from(*p)).dot(&Vector3::from(*n)) > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_geom::{Intrinsics, Rigid};

    #[test]
    fn back_and_occluded_points_are_invisible() {
        let cam = Camera::new(
            Intrinsics::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0),
            Rigid::identity(),
        );
        // Two points on the optical axis facing the camera, one behind the other; one facing away.
        let pts = [[0.0, 0.0, 2.0], [0.0, 0.0, 2.5], [0.3, 0.0, 2.0]];
        let nrm = [[0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]];
        let v = visible(&pts, &nrm, &[], std::slice::from_ref(&cam), 0.03);
        assert_eq!(v, vec![true, false, false]);
        let v = visible(&pts[..1], &nrm[..1], &[[0.0, 0.0, 1.5]], &[cam], 0.03);
        assert_eq!(v, vec![false]);
        assert_eq!(stride_indices(10, 4), vec![0, 3, 6, 9]);
        assert_eq!(stride_indices(3, 4), vec![0, 1, 2]);
    }
}
