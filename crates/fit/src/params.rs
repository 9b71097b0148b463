//! The unknowns of a frame fit and how the solver's flat parameter vector maps onto them.
//!
//! Layout of the increment vector δ (length [`Layout::total`]):
//! `[body pose (3J, axis-angle per joint, joint 0 = global orientation), betas (K), body
//! translation (3), object rotation increment ω (3), object translation (3)]`.
//! Body parameters are updated additively (the body crate's Jacobians are with respect to the
//! axis-angle values); the object rotation is updated on the manifold, `R ← exp(ω) R`, so its
//! Jacobian is always taken at `ω = 0`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Index ranges of the parameter blocks in the flat vector (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of body joints J.
    pub joints: usize,
    /// Number of shape coefficients K.
    pub betas: usize,
}

impl Layout {
    /// A layout for a body with `joints` joints and `betas` shape coefficients.
    pub fn new(joints: usize, betas: usize) -> Layout {
        Layout { joints, betas }
    }
    /// Number of body parameters `3J + K + 3` (the body crate's Jacobian width).
    pub fn body_len(&self) -> usize {
        3 * self.joints + self.betas + 3
    }
    /// Start of the betas.
    pub fn betas_start(&self) -> usize {
        3 * self.joints
    }
    /// Start of the body translation.
    pub fn trans_start(&self) -> usize {
        3 * self.joints + self.betas
    }
    /// Start of the object rotation increment ω.
    pub fn obj_rot_start(&self) -> usize {
        self.body_len()
    }
    /// Start of the object translation.
    pub fn obj_trans_start(&self) -> usize {
        self.body_len() + 3
    }
    /// Total number of parameters.
    pub fn total(&self) -> usize {
        self.body_len() + 6
    }
}

/// Which parameter blocks the solver may change (`true` = optimised, `false` = frozen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Blocks {
    /// Global orientation (pose of joint 0).
    pub global_orient: bool,
    /// Pose of joints 1..J.
    pub body_pose: bool,
    /// Shape coefficients.
    pub betas: bool,
    /// Body translation.
    pub trans: bool,
    /// Object rotation.
    pub obj_rot: bool,
    /// Object translation.
    pub obj_trans: bool,
}

impl Default for Blocks {
    fn default() -> Self {
        Blocks::all()
    }
}

impl Blocks {
    /// Every block free.
    pub fn all() -> Blocks {
        Blocks {
            global_orient: true,
            body_pose: true,
            betas: true,
            trans: true,
            obj_rot: true,
            obj_trans: true,
        }
    }
    /// Only the body blocks free.
    pub fn body_only() -> Blocks {
        Blocks { obj_rot: false, obj_trans: false, ..Blocks::all() }
    }
    /// Only the object blocks free.
    pub fn object_only() -> Blocks {
        Blocks {
            global_orient: false,
            body_pose: false,
            betas: false,
            trans: false,
            obj_rot: true,
            obj_trans: true,
        }
    }
    /// The indices of the free parameters under `layout`, ascending.
    pub fn active(&self, layout: &Layout) -> Vec<usize> {
        let mut v = Vec::with_capacity(layout.total());
        let mut push = |on: bool, r: std::ops::Range<usize>| {
            if on {
                v.extend(r);
            }
        };
        push(self.global_orient, 0..3);
        push(self.body_pose, 3..3 * layout.joints);
        push(self.betas, layout.betas_start()..layout.trans_start());
        push(self.trans, layout.trans_start()..layout.body_len());
        push(self.obj_rot, layout.obj_rot_start()..layout.obj_trans_start());
        push(self.obj_trans, layout.obj_trans_start()..layout.total());
        v
    }
}

/// The current estimate of one frame: body parameters and object pose.
///
/// The object pose follows BEHAVE's convention (reference `behave_format.md` §3.2): a vertex of
/// the *centred* template `x_c` sits at `obj_rot · x_c + obj_trans` in world (k1 camera) metres.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Body parameters `[pose (3J), betas (K), trans (3)]` (radians, unitless, metres).
    pub body: Vec<f64>,
    /// Object rotation (centred template → world).
    pub obj_rot: Matrix3<f64>,
    /// Object translation, metres.
    pub obj_trans: Vector3<f64>,
}

impl State {
    /// The rest state: zero pose and shape, zero translation, identity object pose.
    pub fn zeros(layout: &Layout) -> State {
        State {
            body: vec![0.0; layout.body_len()],
            obj_rot: Matrix3::identity(),
            obj_trans: Vector3::zeros(),
        }
    }
    /// The body pose (3J axis-angle values).
    pub fn pose<'a>(&'a self, layout: &Layout) -> &'a [f64] {
        &self.body[..3 * layout.joints]
    }
    /// The shape coefficients.
    pub fn betas<'a>(&'a self, layout: &Layout) -> &'a [f64] {
        &self.body[layout.betas_start()..layout.trans_start()]
    }
    /// The body translation, metres.
    pub fn trans(&self, layout: &Layout) -> [f64; 3] {
        let t = layout.trans_start();
        [self.body[t], self.body[t + 1], self.body[t + 2]]
    }
    /// Applies an increment `delta` given on the `active` indices (see [`Blocks::active`]).
    pub fn apply(&self, layout: &Layout, active: &[usize], delta: &[f64]) -> State {
        let mut full = vec![0.0; layout.total()];
        for (&i, &d) in active.iter().zip(delta) {
            full[i] = d;
        }
        self.apply_full(layout, &full)
    }
    /// Applies a full-length increment (frozen entries must be 0).
    pub fn apply_full(&self, layout: &Layout, full: &[f64]) -> State {
        let mut s = self.clone();
        for (b, d) in s.body.iter_mut().zip(full) {
            *b += d;
        }
        let r = layout.obj_rot_start();
        let w = Vector3::new(full[r], full[r + 1], full[r + 2]);
        s.obj_rot = behave_geom::rotation::exp(&w) * self.obj_rot;
        let t = layout.obj_trans_start();
        s.obj_trans += Vector3::new(full[t], full[t + 1], full[t + 2]);
        s
    }
    /// True when every value is finite.
    pub fn is_finite(&self) -> bool {
        self.body.iter().all(|x| x.is_finite())
            && self.obj_rot.iter().all(|x| x.is_finite())
            && self.obj_trans.iter().all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn active_indices_follow_blocks() {
        let l = Layout::new(4, 2);
        assert_eq!(l.total(), 12 + 2 + 3 + 6);
        assert_eq!(Blocks::all().active(&l), (0..l.total()).collect::<Vec<_>>());
        assert_eq!(Blocks::object_only().active(&l), (17..23).collect::<Vec<_>>());
        let b = Blocks { body_pose: false, betas: false, ..Blocks::body_only() };
        assert_eq!(b.active(&l), vec![0, 1, 2, 14, 15, 16]);
    }

    #[test]
    fn rotation_increment_is_left_multiplied() {
        let l = Layout::new(1, 0);
        let mut s = State::zeros(&l);
        s.obj_rot = behave_geom::rotation::exp(&Vector3::new(0.0, 0.0, 0.5));
        let idx: Vec<usize> = (l.obj_rot_start()..l.total()).collect();
        let s2 = s.apply(&l, &idx, &[0.0, 0.0, 0.25, 1.0, 0.0, 0.0]);
        let want = behave_geom::rotation::exp(&Vector3::new(0.0, 0.0, 0.75));
        assert!((s2.obj_rot - want).norm() < 1e-12);
        assert_eq!(s2.obj_trans, Vector3::new(1.0, 0.0, 0.0));
    }
}
