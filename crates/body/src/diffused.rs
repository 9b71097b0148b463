//! The diffused body (LoopReg; BEHAVE's `VolumetricSMPL`, reference `behave_format.md` §6.1):
//! skinning weights, shape directions and pose correctives extended from the surface to all of
//! canonical space, so any canonical point `c` (on or off the surface) can be posed as
//! `M(c, θ, β) = Σ_k w_k(c) A_k(θ, β) (c + S(c) β + P(c) f(θ)) + trans`.
//!
//! A regular grid of nodes (default 64³) spans the T-posed mean body's bounding box plus a
//! margin. Each node holds the attributes of its closest surface point (barycentric
//! interpolation of the closest face's vertex attributes), stored compactly as that point's three
//! vertices and barycentric weights; a query point interpolates its 8 surrounding nodes
//! trilinearly, so the attributes are continuous in `c` (piecewise trilinear). Outside the grid
//! the lookup is clamped to the boundary (attributes constant along the clamped axis).
//!
//! Jacobians of the posed points are exact for this interpolant, w.r.t. the parameters
//! `[pose (3J), betas (K), trans (3)]` and w.r.t. the canonical point (for moving correspondences).

use nalgebra::{DMatrix, Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::{BodyError, Result};
use crate::forward::PointRef;
use crate::jacobian::{Scratch, point_jacobian};
use crate::model::{Body, BodyParams};

/// Default grid resolution (nodes per axis), as BEHAVE's `VolumetricSMPL`.
pub const DEFAULT_RES: usize = 64;
/// Default margin around the template's bounding box, metres.
pub const DEFAULT_MARGIN: f64 = 0.1;

/// A body model with its attributes diffused into a canonical-space grid (see the module docs).
#[derive(Debug, Clone)]
pub struct DiffusedBody {
    body: Body,
    /// Grid origin (the first node), metres.
    min: [f64; 3],
    /// Node spacing per axis, metres.
    step: [f64; 3],
    /// Nodes per axis.
    res: usize,
    /// Per node: the three vertices of the closest face.
    node_verts: Vec<[u32; 3]>,
    /// Per node: barycentric weights of the closest point in that face.
    node_bary: Vec<[f64; 3]>,
}

/// Posed points with their exact Jacobians (see [`DiffusedBody::pose_points_jacobian`]).
#[derive(Debug, Clone)]
pub struct DiffusedJacobian {
    /// Posed points, metres.
    pub points: Vec<[f64; 3]>,
    /// `3n × P` w.r.t. `[pose (3J), betas (K), trans (3)]`; row `3 i + r` is coordinate `r` of point `i`.
    pub d_params: DMatrix<f64>,
    /// Per point `∂y/∂c` (row-major: `[r][d] = ∂y_r / ∂c_d`).
    pub d_canonical: Vec<[[f64; 3]; 3]>,
}

/// A sparse combination of vertices `Σ (v, a) attr(v)` and its three spatial derivatives.
type Combo = Vec<(u32, f64)>;

impl DiffusedBody {
    /// Diffuses `body` into a `res³` grid over its template's bounding box grown by `margin`
    /// metres on every side. The body must have faces. Closest points use
    /// `behave_geom::spatial::MeshIndex`.
    pub fn new(body: &Body, res: usize, margin: f64) -> Result<Self> {
        body.validate()?;
        if res < 2 {
            return Err(BodyError::Invalid(format!("diffused body: grid resolution {res} < 2")));
        }
        if body.faces.is_empty() {
            return Err(BodyError::Invalid(format!("diffused body: {} has no faces", body.name)));
        }
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(BodyError::Invalid(format!("diffused body: margin {margin} is invalid")));
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &body.v_template {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        let min: [f64; 3] = std::array::from_fn(|c| lo[c] - margin);
        let step: [f64; 3] =
            std::array::from_fn(|c| ((hi[c] + margin - min[c]) / (res - 1) as f64).max(1e-9));
        let mesh = behave_geom::TriMesh {
            vertices: body.v_template.iter().map(|p| p.map(|x| x as f32)).collect(),
            faces: body.faces.clone(),
            colors: None,
        };
        let index = behave_geom::spatial::MeshIndex::new(&mesh)
            .map_err(|e| BodyError::Invalid(format!("diffused body: {e}")))?;
        let nodes: Vec<[f32; 3]> = (0..res * res * res)
            .map(|n| {
                let (i, j, k) = (n / (res * res), (n / res) % res, n % res);
                [
                    (min[0] + i as f64 * step[0]) as f32,
                    (min[1] + j as f64 * step[1]) as f32,
                    (min[2] + k as f64 * step[2]) as f32,
                ]
            })
            .collect();
        let closest = index.closest_many(&nodes);
        let mut node_verts = Vec::with_capacity(nodes.len());
        let mut node_bary = Vec::with_capacity(nodes.len());
        for (n, cp) in closest.iter().enumerate() {
            let Some(face) = body.faces.get(cp.face as usize) else {
                return Err(BodyError::Invalid(format!(
                    "diffused body: no closest face for node {n}"
                )));
            };
            let b = cp.bary.map(|x| x as f64);
            let s = b[0] + b[1] + b[2];
            node_verts.push(*face);
            node_bary.push(if s > 0.0 && s.is_finite() {
                b.map(|x| x / s)
            } else {
                [1.0, 0.0, 0.0]
            });
        }
        Ok(DiffusedBody { body: body.clone(), min, step, res, node_verts, node_bary })
    }

    /// [`DiffusedBody::new`] with the defaults: 64³ nodes, 0.1 m margin.
    pub fn with_defaults(body: &Body) -> Result<Self> {
        Self::new(body, DEFAULT_RES, DEFAULT_MARGIN)
    }

    /// The underlying body model.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// Grid bounds `(first node, last node)`, metres.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let r = (self.res - 1) as f64;
        (self.min, std::array::from_fn(|c| self.min[c] + r * self.step[c]))
    }

    /// Nodes per axis.
    pub fn resolution(&self) -> usize {
        self.res
    }

    /// The vertex combination of the diffused attributes at `c` and its gradient combinations
    /// `∂/∂c_x, ∂/∂c_y, ∂/∂c_z`.
    fn combos(&self, c: &[f64; 3]) -> (Combo, [Combo; 3]) {
        let n = self.res;
        let mut base = [0usize; 3];
        let mut frac = [0.0f64; 3];
        let mut inside = [true; 3];
        for a in 0..3 {
            let u = (c[a] - self.min[a]) / self.step[a];
            let top = (n - 1) as f64;
            let uc = if u.is_finite() { u.clamp(0.0, top) } else { 0.0 };
            inside[a] = u.is_finite() && u > 0.0 && u < top;
            let b = (uc.floor() as usize).min(n - 2);
            base[a] = b;
            frac[a] = uc - b as f64;
        }
        let mut val = Vec::with_capacity(24);
        let mut grad: [Combo; 3] = std::array::from_fn(|_| Vec::with_capacity(24));
        for c in behave_geom::spatial::trilinear_corners(frac, inside, self.step) {
            let o = c.offset;
            let node = ((base[0] + o[0]) * n + base[1] + o[1]) * n + base[2] + o[2];
            let (w, g) = (c.weight, c.gradient);
            for t in 0..3 {
                let v = self.node_verts[node][t];
                let b = self.node_bary[node][t];
                if w != 0.0 {
                    val.push((v, w * b));
                }
                for a in 0..3 {
                    if g[a] != 0.0 {
                        grad[a].push((v, g[a] * b));
                    }
                }
            }
        }
        (val, grad)
    }

    /// Diffused per-point model data at `c`: (weights, shapedirs 3K, posedirs 3P or empty).
    fn attributes(&self, combo: &Combo) -> (Vec<(u16, f64)>, Vec<f64>, Vec<f64>) {
        let b = &self.body;
        let k3 = 3 * b.num_betas;
        let p3 = if b.posedirs.is_empty() { 0 } else { 27 * (b.num_joints() - 1) };
        let mut dense_w = vec![0.0; b.num_joints()];
        let mut sd = vec![0.0; k3];
        let mut pd = vec![0.0; p3];
        for &(v, a) in combo {
            let v = v as usize;
            for &(j, w) in &b.weights[v] {
                dense_w[j as usize] += a * w;
            }
            for (o, s) in sd.iter_mut().zip(&b.shapedirs[v * k3..(v + 1) * k3]) {
                *o += a * s;
            }
            if p3 > 0 {
                for (o, s) in pd.iter_mut().zip(&b.posedirs[v * p3..(v + 1) * p3]) {
                    *o += a * s;
                }
            }
        }
        let weights = dense_w
            .iter()
            .enumerate()
            .filter(|e| *e.1 != 0.0)
            .map(|(j, &w)| (j as u16, w))
            .collect();
        (weights, sd, pd)
    }

    fn check_points(canonical: &[[f64; 3]]) -> Result<()> {
        match canonical.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            Some(i) => {
                Err(BodyError::Invalid(format!("diffused body: canonical point {i} is not finite")))
            }
            None => Ok(()),
        }
    }

    /// Poses canonical points: `M(c, θ, β)` for each `c` (metres, model frame + `trans`).
    pub fn pose_points(
        &self,
        canonical: &[[f64; 3]],
        params: &BodyParams,
    ) -> Result<Vec<[f64; 3]>> {
        Self::check_points(canonical)?;
        let chain = self.body.chain(params)?;
        Ok(canonical
            .par_iter()
            .map(|c| {
                let (combo, _) = self.combos(c);
                let (w, sd, pd) = self.attributes(&combo);
                let pt = PointRef { rest: *c, weights: &w, shapedirs: &sd, posedirs: &pd };
                let x = pt.blended(&chain);
                let (m, t) = pt.blend(&chain);
                (m * x + t + chain.trans).into()
            })
            .collect())
    }

    /// Poses canonical points with exact Jacobians w.r.t. the parameters and the canonical point.
    pub fn pose_points_jacobian(
        &self,
        canonical: &[[f64; 3]],
        params: &BodyParams,
    ) -> Result<DiffusedJacobian> {
        Self::check_points(canonical)?;
        let b = &self.body;
        let chain = b.chain(params)?;
        let d = b.chain_derivs(&chain);
        let n = canonical.len();
        let ld = 3 * n;
        let mut d_params = DMatrix::zeros(ld, BodyParams::dim(b));
        let mut scratch = Scratch::new(b.num_joints());
        let mut points = Vec::with_capacity(n);
        let mut d_canonical = Vec::with_capacity(n);
        let out = d_params.as_mut_slice();
        for (i, c) in canonical.iter().enumerate() {
            let (combo, grads) = self.combos(c);
            let (w, sd, pd) = self.attributes(&combo);
            let pt = PointRef { rest: *c, weights: &w, shapedirs: &sd, posedirs: &pd };
            let e = point_jacobian(&b.parents, &chain, &d, &pt, &mut scratch, out, ld, 3 * i);
            points.push([e.y.x, e.y.y, e.y.z]);
            // ∂y/∂c_a = Σ_m g_a,m [Σ_k W_mk (R_k x + t_k) + M (S_m β + P_m f)] + M e_a.
            let mut jc = e.m;
            for (a, g) in grads.iter().enumerate() {
                let mut q = Vector3::zeros();
                for &(v, ga) in g {
                    let vp = PointRef::vertex(b, v as usize);
                    let mut u = Vector3::zeros();
                    for &(j, wj) in vp.weights {
                        let j = j as usize;
                        u += (chain.rot_world[j] * e.x + chain.skin_t[j]) * wj;
                    }
                    let shift = vp.blended(&chain) - Vector3::from(vp.rest);
                    q += (u + e.m * shift) * ga;
                }
                for r in 0..3 {
                    jc[(r, a)] += q[r];
                }
            }
            d_canonical.push(to_rows(&jc));
        }
        Ok(DiffusedJacobian { points, d_params, d_canonical })
    }
}

fn to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}
