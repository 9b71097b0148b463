//! Scripted interactions: what the person and the object do over a sequence, as smooth
//! functions of the normalised time `s ∈ [0, 1]`.
//!
//! Everything here is in the person's starting frame `L` (y down, the person faces −z, left is
//! +x, feet at the origin on the floor). The simulator ([`super::simulate`]) turns a [`Key`] into
//! a full-body pose by IK and places everything in the world.

use super::ObjectInfo;
use crate::error::{Result, SynthError};
use crate::skeleton::Posture;
use nalgebra::{Matrix3, Vector3};

/// Smoothstep from 0 at `a` to 1 at `b` (C¹, flat ends).
pub fn ramp(s: f64, a: f64, b: f64) -> f64 {
    let x = ((s - a) / (b - a)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// 1 between the two ramps: up over `[a, b]`, down over `[c, d]`.
pub fn bump(s: f64, a: f64, b: f64, c: f64, d: f64) -> f64 {
    ramp(s, a, b) * (1.0 - ramp(s, c, d))
}

/// Which body point a contact drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effector {
    /// Left palm (SMPL joint 22).
    LeftHand,
    /// Right palm (SMPL joint 23).
    RightHand,
    /// Right toes (SMPL joint 11).
    RightFoot,
}

/// A contact target: `point` (object frame) with outward `normal`, blended in with `weight`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Driven body point.
    pub effector: Effector,
    /// Contact point on the object, template frame, metres.
    pub point: Vector3<f64>,
    /// Outward surface normal at the point (template frame, unit).
    pub normal: Vector3<f64>,
    /// Blend weight in `[0, 1]` (1 = the effector is on the point).
    pub weight: f64,
}

/// How the object moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectMotion {
    /// Rigid pose in `L`: `x_L = r x_template + t`.
    Free { r: Matrix3<f64>, t: Vector3<f64> },
    /// Worn on the back: fixed offset in the upper-spine (SMPL joint 9) frame.
    OnBack,
}

/// Everything scripted at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// Pelvis horizontal position in `L` (x, z), metres.
    pub pelvis_xz: [f64; 2],
    /// Body posture before IK.
    pub posture: Posture,
    /// Object pose.
    pub object: ObjectMotion,
    /// Contacts to reach by IK.
    pub contacts: Vec<Contact>,
    /// Whether the object supports the body from below (sitting).
    pub supports: bool,
    /// Whether the contacts carry the object (it may be shifted onto the hands).
    pub carried: bool,
    /// How far the carry has progressed, `[0, 1]` (0 = object still resting).
    pub lift_amount: f64,
}

/// The behaviours every BEHAVE action maps to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Behaviour {
    /// Two hands on the sides; lift, optionally walk (`walk` metres), hug close, or play.
    TwoHands { walk: f64, hug: bool, play: bool, start_lifted: bool },
    /// One hand on the handle; carry at the right side.
    OneHand,
    /// Hands (or the right foot) on the near face; the object slides as the person walks.
    Slide { dist: f64, foot: bool, one_hand: bool },
    /// Sit on the object (`cycles` sit-downs).
    Sit { cycles: u32 },
    /// Backpack worn on the back.
    Back,
    /// Hands on top, leaning on the object.
    Lean,
    /// Object on the floor nearby, free arm motion.
    Free,
}

/// The actions of BEHAVE's sequence names this simulator scripts.
pub const ACTIONS: [&str; 15] = [
    "lift", "move", "push", "pull", "pushfoot", "sit", "sitstand", "hand", "hug", "back", "play",
    "typing", "lean", "free", "twohand",
];

/// Actions that make sense for `obj` (first = default), following BEHAVE's sequence names.
pub fn actions_for(obj: &str) -> &'static [&'static str] {
    match obj {
        "backpack" => &["back", "hand", "hug", "twohand"],
        "basketball" => &["play", "hand", "lift"],
        "yogaball" => &["play", "sit"],
        "boxlarge" | "boxlong" | "boxmedium" => {
            &["lift", "move", "hug", "push", "pull", "pushfoot"]
        }
        "boxsmall" | "boxtiny" => &["lift", "hand", "move"],
        "chairblack" | "chairwood" => &["sit", "lift", "hand", "sitstand"],
        "keyboard" => &["typing", "move"],
        "monitor" => &["move", "hand"],
        "plasticcontainer" | "trashbin" => &["lift", "move"],
        "stool" => &["sit", "lift", "move"],
        "suitcase" => &["lift", "move", "hand", "pull"],
        "tablesmall" => &["lean", "lift", "move"],
        "tablesquare" => &["sit", "lift", "move"],
        "toolbox" => &["lift", "hand"],
        "yogamat" => &["lift", "hug"],
        _ => &["free"],
    }
}

/// The behaviour of `action` with object `obj`; errors for unknown actions.
pub fn behaviour(obj: &str, action: &str) -> Result<Behaviour> {
    let big = matches!(obj, "chairblack" | "chairwood" | "tablesmall" | "tablesquare" | "yogaball");
    Ok(match action {
        "lift" | "twohand" => {
            Behaviour::TwoHands { walk: 0.0, hug: false, play: false, start_lifted: false }
        }
        "move" => Behaviour::TwoHands { walk: 0.6, hug: false, play: false, start_lifted: false },
        "hug" => Behaviour::TwoHands { walk: 0.0, hug: true, play: false, start_lifted: false },
        "play" => Behaviour::TwoHands { walk: 0.0, hug: false, play: true, start_lifted: true },
        "typing" => Behaviour::TwoHands { walk: 0.0, hug: false, play: false, start_lifted: true },
        "push" => Behaviour::Slide { dist: 0.6, foot: false, one_hand: false },
        "pull" => Behaviour::Slide { dist: -0.6, foot: false, one_hand: false },
        "pushfoot" => Behaviour::Slide { dist: 0.3, foot: true, one_hand: false },
        "hand" if big => Behaviour::Slide { dist: 0.4, foot: false, one_hand: true },
        "hand" => Behaviour::OneHand,
        "sit" => Behaviour::Sit { cycles: 1 },
        "sitstand" => Behaviour::Sit { cycles: 2 },
        "back" => Behaviour::Back,
        "lean" => Behaviour::Lean,
        "free" => Behaviour::Free,
        _ => {
            return Err(SynthError::Arg(format!(
                "unknown action `{action}`; known: {}",
                ACTIONS.join(", ")
            )));
        }
    })
}

fn yaw(a: f64) -> Matrix3<f64> {
    // Rotation about the (down-pointing) y axis.
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Posture of a squat of depth `a ∈ [0, 1]` (hips and knees bend, torso leans forward).
fn squat(base: &Posture, a: f64) -> Posture {
    let mut p = *base;
    p.hip_flex = [1.15 * a; 2];
    p.knee_flex = [1.5 * a; 2];
    p.ankle_flex = [0.45 * a; 2];
    p.spine_flex += 0.75 * a;
    p
}

/// Gait at phase `ph` (radians) with amplitude `amp ∈ [0, 1]`.
fn gait(base: &Posture, ph: f64, amp: f64) -> Posture {
    let mut p = *base;
    let sw = ph.sin() * 0.35 * amp;
    p.hip_flex[0] += sw;
    p.hip_flex[1] -= sw;
    p.knee_flex[0] += (ph.sin().max(0.0)) * 0.5 * amp;
    p.knee_flex[1] += ((-ph).sin().max(0.0)) * 0.5 * amp;
    p
}

/// Squat depth needed to bring the hands to `h` metres above the floor.
fn squat_for(h: f64) -> f64 {
    ((0.80 - h) / 0.6).clamp(0.0, 1.0)
}

/// Evaluates `beh` at time `s` (normalised) and `t` (seconds) for object `o`.
pub fn key(beh: Behaviour, o: &ObjectInfo, s: f64, t: f64) -> Key {
    let stand = Posture::standing();
    let ex = Vector3::x();
    let up = -Vector3::y();
    let mut k = Key {
        pelvis_xz: [0.0, 0.0],
        posture: stand,
        object: ObjectMotion::Free { r: Matrix3::identity(), t: Vector3::zeros() },
        contacts: Vec::new(),
        supports: false,
        carried: false,
        lift_amount: 0.0,
    };
    let gait_phase = 2.0 * std::f64::consts::PI * t / 1.1;
    match beh {
        Behaviour::TwoHands { walk, hug, play, start_lifted } => {
            let (w, l) = if start_lifted {
                (1.0, 1.0)
            } else {
                (bump(s, 0.05, 0.2, 0.85, 0.97), bump(s, 0.2, 0.38, 0.68, 0.85))
            };
            let target_h = if hug {
                1.15
            } else if start_lifted {
                1.0
            } else {
                0.95
            };
            let lift = (target_h - o.grip_h).max(if o.big { 0.25 } else { 0.1 });
            let lift = if o.big { lift.min(0.35) } else { lift };
            let near = if hug { 0.10 } else { 0.40 };
            let walked = walk * ramp(s, 0.38, 0.68);
            let moving = bump(s, 0.36, 0.42, 0.64, 0.7) * (walk.abs() > 0.0) as i32 as f64;
            let mut c =
                Vector3::new(-o.centre.x, -l * lift, -(near + o.depth / 2.0) - o.centre.z - walked);
            if play {
                c += Vector3::new(0.12 * (2.0 * t).cos(), 0.10 * (2.0 * t).sin(), 0.0);
            }
            k.object = ObjectMotion::Free { r: Matrix3::identity(), t: c };
            k.pelvis_xz = [0.0, -walked];
            let a = squat_for(o.grip_h + l * lift)
                * ramp(s.max(if start_lifted { 1.0 } else { 0.0 }), 0.0, 0.2);
            k.posture = gait(&squat(&stand, a), gait_phase, moving);
            let gy = o.grip_y;
            k.contacts = vec![
                Contact {
                    effector: Effector::LeftHand,
                    point: Vector3::new(o.hi.x, gy, o.centre.z),
                    normal: ex,
                    weight: w,
                },
                Contact {
                    effector: Effector::RightHand,
                    point: Vector3::new(o.lo.x, gy, o.centre.z),
                    normal: -ex,
                    weight: w,
                },
            ];
            k.carried = l > 1e-6;
            k.lift_amount = l;
        }
        Behaviour::OneHand => {
            let w = bump(s, 0.05, 0.2, 0.85, 0.97);
            let l = bump(s, 0.2, 0.38, 0.68, 0.85);
            let lift = (0.72 - o.handle.y.abs()).max(0.08);
            let r = yaw(std::f64::consts::FRAC_PI_2);
            let hp = r * o.handle;
            let t0 = Vector3::new(-0.32 - hp.x, -l * lift, -0.05 - hp.z);
            k.object = ObjectMotion::Free { r, t: t0 };
            let a = squat_for(o.handle.y.abs() + l * lift)
                * ramp(s, 0.0, 0.2)
                * (1.0 - ramp(s, 0.85, 1.0));
            let mut p = squat(&stand, a);
            p.spine_twist = -0.2 * a;
            k.posture = p;
            k.contacts = vec![Contact {
                effector: Effector::RightHand,
                point: o.handle,
                normal: o.handle_n,
                weight: w,
            }];
            k.carried = l > 1e-6;
            k.lift_amount = l;
        }
        Behaviour::Slide { dist, foot, one_hand } => {
            let w = bump(s, 0.05, 0.2, 0.85, 0.97);
            let moved = dist * ramp(s, 0.25, 0.8);
            let moving = bump(s, 0.22, 0.3, 0.75, 0.83) * (!foot) as i32 as f64;
            let gap = if foot { 0.42 } else { 0.38 };
            let base = if one_hand {
                Vector3::new(-0.35 - o.centre.x, 0.0, -0.25 - o.centre.z)
            } else {
                Vector3::new(-o.centre.x, 0.0, -(gap + o.depth / 2.0) - o.centre.z)
            };
            k.object =
                ObjectMotion::Free { r: Matrix3::identity(), t: base - Vector3::z() * moved };
            k.pelvis_xz = [0.0, if foot { 0.0 } else { -moved }];
            let hy = -(o.height * 0.8).min(0.95);
            let a = squat_for(-hy) * w;
            k.posture = gait(&squat(&stand, a * 0.8), gait_phase, moving);
            let ez = Vector3::z();
            k.contacts = if foot {
                let fy = -(o.height * 0.4).min(0.12);
                vec![Contact {
                    effector: Effector::RightFoot,
                    point: Vector3::new(o.centre.x - 0.05, fy, o.hi.z),
                    normal: ez,
                    weight: w,
                }]
            } else if one_hand {
                vec![Contact {
                    effector: Effector::RightHand,
                    point: o.handle,
                    normal: o.handle_n,
                    weight: w,
                }]
            } else {
                let dx = (o.width * 0.3).min(0.2);
                vec![
                    Contact {
                        effector: Effector::LeftHand,
                        point: Vector3::new(o.centre.x + dx, hy, o.hi.z),
                        normal: ez,
                        weight: w,
                    },
                    Contact {
                        effector: Effector::RightHand,
                        point: Vector3::new(o.centre.x - dx, hy, o.hi.z),
                        normal: ez,
                        weight: w,
                    },
                ]
            };
        }
        Behaviour::Sit { cycles } => {
            let n = cycles as f64;
            let ph = (s * n).fract();
            let last = s >= 1.0;
            let sig = if last { 0.0 } else { bump(ph, 0.15, 0.4, 0.7, 0.92) };
            let lean = if last {
                0.0
            } else {
                bump(ph, 0.1, 0.25, 0.3, 0.45) + bump(ph, 0.65, 0.72, 0.8, 0.92)
            };
            k.object = ObjectMotion::Free { r: Matrix3::identity(), t: -o.centre };
            let front = -(o.depth / 2.0 + 0.12);
            k.pelvis_xz = [0.0, front + (o.seat_z - o.centre.z + 0.04 - front) * sig];
            let mut p = stand;
            p.hip_flex = [1.45 * sig; 2];
            p.knee_flex = [1.45 * sig; 2];
            p.spine_flex = 0.35 * lean - 0.1 * sig;
            p.shoulder_fwd = [0.5 * sig; 2];
            p.elbow_flex = [0.25 + 0.6 * sig; 2];
            k.posture = p;
            k.supports = true;
        }
        Behaviour::Back => {
            k.object = ObjectMotion::OnBack;
            let mut p = stand;
            p.spine_twist = 0.25 * (1.3 * t).sin();
            p.shoulder_fwd = [0.3 * (1.7 * t).sin().max(0.0), 0.3 * (1.7 * t + 1.0).sin().max(0.0)];
            k.posture = p;
        }
        Behaviour::Lean => {
            let w = bump(s, 0.1, 0.3, 0.75, 0.92);
            k.object = ObjectMotion::Free {
                r: Matrix3::identity(),
                t: Vector3::new(-o.centre.x, 0.0, -(0.42 + o.depth / 2.0) - o.centre.z),
            };
            let mut p = stand;
            p.spine_flex = 0.55 * w;
            p.hip_flex = [0.25 * w; 2];
            k.posture = p;
            let y = -o.height;
            k.contacts = vec![
                Contact {
                    effector: Effector::LeftHand,
                    point: Vector3::new(o.centre.x + 0.17, y, o.hi.z - 0.08),
                    normal: up,
                    weight: w,
                },
                Contact {
                    effector: Effector::RightHand,
                    point: Vector3::new(o.centre.x - 0.17, y, o.hi.z - 0.08),
                    normal: up,
                    weight: w,
                },
            ];
        }
        Behaviour::Free => {
            k.object = ObjectMotion::Free {
                r: yaw(0.4),
                t: Vector3::new(0.55 - o.centre.x, 0.0, -0.35 - o.centre.z),
            };
            let mut p = stand;
            p.shoulder_down = [1.25 - 0.9 * bump(s, 0.2, 0.4, 0.6, 0.8), 1.25];
            p.elbow_flex = [0.25 + 0.8 * (3.0 * t).sin().abs() * bump(s, 0.2, 0.4, 0.6, 0.8), 0.25];
            k.posture = p;
        }
    }
    k
}
