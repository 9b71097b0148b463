//! Test helpers: a small articulated toy body (a chain with rigidly attached vertex boxes and
//! finite-difference Jacobians) and a finite-difference checker for [`Term`] Jacobians.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::error::Result;
use crate::model::{BodyModel, Eval, KeypointSource, PosedBody};
use crate::params::{Blocks, Layout, State};
use crate::solver::{Residuals, Term};
use behave_geom::rotation;

/// A chain of `joints` joints along +y; each joint carries a box of 8 vertices (12 triangles).
/// Betas: 0 = bone length, 1 = box size.
pub struct ToyBody {
    joints: usize,
    parents: Vec<i32>,
    faces: Vec<[u32; 3]>,
    keypoints: Vec<KeypointSource>,
}

const BOX: [[f64; 3]; 8] = [
    [-1., -1., -1.],
    [1., -1., -1.],
    [1., 1., -1.],
    [-1., 1., -1.],
    [-1., -1., 1.],
    [1., -1., 1.],
    [1., 1., 1.],
    [-1., 1., 1.],
];
const BOX_FACES: [[u32; 3]; 12] = [
    [0, 2, 1],
    [0, 3, 2],
    [4, 5, 6],
    [4, 6, 7],
    [0, 1, 5],
    [0, 5, 4],
    [2, 3, 7],
    [2, 7, 6],
    [1, 2, 6],
    [1, 6, 5],
    [0, 4, 7],
    [0, 7, 3],
];

impl ToyBody {
    /// A chain of `joints` joints.
    pub fn new(joints: usize) -> ToyBody {
        let parents = (0..joints as i32).map(|j| j - 1).collect();
        let mut faces = Vec::new();
        for j in 0..joints as u32 {
            faces.extend(BOX_FACES.iter().map(|f| [f[0] + 8 * j, f[1] + 8 * j, f[2] + 8 * j]));
        }
        let mut keypoints: Vec<KeypointSource> = (0..joints).map(KeypointSource::Joint).collect();
        keypoints.push(KeypointSource::Vertices(vec![(6, 0.5), (8 * (joints as u32 - 1), 0.5)]));
        ToyBody { joints, parents, faces, keypoints }
    }
}

impl BodyModel for ToyBody {
    fn num_joints(&self) -> usize {
        self.joints
    }
    fn num_betas(&self) -> usize {
        2
    }
    fn num_vertices(&self) -> usize {
        8 * self.joints
    }
    fn faces(&self) -> &[[u32; 3]] {
        &self.faces
    }
    fn parents(&self) -> &[i32] {
        &self.parents
    }
    fn keypoints(&self) -> &[KeypointSource] {
        &self.keypoints
    }
    fn forward(&self, p: &[f64]) -> Result<PosedBody> {
        let l = self.layout();
        let b = &p[l.betas_start()..l.trans_start()];
        let t = Vector3::new(p[l.trans_start()], p[l.trans_start() + 1], p[l.trans_start() + 2]);
        let bone = 0.3 * (1.0 + 0.3 * b[0]);
        let size = 0.08 * (1.0 + 0.3 * b[1]);
        let mut rots: Vec<Matrix3<f64>> = Vec::new();
        let mut pos: Vec<Vector3<f64>> = Vec::new();
        for j in 0..self.joints {
            let r = rotation::exp(&Vector3::new(p[3 * j], p[3 * j + 1], p[3 * j + 2]));
            if j == 0 {
                rots.push(r);
                pos.push(t);
            } else {
                let g = rots[j - 1] * r;
                pos.push(pos[j - 1] + rots[j - 1] * Vector3::new(0.0, bone, 0.0));
                rots.push(g);
            }
        }
        let mut vertices = Vec::new();
        for j in 0..self.joints {
            for c in BOX {
                let o = Vector3::new(c[0] * size, c[1] * size + 0.5 * bone, c[2] * size * 0.7);
                let x = pos[j] + rots[j] * o;
                vertices.push([x.x, x.y, x.z]);
            }
        }
        Ok(PosedBody { vertices, joints: pos.iter().map(|x| [x.x, x.y, x.z]).collect() })
    }
    fn forward_jacobian(
        &self,
        p: &[f64],
        ids: &[u32],
    ) -> Result<(PosedBody, DMatrix<f64>, DMatrix<f64>)> {
        let n = p.len();
        let posed = self.forward(p)?;
        let mut vj = DMatrix::zeros(3 * ids.len(), n);
        let mut jj = DMatrix::zeros(3 * self.joints, n);
        let h = 1e-6;
        for c in 0..n {
            let mut a = p.to_vec();
            let mut b = p.to_vec();
            a[c] += h;
            b[c] -= h;
            let (fa, fb) = (self.forward(&a)?, self.forward(&b)?);
            for (k, &v) in ids.iter().enumerate() {
                for d in 0..3 {
                    vj[(3 * k + d, c)] =
                        (fa.vertices[v as usize][d] - fb.vertices[v as usize][d]) / (2.0 * h);
                }
            }
            for j in 0..self.joints {
                for d in 0..3 {
                    jj[(3 * j + d, c)] = (fa.joints[j][d] - fb.joints[j][d]) / (2.0 * h);
                }
            }
        }
        Ok((posed, vj, jj))
    }
}

/// Checks a term's Jacobian against central finite differences of its residuals over every free
/// parameter (object rotation perturbed on the manifold, `exp(±h e_i) R`). The term must already
/// be prepared. Returns the largest absolute difference.
pub fn fd_check(term: &dyn Term, model: &dyn BodyModel, state: &State, blocks: Blocks) -> f64 {
    let layout: Layout = model.layout();
    let mut ids = Vec::new();
    term.vertices_needed(&mut ids);
    ids.sort_unstable();
    ids.dedup();
    let use_body = term.uses_body();
    let e = Eval::new(model, state, use_body, Some(&ids)).unwrap();
    let mut e = e;
    e.with_jacobian = true;
    let mut base = Residuals::new(layout.total(), true);
    term.evaluate(&e, &mut base).unwrap();
    assert!(!base.is_empty(), "term {} produced no residuals", term.name());
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for i in blocks.active(&layout) {
        let mut d = vec![0.0; layout.total()];
        d[i] = h;
        let sp = state.apply_full(&layout, &d);
        d[i] = -h;
        let sm = state.apply_full(&layout, &d);
        let eval = |s: &State| {
            let e = Eval::new(model, s, use_body, None).unwrap();
            let mut r = Residuals::new(layout.total(), false);
            term.evaluate(&e, &mut r).unwrap();
            r.r
        };
        let (rp, rm) = (eval(&sp), eval(&sm));
        assert_eq!(rp.len(), base.len());
        for k in 0..base.len() {
            let fd = (rp[k] - rm[k]) / (2.0 * h);
            let an = base.j[k * layout.total() + i];
            worst = worst.max((fd - an).abs() / (1.0 + fd.abs()));
        }
    }
    worst
}

/// A camera at `centre` looking at `target` (Kinect axes: x right, y down, z forward), 640×480.
pub fn look_at(centre: [f64; 3], target: [f64; 3]) -> behave_geom::Camera {
    let c = Vector3::from(centre);
    let z = (Vector3::from(target) - c).normalize();
    let down = Vector3::new(0.0, 1.0, 0.0);
    let x = down.cross(&z).normalize();
    let y = z.cross(&x);
    let r = Matrix3::from_columns(&[x, y, z]);
    let k = behave_geom::Intrinsics::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0);
    behave_geom::Camera::new(k, behave_geom::Rigid::new(r, c))
}

/// Four cameras on a 2.2 m ring around `target`, at its height.
pub fn ring(target: [f64; 3]) -> Vec<behave_geom::Camera> {
    (0..4)
        .map(|i| {
            let a = i as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
            let c = [target[0] + 2.2 * a.sin(), target[1] - 0.3, target[2] - 2.2 * a.cos()];
            look_at(c, target)
        })
        .collect()
}

/// The body crate's small synthetic body, with BODY_25 keypoints mapped to joints (tests only).
pub fn synthetic_body() -> behave_body::Body {
    let mut b = behave_body::synthetic::body(&behave_body::synthetic::SyntheticSpec::small());
    // BODY_25 → SMPL joint (face keypoints on the head, feet on the ankles/feet).
    let map =
        [15, 12, 17, 19, 21, 16, 18, 20, 0, 2, 5, 8, 1, 4, 7, 15, 15, 15, 15, 10, 10, 7, 11, 11, 8];
    b.keypoints = Some(map.iter().map(|&j| KeypointSource::Joint(j)).collect());
    b
}

/// A plausible state for the synthetic body: upright in front of the k1-like cameras.
pub fn body_state(body: &dyn BodyModel, seed: u64) -> State {
    let l = body.layout();
    let mut s = State::zeros(&l);
    let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut rnd = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((x >> 33) as f64 / (1u64 << 31) as f64) - 0.5
    };
    let w = rotation::log(
        &(Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
            * rotation::exp(&Vector3::new(0.0, 0.4 * rnd(), 0.0))),
    );
    s.body[..3].copy_from_slice(w.as_slice());
    for i in 3..3 * l.joints {
        s.body[i] = 0.3 * rnd();
    }
    for k in l.betas_start()..l.trans_start() {
        s.body[k] = rnd();
    }
    s.body[l.trans_start()..l.body_len()].copy_from_slice(&[0.05, 0.9, 2.4]);
    s.obj_rot = rotation::exp(&Vector3::new(0.3, -0.5, 0.2));
    s.obj_trans = Vector3::new(0.3, 0.1, 2.0);
    s
}
