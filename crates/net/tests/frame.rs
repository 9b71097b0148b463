//! The `human-object` input frame: a rotation of the whole scene about the vertical changes
//! neither the voxels nor the network's predictions, except that the predicted orientation
//! axes turn with the scene (checked against the camera frame, where they do not).

use behave_geom::TriMesh;
use behave_geom::nalgebra::Matrix3;
use behave_geom::spatial::shapes::{cuboid, uv_sphere};
use behave_net::batch::make_batch;
use behave_net::input::{human_object_yaw, turn_about_vertical, turn_axes};
use behave_net::targets::rotate_about_vertical;
use behave_net::targets::{OrientationTarget, canonical_axes, make_sample, posed_axes};
use behave_net::{GroundTruth, HoiNet, InputFrame, NetConfig, NetInput, Predictor, QuerySpec};
use burn::prelude::*;

/// A sphere "body" at 2 m depth and a box "object" beside it (world metres).
fn scene() -> (TriMesh, TriMesh) {
    (uv_sphere([0.0, 0.0, 2.0], 0.4, 12, 18), cuboid([0.45, -0.2, 1.8], [0.85, 0.1, 2.1]))
}

fn turned(points: &[[f32; 3]], yaw: f32) -> Vec<[f32; 3]> {
    points.iter().map(|p| turn_about_vertical(*p, yaw)).collect()
}

#[test]
fn yaw_points_from_the_object_to_the_human() {
    let (body, object) = scene();
    let (h, o) = (body.sample_surface(500, 1).points, object.sample_surface(300, 2).points);
    // The human is at -x of the object: the direction is (-1, 0, ~0), θ = atan2(-1, 0) = -90°.
    let yaw = human_object_yaw(&h, &o);
    let dir = turn_about_vertical([0.0, 0.0, 1.0], yaw);
    let mean = |c: &[[f32; 3]], a: usize| c.iter().map(|p| p[a]).sum::<f32>() / c.len() as f32;
    let (dx, dz) = (mean(&h, 0) - mean(&o, 0), mean(&h, 2) - mean(&o, 2));
    let n = dx.hypot(dz);
    assert!((dir[0] - dx / n).abs() < 1e-5 && (dir[2] - dz / n).abs() < 1e-5, "{dir:?}");
    assert!(dir[0] < -0.9, "{dir:?}");
    // Undefined direction: too few object points, or the centroids on one vertical.
    assert_eq!(human_object_yaw(&h, &o[..5]), 0.0);
    let above: Vec<[f32; 3]> = h.iter().map(|p| [p[0], p[1] - 1.0, p[2]]).collect();
    assert_eq!(human_object_yaw(&h, &above), 0.0);
}

#[test]
fn a_turned_scene_gives_the_same_grid() {
    let (body, object) = scene();
    let (h, o) = (body.sample_surface(3000, 1).points, object.sample_surface(1000, 2).points);
    let query = body.sample_surface(200, 3).points;
    let a = NetInput::in_frame(&h, &o, 32, InputFrame::HumanObject).unwrap();
    for yaw in [0.7f32, -2.0, 3.1] {
        let (ht, ot) = (turned(&h, yaw), turned(&o, yaw));
        let b = NetInput::in_frame(&ht, &ot, 32, InputFrame::HumanObject).unwrap();
        assert!(
            ((b.yaw - a.yaw - yaw + 3.0 * std::f32::consts::PI)
                .rem_euclid(2.0 * std::f32::consts::PI)
                - std::f32::consts::PI)
                .abs()
                < 1e-4
        );
        for (p, q) in a.to_grid(&query).iter().zip(b.to_grid(&turned(&query, yaw))) {
            for k in 0..3 {
                assert!((p[k] - q[k]).abs() < 1e-4, "{p:?} vs {q:?}");
            }
        }
        // Voxels agree except where a point sits within rounding of a cell boundary.
        let differ = (0..2)
            .map(|ch| {
                let (va, vb) = (a.voxels.channel(ch).unwrap(), b.voxels.channel(ch).unwrap());
                va.iter().zip(vb).filter(|(x, y)| x != y).count()
            })
            .sum::<usize>();
        let occupied = a.voxels.count(0) + a.voxels.count(1);
        assert!(differ * 100 < occupied, "{differ} of {occupied} voxels differ at yaw {yaw}");
        // The camera frame does see the turn.
        let c0 = NetInput::in_frame(&h, &o, 32, InputFrame::Camera).unwrap();
        let c1 = NetInput::in_frame(&ht, &ot, 32, InputFrame::Camera).unwrap();
        assert_eq!((c0.yaw, c1.yaw), (0.0, 0.0));
        assert!(c0.voxels != c1.voxels);
    }
}

#[test]
fn predictions_turn_with_the_scene() {
    let (body, object) = scene();
    let (h, o) = (body.sample_surface(3000, 1).points, object.sample_surface(1000, 2).points);
    let query = object.sample_surface(300, 4).points;
    let mut config = NetConfig::tiny();
    config.input_frame = InputFrame::HumanObject;
    let net = HoiNet::seeded(&config, &Device::flex(), 3);
    let p = Predictor::new(&net, config);
    let yaw = 1.2f32;
    let a = p.predict(&p.input(&h, &o).unwrap(), &query);
    let input_b = p.input(&turned(&h, yaw), &turned(&o, yaw)).unwrap();
    let b = p.predict(&input_b, &turned(&query, yaw));
    let reference = p.predict_reference(&input_b, &turned(&query, yaw));
    // Small differences come from voxels on cell boundaries; most points agree closely.
    let close = |x: f32, y: f32| (x - y).abs() < 2e-3 * (1.0 + y.abs());
    let agree = |xs: &[f32], ys: &[f32]| xs.iter().zip(ys).filter(|(x, y)| close(**x, **y)).count();
    assert!(agree(&a.dist_object, &b.dist_object) * 10 >= query.len() * 9);
    let ta: Vec<f32> = a.orientation.iter().flat_map(|o| turn_axes(o, yaw)).collect();
    let tb: Vec<f32> = b.orientation.iter().flatten().copied().collect();
    assert!(agree(&ta, &tb) * 10 >= ta.len() * 9, "{} of {}", agree(&ta, &tb), ta.len());
    // The tensor path returns the same world axes.
    let tr: Vec<f32> = reference.orientation.iter().flatten().copied().collect();
    assert_eq!(agree(&tr, &tb), tr.len());
}

#[test]
fn batch_targets_are_in_grid_axes() {
    let (body, object) = scene();
    let parts: Vec<u8> = body.vertices.iter().map(|v| ((v[1] + 0.4) / 0.8 * 13.99) as u8).collect();
    let canonical: Vec<[f32; 3]> = body.vertices.iter().map(|v| [v[0], v[1], v[2] - 2.0]).collect();
    let axes = posed_axes(&canonical_axes(&object.vertices), &Matrix3::identity());
    let gt = GroundTruth {
        body: &body,
        body_parts: &parts,
        body_canonical: &canonical,
        object: &object,
        object_orientation: OrientationTarget::single(axes),
        object_name: "box",
    };
    let (h, o) = (body.sample_surface(2000, 1).points, object.sample_surface(800, 2).points);
    let spec = QuerySpec { num_points: 600, ..QuerySpec::default() };
    let s = make_sample(h, o, &gt, &spec, 5).unwrap();
    let mut t = s.clone();
    rotate_about_vertical(&mut t, 0.9, [0.3, 0.0, 2.0]);
    let mut config = NetConfig::tiny();
    config.input_frame = InputFrame::HumanObject;
    let dev = Device::flex();
    let (a, b) = (
        make_batch(&[&s], &config, 600, 1, &dev).unwrap(),
        make_batch(&[&t], &config, 600, 1, &dev).unwrap(),
    );
    let v = |x: Tensor<3>| x.into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
    let v4 = |x: Tensor<4>| x.into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
    for (x, y) in v(a.points).iter().zip(v(b.points)) {
        assert!((x - y).abs() < 1e-4);
    }
    let (oa, ob) = (v4(a.targets.orientation_alternatives), v4(b.targets.orientation_alternatives));
    for (x, y) in oa.iter().zip(&ob) {
        assert!((x - y).abs() < 1e-4, "{oa:?} vs {ob:?}");
    }
    // In the camera frame the targets turn with the scene.
    config.input_frame = InputFrame::Camera;
    let c = make_batch(&[&t], &config, 600, 1, &dev).unwrap();
    let oc = v4(c.targets.orientation_alternatives);
    assert!(oa.iter().zip(&oc).any(|(x, y)| (x - y).abs() > 0.1));
}
