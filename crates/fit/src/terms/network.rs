//! Network-guided terms of the `behave` method (BEHAVE's fitting energies, reference
//! `behave_format.md` §6.1). They read per-frame [`crate::guidance`] data (plain arrays and a
//! distance grid), never the network, so they can be tested with exact ground-truth fields.
//!
//! - [`BodyCorrespondence`] (BEHAVE's `corr`): an observed person point `p` with predicted
//!   canonical correspondence `c` and predicted body distance `d` wants the diffused body
//!   (`behave_body::diffused::DiffusedBody`, LoopReg / BEHAVE's `VolumetricSMPL`) to pose `c` at
//!   distance `d` from `p`. With `u = M(c; θ, β) − p` the 3-D residual is
//!   `√conf · (u − d · u/‖u‖)` (norm `|‖u‖ − d|`, BEHAVE's L1 on `‖p − M(c)‖ − d`), or
//!   `√conf · u` when `d` is below [`crate::guidance::NetworkConfig::corr_vector_below`];
//!   `conf` is the largest predicted part probability.
//! - [`ObjectDistance`] (BEHAVE's `object`): template surface samples `x_k` posed as
//!   `R x_k + t` read the predicted object distance from the frame's
//!   [`crate::guidance::DistanceGrid`]: residual `g(R x_k + t)`, gradient from the trilinear
//!   interpolant, `∂r/∂ω = (R x_k) × ∇g`, `∂r/∂t = ∇g`.
//! - [`Contacts`]: query points predicted within 2 cm of both surfaces; each pulls the body point
//!   of its predicted correspondence, `M(c_q)`, onto the object point closest to the contact
//!   (template point `x_q`, re-associated at every `prepare`): residual `M(c_q) − (R x_q + t)`,
//!   acting on the body and the object.
//!
//! The body-posing terms evaluate the diffused body themselves from the state (they do not read
//! the solver's posed mesh), in parallel chunks.

use std::sync::Arc;

use behave_body::BodyParams;
use behave_body::diffused::DiffusedBody;
use behave_geom::spatial::MeshIndex;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::{FitError, Result};
use crate::geometry::{ObjectShape, to_f32};
use crate::guidance::{ContactPoint, DistanceGrid, HumanPoint};
use crate::model::Eval;
use crate::params::Layout;
use crate::robust::{Loss, TermConfig};
use crate::solver::{Residuals, Term};

/// A posed point and its Jacobian row-block (3 × parameters, row-major).
type PointWithJacobian = ([f64; 3], Vec<f64>);

/// Points per parallel chunk when posing with Jacobians.
const CHUNK: usize = 128;

/// Deterministic surface samples of the centred template (`n` points, fixed seed), metres.
pub fn template_samples(model: &ObjectShape, n: usize) -> Vec<[f64; 3]> {
    let mesh = behave_geom::TriMesh::new(to_f32(&model.vertices), model.faces.clone());
    mesh.sample_surface(n, 0x0b1ec7).points.iter().map(|p| p.map(|x| x as f64)).collect()
}

fn params_of(layout: &Layout, body: &[f64]) -> BodyParams {
    BodyParams {
        pose: body[..layout.betas_start()].to_vec(),
        betas: body[layout.betas_start()..layout.trans_start()].to_vec(),
        trans: [
            body[layout.trans_start()],
            body[layout.trans_start() + 1],
            body[layout.trans_start() + 2],
        ],
    }
}

fn check_body(d: &DiffusedBody, layout: &Layout) -> Result<()> {
    let b = d.body();
    if b.num_joints() != layout.joints || b.num_betas != layout.betas {
        return Err(FitError::Invalid(format!(
            "diffused body {} has {} joints / {} betas, the fit {} / {}",
            b.name,
            b.num_joints(),
            b.num_betas,
            layout.joints,
            layout.betas
        )));
    }
    Ok(())
}

/// Posed canonical points, and (with `jac`) per point the 3 Jacobian rows w.r.t. the body
/// parameters (`3 × body_len`, row-major).
fn pose(
    d: &DiffusedBody,
    layout: &Layout,
    body: &[f64],
    canonical: &[[f64; 3]],
    jac: bool,
) -> Result<Vec<([f64; 3], Vec<f64>)>> {
    check_body(d, layout)?;
    let params = params_of(layout, body);
    let err = |e: behave_body::BodyError| FitError::Invalid(format!("diffused body: {e}"));
    if !jac {
        let pts = d.pose_points(canonical, &params).map_err(err)?;
        return Ok(pts.into_iter().map(|p| (p, Vec::new())).collect());
    }
    let p = layout.body_len();
    let chunks: Vec<Result<Vec<PointWithJacobian>>> = canonical
        .par_chunks(CHUNK)
        .map(|c| {
            let j = d.pose_points_jacobian(c, &params).map_err(err)?;
            if j.d_params.ncols() != p {
                return Err(FitError::Invalid(format!(
                    "diffused body Jacobian has {} columns, expected {p}",
                    j.d_params.ncols()
                )));
            }
            Ok((0..c.len())
                .map(|i| {
                    let mut rows = vec![0.0; 3 * p];
                    for r in 0..3 {
                        for col in 0..p {
                            rows[r * p + col] = j.d_params[(3 * i + r, col)];
                        }
                    }
                    (j.points[i], rows)
                })
                .collect())
        })
        .collect();
    let mut out = Vec::with_capacity(canonical.len());
    for c in chunks {
        out.extend(c?);
    }
    Ok(out)
}

/// Adds `Σ_r m[r] · rows[r]` (rows `3 × p`) into `row[..p]`.
fn add_rows(rows: &[f64], m: [f64; 3], row: &mut [f64], p: usize) {
    for (r, &k) in m.iter().enumerate() {
        if k != 0.0 {
            for (o, &x) in row[..p].iter_mut().zip(&rows[r * p..(r + 1) * p]) {
                *o += k * x;
            }
        }
    }
}

/// BEHAVE's correspondence term (see the module docs).
pub struct BodyCorrespondence {
    cfg: TermConfig,
    diffused: Arc<DiffusedBody>,
    points: Vec<HumanPoint>,
    vector_below: f64,
}

impl BodyCorrespondence {
    /// The term over `points` (observed person points with predictions); `vector_below` is the
    /// predicted distance (metres) under which the residual is the full 3-D offset.
    pub fn new(
        diffused: Arc<DiffusedBody>,
        points: Vec<HumanPoint>,
        vector_below: f64,
        cfg: TermConfig,
    ) -> Self {
        BodyCorrespondence { cfg, diffused, points, vector_below }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

impl Term for BodyCorrespondence {
    fn name(&self) -> &str {
        "network_corr"
    }
    fn dim(&self) -> usize {
        3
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
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let canonical: Vec<[f64; 3]> = self.points.iter().map(|h| h.canonical).collect();
        let posed = pose(&self.diffused, &e.layout, &e.state.body, &canonical, out.with_jacobian)?;
        let p = e.layout.body_len();
        for (h, (y, rows)) in self.points.iter().zip(&posed) {
            let s = h.confidence.max(0.0).sqrt();
            let u = Vector3::from(*y) - Vector3::from(h.position);
            let n = u.norm();
            // r = s (u − d û), ∂r/∂u = s (I − d/‖u‖ (I − û ûᵀ)).
            let (r, m) = if h.dist < self.vector_below || n < 1e-9 {
                (u * s, Matrix3::identity() * s)
            } else {
                let uh = u / n;
                let k = h.dist / n;
                let m = (Matrix3::identity() * (1.0 - k) + uh * uh.transpose() * k) * s;
                ((u - uh * h.dist) * s, m)
            };
            for a in 0..3 {
                let row = out.push(r[a]);
                if !row.is_empty() {
                    add_rows(rows, [m[(a, 0)], m[(a, 1)], m[(a, 2)]], row, p);
                }
            }
        }
        Ok(())
    }
}

/// BEHAVE's object term: the predicted object distance at the posed template samples.
pub struct ObjectDistance {
    cfg: TermConfig,
    samples: Vec<Vector3<f64>>,
    grid: Arc<DistanceGrid>,
}

impl ObjectDistance {
    /// The term over centred template `samples` (metres) reading `grid`.
    pub fn new(samples: Vec<[f64; 3]>, grid: Arc<DistanceGrid>, cfg: TermConfig) -> Self {
        ObjectDistance { cfg, samples: samples.into_iter().map(Vector3::from).collect(), grid }
    }
}

impl Term for ObjectDistance {
    fn name(&self) -> &str {
        "network_object"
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
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let (r, t) = (&e.state.obj_rot, &e.state.obj_trans);
        let (ro, to) = (e.layout.obj_rot_start(), e.layout.obj_trans_start());
        for x in &self.samples {
            let y = r * x;
            let (v, g) = self.grid.sample(&(y + t).into());
            let row = out.push(v);
            if !row.is_empty() {
                let g = Vector3::from(g);
                let w = y.cross(&g);
                for c in 0..3 {
                    row[ro + c] = w[c];
                    row[to + c] = g[c];
                }
            }
        }
        Ok(())
    }
}

/// Predicted contacts pulling the body and the object together (see the module docs).
pub struct Contacts {
    cfg: TermConfig,
    diffused: Arc<DiffusedBody>,
    model: Arc<ObjectShape>,
    contacts: Vec<ContactPoint>,
    index: Option<MeshIndex>,
    /// Per contact: the centred template point closest to it at the last `prepare`.
    targets: Vec<Option<Vector3<f64>>>,
}

impl Contacts {
    /// The term over contact candidates for the body `diffused` and the object `model`.
    pub fn new(
        diffused: Arc<DiffusedBody>,
        model: Arc<ObjectShape>,
        contacts: Vec<ContactPoint>,
        cfg: TermConfig,
    ) -> Self {
        Contacts { cfg, diffused, model, contacts, index: None, targets: Vec::new() }
    }
}

impl Term for Contacts {
    fn name(&self) -> &str {
        "network_contact"
    }
    fn dim(&self) -> usize {
        3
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
        let q: Vec<[f64; 3]> = self.contacts.iter().map(|c| c.position).collect();
        self.targets = ix
            .closest_many(&to_f32(&q))
            .iter()
            .map(|cp| {
                let f = self.model.faces.get(cp.face as usize)?;
                let mut x = Vector3::zeros();
                for (&v, &b) in f.iter().zip(&cp.bary) {
                    x += Vector3::from(self.model.vertices[v as usize]) * b as f64;
                }
                Some(x)
            })
            .collect();
        Ok(())
    }
    fn evaluate(&self, e: &Eval, out: &mut Residuals) -> Result<()> {
        let used: Vec<(usize, Vector3<f64>)> =
            self.targets.iter().enumerate().filter_map(|(i, x)| x.map(|x| (i, x))).collect();
        let canonical: Vec<[f64; 3]> =
            used.iter().map(|(i, _)| self.contacts[*i].canonical).collect();
        let posed = pose(&self.diffused, &e.layout, &e.state.body, &canonical, out.with_jacobian)?;
        let (r, t) = (&e.state.obj_rot, &e.state.obj_trans);
        let (ro, to, p) =
            (e.layout.obj_rot_start(), e.layout.obj_trans_start(), e.layout.body_len());
        for ((_, x), (yb, rows)) in used.iter().zip(&posed) {
            let y = r * x;
            let res = Vector3::from(*yb) - (y + t);
            for a in 0..3 {
                let row = out.push(res[a]);
                if !row.is_empty() {
                    let mut m = [0.0; 3];
                    m[a] = 1.0;
                    add_rows(rows, m, row, p);
                    // ∂(−exp(ω) y)/∂ω = [y]×, row a of the cross-product matrix.
                    let cross = [[0.0, -y.z, y.y], [y.z, 0.0, -y.x], [-y.y, y.x, 0.0]];
                    for c in 0..3 {
                        row[ro + c] = cross[a][c];
                        row[to + c] = if a == c { -1.0 } else { 0.0 };
                    }
                }
            }
        }
        Ok(())
    }
}
