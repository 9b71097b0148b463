//! Exact first derivatives of the forward pass with respect to `[pose (3J), betas (K), trans (3)]`.
//!
//! Analytic chain rule. With `w_{j,i} = R^G_{parent(j)} a_{j,i}` the world axis of the `i`-th
//! axis-angle component of joint `j` (`∂R_j/∂θ_{j,i} = [a_{j,i}]× R_j`), rotating joint `j` moves
//! every point skinned to its subtree `sub(j)` like a rigid rotation about the posed joint `p_j`:
//!
//! `∂y/∂θ_{j,i} = w_{j,i} × (Σ_{k∈sub(j)} w_k A_k x − (Σ_{k∈sub(j)} w_k) p_j) + M ∂x/∂θ_{j,i}`,
//!
//! where `x` is the shaped, pose-blended rest point, `M = Σ_k w_k R^G_k`, and the last term is the
//! pose-corrective part (`∂x/∂θ_{j,i} = P_j ∂vec(R_j)/∂θ_{j,i}`). Betas move the rest joints
//! linearly (`∂J/∂β = J_regressor · S`), hence the posed joints and skinning translations:
//! `∂y/∂β_b = Σ_k w_k (∂p_k/∂β_b − R^G_k ∂J_k/∂β_b) + M S_b`.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::{BodyError, Result};
use crate::forward::{Chain, PointRef};
use crate::model::{Body, BodyParams, Posed};

/// Per-joint derivative data shared by all points of one parameter set.
#[derive(Debug, Clone)]
pub(crate) struct ChainDerivs {
    /// World axes `w_{j,i}` (see the module docs).
    pub axes: Vec<[Vector3<f64>; 3]>,
    /// `∂R_j/∂θ_{j,i}` row-major (9 values per `i`), only when the body has posedirs.
    pub d_rot: Vec<[[f64; 9]; 3]>,
    /// `∂t_k/∂β_b = ∂p_k/∂β_b − R^G_k ∂J_k/∂β_b`, layout `(k * K + b)`.
    pub dt_beta: Vec<Vector3<f64>>,
    /// `∂p_k/∂β_b` of the posed joints, layout `(k * K + b)`.
    pub dp_beta: Vec<Vector3<f64>>,
}

impl Body {
    /// Derivative data of a chain (see [`ChainDerivs`]).
    pub(crate) fn chain_derivs(&self, chain: &Chain) -> ChainDerivs {
        let nj = self.num_joints();
        let k = self.num_betas;
        let with_pd = !self.posedirs.is_empty();
        let mut axes = Vec::with_capacity(nj);
        let mut d_rot = Vec::with_capacity(if with_pd { nj } else { 0 });
        for j in 0..nj {
            let dr = behave_geom::rotation::exp_derivative(&chain.theta[j]);
            let rt = chain.rot_local[j].transpose();
            let parent = match self.parents[j] {
                p if p < 0 => Matrix3::identity(),
                p => chain.rot_world[p as usize],
            };
            axes.push(std::array::from_fn(|i| parent * behave_geom::rotation::vee(&(dr[i] * rt))));
            if with_pd {
                d_rot.push(std::array::from_fn(|i| std::array::from_fn(|m| dr[i][(m / 3, m % 3)])));
            }
        }
        // Joint-rest derivatives ∂J_k/∂β_b = Σ_v w_v S[v][c][b].
        let mut dj = vec![Vector3::zeros(); nj * k];
        for (j, row) in self.j_regressor.iter().enumerate() {
            for &(v, w) in row {
                let s = &self.shapedirs[v as usize * 3 * k..(v as usize + 1) * 3 * k];
                for b in 0..k {
                    dj[j * k + b] += Vector3::new(s[b], s[k + b], s[2 * k + b]) * w;
                }
            }
        }
        let mut dp_beta = vec![Vector3::zeros(); nj * k];
        for j in 0..nj {
            for b in 0..k {
                dp_beta[j * k + b] = match self.parents[j] {
                    p if p < 0 => dj[j * k + b],
                    p => {
                        let p = p as usize;
                        dp_beta[p * k + b] + chain.rot_world[p] * (dj[j * k + b] - dj[p * k + b])
                    }
                };
            }
        }
        let dt_beta =
            (0..nj * k).map(|i| dp_beta[i] - chain.rot_world[i / k.max(1)] * dj[i]).collect();
        ChainDerivs { axes, d_rot, dt_beta, dp_beta }
    }
}

/// Reusable per-thread scratch space for [`point_jacobian`].
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    acc_y: Vec<Vector3<f64>>,
    acc_w: Vec<f64>,
    mark: Vec<bool>,
    touched: Vec<usize>,
}

impl Scratch {
    /// Scratch space for a body with `nj` joints.
    pub fn new(nj: usize) -> Self {
        Scratch {
            acc_y: vec![Vector3::zeros(); nj],
            acc_w: vec![0.0; nj],
            mark: vec![false; nj],
            touched: Vec::with_capacity(nj),
        }
    }
}

/// What [`point_jacobian`] evaluates besides the Jacobian rows.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PointEval {
    /// Posed point including `trans`, metres.
    pub y: Vector3<f64>,
    /// Shaped, pose-blended rest point.
    pub x: Vector3<f64>,
    /// Blended skinning rotation part `Σ_k w_k R^G_k`.
    pub m: Matrix3<f64>,
}

/// Poses `pt` and adds its 3 Jacobian rows (w.r.t. `[pose, betas, trans]`) into the zeroed
/// column-major buffer `out` with leading dimension `ld`, at rows `row0..row0 + 3`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn point_jacobian(
    parents: &[i32],
    chain: &Chain,
    d: &ChainDerivs,
    pt: &PointRef,
    scratch: &mut Scratch,
    out: &mut [f64],
    ld: usize,
    row0: usize,
) -> PointEval {
    let nj = parents.len();
    let k = chain.betas.len();
    let x = pt.blended(chain);
    let (m, t) = pt.blend(chain);
    let y = m * x + t + chain.trans;
    // Chain (rotation) part: accumulate Σ w_k A_k x and Σ w_k over each joint's subtree.
    for &(kj, w) in pt.weights {
        let kj = kj as usize;
        let yk = (chain.rot_world[kj] * x + chain.skin_t[kj]) * w;
        let mut j = kj;
        loop {
            if !scratch.mark[j] {
                scratch.mark[j] = true;
                scratch.touched.push(j);
            }
            scratch.acc_y[j] += yk;
            scratch.acc_w[j] += w;
            match parents[j] {
                p if p < 0 => break,
                p => j = p as usize,
            }
        }
    }
    for &j in &scratch.touched {
        let dvec = scratch.acc_y[j] - chain.joints_posed[j] * scratch.acc_w[j];
        for i in 0..3 {
            let g = d.axes[j][i].cross(&dvec);
            let base = (3 * j + i) * ld + row0;
            out[base] += g.x;
            out[base + 1] += g.y;
            out[base + 2] += g.z;
        }
        scratch.acc_y[j] = Vector3::zeros();
        scratch.acc_w[j] = 0.0;
        scratch.mark[j] = false;
    }
    scratch.touched.clear();
    // Pose-corrective part.
    if !pt.posedirs.is_empty() {
        let np = 9 * (nj - 1);
        for j in 1..nj {
            let off = 9 * (j - 1);
            for i in 0..3 {
                let dr = &d.d_rot[j][i];
                let mut dx = Vector3::zeros();
                for c in 0..3 {
                    let row = &pt.posedirs[c * np + off..c * np + off + 9];
                    dx[c] = row.iter().zip(dr).map(|(a, b)| a * b).sum::<f64>();
                }
                let g = m * dx;
                let base = (3 * j + i) * ld + row0;
                out[base] += g.x;
                out[base + 1] += g.y;
                out[base + 2] += g.z;
            }
        }
    }
    // Shape part.
    for b in 0..k {
        let mut g = m * Vector3::new(pt.shapedirs[b], pt.shapedirs[k + b], pt.shapedirs[2 * k + b]);
        for &(kj, w) in pt.weights {
            g += d.dt_beta[kj as usize * k + b] * w;
        }
        let base = (3 * nj + b) * ld + row0;
        out[base] += g.x;
        out[base + 1] += g.y;
        out[base + 2] += g.z;
    }
    // Translation part.
    for c in 0..3 {
        out[(3 * nj + k + c) * ld + row0 + c] += 1.0;
    }
    PointEval { y, x, m }
}

/// Fills the joint Jacobian (3J × P, column-major) of a chain.
pub(crate) fn joint_jacobian(parents: &[i32], chain: &Chain, d: &ChainDerivs) -> DMatrix<f64> {
    let nj = parents.len();
    let k = chain.betas.len();
    let mut jac = DMatrix::zeros(3 * nj, 3 * nj + k + 3);
    for kj in 0..nj {
        let pk = chain.joints_posed[kj];
        let mut a = parents[kj];
        while a >= 0 {
            let j = a as usize;
            let dvec = pk - chain.joints_posed[j];
            for i in 0..3 {
                let g = d.axes[j][i].cross(&dvec);
                for c in 0..3 {
                    jac[(3 * kj + c, 3 * j + i)] = g[c];
                }
            }
            a = parents[j];
        }
        for b in 0..k {
            for c in 0..3 {
                jac[(3 * kj + c, 3 * nj + b)] = d.dp_beta[kj * k + b][c];
            }
        }
        for c in 0..3 {
            jac[(3 * kj + c, 3 * nj + k + c)] = 1.0;
        }
    }
    jac
}

impl Body {
    /// Forward pass with exact Jacobians, for the vertices `vertex_ids` only.
    ///
    /// Returns `(posed, d_vertices, d_joints)`: `posed.vertices` holds the requested vertices in
    /// request order and `posed.joints` all joints (metres, `+ trans`); `d_vertices` is
    /// `3·ids × P` (row `3 i + c` = coordinate `c` of `vertex_ids[i]`), `d_joints` is `3J × P`,
    /// with columns `[pose (3J, radians), betas (K), trans (3, metres)]`, `P = 3J + K + 3`
    /// (all `num_betas` betas, even when `params.betas` is shorter).
    pub fn forward_jacobian(
        &self,
        params: &BodyParams,
        vertex_ids: &[u32],
    ) -> Result<(Posed, DMatrix<f64>, DMatrix<f64>)> {
        let nv = self.num_vertices();
        if let Some(&bad) = vertex_ids.iter().find(|&&v| v as usize >= nv) {
            return Err(BodyError::Invalid(format!(
                "forward_jacobian: vertex id {bad} out of range for {} ({nv} vertices)",
                self.name
            )));
        }
        let chain = self.chain(params)?;
        let d = self.chain_derivs(&chain);
        let n = vertex_ids.len();
        let ld = 3 * n;
        let mut jv = DMatrix::zeros(ld, BodyParams::dim(self));
        let mut scratch = Scratch::new(self.num_joints());
        let mut vertices = Vec::with_capacity(n);
        {
            let out = jv.as_mut_slice();
            for (i, &v) in vertex_ids.iter().enumerate() {
                let pt = PointRef::vertex(self, v as usize);
                let e =
                    point_jacobian(&self.parents, &chain, &d, &pt, &mut scratch, out, ld, 3 * i);
                vertices.push([e.y.x, e.y.y, e.y.z]);
            }
        }
        let jj = joint_jacobian(&self.parents, &chain, &d);
        let joints = chain.joints_posed.iter().map(|p| (p + chain.trans).into()).collect();
        Ok((Posed { vertices, joints }, jv, jj))
    }
}
