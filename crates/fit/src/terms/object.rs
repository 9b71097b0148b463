//! Object data terms (object pose `(R, t)`, increments `R ← exp(ω) R`) and body–object
//! interpenetration.
//!
//! - [`ScanToObject`]: scan point `p` ↔ closest point on the posed template (face `f`, barycentric
//!   `b`, centred position `x_b`); residual `nᵀ(R x_b + t − p)`, `n` the posed face normal fixed at
//!   `prepare`. Jacobian: `∂r/∂ω = (R x_b) × n`, `∂r/∂t = n`.
//! - [`ObjectToScan`]: camera-visible template vertices (the body as occluder) ↔ nearest scan
//!   point `q`; residual `nᵀ(R x + t − q)` with the posed vertex normal fixed.
//! - [`Penetration`]: object vertices inside the posed body (signed distance < 0 on the body's
//!   `MeshIndex`) are pushed out along the body face normal: `r = n_fᵀ(p_o(ω, t) − x_b(θ))`,
//!   which is negative for a point inside; it acts on both the object and the body.

use std::sync::Arc;

use behave_geom::Camera;
use behave_geom::spatial::{MeshIndex, PointIndex};
use nalgebra::Vector3;

use crate::error::{FitError, Result};
use crate::geometry::{ObjectShape, face_normals, stride_indices, to_f32, vertex_normals};
use crate::model::Eval;
use crate::robust::{Loss, TermConfig};
use crate::solver::{Residuals, Term};

/// Writes `∂(nᵀ(R x + t))/∂(ω, t)` into `row`, with `y = R x` (rotated, untranslated).
fn object_rows(e: &Eval, y: &Vector3<f64>, n: &Vector3<f64>, row: &mut [f64]) {
    let g = y.cross(n);
    let ro = e.layout.obj_rot_start();
    let to = e.layout.obj_trans_start();
    for c in 0..3 {
        row[ro + c] = g[c];
        row[to + c] = n[c];
    }
}

#[derive(Debug, Clone, Copy)]
struct TemplatePoint {
    x: Vector3<f64>,
    normal: Vector3<f64>,
}

/// Scan → object point-to-plane term.
pub struct ScanToObject {
    cfg: TermConfig,
    model: Arc<ObjectShape>,
    points: Vec<[f64; 3]>,
    index: Option<MeshIndex>,
    corr: Vec<Option<TemplatePoint>>,
}

impl ScanToObject {
    /// The term over object scan `points` (metres).
    pub fn new(points: Vec<[f64; 3]>, model: Arc<ObjectShape>, cfg: TermConfig) -> ScanToObject {
        ScanToObject { cfg, model, points, index: None, corr: Vec::new() }
    }
}

impl Term for ScanToObject {
    fn name(&self) -> &str {
        "obj_scan_to_mesh"
    }
    fn weight(&self) -> f64 {
        self.cfg.weight
    }
    fn loss(&self) -> Loss {
        self.cfg.loss
    }
    fn uses_body(&self) -> bool {
        false
    }
    fn prepare(&mut self, e: &Eval) -> Result<()> {
        let posed = self.model.posed(&e.state.obj_rot, &e.state.obj_trans);
        let vf = to_f32(&posed);
        match &mut self.index {
            Some(ix) => {
                ix.refit(&vf).map_err(|e| FitError::Invalid(format!("object refit: {e}")))?
            }
            None => {
                let mesh = behave_geom::TriMesh::new(vf, self.model.faces.clone());
                self.index = Some(
                    MeshIndex::new(&mesh)
                        .map_err(|e| FitError::Invalid(format!("object index: {e}")))?,
                );
            }
        }
        let Some(ix) = &self.index else { return Ok(()) };
        let normals = face_normals(&posed, &self.model.faces);
        let cps = ix.closest_many(&to_f32(&self.points));
        self.corr = cps
            .iter()
            .map(|cp| {
                let f = self.model.faces.get(cp.face as usize)?;
                let mut x = Vector3::zeros();
                for (&v, &b) in f.iter().zip(&cp.bary) {
                    x += Vector3::from(self.model.vertices[v as usize]) * b as f64;
                }
                Some(TemplatePoint { x, normal: Vector3::from(normals[cp.face as usize]) })
            })
            .collect();
        Ok(())
    }
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let (r, t) = (&e.state.obj_rot, &e.state.obj_trans);
        for (p, c) in self.points.iter().zip(&self.corr) {
            let Some(c) = c else { continue };
            let y = r * c.x;
            let res = c.normal.dot(&(y + t - Vector3::from(*p)));
            let row = out.push(res);
            if !row.is_empty() {
                object_rows(e, &y, &c.normal, row);
            }
        }
        Ok(())
    }
}

/// Object → scan point-to-plane term over camera-visible template vertices.
pub struct ObjectToScan {
    cfg: TermConfig,
    model: Arc<ObjectShape>,
    scan: Vec<[f64; 3]>,
    index: PointIndex,
    candidates: Vec<usize>,
    cameras: Vec<Camera>,
    body_occludes: bool,
    corr: Vec<(usize, [f64; 3], Vector3<f64>)>,
}

impl ObjectToScan {
    /// The term for object scan `points`, at most `max_vertices` template vertices, `cameras`;
    /// with `body_occludes` the posed body hides object vertices behind it.
    pub fn new(
        points: Vec<[f64; 3]>,
        model: Arc<ObjectShape>,
        max_vertices: usize,
        cameras: Vec<Camera>,
        body_occludes: bool,
        cfg: TermConfig,
    ) -> Result<ObjectToScan> {
        let index = PointIndex::new(&to_f32(&points))
            .map_err(|e| FitError::Invalid(format!("object points: {e}")))?;
        let candidates = stride_indices(model.vertices.len(), max_vertices);
        Ok(ObjectToScan {
            cfg,
            model,
            scan: points,
            index,
            candidates,
            cameras,
            body_occludes,
            corr: Vec::new(),
        })
    }
}

impl Term for ObjectToScan {
    fn name(&self) -> &str {
        "obj_mesh_to_scan"
    }
    fn weight(&self) -> f64 {
        self.cfg.weight
    }
    fn loss(&self) -> Loss {
        self.cfg.loss
    }
    fn uses_body(&self) -> bool {
        self.body_occludes
    }
    fn prepare(&mut self, e: &Eval) -> Result<()> {
        let posed = self.model.posed(&e.state.obj_rot, &e.state.obj_trans);
        let normals = vertex_normals(&posed, &self.model.faces);
        let pts: Vec<[f64; 3]> = self.candidates.iter().map(|&v| posed[v]).collect();
        let nrm: Vec<[f64; 3]> = self.candidates.iter().map(|&v| normals[v]).collect();
        let vis = crate::geometry::visible(&pts, &nrm, &e.body.vertices, &self.cameras, 0.03);
        let nn = self.index.nearest_many(&to_f32(&pts));
        self.corr = (0..pts.len())
            .filter(|&k| vis[k] && nn[k].0 < self.scan.len())
            .map(|k| (self.candidates[k], self.scan[nn[k].0], Vector3::from(nrm[k])))
            .collect();
        Ok(())
    }
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let (r, t) = (&e.state.obj_rot, &e.state.obj_trans);
        for (v, q, n) in &self.corr {
            let y = r * Vector3::from(self.model.vertices[*v]);
            let res = n.dot(&(y + t - Vector3::from(*q)));
            let row = out.push(res);
            if !row.is_empty() {
                object_rows(e, &y, n, row);
            }
        }
        Ok(())
    }
}

/// Body–object interpenetration (see the module docs).
pub struct Penetration {
    cfg: TermConfig,
    model: Arc<ObjectShape>,
    faces: Vec<[u32; 3]>,
    samples: Vec<usize>,
    index: Option<MeshIndex>,
    corr: Vec<PenetrationPair>,
}

/// One penetration association: the object sample, the body triangle, its barycentric
/// coordinates and the normal.
type PenetrationPair = (usize, [u32; 3], [f64; 3], Vector3<f64>);

impl Penetration {
    /// The term over at most `max_points` template vertices against a body with `faces`.
    pub fn new(
        model: Arc<ObjectShape>,
        faces: Vec<[u32; 3]>,
        max_points: usize,
        cfg: TermConfig,
    ) -> Self {
        let samples = stride_indices(model.vertices.len(), max_points);
        Penetration { cfg, model, faces, samples, index: None, corr: Vec::new() }
    }
}

impl Term for Penetration {
    fn name(&self) -> &str {
        "penetration"
    }
    fn weight(&self) -> f64 {
        self.cfg.weight
    }
    fn loss(&self) -> Loss {
        self.cfg.loss
    }
    fn prepare(&mut self, e: &Eval) -> Result<()> {
        let vf = to_f32(&e.body.vertices);
        match &mut self.index {
            Some(ix) => ix.refit(&vf).map_err(|e| FitError::Invalid(format!("body refit: {e}")))?,
            None => {
                let mesh = behave_geom::TriMesh::new(vf, self.faces.clone());
                self.index = Some(
                    MeshIndex::new(&mesh)
                        .map_err(|e| FitError::Invalid(format!("body index: {e}")))?,
                );
            }
        }
        let Some(ix) = &self.index else { return Ok(()) };
        let fnormals = face_normals(&e.body.vertices, &self.faces);
        let posed = self.model.posed(&e.state.obj_rot, &e.state.obj_trans);
        self.corr.clear();
        for &s in &self.samples {
            let (cp, sd) = ix.closest_signed(to_f32(&posed[s..s + 1])[0]);
            if cp.is_valid() && sd < 0.0 {
                let f = self.faces[cp.face as usize];
                let n = Vector3::from(fnormals[cp.face as usize]);
                self.corr.push((s, f, cp.bary.map(|b| b as f64), n));
            }
        }
        Ok(())
    }
    fn vertices_needed(&self, out: &mut Vec<u32>) {
        out.extend(self.corr.iter().flat_map(|c| c.1));
    }
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let (r, t) = (&e.state.obj_rot, &e.state.obj_trans);
        for (s, f, b, n) in &self.corr {
            let y = r * Vector3::from(self.model.vertices[*s]);
            let mut x = Vector3::zeros();
            for k in 0..3 {
                x += Vector3::from(e.body.vertices[f[k] as usize]) * b[k];
            }
            let d = n.dot(&(y + t - x));
            let res = d.min(0.0);
            let row = out.push(res);
            if !row.is_empty() && d < 0.0 {
                object_rows(e, &y, n, row);
                for k in 0..3 {
                    e.add_vertex_rows(f[k], [-b[k] * n.x, -b[k] * n.y, -b[k] * n.z], row);
                }
            }
        }
        Ok(())
    }
}
