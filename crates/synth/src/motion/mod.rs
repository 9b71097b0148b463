//! Motions: scripted keys ([`script`], with the object's turns from [`turn`]) → posture → the
//! body resting on the floor (or on the seat) → IK onto the object's contact points → the carried
//! object following the hands and kept out of the body.
//!
//! Placement: each sequence places the person's start frame `L` (y down, facing −z, feet on the
//! floor at the origin) on the stage with a seeded yaw of ±45° around facing k1 and a seeded
//! offset of ±0.15 m, so the interaction happens about 2.2 m in front of k1, in view of all four
//! Kinects. Everything is solved in `L`, then mapped to the k1 world.
//!
//! Time: the script is a continuous function of time, and every instant is solved on its own
//! (from the scripted posture, not from the previous instant), so [`simulate_at`] evaluates
//! only the instants a capture writes, and gives exactly the frames [`simulate`] gives at those
//! instants at 30 fps. Per-sequence work (object and body measurements, the layout of the
//! interaction, the object's distance field) is done once.
//!
//! Guarantees (tested over every object/action pair, 30 fps): hands and feet reach their
//! contact points and the held object moves rigidly with them, no body vertex lies deeper than
//! 1 cm inside the object, the body never goes below the floor, joints stay within
//! [`crate::skeleton::JOINT_LIMITS`], and no joint or point of the object's box moves more than
//! 8 cm per frame. The object turns as it is handled ([`turn`]): no faster than 300°/s, by at
//! least 10° wherever the hands handle it; an object no hand holds rests on the floor (or, the
//! backpack, on the body), none sinks more than 1 cm below the floor, a ball or the rolled mat
//! rolling on the floor slips less than 3 mm per frame, a box turned over in the hands is put
//! down at least 170° from its first orientation, and the tipped stool turns by at least 80°.

mod collide;
mod info;
mod plan;
mod reach;
pub mod script;
mod skin;
pub mod turn;

use crate::error::{Result, SynthError};
use crate::objects::ObjectModel;
use crate::rig::Rig;
use crate::skeleton::{
    Avoid, AxisGoal, Goal, Posture, Skeleton, arm_dofs, j, leg_dofs, limited, solve_ik_goals,
};
use behave_body::{Body, BodyParams};
use behave_geom::{Rigid, rotation};
use collide::{Collider, Support};
pub use info::{BodyDims, ObjectInfo};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
pub use script::{ACTIONS, Behaviour, Effector, actions_for, behaviour};
use script::{Key, ObjectMotion};

/// Motion frame rate, frames per second (BEHAVE's Kinects run at 30 fps).
pub const MOTION_FPS: f64 = 30.0;
/// Deepest body penetration into the object the solver leaves, metres.
pub const MAX_PENETRATION: f32 = 0.006;
/// Penetration of the body into a carried object beyond which the solver pushes the object out
/// (to this depth), metres.
const PUSH_DEPTH: f64 = 0.004;
/// Largest shoulder–hand distance while lifting and holding, as a fraction of the arm's length
/// (the layout's reach, so a hold it plans needs no bend).
const HOLD_REACH: f64 = 0.94;
/// Clearance between the palm and the surface it holds, metres (the palm joint sits the palm's
/// half-thickness, measured on the body, plus this from the surface).
pub const PALM_GAP: f64 = 0.0015;
/// Distance of the toe joint from the surface it pushes, metres.
pub const FOOT_OFFSET: f64 = 0.046;

/// One simulated instant: SMPL parameters (72-D pose, world = k1) and the object's
/// template → world transform (`x_world = r x_template + t`).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionFrame {
    /// Body parameters in the k1 world frame.
    pub params: BodyParams,
    /// Object template → world.
    pub object: Rigid,
    /// The scripted contacts at this instant (weight 1 = held).
    pub contacts: Vec<HeldContact>,
}

/// A scripted contact at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeldContact {
    /// The body point in contact.
    pub effector: Effector,
    /// SMPL joint of the effector.
    pub joint: usize,
    /// Contact point on the object, template frame, metres.
    pub point: Vector3<f64>,
    /// Blend weight: 0 = free, 1 = on the point.
    pub weight: f64,
}

/// Subject `sub` (1-based, `Sub01`..`Sub08`)'s shape: 10 betas drawn from N(0, 0.7²) for the
/// first two and N(0, 0.4²) for the rest, seeded by the subject number only (a subject keeps
/// its shape across sequences and captures).
pub fn subject_betas(sub: u32) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(0xB0D1_0000 + sub as u64);
    (0..10)
        .map(|i| {
            let sd = if i < 2 { 0.7 } else { 0.4 };
            let u: f64 = rng.random_range(-1.0..1.0);
            let v: f64 = rng.random_range(-1.0..1.0);
            sd * (u + v) * 0.866 // triangular, unit variance scaled by sd (deterministic, bounded)
        })
        .collect()
}

pub(crate) fn yaw(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Normalised script time of instant `t` (seconds) in a sequence lasting `duration` seconds,
/// for a script that needs `script_len` seconds: `t / duration`, or for a shorter sequence the
/// middle `duration / script_len` of the script at its own pace (so the motion never speeds up).
pub fn script_time(t: f64, duration: f64, script_len: f64) -> f64 {
    if duration >= script_len {
        (t / duration.max(1e-9)).clamp(0.0, 1.0)
    } else {
        (0.5 + (t - 0.5 * duration) / script_len).clamp(0.0, 1.0)
    }
}

/// Simulates `n` frames at 30 fps (a sequence of `(n − 1) / 30` s) of `body` (shape `betas`)
/// doing `action` with `model` on `rig`: [`simulate_at`] at every 30 fps instant.
pub fn simulate(
    body: &Body,
    betas: &[f64],
    model: &ObjectModel,
    action: &str,
    rig: &Rig,
    n: usize,
    seed: u64,
) -> Result<Vec<MotionFrame>> {
    if n == 0 {
        return Err(SynthError::Arg("a motion needs at least one frame".into()));
    }
    let times: Vec<f64> = (0..n).map(|i| i as f64 / MOTION_FPS).collect();
    simulate_at(body, betas, model, action, rig, (n - 1) as f64 / MOTION_FPS, &times, seed)
}

/// The motion of a sequence lasting `duration` seconds, evaluated only at `times` (seconds from
/// its start, any order, each in `[0, duration]`). Deterministic: the frame at an instant
/// depends only on the inputs and that instant, so it equals [`simulate`]'s 30 fps frame there.
#[allow(clippy::too_many_arguments)]
pub fn simulate_at(
    body: &Body,
    betas: &[f64],
    model: &ObjectModel,
    action: &str,
    rig: &Rig,
    duration: f64,
    times: &[f64],
    seed: u64,
) -> Result<Vec<MotionFrame>> {
    if !duration.is_finite() || duration < 0.0 {
        return Err(SynthError::Arg(format!("motion duration {duration} s is not ≥ 0")));
    }
    if let Some(t) = times.iter().find(|t| !(0.0..=duration + 1e-9).contains(*t)) {
        return Err(SynthError::Arg(format!("motion instant {t} s is outside [0, {duration}] s")));
    }
    let ctx = Ctx::new(body, betas, model, action, rig, seed)?;
    let len = ctx.beh.script_len();
    // Every instant is solved on its own (see the module docs): in parallel.
    times.par_iter().map(|&t| ctx.instant(script_time(t, duration, len), t)).collect()
}

/// Everything fixed over a sequence.
pub(crate) struct Ctx<'a> {
    skel: Skeleton,
    skin: skin::Skinner<'a>,
    betas: Vec<f64>,
    beh: Behaviour,
    info: ObjectInfo,
    dims: BodyDims,
    plan: script::Plan,
    collider: Collider,
    support: Option<Support>,
    /// Whether a vertex can rest on a seat (pelvis and thighs).
    seated: Vec<bool>,
    /// Whether a vertex belongs to an arm.
    arm: Vec<bool>,
    /// `L` → k1 world.
    w: Rigid,
    /// Root axis-angle of the standing body in `L`.
    root: Vector3<f64>,
    /// Which way (±1) the object turns ([`script::Plan::turn`]), seeded.
    turn: f64,
}

/// A solved instant in `L`.
pub(crate) struct Solved {
    pose: Vec<f64>,
    trans: Vector3<f64>,
    object: Rigid,
    verts: Vec<[f64; 3]>,
}

impl<'a> Ctx<'a> {
    fn new(
        body: &'a Body,
        betas: &[f64],
        model: &ObjectModel,
        action: &str,
        rig: &Rig,
        seed: u64,
    ) -> Result<Ctx<'a>> {
        let beh = behaviour(&model.name, action)?;
        let info = ObjectInfo::new(model);
        let skel = Skeleton::new(body, betas)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let psi: f64 = rng.random_range(-45.0f64..45.0).to_radians();
        let (dx, dz): (f64, f64) = (rng.random_range(-0.15..0.15), rng.random_range(-0.15..0.15));
        let turn = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let walks = matches!(beh, Behaviour::TwoHands { walk, .. } if walk > 0.0)
            || matches!(beh, Behaviour::Slide { dist, foot: false, .. } if dist > 0.0);
        let z_start = if walks { 0.35 } else { 0.15 };
        let place = Rigid { r: yaw(psi), t: Vector3::new(dx, 0.0, z_start + dz) };
        let dominant: Vec<usize> = body
            .weights
            .iter()
            .map(|w| w.iter().fold((0u16, f64::MIN), |a, b| if b.1 > a.1 { *b } else { a }).0)
            .map(|k| k as usize)
            .collect();
        let mut ctx = Ctx {
            skin: skin::Skinner::new(body, betas, &skel),
            skel,
            betas: betas.iter().copied().take(body.num_betas).collect(),
            beh,
            info,
            dims: BodyDims {
                pelvis_h: 0.0,
                shoulder: [Vector3::zeros(); 2],
                arm: 0.0,
                ankle_h: 0.0,
                toe_h: 0.0,
                feet: [0.0, 0.0],
                arm_r: [0.0, 0.0],
                palm_r: 0.0,
                front: Vec::new(),
                right: Vec::new(),
                back: Vec::new(),
                spine3: Vector3::zeros(),
            },
            plan: script::Plan::default(),
            collider: Collider::new(&model.simplified.mesh)?,
            support: matches!(beh, Behaviour::Sit { .. })
                .then(|| Support::new(&model.simplified.mesh, ObjectInfo::new(model).seat_h)),
            seated: dominant.iter().map(|&k| k <= j::R_HIP).collect(),
            arm: dominant.iter().map(|&k| info::is_arm(k)).collect(),
            w: rig.stage.compose(&place),
            root: rotation::log(&Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)),
            turn,
        };
        ctx.dims = ctx.measure()?;
        let zero = vec![0.0; 72];
        let rest = ctx.vertices(&zero, &Vector3::zeros())?;
        let [ru, rf, rp] = arm_radii(&rest, &ctx.skel, &dominant);
        ctx.dims.arm_r = [ru, rf];
        ctx.dims.palm_r = rp;
        ctx.plan = ctx.make_plan();
        Ok(ctx)
    }

    /// Posed vertices in `L`.
    fn vertices(&self, pose: &[f64], trans: &Vector3<f64>) -> Result<Vec<[f64; 3]>> {
        Ok(self.skin.skin(pose, &self.skel.fk(pose, trans)))
    }

    /// How far to raise the body so no vertex is below the floor or (with `seat`) the seat.
    fn lift(&self, verts: &[[f64; 3]], seat: Option<&Rigid>) -> f64 {
        // A ball's support is the same however it has rolled: looked up with the ball upright.
        let upright = |o: &Rigid| {
            let (c, _) = turn::ball_centre(&self.info);
            Rigid { r: Matrix3::identity(), t: o.apply(&c) - c }
        };
        let inv = seat.map(|o| if self.info.ball { upright(o) } else { *o }.inverse());
        let mut lift = f64::MIN;
        for (k, v) in verts.iter().enumerate() {
            let h = -v[1];
            let sup = match (&inv, &self.support) {
                (Some(inv), Some(s)) if self.seated[k] => {
                    let q = inv.apply(&Vector3::from(*v));
                    s.at(q.x, q.z)
                }
                _ => 0.0,
            };
            lift = lift.max(sup - h);
        }
        lift
    }

    /// The object pose of `key` for the body pose `pose, trans`.
    fn object_pose(&self, key: &Key, pose: &[f64], trans: &Vector3<f64>) -> Rigid {
        match key.object {
            ObjectMotion::Free { r, t } => Rigid { r, t },
            ObjectMotion::OnBack => {
                let fk = self.skel.fk(pose, trans);
                let off = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
                let r9 = fk.rot[j::SPINE3];
                let d = Vector3::new(0.0, -0.36, -self.plan.back);
                Rigid { r: r9 * off, t: fk.pos[j::SPINE3] + r9 * (d - off * self.info.centre) }
            }
        }
    }

    /// Solves the contacts of `key` by IK on `pose` (the arms, the foot with its
    /// leg); returns the mean offset of the held hands from their points (for a carried object).
    fn reach(
        &self,
        key: &Key,
        object: &Rigid,
        pose: &mut [f64],
        trans: &Vector3<f64>,
        free: &[Vector3<f64>],
    ) -> Vector3<f64> {
        let mut hands = Vec::new();
        let mut dofs = Vec::new();
        let mut mu = Vec::new();
        let mut points = Vec::new();
        let mut axes = Vec::new();
        let up = -Vector3::y();
        for c in key.contacts.iter().filter(|c| c.weight > 1e-6) {
            let (eff, off) = self.contact_joint(c.effector);
            let n = object.r * c.normal;
            let g = object.apply(&c.point) + n * off;
            let f = free[eff];
            let bulge = (std::f64::consts::PI * c.weight).sin();
            // The hands' approach arcs out of the surface (the foot's posture already lifts it).
            let arc = if c.effector == Effector::RightFoot {
                Vector3::zeros()
            } else {
                n * 0.10 + up * 0.03
            };
            let target = f + (g - f) * c.weight + arc * bulge;
            let goal = Goal { effector: eff, target };
            if c.effector == Effector::RightFoot {
                // The posture brings the toes to the contact; the IK corrects, mostly with the
                // hip's flexion (the knee, ankle and the hip's other axes are stiff).
                let mut d = leg_dofs(false).to_vec();
                d.extend([limited(j::R_ANKLE, 0), limited(j::R_ANKLE, 2)]);
                let mu = [0.05, 0.1, 0.1, 0.2, 0.02, 0.05];
                // The sole keeps its angle to the surface while pushing.
                let axes: Vec<AxisGoal> = (c.palm != Vector3::zeros())
                    .then_some(AxisGoal {
                        joint: eff,
                        axis: c.palm,
                        dir: n,
                        weight: 0.1 * c.weight,
                    })
                    .into_iter()
                    .collect();
                solve_ik_goals(&self.skel, pose, trans, &[goal], &d, &mu, 40, None, &axes);
            } else {
                hands.push(goal);
                let left = c.effector == Effector::LeftHand;
                dofs.extend(arm_dofs(left));
                mu.extend([0.015, 0.015, 0.015, 0.005]);
                let (sh, el, wr) = if left {
                    (j::L_SHOULDER, j::L_ELBOW, j::L_WRIST)
                } else {
                    (j::R_SHOULDER, j::R_ELBOW, j::R_WRIST)
                };
                if c.palm != Vector3::zeros() {
                    // Keep the hand's grip on the surface: its palm axis along the normal.
                    let wrist = if left { j::L_WRIST } else { j::R_WRIST };
                    dofs.extend((0..3).map(|k| limited(wrist, k)));
                    mu.extend([0.005; 3]);
                    axes.push(AxisGoal {
                        joint: eff,
                        axis: c.palm,
                        dir: n,
                        weight: 0.02 * c.weight,
                    });
                }
                let [ru, rf] = self.dims.arm_r;
                points.extend([
                    (sh, el, 0.5, ru),
                    (el, wr, 0.0, rf),
                    (el, wr, 0.5, rf),
                    (el, wr, 1.0, rf),
                ]);
            }
        }
        if hands.is_empty() {
            return Vector3::zeros();
        }
        let sd = |p: &Vector3<f64>| self.collider.sd_grad(object, p);
        let avoid = Avoid { points, margin: 0.008, sd: &sd };
        solve_ik_goals(&self.skel, pose, trans, &hands, &dofs, &mu, 100, Some(&avoid), &axes);
        let fk = self.skel.fk(pose, trans);
        let held: Vec<Vector3<f64>> = key
            .contacts
            .iter()
            .filter(|c| c.weight > 0.999 && c.effector != Effector::RightFoot)
            .map(|c| {
                let (eff, off) = self.contact_joint(c.effector);
                fk.pos[eff] - (object.apply(&c.point) + object.r * c.normal * off)
            })
            .collect();
        if held.is_empty() {
            Vector3::zeros()
        } else {
            held.iter().sum::<Vector3<f64>>() / held.len() as f64
        }
    }

    /// Solves one instant in `L` from the key at normalised time `s` and time `t` (seconds).
    pub(crate) fn solve(&self, s: f64, t: f64) -> Result<(Key, Solved)> {
        self.solve_with(script::key(self.beh, &self.plan, &self.info, s, t))
    }

    /// Solves one instant in `L` from `key`.
    pub(crate) fn solve_with(&self, key: Key) -> Result<(Key, Solved)> {
        let mut key = key;
        if let (Some((full, least)), ObjectMotion::Free { r, t }) = (key.reach_bend, key.object) {
            key.posture = self.bend_to_reach(&key, full, least, &Rigid { r, t });
        }
        let mut pose = key.posture.pose(&self.root);
        let mut trans = self.place(&self.dims, &pose, key.pelvis_xz, key.anchor_feet);
        let verts = self.vertices(&pose, &trans)?;
        let mut object = self.object_pose(&key, &pose, &trans);
        trans.y -= self.lift(&verts, key.supports.then_some(&object));
        if key.object == ObjectMotion::OnBack {
            object = self.object_pose(&key, &pose, &trans);
        }
        let free = self.skel.fk(&pose, &trans).pos;
        let start = pose.clone();
        let off = self.reach(&key, &object, &mut pose, &trans, &free);
        if key.carried {
            // The object follows the hands (blended in as it leaves its support).
            object.t += off * script::ramp(key.lift_amount, 0.0, 0.15);
        }
        let mut verts = self.vertices(&pose, &trans)?;
        if key.carried {
            // A carried object is pushed out of the body horizontally, away from the pelvis (a
            // fixed direction, so the push is a continuous function of the body and the object:
            // the nearest face of the object may change from one instant to the next), by just
            // what brings its deepest vertex to `PUSH_DEPTH`.
            let pelvis = self.skel.fk(&pose, &trans).pos[j::PELVIS];
            let mut dir = object.apply(&(0.5 * (self.info.lo + self.info.hi))) - pelvis;
            dir.y = 0.0;
            let dir = if dir.norm() > 1e-6 { dir.normalize() } else { -Vector3::z() };
            for k in 0..4 {
                let Some(d) = self.collider.deepest(&object, &verts, -PUSH_DEPTH) else {
                    break;
                };
                object.t += dir * ((-d.depth - PUSH_DEPTH) / d.out.dot(&dir).max(0.5));
                if k == 0 {
                    // Solved again from the scripted posture, as the first reach (so the pose
                    // stays a continuous function of the object's position as the push sets
                    // in), then from the last solution.
                    pose.copy_from_slice(&start);
                }
                self.reach(&key, &object, &mut pose, &trans, &free);
                verts = self.vertices(&pose, &trans)?;
            }
        }
        Ok((key, Solved { pose, trans, object, verts }))
    }

    /// The key's posture bent by about the least fraction of `full` (at least `least`) that
    /// brings the hands' targets on `object` within reach of the shoulders, as a continuous
    /// function of the targets; a target that bending does not bring nearer (above the
    /// shoulders) leaves the bend at `least`.
    fn bend_to_reach(&self, key: &Key, full: script::Bend, least: f64, object: &Rigid) -> Posture {
        let targets: Vec<(usize, Vector3<f64>)> = key
            .contacts
            .iter()
            .filter(|c| c.effector != Effector::RightFoot)
            .map(|c| {
                let (k, off) = self.contact_joint(c.effector);
                let sh = if k == j::L_HAND { j::L_SHOULDER } else { j::R_SHOULDER };
                (sh, object.apply(&c.point) + object.r * c.normal * off)
            })
            .collect();
        let posture = |k: f64| script::bend(&key.posture, full.scaled(k));
        // Largest shoulder–target distance over the arm's reach while holding.
        let ratio = |k: f64| {
            let pose = posture(k).pose(&self.root);
            let f =
                self.skel.fk(&pose, &self.place(&self.dims, &pose, key.pelvis_xz, key.anchor_feet));
            targets
                .iter()
                .map(|(sh, p)| (p - f.pos[*sh]).norm() / (HOLD_REACH * self.dims.arm))
                .fold(0.0, f64::max)
        };
        if targets.is_empty() || least >= 1.0 {
            return posture(least);
        }
        // Damped Gauss–Newton steps on the overshoot (ratio − 1)₊ from `least`, a fixed number:
        // every step is a continuous function of the targets, so is the bend (a search for the
        // least bend that reaches jumps where the ratio is nearly flat in the bend, and between
        // minima). A bend that does not bring the targets nearer is not taken.
        let mut k = least;
        for _ in 0..10 {
            let r = ratio(k);
            if r <= 1.0 {
                break; // the step would be zero
            }
            const H: f64 = 0.02;
            let slope = (ratio(k + H) - r) / H;
            k = (k + (r - 1.0) * (-slope).max(0.0) / (slope * slope + 0.05)).min(1.0);
        }
        posture(k)
    }

    /// The joint an effector drives and its distance from the surface it touches, metres.
    pub(crate) fn contact_joint(&self, e: Effector) -> (usize, f64) {
        match e {
            Effector::LeftHand => (j::L_HAND, self.dims.palm_r + PALM_GAP),
            Effector::RightHand => (j::R_HAND, self.dims.palm_r + PALM_GAP),
            Effector::RightFoot => (j::R_FOOT, FOOT_OFFSET),
        }
    }

    /// The frame at normalised time `s` and time `t`, in the k1 world.
    fn instant(&self, s: f64, t: f64) -> Result<MotionFrame> {
        let (key, sol) = self.solve(s, t)?;
        let mut pose = sol.pose;
        let root =
            rotation::log(&(self.w.r * rotation::exp(&Vector3::new(pose[0], pose[1], pose[2]))));
        pose[..3].copy_from_slice(root.as_slice());
        let rest = self.skel.rest[j::PELVIS];
        let trans = self.w.r * (rest + sol.trans) + self.w.t - rest;
        Ok(MotionFrame {
            params: BodyParams { pose, betas: self.betas.clone(), trans: trans.into() },
            object: self.w.compose(&sol.object),
            contacts: key
                .contacts
                .iter()
                .map(|c| HeldContact {
                    effector: c.effector,
                    joint: self.contact_joint(c.effector).0,
                    point: c.point,
                    weight: c.weight,
                })
                .collect(),
        })
    }
}

/// The body's largest distance from the upper-arm, forearm and palm (wrist → palm joint) bones:
/// their vertices' distance to the bone segment in the shaped rest pose `rest`, over vertices
/// beside the segment (not beyond its ends: fingers), metres.
fn arm_radii(rest: &[[f64; 3]], skel: &Skeleton, dominant: &[usize]) -> [f64; 3] {
    let mut r = [0.0f64; 3];
    for (v, &k) in dominant.iter().enumerate() {
        let (i, a, b) = match k {
            j::L_SHOULDER | j::R_SHOULDER | j::L_ELBOW | j::R_ELBOW => {
                ((k - j::L_SHOULDER) / 2, k, k + 2)
            }
            j::L_WRIST | j::R_WRIST => (2, k, k + 2),
            _ => continue,
        };
        let (pa, pb, p) = (skel.rest[a], skel.rest[b], Vector3::from(rest[v]));
        let d = pb - pa;
        let t = (p - pa).dot(&d) / d.norm_squared();
        if (0.0..=1.0).contains(&t) {
            r[i] = r[i].max((p - (pa + d * t)).norm());
        }
    }
    r
}

#[cfg(test)]
mod tests;
