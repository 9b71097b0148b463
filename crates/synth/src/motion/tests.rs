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

fn check(obj: &str, action: &str, n: usize) {
    if let Err(e) = std::panic::catch_unwind(|| check_inner(obj, action, n)) {
        std::panic::resume_unwind(e);
    }
}

/// Simulates `n` frames at 30 fps with the capsule body and checks every frame.
fn check_inner(obj: &str, action: &str, n: usize) {
    let body = capsule_body(Gender::Male);
    let betas = subject_betas(2);
    let model = objects::build(obj).unwrap();
    let rig = Rig::new("Date04", 640, 480, false).unwrap();
    let frames = simulate(&body, &betas, &model, action, &rig, n, 7).unwrap();
    assert_eq!(frames.len(), n);
    let skel = Skeleton::new(&body, &betas).unwrap();
    let g = gravity();
    // Signed distances are invariant under the object's rigid motion: index the template once
    // and bring the body into the template frame.
    let index = MeshIndex::new(&model.simplified.mesh).unwrap();
    let mut prev: Option<(Vec<Vector3<f64>>, Vector3<f64>)> = None;
    let mut min_hand = f32::MAX;
    // Per contact: the contact point in the holding joint's frame when the hold began.
    let mut held: Vec<Option<Vector3<f64>>> = vec![None; 3];
    for (i, f) in frames.iter().enumerate() {
        let posed = body.forward(&f.params).unwrap();
        let inv = f.object.inverse();
        let pts: Vec<[f32; 3]> = posed
            .vertices
            .iter()
            .map(|v| inv.apply(&Vector3::from(*v)).map(|x| x as f32).into())
            .collect();
        let worst = index.signed_distance_many(&pts).into_iter().fold(f32::MAX, f32::min);
        assert!(worst >= -0.01, "{obj}/{action} frame {i}: penetration {worst}");
        let low = posed
            .vertices
            .iter()
            .map(|v| CAMERA_HEIGHT - g.dot(&Vector3::from(*v)))
            .fold(f64::MAX, f64::min);
        assert!(low > -0.01, "{obj}/{action} frame {i}: body {low} m below the floor");
        if let Some((k, c, v)) = limit_violation(&f.params.pose) {
            panic!("{obj}/{action} frame {i}: joint {k} component {c} = {v} outside its limits");
        }
        let hand_dist = |joint: usize| {
            let p = inv.apply(&Vector3::from(posed.joints[joint])).map(|x| x as f32);
            index.closest(p.into()).distance
        };
        for hand in [j::L_HAND, j::R_HAND] {
            min_hand = min_hand.min(hand_dist(hand));
        }
        let fk = skel.fk(&f.params.pose, &Vector3::from(f.params.trans));
        for (ci, c) in f.contacts.iter().enumerate() {
            if c.weight < 0.999 {
                held[ci] = None;
                continue;
            }
            if c.effector != Effector::RightFoot {
                let d = hand_dist(c.joint);
                assert!(d < 0.04, "{obj}/{action} frame {i}: a holding hand is {d} m off");
            }
            let q = fk.rot[c.joint].transpose() * (f.object.apply(&c.point) - fk.pos[c.joint]);
            let q0 = *held[ci].get_or_insert(q);
            let slip = (q - q0).norm();
            assert!(slip < 0.02, "{obj}/{action} frame {i}: the held point slipped {slip} m");
        }
        let centre = f.object.t;
        if let Some((pj, pc)) = &prev {
            let dj = fk.pos.iter().zip(pj).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            let dc = (centre - pc).norm();
            // 30 fps: 8 cm per frame = 2.4 m/s.
            assert!(dj < 0.08, "{obj}/{action} frame {i}: a joint jumped {dj} m");
            assert!(dc < 0.08, "{obj}/{action} frame {i}: the object jumped {dc} m");
        }
        prev = Some((fk.pos.clone(), centre));
    }
    if needs_hands(action) {
        assert!(min_hand < 0.04, "{obj}/{action}: the hands never reach the object ({min_hand} m)");
    }
}

/// A representative subset of the object/action pairs (every behaviour) over their whole
/// scripts, the capsule body. The full survey of all pairs is `survey_all_pairs` (ignored).
#[test]
fn representative_pairs_are_plausible() {
    let mut failed = Vec::new();
    for (o, a) in [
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
    ] {
        if let Err(e) = std::panic::catch_unwind(|| check_inner(o, a, full_length(o, a))) {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failed.push(msg);
        }
    }
    assert!(failed.is_empty(), "{} pairs fail:\n{}", failed.len(), failed.join("\n"));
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

#[test]
#[ignore = "survey of every object/action pair with the outcome of each; run with --ignored --nocapture"]
fn survey_all_pairs() {
    let mut ok = 0;
    let mut all = 0;
    let only = std::env::var("SURVEY_ONLY").unwrap_or_default();
    for o in objects::OBJECT_NAMES {
        for a in actions_for(o) {
            if !format!("{o}/{a}").contains(&only) {
                continue;
            }
            let r = std::panic::catch_unwind(|| check_inner(o, a, full_length(o, a)));
            println!("SURVEY {o}/{a}: {}", if r.is_ok() { "ok" } else { "FAIL" });
            ok += r.is_ok() as usize;
            all += 1;
        }
    }
    println!("SURVEY {ok} of {all} pairs pass");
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

#[test]
#[ignore = "debug"]
fn debug_pair() {
    let o = std::env::var("OBJ").unwrap_or("boxmedium".into());
    let a = std::env::var("ACT").unwrap_or("lift".into());
    let body = capsule_body(Gender::Male);
    let betas = subject_betas(2);
    let model = objects::build(&o).unwrap();
    let rig = Rig::new("Date04", 640, 480, false).unwrap();
    let ctx = Ctx::new(&body, &betas, &model, &a, &rig, 7).unwrap();
    println!(
        "plan {:?}\ndims pelvis {} arm {} feet {:?}",
        ctx.plan, ctx.dims.pelvis_h, ctx.dims.arm, ctx.dims.feet
    );
    let n = full_length(&o, &a);
    let skel = Skeleton::new(&body, &betas).unwrap();
    for b in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let p = script::bend(
            &crate::skeleton::Posture::standing(),
            script::Bend { squat: b.0, stoop: b.1 },
        );
        let pose = p.pose(&ctx.root);
        let tr = ctx.place(&ctx.dims, &pose, [0.0, 0.0], true);
        let fk = skel.fk(&pose, &tr);
        let h = |k: usize| format!("{:.2},{:.2},{:.2}", fk.pos[k].x, -fk.pos[k].y, fk.pos[k].z);
        println!(
            "bend {b:?}: pelvis {} spine3 {} lsh {} head {} lknee {} lankle {} ltoe {}",
            h(0),
            h(9),
            h(16),
            h(15),
            h(4),
            h(7),
            h(10)
        );
    }
    let mut prev: Option<Vec<Vector3<f64>>> = None;
    for i in 0..n {
        let t = i as f64 / 30.0;
        let s = script_time(t, (n - 1) as f64 / 30.0, ctx.beh.script_len());
        let (key, sol) = ctx.solve(s, t).unwrap();
        let fk = skel.fk(&sol.pose, &sol.trans);
        let (jm, dj) = prev.as_ref().map_or((0, 0.0), |p| {
            fk.pos
                .iter()
                .zip(p)
                .enumerate()
                .map(|(k, (a, b))| (k, (a - b).norm()))
                .fold((0, 0.0), |x, y| if y.1 > x.1 { y } else { x })
        });
        let dom = |v: usize| {
            body.weights[v].iter().fold((0u16, f64::MIN), |a, b| if b.1 > a.1 { *b } else { a }).0
        };
        let (pen, pj) = ctx
            .collider
            .deepest(&sol.object, &sol.verts, 0.0)
            .map_or((0.0, 99), |d| (d.depth, dom(d.vertex)));
        println!(
            "{i:3} s {s:.3} w {:.2} l {:.2} jump {dj:.3} (joint {jm}) pen {pen:.4} (joint {pj}) obj {:?} pelvis {:?}",
            key.contacts.first().map_or(0.0, |c| c.weight),
            key.lift_amount,
            sol.object.t.as_slice(),
            fk.pos[0].as_slice()
        );
        if std::env::var("CONT").is_ok() {
            for c in &key.contacts {
                let (jj, off) = ctx.contact_joint(c.effector);
                let n = sol.object.r * c.normal;
                let tgt = sol.object.apply(&c.point) + n * off;
                let axis =
                    ctx.plan.contacts.iter().find(|x| x.effector == c.effector).unwrap().palm;
                println!(
                    "    {:?} w {:.2} pos err {:.4} axis err {:.3}",
                    c.effector,
                    c.weight,
                    (fk.pos[jj] - tgt).norm(),
                    (fk.rot[jj] * axis - n).norm()
                );
                if c.effector != Effector::RightFoot {
                    let (sh, el, wr) =
                        if c.effector == Effector::LeftHand { (16, 18, 20) } else { (17, 19, 21) };
                    let [ru, rf] = ctx.dims.arm_r;
                    let pts = [
                        (sh, el, 0.5, ru),
                        (el, wr, 0.0, rf),
                        (el, wr, 0.5, rf),
                        (el, wr, 1.0, rf),
                    ];
                    let v: Vec<String> = pts
                        .iter()
                        .map(|&(a, b, t, r)| {
                            let p = fk.pos[a] * (1.0 - t) + fk.pos[b] * t;
                            format!("{:.3}", ctx.collider.sd_grad(&sol.object, &p).0 - r - 0.008)
                        })
                        .collect();
                    println!(
                        "      avoid slack {v:?} (r {ru:.3} {rf:.3} palm {:.3})",
                        ctx.dims.palm_r
                    );
                    let q = |k: usize| {
                        format!(
                            "{:.2},{:.2},{:.2}",
                            sol.pose[3 * k],
                            sol.pose[3 * k + 1],
                            sol.pose[3 * k + 2]
                        )
                    };
                    println!("      shoulder {} elbow {} wrist {}", q(sh), q(el), q(wr));
                }
            }
        }
        if std::env::var("DUMP").is_ok() {
            let q = |k: usize| {
                format!(
                    "{:.2},{:.2},{:.2}",
                    sol.pose[3 * k],
                    sol.pose[3 * k + 1],
                    sol.pose[3 * k + 2]
                )
            };
            println!(
                "    rhip {} rknee {} rankle {} foot {:?}",
                q(2),
                q(5),
                q(8),
                fk.pos[j::R_FOOT].as_slice()
            );
        }
        prev = Some(fk.pos.clone());
    }
}
