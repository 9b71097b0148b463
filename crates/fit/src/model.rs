//! The body model as the solver sees it, and [`Eval`]: one evaluation of the model at a [`State`]
//! (posed vertices and joints, and, when asked, their exact Jacobians) shared by every term.
//!
//! [`BodyModel`] is a small trait so that the solver and the energies can be tested on toy models
//! and so that any body (the open body, SMPL, SMPL-H) plugs in through one adapter.

use nalgebra::DMatrix;

use crate::error::{FitError, Result};
use crate::params::{Layout, State};

/// A posed body: vertices and joints in world metres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PosedBody {
    /// Posed vertices.
    pub vertices: Vec<[f64; 3]>,
    /// Posed joints.
    pub joints: Vec<[f64; 3]>,
}

/// Where a 3-D keypoint comes from on the posed body: the body crate's definition.
pub use behave_body::KeypointSource;

/// A skinned body model with parameters `[pose (3J), betas (K), trans (3)]` (see [`Layout`]).
pub trait BodyModel: Send + Sync {
    /// Number of joints J.
    fn num_joints(&self) -> usize;
    /// Number of shape coefficients K.
    fn num_betas(&self) -> usize;
    /// Number of vertices.
    fn num_vertices(&self) -> usize;
    /// Triangles (counter-clockwise, outward normals).
    fn faces(&self) -> &[[u32; 3]];
    /// Kinematic parents (`-1` for the root).
    fn parents(&self) -> &[i32];
    /// The 3-D keypoint definitions (BODY_25 order; empty when the model has none).
    fn keypoints(&self) -> &[KeypointSource];
    /// Posed vertices and joints for parameters `params` (length `3J + K + 3`).
    fn forward(&self, params: &[f64]) -> Result<PosedBody>;
    /// Posed body plus exact Jacobians: rows `3 · ids.len()` (vertex `ids[k]`, coordinate `c` at
    /// row `3k + c`) and `3J` (joints) by `3J + K + 3` columns.
    fn forward_jacobian(
        &self,
        params: &[f64],
        ids: &[u32],
    ) -> Result<(PosedBody, DMatrix<f64>, DMatrix<f64>)>;
    /// The parameter layout of this model.
    fn layout(&self) -> Layout {
        Layout::new(self.num_joints(), self.num_betas())
    }
}

/// One evaluation of the model at a state: what every [`crate::solver::Term`] reads.
///
/// Jacobian rows are stored row-major with stride [`Layout::body_len`] so that a term can combine
/// them cheaply; they exist only for the vertices the terms asked for.
#[derive(Debug, Clone)]
pub struct Eval {
    /// Parameter layout.
    pub layout: Layout,
    /// The state evaluated.
    pub state: State,
    /// Posed body (empty when no term uses the body).
    pub body: PosedBody,
    /// Whether Jacobians were computed.
    pub with_jacobian: bool,
    vrow: Vec<u32>,
    vjac: Vec<f64>,
    jjac: Vec<f64>,
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.len());
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out.push(m[(r, c)]);
        }
    }
    out
}

impl Eval {
    /// Evaluates `model` at `state`. With `jac_ids = Some(ids)` the vertex Jacobians of `ids`
    /// and all joint Jacobians are computed. With `use_body = false` the body is not evaluated.
    pub fn new(
        model: &dyn BodyModel,
        state: &State,
        use_body: bool,
        jac_ids: Option<&[u32]>,
    ) -> Result<Eval> {
        let layout = model.layout();
        if state.body.len() != layout.body_len() {
            return Err(FitError::Invalid(format!(
                "state has {} body parameters, the model needs {}",
                state.body.len(),
                layout.body_len()
            )));
        }
        let mut e = Eval {
            layout,
            state: state.clone(),
            body: PosedBody::default(),
            with_jacobian: jac_ids.is_some(),
            vrow: Vec::new(),
            vjac: Vec::new(),
            jjac: Vec::new(),
        };
        if !use_body {
            return Ok(e);
        }
        match jac_ids {
            None => e.body = model.forward(&state.body)?,
            Some(ids) => {
                let (posed, vj, jj) = model.forward_jacobian(&state.body, ids)?;
                let p = layout.body_len();
                if vj.nrows() != 3 * ids.len() || vj.ncols() != p || jj.ncols() != p {
                    return Err(FitError::Invalid(format!(
                        "body Jacobian shape {}x{} / {}x{}, expected {}x{p}",
                        vj.nrows(),
                        vj.ncols(),
                        jj.nrows(),
                        jj.ncols(),
                        3 * ids.len()
                    )));
                }
                e.vrow = vec![u32::MAX; posed.vertices.len()];
                for (k, &v) in ids.iter().enumerate() {
                    if let Some(slot) = e.vrow.get_mut(v as usize) {
                        *slot = k as u32;
                    }
                }
                e.vjac = row_major(&vj);
                e.jjac = row_major(&jj);
                e.body = posed;
            }
        }
        Ok(e)
    }

    /// An evaluation without a body (object-only problems and tests).
    pub fn without_body(layout: Layout, state: &State, with_jacobian: bool) -> Eval {
        Eval {
            layout,
            state: state.clone(),
            body: PosedBody::default(),
            with_jacobian,
            vrow: Vec::new(),
            vjac: Vec::new(),
            jjac: Vec::new(),
        }
    }

    /// The 3 Jacobian rows (row-major, `3 × body_len`) of vertex `v`, when computed.
    pub fn vertex_rows(&self, v: u32) -> Option<&[f64]> {
        let k = *self.vrow.get(v as usize)?;
        if k == u32::MAX {
            return None;
        }
        let p = self.layout.body_len();
        self.vjac.get(3 * k as usize * p..(3 * k as usize + 3) * p)
    }

    /// The 3 Jacobian rows of joint `j`, when computed.
    pub fn joint_rows(&self, j: usize) -> Option<&[f64]> {
        let p = self.layout.body_len();
        self.jjac.get(3 * j * p..(3 * j + 3) * p)
    }

    /// Adds `Σ_c coef[c] · ∂x_c/∂θ` of vertex `v` into `row[..body_len]`. Returns false when
    /// the vertex Jacobian was not computed (the term then asked for the wrong vertices).
    pub fn add_vertex_rows(&self, v: u32, coef: [f64; 3], row: &mut [f64]) -> bool {
        match self.vertex_rows(v) {
            Some(rows) => {
                add_rows(rows, coef, row, self.layout.body_len());
                true
            }
            None => false,
        }
    }

    /// Adds `Σ_c coef[c] · ∂J_c/∂θ` of joint `j` into `row[..body_len]`.
    pub fn add_joint_rows(&self, j: usize, coef: [f64; 3], row: &mut [f64]) -> bool {
        match self.joint_rows(j) {
            Some(rows) => {
                add_rows(rows, coef, row, self.layout.body_len());
                true
            }
            None => false,
        }
    }
}

fn add_rows(rows: &[f64], coef: [f64; 3], row: &mut [f64], p: usize) {
    for (c, &k) in coef.iter().enumerate() {
        if k != 0.0 {
            for (o, &x) in row[..p].iter_mut().zip(&rows[c * p..(c + 1) * p]) {
                *o += k * x;
            }
        }
    }
}

impl BodyModel for behave_body::Body {
    fn num_joints(&self) -> usize {
        behave_body::Body::num_joints(self)
    }
    fn num_betas(&self) -> usize {
        self.num_betas
    }
    fn num_vertices(&self) -> usize {
        behave_body::Body::num_vertices(self)
    }
    fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    fn parents(&self) -> &[i32] {
        &self.parents
    }
    fn keypoints(&self) -> &[KeypointSource] {
        self.keypoints.as_deref().unwrap_or(&[])
    }
    fn forward(&self, params: &[f64]) -> Result<PosedBody> {
        let p = to_params(self, params)?;
        let posed = behave_body::Body::forward(self, &p)
            .map_err(|e| FitError::Invalid(format!("body forward: {e}")))?;
        Ok(PosedBody { vertices: posed.vertices, joints: posed.joints })
    }
    fn forward_jacobian(
        &self,
        params: &[f64],
        ids: &[u32],
    ) -> Result<(PosedBody, DMatrix<f64>, DMatrix<f64>)> {
        let p = to_params(self, params)?;
        // The body crate returns only the requested vertices; the terms read all of them.
        let full = behave_body::Body::forward(self, &p)
            .map_err(|e| FitError::Invalid(format!("body forward: {e}")))?;
        let (posed, vj, jj) = behave_body::Body::forward_jacobian(self, &p, ids)
            .map_err(|e| FitError::Invalid(format!("body Jacobian: {e}")))?;
        Ok((PosedBody { vertices: full.vertices, joints: posed.joints }, vj, jj))
    }
}

/// Splits a flat `[pose, betas, trans]` vector into the body crate's [`behave_body::BodyParams`].
pub fn to_params(body: &behave_body::Body, params: &[f64]) -> Result<behave_body::BodyParams> {
    let l = BodyModel::layout(body);
    if params.len() != l.body_len() {
        return Err(FitError::Invalid(format!(
            "{} body parameters given, {} needs {}",
            params.len(),
            body.name,
            l.body_len()
        )));
    }
    let t = l.trans_start();
    Ok(behave_body::BodyParams {
        pose: params[..l.betas_start()].to_vec(),
        betas: params[l.betas_start()..t].to_vec(),
        trans: [params[t], params[t + 1], params[t + 2]],
    })
}

/// Joins [`behave_body::BodyParams`] into the flat vector (missing betas are zero).
pub fn from_params(body: &behave_body::Body, p: &behave_body::BodyParams) -> Vec<f64> {
    let mut v = p.pose.clone();
    v.resize(3 * behave_body::Body::num_joints(body), 0.0);
    let mut b = p.betas.clone();
    b.resize(body.num_betas, 0.0);
    v.extend(b);
    v.extend(p.trans);
    v
}
