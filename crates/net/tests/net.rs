//! End-to-end tests of the network crate on a synthetic frame (a sphere "body", a box "object").

use behave_geom::TriMesh;
use behave_geom::nalgebra::Matrix3;
use behave_geom::spatial::shapes::{cuboid, uv_sphere};
use behave_net::targets::{
    OrientationTarget, canonical_axes, make_sample, posed_axes, rotation_from_axes,
};
use behave_net::{GroundTruth, NetConfig, Predictor, QuerySpec, TrainConfig, TrainingSample};

fn frame() -> (TriMesh, Vec<u8>, Vec<[f32; 3]>, TriMesh) {
    let body = uv_sphere([0.0, 0.0, 2.0], 0.4, 12, 18);
    let parts: Vec<u8> = body.vertices.iter().map(|v| ((v[1] + 0.4) / 0.8 * 13.99) as u8).collect();
    let canonical: Vec<[f32; 3]> = body.vertices.iter().map(|v| [v[0], v[1], v[2] - 2.0]).collect();
    let object = cuboid([0.45, -0.2, 1.8], [0.75, 0.1, 2.1]);
    (body, parts, canonical, object)
}

fn sample(spec: &QuerySpec, seed: u64) -> TrainingSample {
    let (body, parts, canonical, object) = frame();
    let axes = posed_axes(&canonical_axes(&object.vertices), &Matrix3::identity());
    let gt = GroundTruth {
        body: &body,
        body_parts: &parts,
        body_canonical: &canonical,
        object: &object,
        object_orientation: OrientationTarget::single(axes),
        object_name: "box",
    };
    let human = body.sample_surface(2000, 1).points;
    let obj = object.sample_surface(800, 2).points;
    make_sample(human, obj, &gt, spec, seed).unwrap()
}

#[test]
fn targets_match_brute_force() {
    let spec = QuerySpec { num_points: 300, ..QuerySpec::default() };
    let s = sample(&spec, 7);
    let (body, _, _, object) = frame();
    let brute = |m: &TriMesh, p: [f32; 3]| -> f32 {
        // Distance to a dense surface sampling bounds the exact distance from above.
        m.sample_surface(20000, 3)
            .points
            .iter()
            .map(|q| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt())
            .fold(f32::INFINITY, f32::min)
    };
    for i in (0..300).step_by(29) {
        let p = s.points[i];
        let bh = brute(&body, p);
        let bo = brute(&object, p);
        assert!(
            s.dist_human[i] <= bh + 1e-5 && bh - s.dist_human[i] < 0.01,
            "human {i}: {} vs {bh}",
            s.dist_human[i]
        );
        assert!(
            s.dist_object[i] <= bo + 1e-5 && bo - s.dist_object[i] < 0.01,
            "object {i}: {} vs {bo}",
            s.dist_object[i]
        );
    }
    // Correspondence of a point on the sphere is the point itself minus the offset.
    let near: Vec<usize> = (0..300).filter(|&i| s.dist_human[i] < 0.002).collect();
    assert!(!near.is_empty());
    for i in near {
        let c = s.correspondence[i];
        let p = s.points[i];
        assert!((c[2] - (p[2] - 2.0)).abs() < 0.01 && (c[0] - p[0]).abs() < 0.01);
    }
}

#[test]
fn orientation_convention_is_equivariant() {
    // An asymmetric object (an L of two boxes): its axes and signs are well defined.
    let mut object = cuboid([0.0, 0.0, 0.0], [0.6, 0.2, 0.1]);
    let arm = cuboid([0.0, 0.2, 0.0], [0.15, 0.5, 0.1]);
    let off = object.vertices.len() as u32;
    object.vertices.extend(arm.vertices);
    object.faces.extend(arm.faces.iter().map(|f| [f[0] + off, f[1] + off, f[2] + off]));
    let a = canonical_axes(&object.vertices);
    let r = behave_geom::rotation::exp(&behave_geom::nalgebra::Vector3::new(0.3, -1.1, 0.4));
    let rotated: Vec<[f32; 3]> = object
        .vertices
        .iter()
        .map(|v| {
            let p = r * behave_geom::nalgebra::Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64);
            [p.x as f32, p.y as f32, p.z as f32]
        })
        .collect();
    let b = canonical_axes(&rotated);
    let want = posed_axes(&a, &r);
    for k in 0..9 {
        assert!(
            (b[(k / 3, k % 3)] as f32 - want[k]).abs() < 1e-4,
            "axes of the rotated object = rotated axes"
        );
    }
    let back = rotation_from_axes(&a, &want);
    assert!((back - r).norm() < 1e-6);
}

#[test]
fn tiny_overfits_one_frame_and_reloads_identically() {
    let spec = QuerySpec { num_points: 4000, ..QuerySpec::default() };
    let s = sample(&spec, 11);
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    cfg.epochs = 80;
    cfg.points_per_sample = 2000;
    cfg.learning_rate = 3e-3;
    cfg.max_rotation = 0.0;
    cfg.dropout = 0.0;
    cfg.noise = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let train = vec![s.clone()];
    let mut first = None;
    let mut last = 0.0;
    let (net, state) = behave_net::train(&train, &[], &cfg, dir.path(), false, |_, _, l| {
        first.get_or_insert(l.total);
        last = l.total;
    })
    .unwrap();
    let first = first.unwrap();
    assert!(last < first / 10.0, "loss fell from {first} to {last} only");
    assert_eq!(state.epochs_done, 80);
    for f in ["model.bpk", "model.json", "log.csv", "loss.png", "train_state.json"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    // Save -> load gives identical predictions.
    let a = Predictor::new(&net, cfg.net.clone());
    let b = Predictor::load(&dir.path().join("model.bpk"), Some(&NetConfig::tiny())).unwrap();
    let input = a.input(&s.human_cloud, &s.object_cloud).unwrap();
    let pa = a.predict(&input, &s.points[..500]);
    let pb = b.predict(&input, &s.points[..500]);
    assert_eq!(pa, pb);
    // Weights of another configuration are refused.
    let e = Predictor::load(&dir.path().join("model.bpk"), Some(&NetConfig::lite())).err().unwrap();
    assert!(e.to_string().contains("configuration"), "{e}");
    // Resuming a finished run does no more epochs and keeps the log.
    let (_, state2) =
        behave_net::train(&train, &[], &cfg, dir.path(), true, |_, _, _| panic!("no step"))
            .unwrap();
    assert_eq!(state2.log.len(), 80);
}
