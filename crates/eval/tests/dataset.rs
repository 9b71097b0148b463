//! Dataset-level evaluation tests on a BEHAVE-layout fixture built with behave_data's writers:
//! ground truth against itself, known perturbations, missing / broken predictions, protocols,
//! contacts and acceleration.

mod fixture;

use behave_eval::evaluate::FrameRecord;
use behave_eval::{EvalConfig, Protocol, Report, evaluate};
use behave_geom::TriMesh;
use fixture::*;

fn config(fx: &Fixture, pred: &std::path::Path, fit: &str) -> EvalConfig {
    let mut cfg = EvalConfig::new(pred, &fx.root, fit);
    cfg.chamfer_samples = 300;
    cfg
}

fn gt_config(fx: &Fixture) -> EvalConfig {
    let mut cfg = config(fx, &fx.sequences(), "fit02");
    cfg.obj_fit = Some("fit01".into());
    cfg
}

fn ok_frames(r: &Report) -> Vec<&FrameRecord> {
    r.per_frame.iter().filter(|f| f.status == "ok").collect()
}

fn translated(m: &TriMesh, d: [f32; 3]) -> TriMesh {
    let mut out = m.clone();
    for v in &mut out.vertices {
        for a in 0..3 {
            v[a] += d[a];
        }
    }
    out
}

#[test]
fn ground_truth_against_itself_is_zero() {
    let fx = Fixture::new();
    let r = evaluate(&gt_config(&fx)).unwrap();
    assert_eq!((r.frames_evaluated, r.frames_missing, r.frames_failed), (4, 0, 0));
    let o = &r.overall;
    for p in [&o.smpl_v2v_cm, &o.obj_v2v_cm] {
        for s in [&p.aligned, &p.unaligned] {
            assert!(s.mean.abs() < 1e-3 && s.median.abs() < 1e-3 && s.std.abs() < 1e-3, "{o:?}");
        }
    }
    assert!(o.contact.is_none() && o.accel_cm.is_none());
    assert_eq!(r.per_sequence[SEQ].frames, 4);
    assert_eq!(r.per_object[OBJ].frames, 4);
    // The JSON carries the documented keys.
    let j = serde_json::to_value(&r).unwrap();
    for key in ["smpl_v2v_cm", "obj_v2v_cm", "smpl_chamfer_cm", "obj_chamfer_cm"] {
        for a in ["aligned", "world"] {
            for s in ["mean", "median", "std"] {
                assert!(j["overall"][key][a][s].is_number(), "overall.{key}.{a}.{s}");
            }
        }
    }
    assert_eq!(j["frames_evaluated"], 4);
    assert_eq!(j["per_frame"].as_array().unwrap().len(), 4);
    assert!(j["per_sequence"][SEQ].is_object() && j["per_object"][OBJ].is_object());
    // And it reads back.
    let back: Report = serde_json::from_value(j).unwrap();
    assert_eq!(back.overall, r.overall);
}

#[test]
fn object_translated_by_five_cm() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    for (i, f) in FRAMES.iter().enumerate() {
        write_prediction(
            &pred,
            f,
            "ours",
            &fx.gt_body[i],
            &translated(&fx.gt_object[i], [0.05, 0.0, 0.0]),
        );
    }
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    assert_eq!(r.frames_evaluated, 4);
    let o = &r.overall;
    assert!((o.obj_v2v_cm.unaligned.mean - 5.0).abs() < 1e-3, "{o:?}");
    assert!(o.obj_v2v_cm.unaligned.std < 1e-3);
    assert!(o.smpl_v2v_cm.unaligned.mean < 1e-3);
    // The joint alignment spreads the error over body and object, but the body's 13,718 vertices
    // dominate it: measured 4.988 cm for the object (by_hand.rs checks such values exactly
    // against an independent Umeyama). Limits: a visible pull below 5 cm, not more than 1 mm.
    let a = o.obj_v2v_cm.aligned.mean;
    assert!(a > 4.9 && a < 4.999, "{o:?}");
    assert!(o.smpl_v2v_cm.aligned.mean > 1e-4 && o.smpl_v2v_cm.aligned.mean < 0.1, "{o:?}");
}

#[test]
fn object_rotated_ten_degrees_about_its_centre() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    let th = 10f64.to_radians();
    let mut want = 0.0;
    for (i, f) in FRAMES.iter().enumerate() {
        let c = fx.object_trans[i];
        let mut obj = fx.gt_object[i].clone();
        let mut sum = 0.0;
        for v in &mut obj.vertices {
            let (x, z) = (v[0] as f64 - c[0], v[2] as f64 - c[2]);
            // A vertex at distance ρ from the axis moves by 2ρ sin(θ/2).
            sum += 2.0 * (x * x + z * z).sqrt() * (th / 2.0).sin();
            v[0] = (c[0] + th.cos() * x + th.sin() * z) as f32;
            v[2] = (c[2] - th.sin() * x + th.cos() * z) as f32;
        }
        want += 100.0 * sum / obj.vertices.len() as f64 / FRAMES.len() as f64;
        write_prediction(&pred, f, "ours", &fx.gt_body[i], &obj);
    }
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    let got = r.overall.obj_v2v_cm.unaligned.mean;
    assert!((got - want).abs() < 1e-3, "{got} vs {want}");
    assert!(want > 2.0);
    assert!(r.overall.smpl_v2v_cm.unaligned.mean < 1e-3);
}

#[test]
fn missing_and_broken_predictions_are_reported_per_frame() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    // Frame 0 fine, frame 1 missing, frame 2 one body vertex short, frame 3 a NaN vertex.
    write_prediction(&pred, FRAMES[0], "ours", &fx.gt_body[0], &fx.gt_object[0]);
    let mut short = fx.gt_body[2].clone();
    let last = short.vertices.len() as u32 - 1;
    short.vertices.pop();
    short.faces.retain(|f| !f.contains(&last));
    write_prediction(&pred, FRAMES[2], "ours", &short, &fx.gt_object[2]);
    let mut nan = fx.gt_body[3].clone();
    nan.vertices[5] = [f32::NAN, 0.0, 0.0];
    write_prediction(&pred, FRAMES[3], "ours", &nan, &fx.gt_object[3]);
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    assert_eq!((r.frames_evaluated, r.frames_missing, r.frames_failed), (1, 1, 2));
    let st: Vec<&str> = r.per_frame.iter().map(|f| f.status.as_str()).collect();
    assert_eq!(st, ["ok", "missing", "failed", "failed"]);
    let reason = |i: usize| r.per_frame[i].reason.clone().unwrap_or_default();
    assert!(reason(2).contains("vertex counts differ"), "{}", reason(2));
    assert!(reason(3).contains("finite") && reason(3).contains("vertex 5"), "{}", reason(3));
    assert!(r.markdown().contains("1 missing, 2 failed"));
    // Nothing predicted at all: zero evaluated, every frame missing.
    let empty = fx._dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let r = evaluate(&config(&fx, &empty, "ours")).unwrap();
    assert_eq!((r.frames_evaluated, r.frames_missing), (0, 4));
}

#[test]
fn window_of_one_equals_behave_and_windows_give_acceleration() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    for (i, f) in FRAMES.iter().enumerate() {
        let d = [0.01 * i as f32, 0.02, -0.01 * (i * i) as f32];
        write_prediction(&pred, f, "ours", &translated(&fx.gt_body[i], d), &fx.gt_object[i]);
    }
    let mut cfg = config(&fx, &pred, "ours");
    let behave = evaluate(&cfg).unwrap();
    cfg.protocol = Protocol::Window(1);
    let w1 = evaluate(&cfg).unwrap();
    assert_eq!(w1.protocol, "window:1");
    let errs = |r: &Report| r.per_frame.iter().map(|f| f.errors.unwrap()).collect::<Vec<_>>();
    assert_eq!(errs(&behave), errs(&w1));
    assert_eq!(behave.overall.smpl_v2v_cm, w1.overall.smpl_v2v_cm);
    assert!(w1.overall.accel_cm.is_none());
    // One window over all four frames: the body's quadratic z offset (-1 cm/frame² · 2) is not a
    // similarity, so aligned errors grow and the acceleration error is non-zero.
    cfg.protocol = Protocol::Window(4);
    let w4 = evaluate(&cfg).unwrap();
    assert!(w4.overall.smpl_v2v_cm.aligned.mean > behave.overall.smpl_v2v_cm.aligned.mean);
    let acc = w4.per_sequence[SEQ].accel_cm.unwrap();
    assert_eq!(acc.frames, 2);
    assert!(acc.smpl > 0.5, "{acc:?}");
    // Ground truth against itself: zero acceleration error, body and object.
    let mut g = gt_config(&fx);
    g.protocol = Protocol::Window(3);
    let r = evaluate(&g).unwrap();
    let acc = r.overall.accel_cm.unwrap();
    assert_eq!(acc.frames, 1);
    assert!(acc.smpl < 1e-3 && acc.obj.unwrap() < 1e-3, "{acc:?}");
}

#[test]
fn chore_filter_drops_frames_with_low_k1_visibility() {
    let fx = Fixture::new();
    fx.write_masks(0, 10, 100); // 0.1: filtered
    fx.write_masks(1, 50, 100); // 0.5: kept
    fx.write_masks(2, 30, 100); // 0.3: kept (≥ 0.3)
    // frame 3: no masks, filtered
    let mut cfg = gt_config(&fx);
    cfg.protocol = Protocol::Chore;
    let r = evaluate(&cfg).unwrap();
    let st: Vec<&str> = r.per_frame.iter().map(|f| f.status.as_str()).collect();
    assert_eq!(st, ["filtered", "ok", "ok", "filtered"]);
    assert_eq!((r.frames_evaluated, r.frames_filtered), (2, 2));
    assert!(r.per_frame[0].reason.as_deref().unwrap().contains("0.100 < 0.3"));
}

#[test]
fn contacts_are_scored_by_two_cm_matching() {
    let fx = Fixture::new();
    let gt_pts = [[0.8f32, 0.1, 3.0], [0.9, 0.1, 3.0], [1.0, 0.1, 3.0], [1.1, 0.1, 3.0]];
    // Predicted: two within 1 cm of truth points, one 5 cm away from all.
    let pred_pts = [[0.805f32, 0.1, 3.0], [0.9, 0.11, 3.0], [1.35, 0.1, 3.0]];
    let folder = "toolbox";
    write_contact_file(&fx.frame(0).object_contact_npz(folder), &gt_pts);
    let pred = fx._dir.path().join("pred");
    for (i, f) in FRAMES.iter().enumerate() {
        write_prediction(&pred, f, "ours", &fx.gt_body[i], &fx.gt_object[i]);
    }
    let p =
        pred.join(SEQ).join(FRAMES[0]).join(folder).join("ours").join("toolbox_fit_contact.npz");
    write_contact_file(&p, &pred_pts);
    // Frame 1 has a prediction but no ground truth: not scored.
    let p1 =
        pred.join(SEQ).join(FRAMES[1]).join(folder).join("ours").join("toolbox_fit_contact.npz");
    write_contact_file(&p1, &pred_pts);
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    let c = r.per_frame[0].contact.unwrap();
    assert_eq!((c.predicted, c.truth, c.correct, c.recalled), (3, 4, 2, 2));
    assert!((c.precision - 2.0 / 3.0).abs() < 1e-12 && (c.recall - 0.5).abs() < 1e-12);
    assert!((c.f1 - 2.0 * (2.0 / 3.0) * 0.5 / (2.0 / 3.0 + 0.5)).abs() < 1e-12);
    assert!(r.per_frame[1].contact.is_none());
    assert_eq!(r.overall.contact.unwrap(), c);
    let j = serde_json::to_value(&r).unwrap();
    assert!(j["overall"]["contact"]["f1"].is_number());
    assert!(ok_frames(&r).len() == 4);
}

#[test]
fn parameter_only_predictions_pkl_and_30fps_npz() {
    use behave_data::write::{write_object_fit_all, write_smpl_fit_all};
    use behave_data::{Capture, ObjectFitAll, SmplFitAll};
    let fx = Fixture::new();
    let seq = Capture::open(&fx.root).unwrap().sequence(SEQ).unwrap();
    let pred = fx._dir.path().join("pred");
    // Frame 0: only the pkls (posed through the open body and the template).
    let src = fx.frame(0);
    let dst = pred.join(SEQ).join(FRAMES[0]);
    for (from, to) in [
        (src.person_fit_pkl(), dst.join("person/ours/person_fit.pkl")),
        (src.object_fit_pkl(OBJ), dst.join(format!("{OBJ}/ours/{OBJ}_fit.pkl"))),
    ] {
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(from, to).unwrap();
    }
    // Frames 1 and 2 from the 30 fps files; frame 3 has no row.
    let frames: Vec<String> = FRAMES[1..3].iter().map(|s| s.to_string()).collect();
    let params = frames.iter().map(|f| seq.frame(f).person_fit().unwrap()).collect();
    let poses = frames.iter().map(|f| seq.frame(f).object_fit().unwrap()).collect();
    let sd = pred.join(SEQ);
    write_smpl_fit_all(
        &sd,
        &SmplFitAll { frame_times: frames.clone(), params, gender: seq.gender() },
    )
    .unwrap();
    write_object_fit_all(&sd, &ObjectFitAll { frame_times: frames, poses }).unwrap();
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    let st: Vec<&str> = r.per_frame.iter().map(|f| f.status.as_str()).collect();
    assert_eq!(st, ["ok", "ok", "ok", "missing"], "{:?}", r.per_frame);
    // float32 parameters: agreement to well under a millimetre.
    let o = &r.overall;
    assert!(o.smpl_v2v_cm.unaligned.mean < 0.01 && o.obj_v2v_cm.unaligned.mean < 0.01, "{o:?}");
    // One of the two 30 fps files alone is an error for the frames without a per-frame prediction.
    std::fs::remove_file(sd.join("object_fit_all.npz")).unwrap();
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    assert_eq!(r.per_frame[1].status, "failed");
    assert!(r.per_frame[1].reason.as_deref().unwrap().contains("object_fit_all.npz"));
    assert_eq!(r.per_frame[0].status, "ok");
}

/// A predicted object of another topology (here: the ground-truth surface plus one extra,
/// unreferenced vertex) has no object v2v: the column stays pure (the other frames' mean only),
/// the frame says why, the Chamfer columns still score it, and JSON keeps the value missing.
#[test]
fn mixed_object_topology_keeps_the_v2v_column_pure() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    for (i, f) in FRAMES.iter().enumerate() {
        let mut obj = translated(&fx.gt_object[i], [0.05, 0.0, 0.0]);
        if i >= 2 {
            obj.vertices.push(obj.vertices[0]);
        }
        write_prediction(&pred, f, "ours", &fx.gt_body[i], &obj);
    }
    let r = evaluate(&config(&fx, &pred, "ours")).unwrap();
    assert_eq!(r.frames_evaluated, 4);
    let o = &r.overall;
    assert_eq!(o.obj_v2v_missing, 2);
    assert!((o.obj_v2v_cm.unaligned.mean - 5.0).abs() < 1e-3, "{o:?}");
    for (i, rec) in r.per_frame.iter().enumerate() {
        let e = rec.errors.unwrap();
        assert_eq!(e.obj_v2v_unaligned.is_nan(), i >= 2, "{rec:?}");
        assert!(e.obj_chamfer_unaligned.is_finite() && e.obj_chamfer_unaligned > 1.0);
        assert_eq!(rec.reason.is_some(), i >= 2);
        if i >= 2 {
            assert!(rec.reason.as_deref().unwrap().contains("object v2v missing"), "{rec:?}");
        }
    }
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("\"obj_v2v_aligned\":null"), "missing is null in JSON");
    let back: Report = serde_json::from_str(&json).unwrap();
    assert!(back.per_frame[3].errors.unwrap().obj_v2v_aligned.is_nan());
    assert_eq!(back.overall.obj_v2v_missing, 2);
    assert!(r.markdown().contains("Object v2v missing for 2 of 4 frames"));
}
