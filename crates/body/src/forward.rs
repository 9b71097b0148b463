//! The SMPL forward pass (reference `body_models.md` §1.7): shape blend → joints from the shaped
//! vertices → pose feature `(R − I)` for joints ≥ 1 → pose blend → kinematic chain → linear blend
//! skinning → `+ trans`, with no root recentering.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::Result;
use crate::model::{Body, BodyParams, Posed};
use behave_geom::TriMesh;

/// The kinematic chain of one parameter set: everything per joint that skinning needs.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    /// Axis-angle per joint, radians.
    pub theta: Vec<Vector3<f64>>,
    /// Local rotations `R_j = exp(θ_j)`.
    pub rot_local: Vec<Matrix3<f64>>,
    /// World rotations `R^G_j` (product of local rotations from the root).
    pub rot_world: Vec<Matrix3<f64>>,
    /// Posed joints `p_j` (without `trans`), metres.
    pub joints_posed: Vec<Vector3<f64>>,
    /// Skinning translations `t_j = p_j − R^G_j J_j`, so `A_j x = R^G_j x + t_j`.
    pub skin_t: Vec<Vector3<f64>>,
    /// Pose feature `R_j − I` for joints ≥ 1, row-major, `9 (J − 1)` values (empty without posedirs).
    pub pose_feature: Vec<f64>,
    /// Betas padded with zeros to `num_betas`.
    pub betas: Vec<f64>,
    /// Translation.
    pub trans: Vector3<f64>,
}

/// One point to skin: rest position and its per-point model data (a model vertex, or a diffused
/// canonical point of [`crate::diffused::DiffusedBody`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PointRef<'a> {
    /// Template position, metres.
    pub rest: [f64; 3],
    /// Sparse skinning weights.
    pub weights: &'a [(u16, f64)],
    /// Shape directions, `3 * K`, layout `c * K + b`.
    pub shapedirs: &'a [f64],
    /// Pose correctives, `3 * 9 (J − 1)`, layout `c * P + p`, or empty.
    pub posedirs: &'a [f64],
}

impl<'a> PointRef<'a> {
    /// The model vertex `v` (assumes a validated body).
    pub fn vertex(body: &'a Body, v: usize) -> Self {
        let k = body.num_betas;
        let p = if body.posedirs.is_empty() { 0 } else { 27 * (body.num_joints() - 1) };
        PointRef {
            rest: body.v_template[v],
            weights: &body.weights[v],
            shapedirs: &body.shapedirs[v * 3 * k..(v + 1) * 3 * k],
            posedirs: &body.posedirs[v * p..(v + 1) * p],
        }
    }

    /// Shaped and pose-blended rest position `x = rest + S β + P f`.
    #[inline]
    pub fn blended(&self, chain: &Chain) -> Vector3<f64> {
        let k = chain.betas.len();
        let mut x = Vector3::from(self.rest);
        if k > 0 {
            for c in 0..3 {
                let row = &self.shapedirs[c * k..(c + 1) * k];
                x[c] += dot(row, &chain.betas);
            }
        }
        if !self.posedirs.is_empty() {
            let np = chain.pose_feature.len();
            for c in 0..3 {
                let row = &self.posedirs[c * np..(c + 1) * np];
                x[c] += dot(row, &chain.pose_feature);
            }
        }
        x
    }

    /// Blended skinning transform `(M, t) = Σ_k w_k (R^G_k, t_k)`.
    #[inline]
    pub fn blend(&self, chain: &Chain) -> (Matrix3<f64>, Vector3<f64>) {
        let mut m = Matrix3::zeros();
        let mut t = Vector3::zeros();
        for &(j, w) in self.weights {
            let j = j as usize;
            m += chain.rot_world[j] * w;
            t += chain.skin_t[j] * w;
        }
        (m, t)
    }
}

/// `Σ a_i b_i` over the common length with four independent accumulators (the sequential sum
/// is bound by add latency; this lets the compiler vectorise).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Rest joint `j` of the shaped body: `Σ_v w_v (v_template[v] + S[v] β)`.
pub(crate) fn shaped_joint(body: &Body, j: usize, betas: &[f64]) -> Vector3<f64> {
    let k = body.num_betas;
    let mut out = Vector3::zeros();
    for &(v, w) in &body.j_regressor[j] {
        let v = v as usize;
        let mut p = Vector3::from(body.v_template[v]);
        if k > 0 {
            let s = &body.shapedirs[v * 3 * k..(v + 1) * 3 * k];
            for c in 0..3 {
                p[c] += s[c * k..(c + 1) * k].iter().zip(betas).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        out += p * w;
    }
    out
}

impl Body {
    /// Validates `params` and runs the kinematic chain (rotations, joints, skinning transforms).
    pub(crate) fn chain(&self, params: &BodyParams) -> Result<Chain> {
        params.validate(self)?;
        let nj = self.num_joints();
        let mut betas = params.betas.clone();
        betas.resize(self.num_betas, 0.0);
        let theta: Vec<Vector3<f64>> = (0..nj)
            .map(|j| {
                Vector3::new(params.pose[3 * j], params.pose[3 * j + 1], params.pose[3 * j + 2])
            })
            .collect();
        let rot_local: Vec<Matrix3<f64>> = theta.iter().map(behave_geom::rotation::exp).collect();
        let joints_rest: Vec<Vector3<f64>> =
            (0..nj).map(|j| shaped_joint(self, j, &betas)).collect();
        let mut rot_world = Vec::with_capacity(nj);
        let mut joints_posed = Vec::with_capacity(nj);
        for j in 0..nj {
            let p = self.parents[j];
            if p < 0 {
                rot_world.push(rot_local[j]);
                joints_posed.push(joints_rest[j]);
            } else {
                let p = p as usize;
                let rw = rot_world[p] * rot_local[j];
                let pj = joints_posed[p] + rot_world[p] * (joints_rest[j] - joints_rest[p]);
                rot_world.push(rw);
                joints_posed.push(pj);
            }
        }
        let skin_t = (0..nj).map(|j| joints_posed[j] - rot_world[j] * joints_rest[j]).collect();
        let mut pose_feature = Vec::new();
        if !self.posedirs.is_empty() {
            pose_feature.reserve(9 * (nj - 1));
            for r in &rot_local[1..] {
                for a in 0..3 {
                    for b in 0..3 {
                        pose_feature.push(r[(a, b)] - if a == b { 1.0 } else { 0.0 });
                    }
                }
            }
        }
        Ok(Chain {
            theta,
            rot_local,
            rot_world,
            joints_posed,
            skin_t,
            pose_feature,
            betas,
            trans: Vector3::from(params.trans),
        })
    }

    /// The forward pass: posed vertices and joints (metres, model frame, `+ trans`).
    ///
    /// Errors if `params` has the wrong pose length, too many betas or a non-finite value.
    /// The body itself must be valid ([`Body::validate`]; every loader checks it).
    pub fn forward(&self, params: &BodyParams) -> Result<Posed> {
        let chain = self.chain(params)?;
        let vertices = (0..self.num_vertices())
            .map(|v| {
                let pt = PointRef::vertex(self, v);
                let x = pt.blended(&chain);
                let (m, t) = pt.blend(&chain);
                let y = m * x + t + chain.trans;
                [y.x, y.y, y.z]
            })
            .collect();
        let joints = chain.joints_posed.iter().map(|p| (p + chain.trans).into()).collect();
        Ok(Posed { vertices, joints })
    }

    /// [`Body::forward`] for many parameter sets, in parallel (rayon); results in input order.
    /// Fails on the first invalid parameter set (its error names the field).
    pub fn forward_batch(&self, params: &[BodyParams]) -> Result<Vec<Posed>> {
        params.par_iter().map(|p| self.forward(p)).collect()
    }

    /// The posed surface as a mesh (f32 vertices, the model's faces). `posed` must hold all
    /// vertices (the output of [`Body::forward`]).
    pub fn mesh(&self, posed: &Posed) -> TriMesh {
        TriMesh {
            vertices: posed
                .vertices
                .iter()
                .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
                .collect(),
            faces: self.faces.clone(),
            colors: None,
        }
    }

    /// Height of the mean body in the rest pose: `max y − min y` of the template, metres.
    pub fn rest_height(&self) -> f64 {
        let (lo, hi) = self
            .v_template
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
        if lo.is_finite() { hi - lo } else { 0.0 }
    }
}
