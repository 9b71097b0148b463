//! Joint-only kinematics on a [`Body`]'s tree: forward kinematics, named postures, and a damped
//! least-squares IK for arm and leg chains.
//!
//! Forward kinematics here reproduces [`Body::forward`]'s posed joints exactly (LBS joints are
//! the kinematic chain of the shaped rest joints), at a fraction of the cost, so the IK can use
//! central differences. Angle conventions (SMPL frame: Y up, facing +Z, left = +X, T-pose):
//! hip flexion (thigh forward) = −x rotation, knee flexion = +x, spine flexion (bend forward) =
//! +x, left shoulder adduction (arm down) = −z (right: +z), left elbow flexion = −y (right: +y).

use behave_body::{Body, BodyParams};
use behave_geom::rotation;
use nalgebra::{Matrix3, Vector3};

use crate::error::{Result, SynthError};

mod ik;
pub use ik::{Avoid, AxisGoal, Goal, solve_ik_goals};

/// SMPL joint indices used by the scripts.
pub mod j {
    /// Pelvis (root).
    pub const PELVIS: usize = 0;
    /// Left hip.
    pub const L_HIP: usize = 1;
    /// Right hip.
    pub const R_HIP: usize = 2;
    /// Lower spine.
    pub const SPINE1: usize = 3;
    /// Left knee.
    pub const L_KNEE: usize = 4;
    /// Right knee.
    pub const R_KNEE: usize = 5;
    /// Middle spine.
    pub const SPINE2: usize = 6;
    /// Left ankle.
    pub const L_ANKLE: usize = 7;
    /// Right ankle.
    pub const R_ANKLE: usize = 8;
    /// Upper spine.
    pub const SPINE3: usize = 9;
    /// Left foot (toes).
    pub const L_FOOT: usize = 10;
    /// Right foot (toes).
    pub const R_FOOT: usize = 11;
    /// Neck.
    pub const NECK: usize = 12;
    /// Head.
    pub const HEAD: usize = 15;
    /// Left shoulder.
    pub const L_SHOULDER: usize = 16;
    /// Right shoulder.
    pub const R_SHOULDER: usize = 17;
    /// Left elbow.
    pub const L_ELBOW: usize = 18;
    /// Right elbow.
    pub const R_ELBOW: usize = 19;
    /// Left wrist.
    pub const L_WRIST: usize = 20;
    /// Right wrist.
    pub const R_WRIST: usize = 21;
    /// Left hand (palm).
    pub const L_HAND: usize = 22;
    /// Right hand (palm).
    pub const R_HAND: usize = 23;
}

/// The shaped rest skeleton of one subject.
#[derive(Debug, Clone)]
pub struct Skeleton {
    /// Parent of each joint (`-1` for the root).
    pub parents: Vec<i32>,
    /// Shaped rest joints (metres, SMPL frame, no translation).
    pub rest: Vec<Vector3<f64>>,
}

/// World rotations and positions of all joints.
#[derive(Debug, Clone)]
pub struct JointFrames {
    /// World rotation of each joint.
    pub rot: Vec<Matrix3<f64>>,
    /// World position of each joint, metres.
    pub pos: Vec<Vector3<f64>>,
}

impl Skeleton {
    /// The rest skeleton of `body` with shape `betas` (needs SMPL's 24-joint tree).
    pub fn new(body: &Body, betas: &[f64]) -> Result<Skeleton> {
        if body.num_joints() != 24 {
            return Err(SynthError::Arg(format!(
                "body {} has {} joints; the simulator scripts SMPL's 24-joint tree",
                body.name,
                body.num_joints()
            )));
        }
        let mut p = BodyParams::zeros(body);
        p.betas = betas.iter().copied().take(body.num_betas).collect();
        let posed =
            body.forward(&p).map_err(|e| SynthError::Other(format!("body forward: {e}")))?;
        Ok(Skeleton {
            parents: body.parents.clone(),
            rest: posed.joints.iter().map(|j| Vector3::from(*j)).collect(),
        })
    }

    /// Forward kinematics of `pose` (3 per joint, axis-angle) plus `trans` (metres).
    pub fn fk(&self, pose: &[f64], trans: &Vector3<f64>) -> JointFrames {
        let n = self.parents.len();
        let mut rot = Vec::with_capacity(n);
        let mut pos = Vec::with_capacity(n);
        for k in 0..n {
            let w = Vector3::new(pose[3 * k], pose[3 * k + 1], pose[3 * k + 2]);
            let r = rotation::exp(&w);
            let p = self.parents[k];
            if p < 0 {
                rot.push(r);
                pos.push(self.rest[k] + trans);
            } else {
                let p = p as usize;
                let pr: Matrix3<f64> = rot[p];
                let pp: Vector3<f64> = pos[p];
                pos.push(pp + pr * (self.rest[k] - self.rest[p]));
                rot.push(pr * r);
            }
        }
        JointFrames { rot, pos }
    }
}

/// One IK degree of freedom: pose parameter index with its limits (radians).
#[derive(Debug, Clone, Copy)]
pub struct Dof {
    /// Index into the 72-D pose.
    pub index: usize,
    /// Lower limit, radians.
    pub lo: f64,
    /// Upper limit, radians.
    pub hi: f64,
}

const fn dof(index: usize, lo: f64, hi: f64) -> Dof {
    Dof { index, lo, hi }
}

/// Range of motion of every non-root joint: bounds `[lo, hi]` (radians) of each axis-angle
/// component in the parent frame (SMPL axes), after the usual clinical ranges: hip flexion up to
/// 120° and extension 35°, knee 0–145°, spine segments ±25–35° (three of them), shoulders about
/// ±100° per component (the arm hangs at 72° of adduction), elbow flexion 0–150°, wrists ±45°.
/// The simulator's postures and IK stay inside these bounds (tested).
pub const JOINT_LIMITS: [[[f64; 2]; 3]; 24] = {
    const S: [[f64; 2]; 3] = [[-0.45, 0.6], [-0.45, 0.45], [-0.35, 0.35]];
    const HIP: [[f64; 2]; 3] = [[-2.1, 0.6], [-0.7, 0.7], [-0.8, 0.8]];
    const KNEE: [[f64; 2]; 3] = [[-0.05, 2.5], [-0.3, 0.3], [-0.3, 0.3]];
    const ANKLE: [[f64; 2]; 3] = [[-0.8, 0.8], [-0.5, 0.5], [-0.5, 0.5]];
    const FOOT: [[f64; 2]; 3] = [[-0.5, 0.5], [-0.3, 0.3], [-0.3, 0.3]];
    const NECK: [[f64; 2]; 3] = [[-0.6, 0.6], [-0.8, 0.8], [-0.5, 0.5]];
    const COLLAR: [[f64; 2]; 3] = [[-0.4, 0.4], [-0.4, 0.4], [-0.4, 0.4]];
    const SHOULDER: [[f64; 2]; 3] = [[-1.7, 1.7], [-1.8, 1.8], [-1.8, 1.8]];
    const L_ELBOW: [[f64; 2]; 3] = [[-0.3, 0.3], [-2.6, 0.0], [-0.3, 0.3]];
    const R_ELBOW: [[f64; 2]; 3] = [[-0.3, 0.3], [0.0, 2.6], [-0.3, 0.3]];
    const WRIST: [[f64; 2]; 3] = [[-0.8, 0.8], [-0.8, 0.8], [-0.8, 0.8]];
    const HAND: [[f64; 2]; 3] = [[-0.3, 0.3], [-0.3, 0.3], [-0.3, 0.3]];
    const FREE: [[f64; 2]; 3] = [[-7.0, 7.0], [-7.0, 7.0], [-7.0, 7.0]];
    [
        FREE, HIP, HIP, S, KNEE, KNEE, S, ANKLE, ANKLE, S, FOOT, FOOT, NECK, COLLAR, COLLAR, NECK,
        SHOULDER, SHOULDER, L_ELBOW, R_ELBOW, WRIST, WRIST, HAND, HAND,
    ]
};

/// The first pose component outside [`JOINT_LIMITS`] as `(joint, component, value)`, if any.
pub fn limit_violation(pose: &[f64]) -> Option<(usize, usize, f64)> {
    (1..24.min(pose.len() / 3)).find_map(|k| {
        (0..3).find_map(|c| {
            let v = pose[3 * k + c];
            let [lo, hi] = JOINT_LIMITS[k][c];
            (v < lo - 1e-9 || v > hi + 1e-9).then_some((k, c, v))
        })
    })
}

/// The IK degree of freedom for component `c` of joint `k`, with the [`JOINT_LIMITS`] bounds.
pub fn limited(k: usize, c: usize) -> Dof {
    let [lo, hi] = JOINT_LIMITS[k][c];
    dof(3 * k + c, lo, hi)
}

/// The arm chain of side `left` (shoulder 3 DOF, elbow flexion), with joint limits.
pub fn arm_dofs(left: bool) -> [Dof; 4] {
    let (s, e) = if left { (j::L_SHOULDER, j::L_ELBOW) } else { (j::R_SHOULDER, j::R_ELBOW) };
    [limited(s, 0), limited(s, 1), limited(s, 2), limited(e, 1)]
}

/// The leg chain of side `left` (hip 3 DOF, knee flexion), with joint limits.
pub fn leg_dofs(left: bool) -> [Dof; 4] {
    let (h, k) = if left { (j::L_HIP, j::L_KNEE) } else { (j::R_HIP, j::R_KNEE) };
    [limited(h, 0), limited(h, 1), limited(h, 2), limited(k, 0)]
}

/// Spine flexion and twist of the three spine joints (the torso helps the arms reach).
pub fn spine_dofs() -> [Dof; 6] {
    [
        limited(j::SPINE1, 0),
        limited(j::SPINE2, 0),
        limited(j::SPINE3, 0),
        limited(j::SPINE1, 1),
        limited(j::SPINE2, 1),
        limited(j::SPINE3, 1),
    ]
}

/// A body posture by named angles (radians), turned into SMPL pose vectors by [`Posture::pose`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Posture {
    /// Forward tilt of the pelvis (a stoop), radians. The thighs tilt with it unless the hips
    /// extend by as much: `hip_flex` is relative to the pelvis, so `hip_flex = pelvis_pitch`
    /// keeps the thighs vertical.
    pub pelvis_pitch: f64,
    /// Forward bend of the whole spine (split over spine1..3).
    pub spine_flex: f64,
    /// Sideways twist of the spine (about the vertical), split over spine1..3.
    pub spine_twist: f64,
    /// Hip flexion `[left, right]` (thigh forward).
    pub hip_flex: [f64; 2],
    /// Knee flexion `[left, right]`.
    pub knee_flex: [f64; 2],
    /// Ankle dorsiflexion `[left, right]`.
    pub ankle_flex: [f64; 2],
    /// Shoulder adduction `[left, right]` (0 = T-pose, about 1.3 = arms down).
    pub shoulder_down: [f64; 2],
    /// Shoulder forward swing `[left, right]`.
    pub shoulder_fwd: [f64; 2],
    /// Elbow flexion `[left, right]`.
    pub elbow_flex: [f64; 2],
    /// Head nod (forward).
    pub head_flex: f64,
}

impl Posture {
    /// The relaxed standing posture: arms down at the sides, slightly bent elbows.
    pub fn standing() -> Posture {
        Posture { shoulder_down: [1.25, 1.25], elbow_flex: [0.25, 0.25], ..Default::default() }
    }

    /// Linear interpolation `a + (b − a) w` of every angle.
    pub fn lerp(&self, b: &Posture, w: f64) -> Posture {
        let l = |x: f64, y: f64| x + (y - x) * w;
        let l2 = |x: [f64; 2], y: [f64; 2]| [l(x[0], y[0]), l(x[1], y[1])];
        Posture {
            pelvis_pitch: l(self.pelvis_pitch, b.pelvis_pitch),
            spine_flex: l(self.spine_flex, b.spine_flex),
            spine_twist: l(self.spine_twist, b.spine_twist),
            hip_flex: l2(self.hip_flex, b.hip_flex),
            knee_flex: l2(self.knee_flex, b.knee_flex),
            ankle_flex: l2(self.ankle_flex, b.ankle_flex),
            shoulder_down: l2(self.shoulder_down, b.shoulder_down),
            shoulder_fwd: l2(self.shoulder_fwd, b.shoulder_fwd),
            elbow_flex: l2(self.elbow_flex, b.elbow_flex),
            head_flex: l(self.head_flex, b.head_flex),
        }
    }

    /// The 72-D SMPL pose of this posture with root axis-angle `root` (the pelvis pitch is
    /// applied in the pelvis frame, after `root`), within [`JOINT_LIMITS`].
    pub fn pose(&self, root: &Vector3<f64>) -> Vec<f64> {
        let mut p = vec![0.0; 72];
        let mut set = |k: usize, w: [f64; 3]| p[3 * k..3 * k + 3].copy_from_slice(&w);
        let root = if self.pelvis_pitch == 0.0 {
            *root
        } else {
            rotation::log(
                &(rotation::exp(root) * rotation::exp(&Vector3::new(self.pelvis_pitch, 0.0, 0.0))),
            )
        };
        set(j::PELVIS, [root.x, root.y, root.z]);
        for s in [j::SPINE1, j::SPINE2, j::SPINE3] {
            set(s, [self.spine_flex / 3.0, self.spine_twist / 3.0, 0.0]);
        }
        set(j::NECK, [self.head_flex * 0.5, 0.0, 0.0]);
        set(j::HEAD, [self.head_flex * 0.5, 0.0, 0.0]);
        for (i, left) in [(0usize, true), (1, false)] {
            let sg = if left { -1.0 } else { 1.0 };
            let (hip, knee, ankle) = if left {
                (j::L_HIP, j::L_KNEE, j::L_ANKLE)
            } else {
                (j::R_HIP, j::R_KNEE, j::R_ANKLE)
            };
            let (sh, el) =
                if left { (j::L_SHOULDER, j::L_ELBOW) } else { (j::R_SHOULDER, j::R_ELBOW) };
            set(hip, [-self.hip_flex[i], 0.0, 0.0]);
            set(knee, [self.knee_flex[i], 0.0, 0.0]);
            set(ankle, [-self.ankle_flex[i] * 0.5, 0.0, 0.0]);
            // Shoulder: adduction (about z) brings the arm down, then a swing about x moves it
            // forward (both applied in the parent frame).
            let r = rotation::exp(&Vector3::new(0.0, 0.0, sg * self.shoulder_down[i]));
            let f = rotation::exp(&Vector3::new(-self.shoulder_fwd[i], 0.0, 0.0));
            let w = rotation::log(&(f * r));
            set(sh, [w.x, w.y, w.z]);
            set(el, [0.0, sg * self.elbow_flex[i], 0.0]);
        }
        // Combined angles (a bend plus a gait, say) stop at the joint limits.
        for k in 1..24 {
            for c in 0..3 {
                let [lo, hi] = JOINT_LIMITS[k][c];
                p[3 * k + c] = p[3 * k + c].clamp(lo, hi);
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capsule::capsule_body;
    use behave_body::Gender;

    #[test]
    fn fk_matches_body_forward_joints() {
        let body = capsule_body(Gender::Male);
        let betas = vec![0.5, -0.3];
        let skel = Skeleton::new(&body, &betas).unwrap();
        let post = Posture {
            spine_flex: 0.3,
            hip_flex: [0.4, 0.1],
            knee_flex: [0.6, 0.2],
            ..Posture::standing()
        };
        let pose = post.pose(&Vector3::new(0.1, 0.2, -0.3));
        let trans = Vector3::new(0.3, -0.2, 2.0);
        let f = skel.fk(&pose, &trans);
        let p = BodyParams { pose: pose.clone(), betas, trans: [0.3, -0.2, 2.0] };
        let posed = body.forward(&p).unwrap();
        for k in 0..24 {
            assert!((f.pos[k] - Vector3::from(posed.joints[k])).norm() < 1e-9, "joint {k}");
        }
    }

    #[test]
    fn posture_signs_move_limbs_as_documented() {
        let body = capsule_body(Gender::Male);
        let skel = Skeleton::new(&body, &[]).unwrap();
        let z = Vector3::zeros();
        let f0 = skel.fk(&Posture::standing().pose(&z), &z);
        // Arms down: hands below the shoulders.
        assert!(f0.pos[j::L_HAND].y < f0.pos[j::L_SHOULDER].y - 0.4);
        assert!(f0.pos[j::R_HAND].y < f0.pos[j::R_SHOULDER].y - 0.4);
        let bent = Posture {
            hip_flex: [1.0, 1.0],
            knee_flex: [2.0, 2.0],
            spine_flex: 0.5,
            ..Posture::standing()
        };
        let f1 = skel.fk(&bent.pose(&z), &z);
        assert!(f1.pos[j::L_KNEE].z > 0.2, "hip flexion moves the knee forward (+z)");
        assert!(
            f1.pos[j::L_ANKLE].z < f1.pos[j::L_KNEE].z - 0.2,
            "knee flexion moves the ankle back"
        );
        assert!(f1.pos[j::NECK].z > 0.1, "spine flexion bends forward");
        let fwd = Posture { shoulder_fwd: [1.2, 1.2], ..Posture::standing() };
        let f2 = skel.fk(&fwd.pose(&z), &z);
        assert!(f2.pos[j::L_HAND].z > 0.3 && f2.pos[j::R_HAND].z > 0.3, "arms swing forward");
    }

    #[test]
    fn goal_ik_reaches_both_hands_and_moves_little_for_a_small_change() {
        let body = capsule_body(Gender::Male);
        let skel = Skeleton::new(&body, &[]).unwrap();
        let z = Vector3::zeros();
        let solve = |dz: f64| {
            let mut pose = Posture::standing().pose(&z);
            let goals = [
                Goal { effector: j::L_HAND, target: Vector3::new(0.25, 0.05, 0.35 + dz) },
                Goal { effector: j::R_HAND, target: Vector3::new(-0.25, 0.05, 0.35 + dz) },
            ];
            let mut dofs = arm_dofs(true).to_vec();
            dofs.extend(arm_dofs(false));
            let d = solve_ik_goals(&skel, &mut pose, &z, &goals, &dofs, &[0.005; 8], 60, None, &[]);
            assert!(d < 1e-3, "residual {d}");
            assert!(limit_violation(&pose).is_none());
            pose
        };
        let (a, b) = (solve(0.0), solve(0.002));
        let change = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(change < 0.05, "2 mm of target moved a joint by {change} rad");
    }

    #[test]
    fn ik_reaches_reachable_targets_within_limits() {
        let body = capsule_body(Gender::Male);
        let skel = Skeleton::new(&body, &[]).unwrap();
        let z = Vector3::zeros();
        for left in [true, false] {
            let mut pose = Posture::standing().pose(&z);
            let sx = if left { 1.0 } else { -1.0 };
            let target = Vector3::new(sx * 0.2, 0.1, 0.35);
            let eff = if left { j::L_HAND } else { j::R_HAND };
            let goal = [Goal { effector: eff, target }];
            let d = solve_ik_goals(
                &skel,
                &mut pose,
                &z,
                &goal,
                &arm_dofs(left),
                &[1e-4; 4],
                60,
                None,
                &[],
            );
            assert!(d < 5e-3, "left={left}: residual {d}");
            for dd in arm_dofs(left) {
                assert!(pose[dd.index] >= dd.lo && pose[dd.index] <= dd.hi);
            }
        }
    }
}
