//! Tracker tests on a small capture written to disk with the data crate's writers: outputs in
//! BEHAVE's layout, a killed run resumes to byte-identical outputs, bad frames are marked.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use behave_body::Gender;
use behave_data::write::{
    write_camera_config, write_info, write_intrinsics, write_mesh, write_openpose, write_template,
};
use behave_data::{Capture, OpenPose, SeqInfo};
use behave_geom::TriMesh;
use nalgebra::Vector3;

use crate::config::FitConfig;
use crate::geometry::{ObjectShape, to_f32};
use crate::model::{BodyModel, Eval};
use crate::prior::PosePrior;
use crate::solver::SolverConfig;
use crate::terms::points::keypoint_position;
use crate::testutil::{body_state, ring, synthetic_body};
use crate::track::{TrackOptions, read_info, track};

const SEQ: &str = "Date03_Sub03_boxsmall";

fn write_capture(root: &Path, body: &behave_body::Body) {
    let cams = ring([0.0, 0.3, 2.4]);
    for (k, c) in cams.iter().enumerate() {
        write_camera_config(root, "Date03", k as u32, &c.cam_to_world).unwrap();
        write_intrinsics(root, k as u32, &c.intrinsics).unwrap();
    }
    let m = behave_synth::objects::build("boxsmall").unwrap();
    write_template(root, "boxsmall", &m.simplified.mesh).unwrap();
    let seq_dir = root.join("sequences").join(SEQ);
    write_info(&seq_dir, &SeqInfo::standard("Date03", "boxsmall", Gender::Male, vec![0, 1, 2, 3]))
        .unwrap();
    let shape = ObjectShape::from_mesh("boxsmall", &m.simplified.mesh).unwrap();
    for f in 0..4 {
        let mut s = body_state(body, 21);
        s.body[BodyModel::layout(body).trans_start()] += 0.02 * f as f64;
        s.obj_trans += Vector3::new(0.0, 0.01 * f as f64, 0.0);
        let dir = seq_dir.join(format!("t{:08.3}", 3.0 + f as f64));
        let posed = BodyModel::forward(body, &s.body).unwrap();
        let person = TriMesh::point_cloud(to_f32(&posed.vertices), None);
        // Frame 2 has no object points and no keypoints for camera 3; frame 3 no person points.
        let obj = if f == 2 {
            vec![]
        } else {
            shape.mesh(&s.obj_rot, &s.obj_trans).sample_surface(800, f).points
        };
        let person = if f == 3 { TriMesh::point_cloud(vec![], None) } else { person };
        write_mesh(&dir.join("person").join("person.ply"), &person).unwrap();
        write_mesh(&dir.join("boxsmall").join("boxsmall.ply"), &TriMesh::point_cloud(obj, None))
            .unwrap();
        let e = Eval::new(body, &s, true, None).unwrap();
        for (k, c) in cams.iter().enumerate() {
            if f == 2 && k == 3 {
                continue;
            }
            let mut op = OpenPose::empty();
            for (i, d) in BodyModel::keypoints(body).iter().enumerate() {
                let x = keypoint_position(&e, d).unwrap();
                if let Some(uv) = c.project_world(&Vector3::from(x)) {
                    op.body[i] = [uv[0] as f32, uv[1] as f32, 0.9];
                }
            }
            write_openpose(&dir.join(format!("k{k}.color.json")), &op).unwrap();
        }
    }
}

fn all_files(dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            all_files(&p, out);
        } else {
            out.insert(p.display().to_string(), std::fs::read(&p).unwrap());
        }
    }
}

#[test]
fn killed_run_resumes_to_identical_outputs_and_bad_frames_are_marked() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("data");
    let body = synthetic_body();
    write_capture(&root, &body);
    let capture = Capture::open(&root).unwrap();
    let out = tmp.path().join("out");
    let cfg = FitConfig {
        solver: SolverConfig { max_iters: 6, ..Default::default() },
        ..Default::default()
    };
    let opts = TrackOptions {
        method: crate::track::Method::FitInput,
        out: out.clone(),
        force: false,
        cfg,
        sequences: None,
        shard: behave_jobs::Shard::default(),
    };
    let prior = PosePrior::weak(24);
    let bodies = crate::track::Bodies::Fixed(body.clone());
    let r = track(&capture, &bodies, &prior, &opts).unwrap();
    let s = r[0].as_ref().unwrap();
    assert_eq!((s.frames, s.fitted, s.resumed), (4, 4, 0), "{s:?}");
    let f0 = out.join(SEQ).join("t0003.000");
    for p in [
        "person/fit-input/person_fit.pkl",
        "person/fit-input/person_fit.ply",
        "boxsmall/fit-input/boxsmall_fit.pkl",
        "boxsmall/fit-input/boxsmall_fit.ply",
    ] {
        assert!(f0.join(p).is_file(), "missing {p}");
    }
    assert!(
        out.join(SEQ).join("smpl_fit_all.npz").is_file()
            && out.join(SEQ).join("object_fit_all.npz").is_file()
    );
    let info =
        |f: &str| read_info(&out.join(SEQ).join(f).join("person/fit-input/fit_info.json")).unwrap();
    let i0 = info("t0003.000");
    assert_eq!(i0.status, "ok", "{:?}", i0.problems);
    let i2 = info("t0005.000");
    assert_eq!(i2.status, "partial");
    assert!(
        i2.fit.status.flags.contains(&"no_object_points".to_string()),
        "{:?}",
        i2.fit.status.flags
    );
    assert!(!i2.input_errors.is_empty(), "missing k3 keypoints must be reported");
    assert!(info("t0006.000").fit.status.flags.contains(&"no_person_points".to_string()));
    // The pkl holds BEHAVE's 156-D pose.
    let pkl = behave_pyio::pickle::load_file(f0.join("person/fit-input/person_fit.pkl")).unwrap();
    let pose = pkl.get("pose").unwrap().to_ndarray().unwrap();
    assert_eq!(pose.shape, vec![156]);

    let mut before = BTreeMap::new();
    all_files(&out, &mut before);
    // "Kill" the run after two frames: remove the last frames' outputs and the npz files.
    for f in ["t0005.000", "t0006.000"] {
        std::fs::remove_dir_all(out.join(SEQ).join(f)).unwrap();
    }
    std::fs::remove_file(out.join(SEQ).join("smpl_fit_all.npz")).unwrap();
    std::fs::remove_file(out.join(SEQ).join("object_fit_all.npz")).unwrap();
    let r = track(&capture, &bodies, &prior, &opts).unwrap();
    let s = r[0].as_ref().unwrap();
    assert_eq!((s.fitted, s.resumed), (2, 2), "{s:?}");
    let mut after = BTreeMap::new();
    all_files(&out, &mut after);
    assert_eq!(before.keys().collect::<Vec<_>>(), after.keys().collect::<Vec<_>>());
    for (k, v) in &before {
        assert!(after[k] == *v, "{k} differs after resuming");
    }
}

/// An untrained `tiny` network: only the plumbing of the `behave` method is under test.
fn tiny_predictor() -> Arc<behave_net::Predictor> {
    let cfg = behave_net::NetConfig::tiny();
    let net = behave_net::HoiNet::new(&cfg, &burn::prelude::Device::flex());
    Arc::new(behave_net::Predictor::new(&net, cfg))
}

#[test]
fn behave_method_tracks_a_simulated_capture_and_degrades_without_person_points() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let synth = behave_synth::SynthConfig {
        sequences: 1,
        frames: 3,
        width: 320,
        height: 240,
        objects: vec!["boxmedium".into()],
        subjects: vec![3],
        body: behave_synth::BodyChoice::Capsule,
        contacts: false,
        ..Default::default()
    };
    let sim = behave_synth::generate(&synth, &data).unwrap();
    let seq = sim.sequences[0].clone();
    let capture = Capture::open(&data).unwrap();
    // Frame 3 gets fused clouds with no person points: the network cannot run there.
    let s = capture.sequence(&seq).unwrap();
    let last = s.frame(&s.frames[2]);
    let folder = last.object_folder();
    write_mesh(&last.paths.person_cloud(), &TriMesh::point_cloud(vec![], None)).unwrap();
    let obj = vec![[0.0f32, 0.0, 2.0]; 50];
    write_mesh(&last.paths.object_cloud(&folder), &TriMesh::point_cloud(obj, None)).unwrap();

    let mut cfg = FitConfig {
        solver: SolverConfig { max_iters: 5, ..Default::default() },
        ..Default::default()
    };
    cfg.network.diffused_res = 24;
    // Untrained answers are arbitrary: keep every person point so the term is exercised.
    cfg.network.max_body_dist = 1e3;
    cfg.terms.extra.insert(
        "network_contact".into(),
        crate::config::TermConfig { weight: 1e3, loss: crate::robust::Loss::L2 },
    );
    // Off by default (weak shipped correspondences); turned on here so it is exercised.
    cfg.terms.extra.insert(
        "network_corr".into(),
        crate::config::TermConfig { weight: 5e3, loss: crate::robust::Loss::L2 },
    );
    let out = tmp.path().join("out");
    let opts = TrackOptions {
        method: crate::track::Method::Behave(tiny_predictor()),
        out: out.clone(),
        force: false,
        cfg,
        sequences: None,
        shard: behave_jobs::Shard::default(),
    };
    let body = behave_synth::capsule::capsule_body(Gender::Male);
    let bodies = crate::track::Bodies::Fixed(body);
    let r = track(&capture, &bodies, &PosePrior::weak(24), &opts).unwrap();
    let sum = r[0].as_ref().unwrap();
    assert_eq!((sum.frames, sum.fitted, sum.failed.len()), (3, 3, 0), "{sum:?}");
    let info = |k: usize| {
        let dir = out.join(&seq).join(&s.frames[k]);
        assert!(dir.join("person/behave/person_fit.pkl").is_file());
        assert!(dir.join(format!("{folder}/behave/{folder}_fit.ply")).is_file());
        read_info(&dir.join("person/behave/fit_info.json")).unwrap()
    };
    let i0 = info(0);
    assert_eq!(i0.method, "behave");
    assert!(i0.fit.status.flags.contains(&"network".to_string()), "{:?}", i0.fit.status.flags);
    let names: Vec<String> =
        i0.fit.body_report.as_ref().unwrap().terms.iter().map(|t| t.name.clone()).collect();
    assert!(names.contains(&"network_corr".to_string()), "{names:?}");
    assert!(i0.fit.status.network_points > 100, "{}", i0.fit.status.network_points);
    let i2 = info(2);
    assert_eq!(i2.status, "partial");
    assert!(i2.fit.status.flags.contains(&"no_network".to_string()), "{:?}", i2.fit.status.flags);
    assert!(i2.input_errors.iter().any(|e| e.contains("network")), "{:?}", i2.input_errors);
    assert!(i2.fit.state().is_finite());
}

#[test]
fn behave_with_every_network_term_off_equals_fit_input() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    let synth = behave_synth::SynthConfig {
        sequences: 1,
        frames: 2,
        width: 320,
        height: 240,
        objects: vec!["boxmedium".into()],
        subjects: vec![3],
        body: behave_synth::BodyChoice::Capsule,
        contacts: false,
        ..Default::default()
    };
    let sim = behave_synth::generate(&synth, &data).unwrap();
    let seq = sim.sequences[0].clone();
    let capture = Capture::open(&data).unwrap();
    let mut cfg = FitConfig {
        solver: SolverConfig { max_iters: 4, ..Default::default() },
        ..Default::default()
    };
    cfg.network.diffused_res = 16;
    // Every network term off: correspondences, parts, object distance, orientation (through
    // `axes_max_dist = 0`, the switch the issue found broken), contacts.
    let off = crate::config::TermConfig { weight: 0.0, loss: crate::robust::Loss::L2 };
    for name in ["network_corr", "network_object", "network_contact"] {
        cfg.terms.extra.insert(name.into(), off);
    }
    cfg.network.use_parts = false;
    cfg.network.axes_max_dist = 0.0;
    let body = behave_synth::capsule::capsule_body(Gender::Male);
    let bodies = crate::track::Bodies::Fixed(body);
    let run = |method: crate::track::Method| {
        let out = tmp.path().join(method.name());
        let opts = TrackOptions {
            method,
            out: out.clone(),
            force: false,
            cfg: cfg.clone(),
            sequences: None,
            shard: behave_jobs::Shard::default(),
        };
        let r = track(&capture, &bodies, &PosePrior::weak(24), &opts).unwrap();
        assert!(r[0].as_ref().unwrap().failed.is_empty());
        out
    };
    let (a, b) =
        (run(crate::track::Method::FitInput), run(crate::track::Method::Behave(tiny_predictor())));
    let s = capture.sequence(&seq).unwrap();
    for f in &s.frames {
        let ia = read_info(&a.join(&seq).join(f).join("person/fit-input/fit_info.json")).unwrap();
        let ib = read_info(&b.join(&seq).join(f).join("person/behave/fit_info.json")).unwrap();
        assert!(ib.fit.status.flags.contains(&"network".to_string()), "{:?}", ib.fit.status.flags);
        assert!(!ib.fit.status.flags.contains(&"network_rotation".to_string()));
        assert_eq!(ia.fit.body, ib.fit.body, "{f}: body differs");
        assert_eq!(ia.fit.obj_angle, ib.fit.obj_angle, "{f}: object rotation differs");
        assert_eq!(ia.fit.obj_trans, ib.fit.obj_trans, "{f}: object translation differs");
        let bytes = |root: &std::path::Path, m: &str| {
            std::fs::read(root.join(&seq).join(f).join(format!("person/{m}/person_fit.pkl")))
                .unwrap()
        };
        assert_eq!(bytes(&a, "fit-input"), bytes(&b, "behave"));
    }
}

/// A user's own rig may have any number of Kinects: a simulated capture with one camera and
/// with two goes through lifting, `fit-input` tracking and the evaluation.
#[test]
fn tracker_and_evaluation_accept_any_camera_count() {
    for kinects in [vec![1u32], vec![0, 2]] {
        let tmp = tempfile::tempdir().unwrap();
        let data = tmp.path().join("data");
        let synth = behave_synth::SynthConfig {
            sequences: 1,
            frames: 2,
            width: 160,
            height: 120,
            objects: vec!["boxmedium".into()],
            subjects: vec![3],
            body: behave_synth::BodyChoice::Capsule,
            contacts: false,
            kinects: kinects.clone(),
            ..Default::default()
        };
        behave_synth::generate(&synth, &data).unwrap();
        let capture = Capture::open(&data).unwrap();
        let cfg = FitConfig {
            solver: SolverConfig { max_iters: 5, ..Default::default() },
            ..Default::default()
        };
        let out = tmp.path().join("out");
        let opts = TrackOptions {
            method: crate::track::Method::FitInput,
            out: out.clone(),
            force: false,
            cfg,
            sequences: None,
            shard: behave_jobs::Shard::default(),
        };
        let bodies = crate::track::Bodies::Fixed(behave_synth::capsule::capsule_body(Gender::Male));
        let r = track(&capture, &bodies, &PosePrior::weak(24), &opts).unwrap();
        let sum = r[0].as_ref().unwrap();
        assert_eq!((sum.frames, sum.failed.len()), (2, 0), "{kinects:?}: {sum:?}");
        let mut ec = behave_eval::EvalConfig::new(&out, &data, "fit-input");
        ec.split = "all".into();
        let rep = behave_eval::evaluate(&ec).unwrap();
        assert_eq!(rep.frames_evaluated, 2, "{kinects:?}");
        assert!(rep.overall.smpl_v2v_cm.unaligned.mean.is_finite(), "{kinects:?}");
    }
}
