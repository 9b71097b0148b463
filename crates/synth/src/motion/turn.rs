//! How the object turns while it is handled: the rotations the scripts ([`super::script::key`])
//! add to the object's scripted pose, each a continuous function of the script's phase (and of
//! the time for periodic motions), zero where the object rests untouched on the floor.
//!
//! - Carried with both hands: pitched about the line between the hands (the wrists turn, the
//!   grips stay) as it comes up, and turned to and fro about the vertical while held ([`Carry`]:
//!   large furniture pitches its near side up and does not sway, an object held on top turns
//!   about the vertical, a hugged one rolls sideways against the chest).
//! - Carried with one hand: swinging on its handle (a pendulum about the body's left–right axis
//!   through the handle; the toolbox by [`TOOLBOX_SWING`]).
//! - Lifted (the small and medium boxes): turned over in the hands, half a turn about the line
//!   between the hands at the middle of its sides, and put down upside down ([`turned_over`]);
//!   the stool is tipped over on its side, its legs pointing away, and back ([`tipped`]).
//! - Played with, typed on (held throughout): turned to and fro about the line between the hands.
//! - Pushed or pulled on the floor: turning about the vertical as it slides (boxes), tilted back
//!   onto its near edge and dragged (chairs, a pulled suitcase).
//! - Pushed with the foot: pivoting about the pushed point.
//! - Leant on: turning about the vertical under the hands.
//! - Sat on: turned and pushed back a little under the person (chairs, stools, tables); a ball
//!   rolls back under them.
//! - Balls roll without slipping: a ball on the floor that moves by `d` turns by `|d| / radius`
//!   about the horizontal axis `d × y` (y down), so the point touching the floor stays put. A
//!   rolled mat (a cylinder lying on the floor) rolls so too, across its axis, before it is
//!   picked up ([`MAT_ROLL`]).
//!
//! All rotations are in the person's frame `L` (y down, facing −z); their direction (left or
//! right, forward or back) follows the sequence's seeded [`super::script::Plan::turn`].

use super::ObjectInfo;
use super::script::{Behaviour, Plan};
use behave_geom::{Rigid, rotation};
use nalgebra::{Matrix3, Vector3};

/// Pitch of a two-hand carry once it is up, degrees.
pub const CARRY_PITCH: f64 = 18.0;
/// Amplitude of the to-and-fro turn about the vertical of a two-hand carry, degrees.
pub const CARRY_YAW: f64 = 10.0;
/// Amplitude of a one-hand carry's swing on its handle, degrees.
pub const SWING: f64 = 16.0;
/// Amplitude of the toolbox's swing on its handle, degrees (its load hangs 0.27 m below the
/// handle, a pendulum that swings further than a suitcase held close to the leg).
pub const TOOLBOX_SWING: f64 = 28.0;
/// Turn of a box turned over in the hands as it is lifted, degrees: upside down, and put down
/// so.
pub const FLIP: f64 = 180.0;
/// Fractions of the lift script over which a box is turned over (the object is 70 % up at
/// the start and again at the end: 1.7 s at the 6 s pace, at most 160°/s).
pub const FLIP_PHASE: [f64; 2] = [0.36, 0.64];
/// Tip of a stool lifted and tipped over in the hands, degrees: on its side, its legs pointing
/// away from the person, then back upright before it is put down.
pub const TIP: f64 = 90.0;
/// Fractions of the lift script over which a stool is tipped over (up over the first two,
/// back over the last two: 0.84 s each way at the 6 s pace, at most 160°/s).
pub const TIP_PHASE: [f64; 4] = [0.34, 0.48, 0.52, 0.66];
/// How far a rolled mat rolls on the floor in to where it is picked up, metres (1.6 rad for
/// its 7.5 cm radius).
pub const MAT_ROLL: f64 = 0.12;
/// Amplitude of the turn of an object held throughout (played with, typed on), degrees.
pub const HELD_TURN: f64 = 25.0;
/// Turn of a box pushed or pulled over its whole slide, degrees.
pub const SLIDE_YAW: f64 = 12.0;
/// Tilt of a dragged chair or a pulled suitcase onto its near edge, degrees.
pub const DRAG_TILT: f64 = 14.0;
/// Turn of a box pushed with the foot over the push, degrees.
pub const FOOT_YAW: f64 = 14.0;
/// Turn of a table leant on, degrees.
pub const LEAN_YAW: f64 = 12.0;
/// Turn of a seat under a seated person, degrees, and how far it is pushed back, metres.
pub const SEAT_YAW: f64 = 8.0;
/// See [`SEAT_YAW`].
pub const SEAT_PUSH: f64 = 0.03;
/// How far a ball sat on rolls back under the person, metres.
pub const SEAT_ROLL: f64 = 0.09;
/// How far a ball on the floor rolls in to where it is picked up, metres.
pub const ROLL_IN: f64 = 0.2;

/// Rotation of `deg` degrees about `axis` (any length but zero).
pub fn rot(axis: &Vector3<f64>, deg: f64) -> Matrix3<f64> {
    rotation::exp(&(axis.normalize() * deg.to_radians()))
}

/// `pose` turned by `q` about the point `pivot` (both in the pose's target frame).
pub fn about(pose: &Rigid, q: &Matrix3<f64>, pivot: &Vector3<f64>) -> Rigid {
    Rigid { r: q * pose.r, t: q * (pose.t - pivot) + pivot }
}

/// Template-frame centre of a ball (`info.ball`) and its radius, metres.
pub fn ball_centre(o: &ObjectInfo) -> (Vector3<f64>, f64) {
    let r = 0.5 * o.height;
    (Vector3::new(o.centre.x, -r, o.centre.z), r)
}

/// `pose` of a ball moved by the horizontal displacement `d` (`L`), rolling without slip: turned
/// by `|d| / radius` about `d × y` through its centre.
pub fn rolled(pose: &Rigid, o: &ObjectInfo, d: &Vector3<f64>) -> Rigid {
    let (c, radius) = ball_centre(o);
    let centre = pose.apply(&c);
    let q = rotation::exp(&(d.cross(&Vector3::y()) / radius));
    let mut p = about(pose, &q, &centre);
    p.t += d;
    p
}

/// How a two-hand carry turns the object (see [`carried`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Carry {
    /// Pitched about the line between the hands and (`sway`) turned to and fro about the
    /// vertical, both times `scale`: 1 up to 0.5 m across, less for larger objects (a table's
    /// edges move about as far as a box's). Large furniture does not sway (its hands move fast
    /// enough as it is lifted and carried) and always pitches its near side up (its legs stay
    /// off the walking thighs).
    Pitch {
        /// Fraction of [`CARRY_PITCH`] and [`CARRY_YAW`].
        scale: f64,
        /// Whether it turns to and fro.
        sway: bool,
    },
    /// Held on top (thin objects): turned about the vertical (the palms stay on the top).
    Turn,
    /// Hugged against the chest: rolled sideways about the forward axis (the face against the
    /// chest stays against it).
    Roll,
}

impl Carry {
    /// The carry of `o`, hugged or not.
    pub fn of(o: &ObjectInfo, hug: bool) -> Carry {
        if hug {
            Carry::Roll
        } else if o.grip_h < 0.06 {
            Carry::Turn
        } else {
            let extent = o.width.max(o.depth).max(o.height);
            let big = if o.big { 0.6 } else { 0.5 };
            Carry::Pitch { scale: (big / extent).min(1.0), sway: !o.big }
        }
    }
}

/// Constant part of the turn of a carry held on top or hugged, degrees (the to-and-fro part is
/// a third of it).
pub const CARRY_TURN: f64 = 11.0;

/// A two-hand carry's pose `pose` turned by the carry's amount `f ∈ [0, 1]` (0 on the floor, 1
/// fully up) at time `t` (seconds), as `how` says, in the direction `sign`: about the line
/// between the grip points `a`, `b` (template frame) by [`CARRY_PITCH`] and to and fro about the
/// vertical by [`CARRY_YAW`] (period 3 s) through their middle; or about the vertical or the
/// forward axis by [`CARRY_TURN`] and a third of it to and fro.
pub fn carried(
    pose: &Rigid,
    (a, b): (&Vector3<f64>, &Vector3<f64>),
    f: f64,
    t: f64,
    sign: f64,
    how: Carry,
) -> Rigid {
    if f <= 0.0 {
        return *pose;
    }
    let mid = pose.apply(&(0.5 * (a + b)));
    let wave = (2.0 * std::f64::consts::PI * t / 3.0).sin();
    let q = match how {
        Carry::Pitch { scale, sway } => {
            let axis = pose.r * (a - b);
            let yaw = CARRY_YAW * scale * f * wave * sway as i32 as f64;
            // (Large furniture always lifts its near side: its legs stay off the thighs.)
            let sign = if sway { sign } else { 1.0 };
            rot(&Vector3::y(), yaw) * rot(&axis, sign * CARRY_PITCH * scale * f)
        }
        Carry::Turn => rot(&Vector3::y(), CARRY_TURN * f * (sign + wave / 3.0)),
        Carry::Roll => rot(&Vector3::z(), CARRY_TURN * f * (sign + wave / 3.0)),
    };
    about(pose, &q, &mid)
}

/// An object held throughout (play, typing) turned to and fro by [`HELD_TURN`] about the line
/// between the grip points `a`, `b` (template frame) at time `t`, with period `period` seconds.
pub fn held(
    pose: &Rigid,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    t: f64,
    period: f64,
    sign: f64,
) -> Rigid {
    let mid = pose.apply(&(0.5 * (a + b)));
    let axis = pose.r * (a - b);
    let deg = sign * HELD_TURN * (2.0 * std::f64::consts::PI * t / period).sin();
    about(pose, &rot(&axis, deg), &mid)
}

/// A one-hand carry's pose swinging on its handle `handle` (template frame) by `amp` degrees
/// ([`ObjectInfo::swing`]) times the carry's amount `f` about the body's left–right axis, at
/// time `t` (period 1.4 s).
pub fn swung(pose: &Rigid, handle: &Vector3<f64>, amp: f64, f: f64, t: f64, sign: f64) -> Rigid {
    if f <= 0.0 {
        return *pose;
    }
    let deg = sign * amp * f * (2.0 * std::f64::consts::PI * t / 1.4).sin();
    about(pose, &rot(&Vector3::x(), deg), &pose.apply(handle))
}

/// Whether behaviour `beh` of object `o` turns it over in the hands: a plain two-hand lift
/// (no walk, hug or play) of a box that flips ([`ObjectInfo::flips`]).
pub fn turns_over(o: &ObjectInfo, beh: Behaviour) -> bool {
    o.flips
        && matches!(
            beh,
            Behaviour::TwoHands { walk, hug: false, play: false, start_lifted: false } if walk == 0.0
        )
}

/// `pose` turned over by `phi ∈ [0, 1]` of [`FLIP`] about the line between the grip points
/// `a`, `b` (template frame), in the direction `sign`. With the grips at the middle of the
/// sides (half height, middle in z), the half-turned box fills the same box as before: it is
/// put down upside down on the floor where it was picked up, with its grips where they were.
pub fn turned_over(
    pose: &Rigid,
    (a, b): (&Vector3<f64>, &Vector3<f64>),
    phi: f64,
    sign: f64,
) -> Rigid {
    if phi <= 0.0 {
        return *pose;
    }
    let mid = pose.apply(&(0.5 * (a + b)));
    about(pose, &rot(&(pose.r * (a - b)), sign * FLIP * phi), &mid)
}

/// Whether behaviour `beh` of object `o` tips it over in the hands: a plain two-hand lift of
/// an object that tips ([`ObjectInfo::tips`]).
pub fn tips_over(o: &ObjectInfo, beh: Behaviour) -> bool {
    o.tips
        && matches!(
            beh,
            Behaviour::TwoHands { walk, hug: false, play: false, start_lifted: false } if walk == 0.0
        )
}

/// `pose` tipped over by `phi ∈ [0, 1]` of [`TIP`] about the line between the grip points `a`,
/// `b` (template frame), the way that swings its bottom away from the person (−z in `L`): the
/// grips at the top, nothing above them comes nearer the body than they are.
pub fn tipped(pose: &Rigid, (a, b): (&Vector3<f64>, &Vector3<f64>), phi: f64) -> Rigid {
    if phi <= 0.0 {
        return *pose;
    }
    let mid = pose.apply(&(0.5 * (a + b)));
    about(pose, &rot(&(pose.r * (a - b)), tip_sign(pose, (a, b)) * TIP * phi), &mid)
}

/// The direction (±1, about `pose.r (a − b)`) of [`tipped`]'s turn: the one that swings the
/// bottom away from the person. A tipped object's carry pitches the same way
/// ([`carried`]'s `sign`), so the two add up.
pub fn tip_sign(pose: &Rigid, (a, b): (&Vector3<f64>, &Vector3<f64>)) -> f64 {
    let down = pose.r * Vector3::y();
    if (rot(&(pose.r * (a - b)), 90.0) * down).z < 0.0 { 1.0 } else { -1.0 }
}

/// How much nearer the body than its near face a box turned over about the middle of its sides
/// comes: the half diagonal of its height × depth section less its half depth, metres (the
/// extra gap its hold keeps).
pub fn flip_clearance(o: &ObjectInfo) -> f64 {
    (0.5 * o.height).hypot(0.5 * o.depth) - 0.5 * o.depth
}

/// `pose` tilted by `deg` onto its near (+z in `L`) bottom edge, toward the person (the top
/// comes toward them, the far side leaves the floor).
pub fn tilted_back(pose: &Rigid, o: &ObjectInfo, deg: f64) -> Rigid {
    let (lo, hi) = turned_box(pose, o);
    let pivot = Vector3::new(0.5 * (lo.x + hi.x), hi.y, hi.z);
    about(pose, &rot(&Vector3::x(), -deg), &pivot)
}

/// `pose` turned by `deg` about the vertical through the point `p` (`L`).
pub fn yawed(pose: &Rigid, deg: f64, p: &Vector3<f64>) -> Rigid {
    about(pose, &rot(&Vector3::y(), deg), p)
}

/// The pose of an object slid on the floor to `slid`, `m ∈ [0, 1]` of the way, turned as the
/// behaviour `beh` turns it (`tilt ∈ [0, 1]`: how far a dragged object is tilted back), and
/// the horizontal shift (`L`) of the hands' contacts that the turn brings (the person steps
/// with it).
pub fn slid(
    slid: &Rigid,
    plan: &Plan,
    o: &ObjectInfo,
    beh: Behaviour,
    m: f64,
    tilt: f64,
) -> (Rigid, Vector3<f64>) {
    let Behaviour::Slide { foot, one_hand, .. } = beh else {
        return (*slid, Vector3::zeros());
    };
    let Some(first) = plan.contacts.first() else {
        return (*slid, Vector3::zeros());
    };
    let pose = if foot {
        // Pushed off its middle: pivoting about the pushed point.
        yawed(slid, plan.turn * FOOT_YAW * m, &slid.apply(&first.point))
    } else if one_hand || o.height > 2.0 * o.depth {
        // Chairs dragged by the backrest, tall things pulled by their top: tilted back.
        tilted_back(slid, o, DRAG_TILT * tilt)
    } else {
        // Turning about the middle of the hands; the person steps back from the side of the
        // near face that comes toward them (as far as it comes at the hips' half-width).
        let deg = plan.turn * SLIDE_YAW * m;
        let pose = yawed(slid, deg, &slid.apply(&contacts_mid(plan)));
        return (pose, Vector3::z() * HIPS * deg.to_radians().sin().abs());
    };
    let mid = contacts_mid(plan);
    let mut shift = pose.apply(&mid) - slid.apply(&mid);
    shift.y = 0.0;
    (pose, shift)
}

/// Half-width of the hips the person keeps clear of a turning face, metres.
const HIPS: f64 = 0.15;

/// Middle of the plan's contact points (template frame; the origin without contacts).
pub fn contacts_mid(plan: &Plan) -> Vector3<f64> {
    let n = plan.contacts.len().max(1) as f64;
    plan.contacts.iter().map(|c| c.point).sum::<Vector3<f64>>() / n
}

/// The pose of a seat (`L`, upright at the origin) with the person `sig ∈ [0, 1]` of the way
/// seated: turned by [`SEAT_YAW`] about the seated pelvis and pushed back by [`SEAT_PUSH`]; a
/// ball rolls back by [`SEAT_ROLL`].
pub fn sat_on(o: &ObjectInfo, plan: &Plan, sig: f64) -> Rigid {
    let base = Rigid { r: Matrix3::identity(), t: -o.centre };
    let back = Vector3::z();
    if o.ball {
        return rolled(&base, o, &(back * SEAT_ROLL * sig));
    }
    let mut pose = yawed(&base, plan.turn * SEAT_YAW * sig, &Vector3::new(0.0, 0.0, plan.seat));
    pose.t += back * SEAT_PUSH * sig;
    pose
}

/// Bounds in `L` of the object's template box at `pose`.
pub fn turned_box(pose: &Rigid, o: &ObjectInfo) -> (Vector3<f64>, Vector3<f64>) {
    let mut lo = Vector3::repeat(f64::MAX);
    let mut hi = Vector3::repeat(f64::MIN);
    for k in 0..8 {
        let p = Vector3::new(
            if k & 1 == 0 { o.lo.x } else { o.hi.x },
            if k & 2 == 0 { o.lo.y } else { o.hi.y },
            if k & 4 == 0 { o.lo.z } else { o.hi.z },
        );
        let q = pose.apply(&p);
        lo = lo.inf(&q);
        hi = hi.sup(&q);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball() -> ObjectInfo {
        let lo = Vector3::new(-0.12, -0.24, -0.12);
        let hi = Vector3::new(0.12, 0.0, 0.12);
        ObjectInfo::from_box(lo, hi, true)
    }

    #[test]
    fn a_rolled_ball_keeps_its_floor_point_and_height() {
        let o = ball();
        let pose =
            Rigid { r: rot(&Vector3::new(0.3, 1.0, 0.2), 40.0), t: Vector3::new(0.5, 0.0, -1.0) };
        let (c, r) = ball_centre(&o);
        let d = Vector3::new(0.03, 0.0, -0.2);
        let a = rolled(&pose, &o, &(d * 0.5));
        let b = rolled(&pose, &o, &d);
        // The centre moves by d, level.
        assert!(((b.apply(&c) - pose.apply(&c)) - d).norm() < 1e-12);
        // Angle |d| / r.
        let ang = rotation::angle_between(&pose.r, &b.r);
        assert!((ang - d.norm() / r).abs() < 1e-9, "{ang}");
        // Between two rolled poses the material point on the floor does not move (first
        // order): a small step from `a`.
        let e = rolled(&pose, &o, &(d * 0.5 + d * 1e-4));
        let floor = a.apply(&c) + Vector3::y() * r;
        let q = a.inverse().apply(&floor);
        let (slip, step) = ((e.apply(&q) - floor).norm(), (d * 1e-4).norm());
        assert!(slip < 1e-3 * step, "slip {slip} for a centre step of {step}");
        // (A ball turned without moving would slip by its whole turn times the radius.)
        let spun = about(&a, &rot(&Vector3::x(), (step / r).to_degrees()), &a.apply(&c));
        assert!((spun.apply(&q) - floor).norm() > 0.9 * step);
    }

    #[test]
    fn tilting_back_keeps_the_near_edge_on_the_floor_and_lifts_the_rest() {
        let o = ObjectInfo::from_box(
            Vector3::new(-0.2, -0.9, -0.25),
            Vector3::new(0.2, 0.0, 0.25),
            false,
        );
        let pose = Rigid { r: Matrix3::identity(), t: Vector3::new(0.0, 0.0, -0.8) };
        let p = tilted_back(&pose, &o, 14.0);
        let (lo, hi) = turned_box(&p, &o);
        assert!(hi.y.abs() < 1e-12, "lowest point on the floor: {}", hi.y);
        // The top comes toward the person (+z) and the far bottom edge leaves the floor.
        let top = p.apply(&Vector3::new(0.0, -0.9, 0.0));
        assert!(top.z > -0.8 + 0.9 * 14f64.to_radians().sin() - 1e-9, "{top}");
        let far = p.apply(&Vector3::new(0.0, 0.0, -0.25));
        assert!(far.y < -0.5 * 0.5 * 14f64.to_radians().sin(), "far edge at {}", far.y);
        assert!(hi.z > -0.8 + 0.25);
        let _ = lo;
    }

    #[test]
    fn a_box_turned_over_fills_the_same_box_keeps_its_grips_and_sweeps_its_clearance() {
        let o = ObjectInfo::from_box(
            Vector3::new(-0.21, -0.30, -0.16),
            Vector3::new(0.21, 0.0, 0.16),
            false,
        );
        let pose = Rigid { r: rot(&Vector3::y(), 25.0), t: Vector3::new(0.1, -0.7, -0.5) };
        // Grips at the middle of the sides.
        let (a, b) = (Vector3::new(0.21, -0.15, 0.0), Vector3::new(-0.21, -0.15, 0.0));
        for sign in [1.0, -1.0] {
            let p = turned_over(&pose, (&a, &b), 1.0, sign);
            assert!((p.apply(&a) - pose.apply(&a)).norm() < 1e-12);
            assert!((p.apply(&b) - pose.apply(&b)).norm() < 1e-12);
            let ang = rotation::angle_between(&pose.r, &p.r).to_degrees();
            assert!((ang - FLIP).abs() < 1e-6, "{ang}");
            // Upside down: the top's middle is where the bottom's was, in the same box.
            let (top, bottom) = (Vector3::new(0.0, -0.30, 0.0), Vector3::zeros());
            assert!((p.apply(&top) - pose.apply(&bottom)).norm() < 1e-12);
            let (l0, h0) = turned_box(&pose, &o);
            let (l1, h1) = turned_box(&p, &o);
            assert!((l0 - l1).norm() < 1e-12 && (h0 - h1).norm() < 1e-12);
        }
        // Brute force over the turn: how far the corners come beyond the near face (+z in the
        // template frame) of the upright box.
        let id = Rigid::identity();
        let mut most = f64::MIN;
        for k in 0..=1000 {
            let p = turned_over(&id, (&a, &b), k as f64 / 1000.0, 1.0);
            most = most.max(turned_box(&p, &o).1.z - o.hi.z);
        }
        let c = flip_clearance(&o);
        assert!(most <= c + 1e-12 && most > c - 1e-4, "swept {most}, clearance {c}");
        assert_eq!(turned_over(&pose, (&a, &b), 0.0, 1.0), pose);
        // A plain lift of a box that flips turns it over; a carry or a hug does not.
        let flipping = ObjectInfo { flips: true, ..o.clone() };
        let lift = Behaviour::TwoHands { walk: 0.0, hug: false, play: false, start_lifted: false };
        assert!(turns_over(&flipping, lift));
        assert!(!turns_over(&o, lift));
        let carry = Behaviour::TwoHands { walk: 0.6, hug: false, play: false, start_lifted: false };
        let hug = Behaviour::TwoHands { walk: 0.0, hug: true, play: false, start_lifted: false };
        assert!(!turns_over(&flipping, carry) && !turns_over(&flipping, hug));
    }

    #[test]
    fn a_tipped_stool_keeps_its_grips_and_swings_its_bottom_away() {
        let o = ObjectInfo::from_box(
            Vector3::new(-0.2, -0.46, -0.2),
            Vector3::new(0.2, 0.0, 0.2),
            false,
        );
        // Held in front of the person (who is at +z), grips at the seat's edge near its side.
        let pose = Rigid { r: rot(&Vector3::y(), 10.0), t: Vector3::new(0.0, -0.4, -0.5) };
        let (a, b) = (Vector3::new(0.2, -0.437, 0.12), Vector3::new(-0.2, -0.437, 0.12));
        let p = tipped(&pose, (&a, &b), 1.0);
        assert!((p.apply(&a) - pose.apply(&a)).norm() < 1e-12);
        assert!((p.apply(&b) - pose.apply(&b)).norm() < 1e-12);
        let ang = rotation::angle_between(&pose.r, &p.r).to_degrees();
        assert!((ang - TIP).abs() < 1e-6, "{ang}");
        // The bottom's middle went from below the grips to in front of them, away from the
        // person, at the same height.
        let (bottom, mid) = (Vector3::new(0.0, 0.0, 0.0), 0.5 * (a + b));
        let (g, q) = (pose.apply(&mid), p.apply(&bottom));
        assert!(q.z < g.z - 0.4 && (q.y - g.y).abs() < 0.15, "bottom at {q}, grips at {g}");
        // Over the whole tip no corner comes nearer the person than the grips' height above
        // them allows (2.3 cm) beyond the upright box.
        let mut most = f64::MIN;
        for k in 0..=100 {
            let p = tipped(&pose, (&a, &b), k as f64 / 100.0);
            most = most.max(turned_box(&p, &o).1.z - turned_box(&pose, &o).1.z);
        }
        assert!(most < 0.03, "came {most} m nearer");
        let lift = Behaviour::TwoHands { walk: 0.0, hug: false, play: false, start_lifted: false };
        assert!(tips_over(&ObjectInfo { tips: true, ..o.clone() }, lift) && !tips_over(&o, lift));
    }

    #[test]
    fn a_rolled_mat_keeps_the_line_it_touches_the_floor_with() {
        // A cylinder of radius 7.5 cm along x, rolled across its axis (z).
        let o = ObjectInfo::from_box(
            Vector3::new(-0.305, -0.15, -0.075),
            Vector3::new(0.305, 0.0, 0.075),
            false,
        );
        let pose = Rigid { r: rot(&Vector3::y(), 90.0), t: Vector3::new(0.0, 0.0, -0.6) };
        let across = (pose.r * Vector3::x()).cross(&Vector3::y()).normalize();
        let d = across * MAT_ROLL;
        let p = rolled(&pose, &o, &d);
        // Turned about its own axis by |d| / r, its axis where it was moved to, on the floor.
        let ang = rotation::angle_between(&pose.r, &p.r);
        assert!((ang - MAT_ROLL / 0.075).abs() < 1e-9, "{ang}");
        let axis = |q: &Rigid| q.r * Vector3::x();
        assert!(axis(&p).cross(&axis(&pose)).norm() < 1e-12);
        let (c, _) = ball_centre(&o);
        assert!((p.apply(&c) - pose.apply(&c) - d).norm() < 1e-12);
        assert!((p.apply(&c).y + 0.075).abs() < 1e-12, "the axis stays 7.5 cm up");
        // The material line on the floor does not slip (first order) for a small step.
        let e = rolled(&pose, &o, &(d * (1.0 + 1e-4)));
        let floor = p.apply(&c) + Vector3::y() * 0.075;
        let q = p.inverse().apply(&floor);
        assert!((e.apply(&q) - floor).norm() < 1e-3 * (d * 1e-4).norm());
    }

    #[test]
    fn a_carry_pitches_about_the_grip_line() {
        let pose = Rigid { r: rot(&Vector3::y(), 30.0), t: Vector3::new(0.1, -0.8, -0.4) };
        let (a, b) = (Vector3::new(0.2, -0.1, 0.05), Vector3::new(-0.2, -0.1, 0.05));
        // At t = 0 the to-and-fro turn is zero: only the pitch, which keeps the grips.
        let p = carried(&pose, (&a, &b), 1.0, 0.0, 1.0, Carry::Pitch { scale: 1.0, sway: true });
        assert!((p.apply(&a) - pose.apply(&a)).norm() < 1e-12);
        assert!((p.apply(&b) - pose.apply(&b)).norm() < 1e-12);
        let ang = rotation::angle_between(&pose.r, &p.r).to_degrees();
        assert!((ang - CARRY_PITCH).abs() < 1e-9, "{ang}");
        assert_eq!(carried(&pose, (&a, &b), 0.0, 0.7, 1.0, Carry::Roll), pose);
    }
}
