//! Scripted interactions: what the person and the object do over a sequence, as continuous
//! functions of the normalised time `s ∈ [0, 1]` (and of the time `t` in seconds for periodic
//! motions), given the sequence's [`Plan`] (where the object rests and is held, where the hands
//! go, how far the person bends; see `plan.rs`).
//!
//! Everything here is in the person's starting frame `L` (y down, the person faces −z, left is
//! +x, feet at the origin on the floor). The simulator ([`super::simulate`]) turns a [`Key`] into
//! a full-body pose by IK and places everything in the world.
//!
//! Phases of a two- or one-hand manipulation (fractions of its 6 s script): bend (0–0.18) and
//! reach (0.06–0.19), lift (0.19–0.46, [`LIFT`]), hold or walk (0.43–0.57), put down (0.54–0.81),
//! release (0.81–0.94), stand up (0.82–1).

use super::ObjectInfo;
use super::turn;
use crate::error::{Result, SynthError};
use crate::skeleton::Posture;
use behave_geom::Rigid;
use nalgebra::{Matrix3, Vector3};

/// The lift of a two- or one-hand manipulation, fractions of its script: the object leaves the
/// floor at `LIFT[0]`, is held up from `LIFT[1]` to `LIFT[2]` and back on the floor at `LIFT[3]`
/// (1.6 s each way at the 6 s pace: a faster lift from a deep bend moves the head by more than
/// 8 cm per 30 fps frame).
pub const LIFT: [f64; 4] = [0.19, 0.46, 0.54, 0.81];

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
    /// The holding joint's local axis that faces the surface (its normal along it, kept while
    /// held so the hand does not turn on the object), or zero for none.
    pub palm: Vector3<f64>,
}

/// How the object moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectMotion {
    /// Rigid pose in `L`: `x_L = r x_template + t`.
    Free {
        /// Rotation template → `L`.
        r: Matrix3<f64>,
        /// Translation, metres.
        t: Vector3<f64>,
    },
    /// Worn on the back: fixed offset in the upper-spine (SMPL joint 9) frame.
    OnBack,
}

/// Everything scripted at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// Horizontal position (x, z) in `L` of the feet (`anchor_feet`) or of the pelvis, metres.
    pub pelvis_xz: [f64; 2],
    /// Whether `pelvis_xz` places the feet (the pelvis moves as the legs bend) or the pelvis.
    pub anchor_feet: bool,
    /// Body posture before IK.
    pub posture: Posture,
    /// Object pose.
    pub object: ObjectMotion,
    /// Contacts to reach by IK.
    pub contacts: Vec<Contact>,
    /// Whether the object supports the body from below (sitting).
    pub supports: bool,
    /// Whether the hands carry the object (it follows them and is kept out of the body).
    pub carried: bool,
    /// How far the carry has progressed, `[0, 1]` (0 = object still resting).
    pub lift_amount: f64,
    /// While lifting or putting down: `(full, least)`: the solver adds the least fraction (at
    /// least `least`) of the bend `full` that keeps the hands' targets within reach.
    pub reach_bend: Option<(Bend, f64)>,
}

/// How far the person bends down: `squat` (hips and knees, pelvis down) and `stoop` (pelvis
/// and spine forward, legs nearly straight), each in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bend {
    /// Squat depth.
    pub squat: f64,
    /// Stoop depth.
    pub stoop: f64,
}

impl Bend {
    /// Both amounts scaled by `k`.
    pub fn scaled(&self, k: f64) -> Bend {
        Bend { squat: self.squat * k, stoop: self.stoop * k }
    }
}

/// The per-sequence layout of an interaction (all in `L`, pelvis/feet at the origin).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Object pose resting on the floor at the start.
    pub rest: Rigid,
    /// Object pose while held (before walking).
    pub hold: Rigid,
    /// Contact points and normals (template frame; weights are set by the script).
    pub contacts: Vec<Contact>,
    /// The bend that reaches the contacts with the object at `rest`.
    pub bend: Bend,
    /// Sitting: the pelvis z when seated (the knees clear the seat's front edge).
    pub seat: f64,
    /// Worn on the back: distance of the object's back-facing side behind the upper spine.
    pub back: f64,
    /// Pushing with the foot: right hip and knee flexion that put the toes on the contact when
    /// the push starts and when it ends, radians.
    pub foot: [[f64; 2]; 2],
    /// Which way (±1) the object turns in this sequence (seeded; see [`super::turn`]).
    pub turn: f64,
}

impl Default for Plan {
    fn default() -> Plan {
        Plan {
            rest: Rigid::identity(),
            hold: Rigid::identity(),
            contacts: Vec::new(),
            bend: Bend::default(),
            seat: 0.0,
            back: 0.0,
            foot: [[0.0; 2]; 2],
            turn: 1.0,
        }
    }
}

/// The behaviours every BEHAVE action maps to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Behaviour {
    /// Two hands on the sides; lift, optionally walk (`walk` metres), hug close, or play.
    TwoHands {
        /// Distance walked while carrying, metres.
        walk: f64,
        /// Held against the chest.
        hug: bool,
        /// Moved around in front of the body (ball play).
        play: bool,
        /// Held from the first instant (never on the floor).
        start_lifted: bool,
    },
    /// One hand on the handle; carry at the right side.
    OneHand,
    /// Hands (or the right foot) on the near face; the object slides as the person walks.
    Slide {
        /// Distance the object slides, metres (negative: pulled toward the person).
        dist: f64,
        /// Pushed with the right foot.
        foot: bool,
        /// One hand on the handle (dragging furniture).
        one_hand: bool,
    },
    /// Sit on the object (`cycles` sit-downs).
    Sit {
        /// Number of sit-downs.
        cycles: u32,
    },
    /// Backpack worn on the back.
    Back,
    /// Hands on top, leaning on the object.
    Lean,
    /// Object on the floor nearby, free arm motion.
    Free,
}

impl Behaviour {
    /// Seconds the script needs at its natural pace; a shorter sequence shows the middle of it
    /// at that pace ([`super::script_time`]).
    pub fn script_len(&self) -> f64 {
        match self {
            Behaviour::TwoHands { start_lifted: true, .. } => 3.0,
            Behaviour::TwoHands { .. } | Behaviour::OneHand => 6.0,
            Behaviour::Slide { .. } => 5.0,
            Behaviour::Sit { cycles } => 3.5 * (*cycles).max(1) as f64,
            Behaviour::Lean => 4.0,
            Behaviour::Back | Behaviour::Free => 3.0,
        }
    }

    /// Whether the script puts a hand on the object.
    pub fn uses_hands(&self) -> bool {
        !matches!(
            self,
            Behaviour::Sit { .. }
                | Behaviour::Back
                | Behaviour::Free
                | Behaviour::Slide { foot: true, .. }
        )
    }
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
        "pushfoot" => Behaviour::Slide { dist: 0.15, foot: true, one_hand: false },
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

/// Rotation about the (down-pointing) y axis.
pub fn yaw(a: f64) -> Matrix3<f64> {
    super::yaw(a)
}

/// `base` bent by `b` (see [`Bend`]); angles stay within the joint limits.
pub fn bend(base: &Posture, b: Bend) -> Posture {
    let mut p = *base;
    let (a, st) = (b.squat, b.stoop);
    p.pelvis_pitch += 1.0 * st;
    for k in 0..2 {
        p.hip_flex[k] = (p.hip_flex[k] + 1.6 * a + 1.0 * st).min(2.05);
        p.knee_flex[k] += 2.3 * a + 0.15 * st;
        p.ankle_flex[k] += 1.0 * a;
    }
    p.spine_flex += 0.3 * a + 0.65 * st;
    p.head_flex -= 0.3 * st;
    p
}

/// Gait at phase `ph` (radians) with amplitude `amp ∈ [0, 1]`.
pub(crate) fn gait(base: &Posture, ph: f64, amp: f64) -> Posture {
    let mut p = *base;
    let sw = ph.sin() * 0.3 * amp;
    p.hip_flex[0] = (p.hip_flex[0] + sw).clamp(-0.5, 2.05);
    p.hip_flex[1] = (p.hip_flex[1] - sw).clamp(-0.5, 2.05);
    p.knee_flex[0] += (ph.sin().max(0.0)) * 0.45 * amp;
    p.knee_flex[1] += ((-ph).sin().max(0.0)) * 0.45 * amp;
    p
}

fn with_weight(cs: &[Contact], w: f64) -> Vec<Contact> {
    cs.iter().map(|c| Contact { weight: w, ..*c }).collect()
}

/// Evaluates `beh` at normalised time `s` and time `t` (seconds) with the sequence's `plan`.
pub fn key(beh: Behaviour, plan: &Plan, o: &ObjectInfo, s: f64, t: f64) -> Key {
    let stand = Posture::standing();
    let mut k = Key {
        pelvis_xz: [0.0, 0.0],
        anchor_feet: true,
        posture: stand,
        object: ObjectMotion::Free { r: plan.rest.r, t: plan.rest.t },
        contacts: Vec::new(),
        supports: false,
        carried: false,
        lift_amount: 0.0,
        reach_bend: None,
    };
    let gait_phase = 2.0 * std::f64::consts::PI * t / 1.1;
    match beh {
        Behaviour::TwoHands { .. } | Behaviour::OneHand => {
            let (walk, play, start_lifted, hug) = match beh {
                Behaviour::TwoHands { walk, play, start_lifted, hug } => {
                    (walk, play, start_lifted, hug)
                }
                _ => (0.0, false, false, false),
            };
            let (w, l, bw) = if start_lifted {
                (1.0, 1.0, 0.0)
            } else {
                let l = bump(s, LIFT[0], LIFT[1], LIFT[2], LIFT[3]);
                (bump(s, 0.06, 0.19, 0.81, 0.94), l, bump(s, 0.0, 0.18, 0.82, 1.0) * (1.0 - l))
            };
            let walked = walk * ramp(s, 0.43, 0.57);
            let moving = bump(s, 0.42, 0.46, 0.54, 0.58) * (walk.abs() > 0.0) as i32 as f64;
            // Up first, then in toward the body, a few centimetres forward (away from the
            // knees) on the way; the person stays bent as long as the object is low (the
            // solver bends down to `reach_bend` as needed to keep it within the arms' reach).
            let (v, h) = (ramp(l, 0.0, 0.8), ramp(l, 0.3, 1.0));
            let (a, b) = (&plan.rest.t, &plan.hold.t);
            // (Farther for a hug: the object ends against the chest, which bends toward it;
            // only once it is off the floor, so nothing skids.)
            let away = if hug { 0.10 } else { 0.06 }
                * (std::f64::consts::PI * l).sin()
                * ramp(l, 0.0, 0.25);
            let mut c = Vector3::new(
                a.x + (b.x - a.x) * h,
                a.y + (b.y - a.y) * v,
                a.z + (b.z - a.z) * h - away - walked,
            );
            if play {
                c += Vector3::new(0.09 * (2.0 * t).sin(), 0.05 * (1.0 - (2.0 * t).cos()), 0.0);
            }
            let mut pose = Rigid { r: plan.hold.r, t: c };
            if o.ball && !start_lifted {
                // A ball rolls in to where it is picked up before the hands come near it.
                let d = Vector3::new(0.3 * plan.turn, 0.0, -1.0) * turn::ROLL_IN;
                pose = turn::rolled(&pose, o, &(d * (1.0 - ramp(s, 0.0, 0.10))));
            } else if o.mat && !start_lifted {
                // A rolled mat rolls in across its axis (seeded side) likewise.
                let across = (plan.hold.r * Vector3::x()).cross(&Vector3::y()).normalize();
                let d = across * plan.turn * turn::MAT_ROLL;
                pose = turn::rolled(&pose, o, &(d * (1.0 - ramp(s, 0.0, 0.10))));
            }
            // Turned once it is up (see `turn`).
            // (Large furniture once it is half up, a table's legs near the thighs; a hugged
            // object once it is against the chest.)
            let f = match (hug, o.big) {
                (true, _) => ramp(l, 0.8, 1.0),
                (_, true) => ramp(l, 0.5, 1.0),
                _ => ramp(l, 0.2, 1.0),
            };
            let sign = plan.turn;
            pose = match (&plan.contacts[..], beh) {
                ([h], Behaviour::OneHand) => turn::swung(&pose, &h.point, o.swing, f, t, sign),
                ([a, b, ..], _) if start_lifted => {
                    turn::held(&pose, &a.point, &b.point, t, if play { 2.0 } else { 3.0 }, sign)
                }
                ([a, b, ..], _) => {
                    let how = turn::Carry::of(o, hug);
                    // (A tipped object pitches the way it tips.)
                    let ab = (&a.point, &b.point);
                    let sign =
                        if turn::tips_over(o, beh) { turn::tip_sign(&pose, ab) } else { sign };
                    let p = turn::carried(&pose, ab, f, t, sign, how);
                    if turn::turns_over(o, beh) {
                        let [f0, f1] = turn::FLIP_PHASE;
                        turn::turned_over(&p, (&a.point, &b.point), ramp(s, f0, f1), sign)
                    } else if turn::tips_over(o, beh) {
                        let [t0, t1, t2, t3] = turn::TIP_PHASE;
                        turn::tipped(&p, (&a.point, &b.point), bump(s, t0, t1, t2, t3))
                    } else {
                        p
                    }
                }
                _ => pose,
            };
            k.object = ObjectMotion::Free { r: pose.r, t: pose.t };
            k.pelvis_xz = [0.0, -walked];
            if l > 0.0 && !start_lifted {
                k.reach_bend = Some((plan.bend, bw));
                k.posture = gait(&stand, gait_phase, moving);
            } else {
                k.posture = gait(&bend(&stand, plan.bend.scaled(bw)), gait_phase, moving);
            }
            k.contacts = with_weight(&plan.contacts, w);
            k.carried = l > 1e-6;
            k.lift_amount = l;
        }
        Behaviour::Slide { dist, foot, .. } => {
            let w = bump(s, 0.10, 0.24, 0.78, 0.94);
            let bw = bump(s, 0.0, 0.22, 0.80, 1.0);
            let moved = dist * ramp(s, 0.25, 0.78);
            let moving = bump(s, 0.22, 0.30, 0.73, 0.81) * (!foot) as i32 as f64;
            let slid = Rigid { r: plan.rest.r, t: plan.rest.t - Vector3::z() * moved };
            let m = if dist != 0.0 { moved / dist } else { 0.0 };
            let (pose, shift) = turn::slid(&slid, plan, o, beh, m, bump(s, 0.24, 0.36, 0.66, 0.78));
            k.object = ObjectMotion::Free { r: pose.r, t: pose.t };
            let mut p = bend(&stand, plan.bend.scaled(bw));
            if foot {
                // The right leg swings forward toward the object before the IK places the toes.
                let [a, b] = plan.foot;
                p.hip_flex[1] += w * (a[0] + (b[0] - a[0]) * m);
                p.knee_flex[1] += w * (a[1] + (b[1] - a[1]) * m);
                // The pelvis (not the feet: one of them is on the object) leans into the push.
                k.anchor_feet = false;
                k.pelvis_xz = [0.0, -0.4 * moved];
            } else {
                // (Stepping with the hands where the object's turn takes them.)
                k.pelvis_xz = [shift.x, -moved + shift.z];
            }
            k.posture = gait(&p, gait_phase, moving);
            k.contacts = with_weight(&plan.contacts, w);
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
            let pose = turn::sat_on(o, plan, sig);
            k.object = ObjectMotion::Free { r: pose.r, t: pose.t };
            let front = -(o.depth / 2.0 + 0.12);
            k.anchor_feet = false;
            k.pelvis_xz = [0.0, front + (plan.seat - front) * sig];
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
            let mid = plan.rest.apply(&turn::contacts_mid(plan));
            let pose = turn::yawed(&plan.rest, plan.turn * turn::LEAN_YAW * w, &mid);
            k.object = ObjectMotion::Free { r: pose.r, t: pose.t };
            k.posture = bend(&stand, plan.bend.scaled(w));
            k.contacts = with_weight(&plan.contacts, w);
        }
        Behaviour::Free => {
            let mut p = stand;
            p.shoulder_down = [1.25 - 0.9 * bump(s, 0.2, 0.4, 0.6, 0.8), 1.25];
            p.elbow_flex = [0.25 + 0.8 * (3.0 * t).sin().abs() * bump(s, 0.2, 0.4, 0.6, 0.8), 0.25];
            k.posture = p;
        }
    }
    k
}
