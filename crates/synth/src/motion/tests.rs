//! Motion tests against independent geometry: signed distances to the object mesh, the floor
//! plane, frame-to-frame displacements, the joint-limit table, and the contact point seen from
//! the hand that holds it.

use super::*;
use crate::capsule::capsule_body;
use crate::objects;
use crate::rig::{CAMERA_HEIGHT, gravity};
use crate::skeleton::{Skeleton, limit_violation};
use behave_body::Gender;
use behave_geom::spatial::MeshIndex;

/// Whether BEHAVE's `action` has the hands on the object (the check's own list).
fn needs_hands(action: &str) -> bool {
    !matches!(action, "sit" | "back" | "free" | "pushfoot" | "sitstand")
}

/// 30 fps frames covering the whole script of `obj`/`action`.
fn full_length(obj: &str, action: &str) -> usize {
    (behaviour(obj, action).unwrap().script_len() * MOTION_FPS).round() as usize + 1
}

/// Simulates `n` frames of `obj`/`action` (the survey's person) and asserts every check.
fn check(obj: &str, action: &str, n: usize) {
    let r = measure(obj, action, n, SURVEYED);
    assert!(r.failures().is_empty(), "{}", r.failures().join("\n"));
}

/// The worst value of every check over a simulated sequence, with the frame where it occurs.
#[derive(Debug, Default)]
struct Report {
    pair: String,
    /// Most negative signed distance of a body vertex to the object, metres (at most 0.05: the
    /// vertices farther from the object's box are not measured), and its frame.
    penetration: (f32, usize),
    /// Lowest body point above the floor, metres.
    low: (f64, usize),
    /// First joint-limit violation `(frame, joint, component, value)`.
    limit: Option<(usize, usize, usize, f64)>,
    /// Farthest holding hand from the object's surface, metres.
    hand_off: (f32, usize),
    /// Largest slip of a held point in its holding joint's frame, metres.
    slip: (f64, usize),
    /// Largest joint displacement between consecutive frames, metres.
    joint_jump: (f64, usize),
    /// Largest displacement of a corner of the object's box between consecutive frames, metres.
    object_jump: (f64, usize),
    /// Largest angle between the object's orientation and its first one, degrees.
    turned: (f64, usize),
    /// Largest rotation between consecutive frames, degrees per second.
    spin: (f64, usize),
    /// Sum of the rotations between consecutive frames, degrees.
    turn_path: f64,
    /// Largest gap under the object while no hand holds it: the smaller of its height above
    /// the floor and its distance from the body less [`BODY_SUPPORT`], metres.
    unsupported: (f64, usize),
    /// Deepest point of the object below the floor, metres (positive = below).
    sunk: (f64, usize),
    /// Largest horizontal slip per frame of a ball's point touching the floor, metres.
    roll_slip: (f64, usize),
    /// Nearest any hand comes to the object, metres, and whether the action needs the hands.
    min_hand: f32,
    needs_hands: bool,
    /// Angle between the object's first and last orientations, degrees, and whether the pair
    /// turns the object over (then at least [`FLIPPED`]: it is put down upside down).
    end_turn: f64,
    flips: bool,
    /// Whether the pair tips the object over in the hands (then `turned` is at least
    /// [`TIPPED`]).
    tips: bool,
}

impl Report {
    /// The failed checks (thresholds: 1 cm penetration, 1 cm below the floor, 4 cm holding hand
    /// off, 2 cm slip, 8 cm per 30 fps frame, 4 cm nearest hand; for the object: at most
    /// [`MAX_SPIN`] deg/s, no gap under it over 1 cm (2 cm to the body it rests on) while no
    /// hand holds it, at most 1 cm below the floor, a rolling ball's floor point slipping at most 3 mm
    /// per frame, and turned by at least [`MIN_TURN`] degrees where the hands handle it).
    fn failures(&self) -> Vec<String> {
        let p = &self.pair;
        let mut f = Vec::new();
        if self.penetration.0 < -0.01 {
            f.push(format!("{p} frame {}: penetration {}", self.penetration.1, self.penetration.0));
        }
        if self.low.0 <= -0.01 {
            f.push(format!("{p} frame {}: body {} m below the floor", self.low.1, self.low.0));
        }
        if let Some((i, k, c, v)) = self.limit {
            f.push(format!("{p} frame {i}: joint {k} component {c} = {v} outside its limits"));
        }
        if self.hand_off.0 >= 0.04 {
            f.push(format!(
                "{p} frame {}: a holding hand is {} m off",
                self.hand_off.1, self.hand_off.0
            ));
        }
        if self.slip.0 >= 0.02 {
            f.push(format!("{p} frame {}: the held point slipped {} m", self.slip.1, self.slip.0));
        }
        if self.joint_jump.0 >= 0.08 {
            f.push(format!(
                "{p} frame {}: a joint jumped {} m",
                self.joint_jump.1, self.joint_jump.0
            ));
        }
        if self.object_jump.0 >= 0.08 {
            let (d, i) = self.object_jump;
            f.push(format!("{p} frame {i}: the object jumped {d} m"));
        }
        if self.needs_hands && self.min_hand >= 0.04 {
            f.push(format!("{p}: the hands never reach the object ({} m)", self.min_hand));
        }
        if self.spin.0 > MAX_SPIN {
            let (d, i) = self.spin;
            f.push(format!("{p} frame {i}: the object turns at {d:.0} deg/s"));
        }
        if self.unsupported.0 > 0.01 {
            let (d, i) = self.unsupported;
            f.push(format!("{p} frame {i}: the object is not held and {d} m above its support"));
        }
        if self.sunk.0 > 0.01 {
            let (d, i) = self.sunk;
            f.push(format!("{p} frame {i}: the object is {d} m below the floor"));
        }
        if self.roll_slip.0 > 0.003 {
            let (d, i) = self.roll_slip;
            f.push(format!("{p} frame {i}: the ball's floor point slipped {d} m"));
        }
        if self.needs_hands && self.turned.0 < MIN_TURN {
            f.push(format!("{p}: the object turns by only {:.1} deg", self.turned.0));
        }
        if self.flips && self.end_turn < FLIPPED {
            f.push(format!("{p}: put down turned by only {:.1} deg, not over", self.end_turn));
        }
        if self.tips && self.turned.0 < TIPPED {
            f.push(format!("{p}: tipped by only {:.1} deg", self.turned.0));
        }
        f
    }

    /// One line with the worst value of each check and its frame.
    fn line(&self) -> String {
        format!(
            "{:24} pen {:6.4}@{:<3} jump {:5.3}@{:<3} obj {:5.3}@{:<3} hand {:5.3}@{:<3} slip {:5.3}@{:<3} low {:6.3} \
             turn {:5.1}@{:<3} path {:6.1} spin {:5.1}@{:<3} gap {:5.3}@{:<3} sunk {:6.3} roll {:5.4}",
            self.pair,
            self.penetration.0,
            self.penetration.1,
            self.joint_jump.0,
            self.joint_jump.1,
            self.object_jump.0,
            self.object_jump.1,
            self.hand_off.0,
            self.hand_off.1,
            self.slip.0,
            self.slip.1,
            self.low.0,
            self.turned.0,
            self.turned.1,
            self.turn_path,
            self.spin.0,
            self.spin.1,
            self.unsupported.0,
            self.unsupported.1,
            self.sunk.0,
            self.roll_slip.0,
        )
    }
}

/// Fastest object rotation the checks allow, degrees per second (10° per 30 fps frame: a ball
/// rolling at 0.8 m/s, a box swung through a half turn in half a second).
const MAX_SPIN: f64 = 300.0;
/// Least rotation from its first orientation of an object the hands handle, degrees.
const MIN_TURN: f64 = 10.0;
/// Least angle between the first and the last orientation of a box turned over, degrees.
const FLIPPED: f64 = 170.0;
/// Least turn of a stool tipped over in the hands, degrees.
const TIPPED: f64 = 80.0;
/// How far an object resting on the body (a backpack, carried by straps the bodies do not
/// model) may stand off it beyond the 1 cm allowed on the floor, metres.
const BODY_SUPPORT: f64 = 0.01;

/// A simulated person: the capsule body's gender, the subject (shape) and the sequence seed.
type Who = (Gender, u32, u64);
/// The person of the survey.
const SURVEYED: Who = (Gender::Male, 2, 7);

/// Simulates `n` frames at 30 fps of `who` (the capsule body) and measures every check on every
/// frame.
fn measure(obj: &str, action: &str, n: usize, who: Who) -> Report {
    let (gender, subject, seed) = who;
    let body = capsule_body(gender);
    let betas = subject_betas(subject);
    let model = objects::build(obj).unwrap();
    let rig = Rig::new("Date04", 640, 480, false).unwrap();
    let frames = simulate(&body, &betas, &model, action, &rig, n, seed).unwrap();
    assert_eq!(frames.len(), n);
    let skel = Skeleton::new(&body, &betas).unwrap();
    let g = gravity();
    // Signed distances are invariant under the object's rigid motion: index the template once
    // and bring the body into the template frame.
    let index = MeshIndex::new(&model.simplified.mesh).unwrap();
    let (lo, hi) = model.simplified.mesh.bounds();
    const NEAR: f32 = 0.05;
    let mut r = Report {
        pair: format!("{obj}/{action}"),
        penetration: (f32::MAX, 0),
        low: (f64::MAX, 0),
        sunk: (f64::MIN, 0),
        min_hand: f32::MAX,
        needs_hands: needs_hands(action),
        flips: flips(obj, action),
        tips: obj == "stool" && action == "lift",
        ..Report::default()
    };
    // The last frame's joints, object box corners and object pose.
    type Last = (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Rigid);
    let mut prev: Option<Last> = None;
    let corners: Vec<Vector3<f64>> = (0..8)
        .map(|k| {
            Vector3::from(std::array::from_fn(|a| if k >> a & 1 == 0 { lo[a] } else { hi[a] }))
        })
        .map(|v: Vector3<f32>| v.cast::<f64>())
        .collect();
    // Balls, and the rolled mat (a cylinder along x through the box's centre), roll.
    let ball = matches!(obj, "basketball" | "yogaball" | "yogamat");
    let radius = 0.5 * (hi[1] - lo[1]) as f64;
    let ball_centre =
        Vector3::new(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]))
            .cast::<f64>();
    let first_r = frames[0].object.r;
    let mut prev_on_floor = false;
    // Per contact: the contact point in the holding joint's frame when the hold began.
    let mut held: Vec<Option<Vector3<f64>>> = vec![None; 3];
    let worse = |a: &mut (f64, usize), v: f64, i: usize| {
        if v > a.0 {
            *a = (v, i)
        }
    };
    for (i, f) in frames.iter().enumerate() {
        let posed = body.forward(&f.params).unwrap();
        let inv = f.object.inverse();
        // Only vertices within `NEAR` of the object's box can be nearer than that to it.
        let pts: Vec<[f32; 3]> = posed
            .vertices
            .iter()
            .map(|v| inv.apply(&Vector3::from(*v)).map(|x| x as f32).into())
            .filter(|p: &[f32; 3]| (0..3).all(|k| p[k] > lo[k] - NEAR && p[k] < hi[k] + NEAR))
            .collect();
        let worst = index.signed_distance_many(&pts).into_iter().fold(NEAR, f32::min);
        if worst < r.penetration.0 {
            r.penetration = (worst, i);
        }
        let low = posed
            .vertices
            .iter()
            .map(|v| CAMERA_HEIGHT - g.dot(&Vector3::from(*v)))
            .fold(f64::MAX, f64::min);
        if low < r.low.0 {
            r.low = (low, i);
        }
        if let Some((k, c, v)) = limit_violation(&f.params.pose) {
            r.limit.get_or_insert((i, k, c, v));
        }
        let hand_dist = |joint: usize| {
            let p = inv.apply(&Vector3::from(posed.joints[joint])).map(|x| x as f32);
            index.closest(p.into()).distance
        };
        for hand in [j::L_HAND, j::R_HAND] {
            r.min_hand = r.min_hand.min(hand_dist(hand));
        }
        let fk = skel.fk(&f.params.pose, &Vector3::from(f.params.trans));
        for (ci, c) in f.contacts.iter().enumerate() {
            if c.weight < 0.999 {
                held[ci] = None;
                continue;
            }
            if c.effector != Effector::RightFoot {
                let d = hand_dist(c.joint);
                if d > r.hand_off.0 {
                    r.hand_off = (d, i);
                }
            }
            let q = fk.rot[c.joint].transpose() * (f.object.apply(&c.point) - fk.pos[c.joint]);
            let q0 = *held[ci].get_or_insert(q);
            worse(&mut r.slip, (q - q0).norm(), i);
        }
        let box_now: Vec<Vector3<f64>> = corners.iter().map(|c| f.object.apply(c)).collect();
        // The object's lowest point above the floor (its template vertices).
        let floor_gap = model
            .simplified
            .mesh
            .vertices
            .iter()
            .map(|v| CAMERA_HEIGHT - g.dot(&f.object.apply(&Vector3::from(*v).cast::<f64>())))
            .fold(f64::MAX, f64::min);
        worse(&mut r.sunk, -floor_gap, i);
        let held_now = f.contacts.iter().any(|c| c.weight > 0.999);
        if !held_now {
            // Resting on the floor, or on the body (the backpack on the back).
            worse(&mut r.unsupported, floor_gap.min(worst as f64 - BODY_SUPPORT), i);
        }
        worse(
            &mut r.turned,
            behave_geom::rotation::angle_between(&first_r, &f.object.r).to_degrees(),
            i,
        );
        let on_floor = ball && floor_gap < 0.005;
        if let Some((pj, pbox, po)) = &prev {
            // 30 fps: 8 cm per frame = 2.4 m/s.
            let dj = fk.pos.iter().zip(pj).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            worse(&mut r.joint_jump, dj, i);
            let db = box_now.iter().zip(pbox).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            worse(&mut r.object_jump, db, i);
            let step = behave_geom::rotation::angle_between(&po.r, &f.object.r).to_degrees();
            worse(&mut r.spin, step * MOTION_FPS, i);
            r.turn_path += step;
            if on_floor && prev_on_floor {
                // The ball's material point touching the floor in the last frame, now.
                let touch = po.apply(&ball_centre) + g * radius;
                let moved = f.object.apply(&po.inverse().apply(&touch)) - touch;
                worse(&mut r.roll_slip, (moved - g * g.dot(&moved)).norm(), i);
            }
        }
        prev_on_floor = on_floor;
        prev = Some((fk.pos.clone(), box_now, f.object));
    }
    if let Some(last) = frames.last() {
        r.end_turn = behave_geom::rotation::angle_between(&first_r, &last.object.r).to_degrees();
    }
    r
}

/// Whether BEHAVE's `obj`/`action` turns the box over (the check's own list: the small and
/// medium boxes, lifted).
fn flips(obj: &str, action: &str) -> bool {
    matches!(obj, "boxsmall" | "boxtiny" | "boxmedium") && action == "lift"
}

/// Every object/action pair: `(object, action)`.
fn all_pairs() -> Vec<(&'static str, &'static str)> {
    objects::OBJECT_NAMES
        .iter()
        .flat_map(|o| actions_for(o).iter().map(move |a| (*o, *a)))
        .collect()
}

/// Measures `pairs` over their whole scripts with `who` on two threads; the reports in order.
fn survey(pairs: &[(&str, &str)], who: Who) -> Vec<Report> {
    let half = pairs.len().div_ceil(2);
    std::thread::scope(|sc| {
        let jobs: Vec<_> = pairs
            .chunks(half.max(1))
            .map(|c| {
                sc.spawn(move || {
                    c.iter()
                        .map(|(o, a)| measure(o, a, full_length(o, a), who))
                        .collect::<Vec<Report>>()
                })
            })
            .collect();
        jobs.into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect::<Vec<Report>>()
    })
}

/// A representative subset of the object/action pairs (every behaviour) over their whole
/// scripts with another person than the survey's (the capsule body, female, subject 5's shape,
/// another seed and so another placement).
#[test]
fn representative_pairs_are_plausible() {
    let pairs = [
        ("backpack", "back"),
        ("boxmedium", "lift"),
        ("boxlarge", "move"),
        ("boxmedium", "hug"),
        ("boxmedium", "push"),
        ("boxlarge", "pull"),
        ("boxmedium", "pushfoot"),
        ("suitcase", "hand"),
        ("chairblack", "hand"),
        ("chairwood", "sit"),
        ("chairblack", "sitstand"),
        ("tablesmall", "lean"),
        ("basketball", "play"),
        ("keyboard", "typing"),
        ("tablesquare", "lift"),
    ];
    let failed: Vec<String> =
        survey(&pairs, (Gender::Female, 5, 11)).iter().flat_map(Report::failures).collect();
    assert!(failed.is_empty(), "{} checks fail:\n{}", failed.len(), failed.join("\n"));
}

/// The object checks flag what they are for: a fast spin, an unheld object off its support, an
/// object in the floor, a skidding ball, a handled object that does not turn, a box meant to be
/// turned over that is put down otherwise.
#[test]
fn the_object_checks_fail_where_they_should() {
    let good = || Report {
        pair: "boxmedium/lift".into(),
        penetration: (0.02, 0),
        low: (0.0, 0),
        min_hand: 0.0,
        needs_hands: true,
        turned: (20.0, 50),
        spin: (40.0, 60),
        ..Report::default()
    };
    assert!(good().failures().is_empty(), "{:?}", good().failures());
    let bad = [
        (Report { spin: (MAX_SPIN + 1.0, 3), ..good() }, "turns at"),
        (Report { unsupported: (0.03, 4), ..good() }, "above its support"),
        (Report { sunk: (0.02, 5), ..good() }, "below the floor"),
        (Report { roll_slip: (0.01, 6), ..good() }, "slipped"),
        (Report { turned: (MIN_TURN - 1.0, 7), ..good() }, "turns by only"),
        (Report { flips: true, end_turn: 90.0, ..good() }, "not over"),
        (Report { tips: true, end_turn: 90.0, ..good() }, "tipped by only"),
    ];
    for (r, what) in bad {
        let f = r.failures();
        assert!(f.len() == 1 && f[0].contains(what), "{what}: {f:?}");
    }
    // Objects nobody handles need not turn.
    let sat =
        Report { pair: "chairwood/sit".into(), needs_hands: false, turned: (0.0, 0), ..good() };
    assert!(sat.failures().is_empty());
}

#[test]
fn short_sequences_show_the_middle_of_the_script_at_its_pace() {
    // 2 s of a 4 s lift: the carry phase, still within every check.
    check("boxmedium", "lift", 61);
    assert!((script_time(1.0, 2.0, 4.0) - 0.5).abs() < 1e-12);
    assert!((script_time(0.0, 2.0, 4.0) - 0.25).abs() < 1e-12);
    assert!((script_time(3.0, 6.0, 4.0) - 0.5).abs() < 1e-12);
    assert_eq!(script_time(6.0, 6.0, 4.0), 1.0);
}

#[test]
fn sparse_instants_equal_the_30fps_frames_and_seeds_are_deterministic() {
    let body = capsule_body(Gender::Female);
    let betas = subject_betas(5);
    let model = objects::build("boxsmall").unwrap();
    let rig = Rig::new("Date03", 640, 480, false).unwrap();
    let all = simulate(&body, &betas, &model, "move", &rig, 121, 11).unwrap();
    let times = [3.0, 0.0, 1.0, 2.5];
    let some = simulate_at(&body, &betas, &model, "move", &rig, 4.0, &times, 11).unwrap();
    for (t, f) in times.iter().zip(&some) {
        assert_eq!(f, &all[(t * MOTION_FPS).round() as usize], "t = {t}");
    }
    let again = simulate_at(&body, &betas, &model, "move", &rig, 4.0, &times, 11).unwrap();
    assert_eq!(some, again);
    let other = simulate_at(&body, &betas, &model, "move", &rig, 4.0, &times, 12).unwrap();
    assert_ne!(some[0].params.trans, other[0].params.trans, "the seed places the person");
    assert!(simulate_at(&body, &betas, &model, "move", &rig, 4.0, &[4.5], 11).is_err());
    assert!(simulate(&body, &betas, &model, "move", &rig, 0, 11).is_err());
}

#[test]
fn a_lifted_box_leaves_the_floor_and_comes_back_down() {
    let body = capsule_body(Gender::Male);
    let model = objects::build("boxlarge").unwrap();
    let rig = Rig::new("Date04", 640, 480, false).unwrap();
    let f = simulate_at(&body, &subject_betas(1), &model, "lift", &rig, 6.0, &[0.0, 3.0, 6.0], 3)
        .unwrap();
    // Height of the object's lowest point above the floor.
    let low = |m: &MotionFrame| {
        model
            .simplified
            .mesh
            .vertices
            .iter()
            .map(|v| {
                let p = m.object.apply(&Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64));
                CAMERA_HEIGHT - gravity().dot(&p)
            })
            .fold(f64::MAX, f64::min)
    };
    assert!(low(&f[0]).abs() < 0.01, "starts on the floor: {}", low(&f[0]));
    assert!(low(&f[1]) > 0.3, "held up: {}", low(&f[1]));
    assert!(low(&f[2]).abs() < 0.01, "put back: {}", low(&f[2]));
    assert!(f[1].contacts.iter().all(|c| c.weight > 0.999));
    assert!(f[0].contacts.iter().all(|c| c.weight < 1e-6));
}

#[test]
fn every_object_has_valid_actions_and_unknown_ones_fail() {
    for o in objects::OBJECT_NAMES {
        for a in actions_for(o) {
            let b = behaviour(o, a).unwrap();
            assert_eq!(b.uses_hands(), needs_hands(a), "{o}/{a}");
        }
    }
    assert!(behaviour("boxlarge", "juggle").is_err());
}

#[test]
fn subject_shapes_are_distinct_and_stable() {
    let all: Vec<Vec<f64>> = (1..=8).map(subject_betas).collect();
    for a in 0..8 {
        assert_eq!(all[a], subject_betas(a as u32 + 1));
        for b in 0..a {
            assert!(all[a].iter().zip(&all[b]).map(|(x, y)| (x - y).abs()).sum::<f64>() > 0.5);
        }
    }
}

/// Every object/action pair over its whole script at 30 fps (subject 2, the capsule body): all
/// pass every check. Prints each pair's worst value of every check and its frame (see
/// `--nocapture`), the margins left to the thresholds.
#[test]
fn survey_all_pairs() {
    let reports = survey(&all_pairs(), SURVEYED);
    let mut failed = Vec::new();
    for r in &reports {
        let f = r.failures();
        println!("SURVEY {} {}", r.line(), if f.is_empty() { "ok" } else { "FAIL" });
        failed.extend(f);
    }
    let ok = reports.iter().filter(|r| r.failures().is_empty()).count();
    println!("SURVEY {ok} of {} pairs pass", reports.len());
    // Per action: the object's turn from its first orientation (least and most over the
    // objects) and its fastest rotation.
    for action in ACTIONS {
        let of: Vec<&Report> =
            reports.iter().filter(|r| r.pair.split('/').nth(1) == Some(action)).collect();
        if of.is_empty() {
            continue;
        }
        let least = of.iter().map(|r| r.turned.0).fold(f64::MAX, f64::min);
        let most = of.iter().map(|r| r.turned.0).fold(0.0, f64::max);
        let spin = of.iter().map(|r| r.spin.0).fold(0.0, f64::max);
        println!(
            "TURN {action:9} {} pairs: turned {least:5.1}–{most:5.1} deg, fastest {spin:5.1} deg/s",
            of.len()
        );
    }
    assert!(failed.is_empty(), "{} checks fail:\n{}", failed.len(), failed.join("\n"));
}

#[test]
#[ignore = "timing print; run with --ignored --nocapture"]
fn motion_cost_per_written_frame() {
    // The bench's sequence: boxmedium, 6 written frames at 1 fps (5 s), open body.
    let body = behave_body::open::load(Gender::Male).unwrap();
    let betas = subject_betas(2);
    let model = objects::build("boxmedium").unwrap();
    let rig = Rig::new("Date03", 640, 480, false).unwrap();
    let times: Vec<f64> = (0..6).map(|i| i as f64).collect();
    let secs = behave_geom::timing::median_secs(3, || {
        simulate_at(&body, &betas, &model, "lift", &rig, 5.0, &times, 7).unwrap();
    });
    println!(
        "MOTION open body, boxmedium/lift, 6 written frames at 1 fps: {:.1} ms per written frame",
        secs * 1e3 / 6.0
    );
    let secs = behave_geom::timing::median_secs(1, || {
        simulate(&body, &betas, &model, "lift", &rig, 151, 7).unwrap();
    });
    println!(
        "MOTION the same at every 30 fps frame: {:.1} ms per 30 fps frame",
        secs * 1e3 / 151.0
    );
}

/// The person of subject `sub` (its gender as `behave synth` assigns it) with `seed`.
fn person(sub: u32, seed: u64) -> Who {
    (crate::generate::subject_gender(sub), sub, seed)
}

/// Every pair with two more people than the survey's, rotating over the subjects: one of the
/// other male subjects (1, 3, 4, 5) and one of the female ones (6, 7, 8), each with its own
/// seed, so every subject of both genders meets many pairs and every pair both genders.
#[test]
fn every_pair_is_plausible_for_other_subjects() {
    let runs: Vec<((&str, &str), Who)> = all_pairs()
        .into_iter()
        .enumerate()
        .flat_map(|(i, p)| {
            let male = [1, 3, 4, 5][i % 4];
            let female = 6 + (i % 3) as u32;
            [(p, person(male, 20 + i as u64)), (p, person(female, 90 + i as u64))]
        })
        .collect();
    // Two threads, as the survey.
    let half = runs.len().div_ceil(2);
    let failed: Vec<String> = std::thread::scope(|sc| {
        let jobs: Vec<_> = runs
            .chunks(half)
            .map(|c| {
                sc.spawn(move || {
                    c.iter()
                        .flat_map(|((o, a), who)| {
                            let (_, sub, seed) = *who;
                            measure(o, a, full_length(o, a), *who)
                                .failures()
                                .into_iter()
                                .map(move |f| format!("sub {sub} seed {seed}: {f}"))
                        })
                        .collect::<Vec<String>>()
                })
            })
            .collect();
        jobs.into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    assert!(failed.is_empty(), "{} checks fail:\n{}", failed.len(), failed.join("\n"));
}

mod sweep;
