//! The `fast` training engine end to end: exact resume, and a `tiny` model overfitting one frame.

use behave_geom::TriMesh;
use behave_geom::nalgebra::Matrix3;
use behave_geom::spatial::shapes::{cuboid, uv_sphere};
use behave_net::engine::Engine;
use behave_net::targets::{OrientationTarget, canonical_axes, make_sample, posed_axes};
use behave_net::train::TrainEngine;
use behave_net::{GroundTruth, NetConfig, Predictor, QuerySpec, TrainConfig, TrainingSample};

/// A sphere "body" with 4 horizontal part bands (20 cm, above the `tiny` grid's 8.7 cm
/// spacing) and a box "object" beside it.
fn sample(num_points: usize, seed: u64, sigmas: Vec<f32>) -> TrainingSample {
    let body: TriMesh = uv_sphere([0.0, 0.0, 2.0], 0.4, 12, 18);
    let parts: Vec<u8> = body.vertices.iter().map(|v| ((v[1] + 0.4) / 0.8 * 3.99) as u8).collect();
    let canonical: Vec<[f32; 3]> = body.vertices.iter().map(|v| [v[0], v[1], v[2] - 2.0]).collect();
    let object = cuboid([0.45, -0.2, 1.8], [0.75, 0.1, 2.1]);
    let axes = posed_axes(&canonical_axes(&object.vertices), &Matrix3::identity());
    let gt = GroundTruth {
        body: &body,
        body_parts: &parts,
        body_canonical: &canonical,
        object: &object,
        object_orientation: OrientationTarget::single(axes),
        object_name: "box",
    };
    let ratios = vec![1.0 / sigmas.len() as f32; sigmas.len()];
    let spec = QuerySpec { num_points, sigmas, ratios };
    let human = body.sample_surface(2000, 1).points;
    let obj = object.sample_surface(800, 2).points;
    make_sample(human, obj, &gt, &spec, seed).unwrap()
}

#[test]
fn fast_engine_resumes_exactly() {
    let sigmas = QuerySpec::default().sigmas;
    let train = vec![sample(1500, 3, sigmas.clone()), sample(1500, 4, sigmas)];
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    assert_eq!(cfg.engine, TrainEngine::Fast, "fast is the default engine");
    cfg.points_per_sample = 500;
    cfg.epochs = 4;
    let straight = tempfile::tempdir().unwrap();
    behave_net::train(&train, &[], &cfg, straight.path(), false, |_, _, _| {}).unwrap();
    let split = tempfile::tempdir().unwrap();
    let mut first = cfg.clone();
    first.epochs = 2;
    behave_net::train(&train, &[], &first, split.path(), false, |_, _, _| {}).unwrap();
    let mut steps = 0;
    let (_, state) =
        behave_net::train(&train, &[], &cfg, split.path(), true, |_, _, _| steps += 1).unwrap();
    assert_eq!(steps, 4, "two more epochs of two steps");
    assert_eq!(state.epochs_done, 4);
    assert_eq!(state.optimizer_steps, Some(8));
    let a = std::fs::read(straight.path().join("optimizer.bin")).unwrap();
    let b = std::fs::read(split.path().join("optimizer.bin")).unwrap();
    assert!(a == b, "Adam's state differs between the straight and the resumed run");
    // The weights, bit for bit (parameters and, through inference, the running statistics).
    let load = |dir: &std::path::Path| {
        let device = burn::prelude::Device::flex();
        let path = dir.join("model.bpk");
        let (net, _) = behave_net::weights::load(&path, Some(&cfg.net), &device).unwrap();
        let params = Engine::new(&net, &cfg.net).parameters().to_vec();
        let predictor = Predictor::new(&net, cfg.net.clone());
        let input = predictor.input(&train[0].human_cloud, &train[0].object_cloud).unwrap();
        (params, predictor.predict(&input, &train[0].points[..300]))
    };
    let (pa, qa) = load(straight.path());
    let (pb, qb) = load(split.path());
    assert!(pa.iter().zip(&pb).all(|(x, y)| x.to_bits() == y.to_bits()), "weights differ");
    assert_eq!(qa, qb);
}

#[test]
fn a_resume_with_other_settings_is_refused() {
    let train = vec![sample(600, 5, QuerySpec::default().sigmas)];
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    cfg.points_per_sample = 200;
    cfg.epochs = 1;
    let dir = tempfile::tempdir().unwrap();
    behave_net::train(&train, &[], &cfg, dir.path(), false, |_, _, _| {}).unwrap();
    let mut other = cfg.clone();
    other.epochs = 2;
    other.learning_rate = 2e-3;
    other.points_per_sample = 300;
    let Err(err) = behave_net::train(&train, &[], &other, dir.path(), true, |_, _, _| {}) else {
        panic!("a resume with another learning rate and point count must be refused");
    };
    let err = err.to_string();
    for needle in ["train_state.json", "learning_rate: was 0.001, now 0.002", "points_per_sample"] {
        assert!(err.contains(needle), "`{needle}` missing from: {err}");
    }
    // Nothing was trained by the refused call; raising `epochs` alone resumes, and the stored
    // settings follow.
    let mut more = cfg.clone();
    more.epochs = 2;
    let (_, state) = behave_net::train(&train, &[], &more, dir.path(), true, |_, _, _| {}).unwrap();
    assert_eq!(state.epochs_done, 2);
    let stored: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("train_state.json")).unwrap())
            .unwrap();
    assert_eq!(stored["config"]["epochs"], 2);
}

#[test]
fn tiny_overfits_one_frame_with_the_fast_engine() {
    // Query points near the surfaces (where parts are learnt and used); one epoch is the frame
    // ten times (ten steps, one checkpoint).
    let s = sample(3000, 11, vec![0.02]);
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    cfg.epochs = 30;
    cfg.points_per_sample = 3000;
    cfg.learning_rate = 3e-3;
    cfg.max_rotation = 0.0;
    cfg.dropout = 0.0;
    cfg.noise = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let (net, _) =
        behave_net::train(&vec![s.clone(); 10], &[], &cfg, dir.path(), false, |_, _, _| {})
            .unwrap();
    let predictor = Predictor::new(&net, cfg.net.clone());
    let input = predictor.input(&s.human_cloud, &s.object_cloud).unwrap();
    // Points near the body, where parts are defined by the nearest surface.
    let near: Vec<usize> = (0..s.points.len()).filter(|&i| s.dist_human[i] < 0.05).collect();
    let pts: Vec<[f32; 3]> = near.iter().map(|&i| s.points[i]).collect();
    let pred = predictor.predict(&input, &pts);
    let p = cfg.net.num_parts;
    let right = near.iter().enumerate().filter(|(k, i)| pred.part(*k, p) == s.parts[**i] as usize);
    let accuracy = right.count() as f64 / near.len() as f64;
    assert!(near.len() > 500, "{} points near the body", near.len());
    assert!(accuracy > 0.9, "part accuracy {accuracy:.3} after {} steps", 10 * cfg.epochs);
}
