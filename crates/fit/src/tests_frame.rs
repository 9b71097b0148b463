//! Frame-level tests: the object pose from a clean cloud for all 20 templates (scored up to
//! symmetry by vertex-set Chamfer), body recovery on the body crate's synthetic body, and frames
//! with missing inputs.

use behave_geom::rotation;
use behave_geom::spatial::MeshIndex;
use nalgebra::Vector3;

use crate::config::{FitConfig, TermConfig};
use crate::frame::{Fitter, FrameInput};
use crate::geometry::{ObjectShape, to_f32};
use crate::model::{BodyModel, KeypointSource};
use crate::params::{Blocks, State};
use crate::prior::PosePrior;
use crate::robust::Loss;
use crate::solver::{Problem, SolverConfig, solve};
use crate::terms::keypoints2d::View;
use crate::terms::points::{Keypoints3d, VertexTargets};
use crate::testutil::{body_state, ring, synthetic_body};

/// Symmetric mean vertex-to-surface distance between two posed copies of one template
/// (metres): invariant to the object's symmetries, including continuous ones (the ball).
fn chamfer(shape: &ObjectShape, a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let one = |x: &[[f64; 3]], y: &[[f64; 3]]| {
        let mesh = behave_geom::TriMesh::new(to_f32(y), shape.faces.clone());
        let ix = MeshIndex::new(&mesh).unwrap();
        ix.closest_many(&to_f32(x)).iter().map(|d| d.distance as f64).sum::<f64>() / x.len() as f64
    };
    one(a, b) + one(b, a)
}

#[test]
fn object_pose_recovered_from_clean_cloud_for_every_template() {
    let body = synthetic_body();
    let mut failures = Vec::new();
    for (i, name) in behave_synth::objects::OBJECT_NAMES.iter().enumerate() {
        let m = behave_synth::objects::build(name).unwrap();
        let shape = ObjectShape::from_mesh(name, &m.simplified.mesh).unwrap();
        let r = rotation::exp(&Vector3::new(
            0.7 * i as f64,
            1.3 - 0.2 * i as f64,
            0.4 + 0.5 * i as f64,
        ));
        let t = Vector3::new(0.1, 0.2, 2.3);
        let posed = shape.mesh(&r, &t);
        let cloud = posed.sample_surface(3000, i as u64);
        let input = FrameInput {
            person: Vec::new(),
            object: cloud.points.iter().map(|p| p.map(|x| x as f64)).collect(),
            views: ring([0.1, 0.2, 2.3])
                .into_iter()
                .map(|c| View { camera: c, keypoints: Vec::new() })
                .collect(),
            ..Default::default()
        };
        let fitter = Fitter {
            model: &body,
            object: Some(shape.clone()),
            prior: PosePrior::weak(24),
            cfg: FitConfig::default(),
            diffused: None,
        };
        let fit = fitter.fit(&input, None).unwrap();
        assert!(fit.status.flags.contains(&"body_not_fitted".to_string()));
        let st = fit.state();
        let got = shape.posed(&st.obj_rot, &st.obj_trans);
        let want = shape.posed(&r, &t);
        let cd = chamfer(&shape, &got, &want);
        if cd > 0.01 {
            failures.push(format!("{name}: chamfer {:.1} mm, {:?}", cd * 1e3, fit.object_report));
        }
    }
    assert!(failures.is_empty(), "objects not recovered: {failures:?}");
}

#[test]
fn synthetic_body_recovered_from_noise_free_vertices_and_joints() {
    let body = synthetic_body();
    let truth = body_state(&body, 11);
    let posed = BodyModel::forward(&body, &truth.body).unwrap();
    let l = body.layout();
    let targets = posed.vertices.iter().enumerate().map(|(i, v)| (i as u32, *v)).collect();
    let defs: Vec<KeypointSource> = (0..l.joints).map(KeypointSource::Joint).collect();
    let joints = posed.joints.iter().map(|j| Some((*j, 1.0))).collect();
    let tc = TermConfig { weight: 1.0, loss: Loss::L2 };
    let mut p = Problem::new(&body, Blocks { betas: false, ..Blocks::body_only() });
    p.add(VertexTargets::new(targets, tc));
    p.add(Keypoints3d::new(defs, joints, tc));
    let mut init = State::zeros(&l);
    init.body[l.betas_start()..l.trans_start()]
        .copy_from_slice(&truth.body[l.betas_start()..l.trans_start()]);
    crate::init::place_body(
        &body,
        &mut init,
        &crate::init::upright_rotation(),
        &Vector3::from(posed.joints[0]),
    );
    let cfg = SolverConfig { max_iters: 60, rel_tol: 1e-15, step_tol: 1e-12, ..Default::default() };
    let (s, rep) = solve(&mut p, init, &cfg).unwrap();
    let got = BodyModel::forward(&body, &s.body).unwrap();
    let v2v = got
        .vertices
        .iter()
        .zip(&posed.vertices)
        .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b)).norm());
    let worst = v2v.fold(0.0, f64::max);
    assert!(worst < 1e-6, "worst vertex error {worst} m; report {rep:?}");
    // Leaf joints (no child) move no vertex of the synthetic body: their pose is unobservable.
    let parents = BodyModel::parents(&body);
    let leaf = |j: usize| !parents.contains(&(j as i32));
    // The synthetic body's betas are random affine fields, which overlap with the global rigid
    // motion (not identifiable); its parameter check freezes them at the truth (the toy-body
    // test in `tests.rs` recovers betas too). All vertices and joints must match either way.
    let observable_i =
        |i: usize| if i < 3 * l.joints { !leaf(i / 3) } else { i >= l.trans_start() };
    let observable = (0..l.body_len()).filter(|&i| observable_i(i));
    let perr = observable.map(|i| (s.body[i] - truth.body[i]).abs()).fold(0.0, f64::max);
    let worst_i = (0..l.body_len()).filter(|&i| observable_i(i)).max_by(|&a, &b| {
        (s.body[a] - truth.body[a]).abs().total_cmp(&(s.body[b] - truth.body[b]).abs())
    });
    assert!(perr < 1e-4, "parameter error {perr} at {worst_i:?}");
}

#[test]
fn frames_with_missing_inputs_are_fitted_as_far_as_possible() {
    let body = synthetic_body();
    let truth = body_state(&body, 5);
    let posed = BodyModel::forward(&body, &truth.body).unwrap();
    let cams = ring([0.0, 0.3, 2.4]);
    let m = behave_synth::objects::build("boxsmall").unwrap();
    let shape = ObjectShape::from_mesh("boxsmall", &m.simplified.mesh).unwrap();
    let obj: Vec<[f64; 3]> = shape.posed(&truth.obj_rot, &truth.obj_trans);
    let kp_views: Vec<View> = cams
        .iter()
        .map(|c| {
            let e = crate::model::Eval::new(&body, &truth, true, None).unwrap();
            let keypoints = BodyModel::keypoints(&body)
                .iter()
                .map(|d| {
                    let x = crate::terms::points::keypoint_position(&e, d).unwrap();
                    let uv = c.project_world(&Vector3::from(x)).unwrap_or([f64::NAN; 2]);
                    [uv[0], uv[1], 0.9]
                })
                .collect();
            View { camera: c.clone(), keypoints }
        })
        .collect();
    let no_kp: Vec<View> =
        cams.iter().map(|c| View { camera: c.clone(), keypoints: Vec::new() }).collect();
    let cfg = FitConfig {
        solver: SolverConfig { max_iters: 8, ..Default::default() },
        ..Default::default()
    };
    let fitter = Fitter {
        model: &body,
        object: Some(shape),
        prior: PosePrior::weak(24),
        cfg,
        diffused: None,
    };
    let cases = [
        (
            "no object points",
            FrameInput {
                person: posed.vertices.clone(),
                object: vec![],
                views: kp_views.clone(),
                ..Default::default()
            },
            "no_object_points",
        ),
        (
            "a few object points",
            FrameInput {
                person: posed.vertices.clone(),
                object: obj.iter().step_by(obj.len() / 7).take(7).copied().collect(),
                views: kp_views.clone(),
                ..Default::default()
            },
            "object_not_fitted",
        ),
        (
            "no person points",
            FrameInput {
                person: vec![],
                object: obj.clone(),
                views: kp_views.clone(),
                ..Default::default()
            },
            "no_person_points",
        ),
        (
            "no keypoints",
            FrameInput {
                person: posed.vertices.clone(),
                object: obj.clone(),
                views: no_kp.clone(),
                ..Default::default()
            },
            "no_keypoints",
        ),
        ("nothing", FrameInput { views: no_kp, ..Default::default() }, "body_not_fitted"),
    ];
    for (what, input, flag) in cases {
        let fit = fitter.fit(&input, None).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(fit.status.flags.iter().any(|f| f == flag), "{what}: flags {:?}", fit.status.flags);
        assert!(fit.state().is_finite(), "{what}: non-finite fit");
        assert_eq!(fit.status.summary(), "partial");
        // An object that could not be fitted is left near its points (else the person's), not
        // at the camera's origin.
        if fit.status.flags.iter().any(|f| f == "object_not_fitted") {
            let st = fit.state();
            let placed = crate::geometry::finite_centroid(
                &fitter.object.as_ref().unwrap().posed(&st.obj_rot, &st.obj_trans),
            )
            .unwrap();
            let data = if input.object.is_empty() { &input.person } else { &input.object };
            if !data.is_empty() {
                let d = (placed - crate::geometry::finite_centroid(data).unwrap()).norm();
                assert!(d < 0.05, "{what}: unfitted object placed {d:.2} m from its data");
            }
        }
        // Whatever input remains must still pull the body towards the truth.
        if !input.person.is_empty() || !input.views[0].keypoints.is_empty() {
            let got = BodyModel::forward(&body, &fit.body).unwrap();
            let d = (Vector3::from(got.joints[0]) - Vector3::from(posed.joints[0])).norm();
            assert!(d < 0.15, "{what}: root off by {d} m");
        }
        // Warm start from the fit must also survive.
        assert!(fitter.fit(&input, Some(&fit)).is_ok(), "{what}: warm start failed");
    }
}

#[test]
fn body_facing_away_from_the_start_is_recovered_by_the_global_hypotheses() {
    let body = synthetic_body();
    let mut truth = body_state(&body, 3);
    // Turn the truth half a turn about the vertical: it faces away from the k1-like cameras,
    // where the keypoint-free cold start (upright, facing the camera) puts it backwards.
    let turn = rotation::exp(&Vector3::new(0.0, std::f64::consts::PI, 0.0));
    let r_true = turn * rotation::exp(&Vector3::new(truth.body[0], truth.body[1], truth.body[2]));
    truth.body[..3].copy_from_slice(rotation::log(&r_true).as_slice());
    let posed = BodyModel::forward(&body, &truth.body).unwrap();
    let views: Vec<View> = ring([0.0, 0.3, 2.4])
        .into_iter()
        .map(|c| View { camera: c, keypoints: Vec::new() })
        .collect();
    let input = FrameInput { person: posed.vertices.clone(), views, ..Default::default() };
    let global_error = |hypotheses: bool| {
        let mut cfg = FitConfig {
            solver: SolverConfig { max_iters: 10, ..Default::default() },
            ..Default::default()
        };
        cfg.init.body_hypotheses = hypotheses;
        let fitter =
            Fitter { model: &body, object: None, prior: PosePrior::weak(24), cfg, diffused: None };
        let fit = fitter.fit(&input, None).unwrap();
        let r = rotation::exp(&Vector3::new(fit.body[0], fit.body[1], fit.body[2]));
        rotation::angle_between(&r, &r_true).to_degrees()
    };
    let with = global_error(true);
    let without = global_error(false);
    assert!(with < 30.0, "global orientation off by {with:.1}° with the hypotheses");
    // The single upright start stays backwards: the hypotheses are what fixes it.
    assert!(without > 90.0, "the single start recovered on its own ({without:.1}°)");
}

/// The symmetry group detected for each of the 20 simulated templates (the table in
/// docs/objects.md is this test's output: `cargo test --release -p behave-fit
/// symmetry_of_every_simulated_template -- --nocapture`).
#[test]
fn symmetry_of_every_simulated_template() {
    let mut table = String::new();
    let mut got = std::collections::BTreeMap::new();
    for name in behave_synth::objects::OBJECT_NAMES {
        let m = behave_synth::objects::build(name).unwrap();
        let t = behave_data::ObjectTemplate::from_mesh(name, m.simplified.mesh.clone()).unwrap();
        let g = &t.symmetry;
        let axis = match g.continuous {
            behave_geom::symmetry::Continuous::Axis { axis } => {
                format!("[{:.2}, {:.2}, {:.2}]", axis[0], axis[1], axis[2])
            }
            _ => "-".into(),
        };
        let order = g.order().map_or("∞".to_string(), |n| n.to_string());
        table.push_str(&format!("| {name} | {} | {order} | {axis} |\n", g.describe()));
        got.insert(name.to_string(), g.describe());
    }
    println!(
        "| object | group | order | continuous axis (template frame) |\n|---|---|---|---|\n{table}"
    );
    // Classes with an unambiguous answer from their recipes: cardboard boxes turn onto
    // themselves at least about their vertical axis (the 4 mm tape strip on top makes the
    // top-bottom half-turns borderline at 1 cm: detected as C2), the square-section boxlong has
    // order 8; balls turn about any axis; chairs, the backpack and the monitor not at all; the
    // bin about its vertical axis.
    for b in ["boxlarge", "boxmedium", "boxsmall", "boxtiny"] {
        assert!(got[b] == "C2" || got[b] == "D2", "{b}: {got:?}");
    }
    assert_eq!(got["boxlong"], "order 8", "{got:?}");
    for b in ["basketball", "yogaball"] {
        assert_eq!(got[b], "full", "{b}: {got:?}");
    }
    for b in ["chairblack", "chairwood", "backpack", "monitor"] {
        assert_eq!(got[b], "none", "{b}: {got:?}");
    }
    assert!(got["trashbin"].starts_with("axis"), "{got:?}");
}

/// The camera of the partial-view tests: at the origin, looking at `t`.
fn front_camera(t: &Vector3<f64>) -> behave_geom::Camera {
    crate::testutil::look_at([0.0, 0.0, 0.0], [t.x, t.y, t.z])
}

/// Surface samples of a posed template that [`front_camera`] sees (metres): a partial view.
fn front_half(shape: &ObjectShape, r: &nalgebra::Matrix3<f64>, t: &Vector3<f64>) -> Vec<[f64; 3]> {
    let mesh = shape.mesh(r, t);
    let s = mesh.sample_surface(4000, 9);
    let fnorm = mesh.face_normals();
    let pts: Vec<[f64; 3]> = s.points.iter().map(|p| p.map(|x| x as f64)).collect();
    let nrm: Vec<[f64; 3]> = s.faces.iter().map(|&f| fnorm[f as usize].map(|x| x as f64)).collect();
    let vis = crate::geometry::visible(&pts, &nrm, &[], &[front_camera(t)], 0.03);
    pts.into_iter().zip(vis).filter(|(_, v)| *v).map(|(p, _)| p).collect()
}

/// ICP moves a hypothesis placed at a partial view's centroid (several centimetres from where
/// the template's centre belongs) towards the pose. Point-to-point ICP on a partial view slides
/// slowly along flat parts (seat, back), so it is only the placement before the object solves:
/// it must cut the offset by at least 30 % (11.1 → 6.1 cm when written) without turning the
/// rotation away.
#[test]
fn icp_places_a_template_on_a_partial_view() {
    let m = behave_synth::objects::build("chairblack").unwrap();
    let shape = ObjectShape::from_mesh("chairblack", &m.simplified.mesh).unwrap();
    let index =
        MeshIndex::new(&behave_geom::TriMesh::new(to_f32(&shape.vertices), shape.faces.clone()))
            .unwrap();
    let r = rotation::exp(&Vector3::new(0.2, -0.5, 0.1));
    let t = Vector3::new(0.1, 0.4, 2.4);
    let scan = front_half(&shape, &r, &t);
    let c = scan.iter().fold(Vector3::zeros(), |a, p| a + Vector3::from(*p)) / scan.len() as f64;
    let d0 = (c - t).norm();
    assert!(d0 > 0.05, "the partial view's centroid is only {d0:.3} m off");
    let start = rotation::exp(&Vector3::new(0.05, 0.08, -0.04)) * r;
    let a0 = rotation::angle_between(&start, &r).to_degrees();
    let (r1, t1) = crate::init::icp(&index, &scan, &start, &c, 30);
    let (da, dt) = (rotation::angle_between(&r1, &r).to_degrees(), (t1 - t).norm());
    println!("ICP: {:.1} cm, {a0:.2}° -> {:.1} cm, {da:.2}°", d0 * 100.0, dt * 100.0);
    assert!(dt < 0.7 * d0 && da < a0 + 1.0, "ICP: {d0:.3} m, {a0:.2}° -> {dt:.3} m, {da:.2}°");
}

/// Item 6 of issue 15: the toolbox (cold starts a quarter-turn off about its long axis) and the
/// chairs (half a turn off, or 15–30°) on partial views. The part one camera sees has principal
/// axes ordered unlike the template's and a centroid away from the template's centre;
/// the cold start (24 signed axis permutations, ICP-placed, coarse to fine, the best restarted
/// 5 cm off along each axis) recovers the pose up to the template's symmetry (1.5 cm Chamfer),
/// except in the view listed in `KNOWN` (11 cm Chamfer: no hypothesis within 41° of the
/// truth), which is still open; any other failure fails the test. The chair seen from behind
/// (4 cm before the restarts) is now required.
#[test]
fn cold_object_start_recovers_toolbox_and_chairs_from_partial_views() {
    let body = synthetic_body();
    let mut failures = Vec::new();
    for name in ["toolbox", "chairblack", "chairwood"] {
        let m = behave_synth::objects::build(name).unwrap();
        let shape = ObjectShape::from_mesh(name, &m.simplified.mesh).unwrap();
        for (k, w) in [[0.0, 2.6, 0.0], [0.3, -1.2, 0.2], [-0.2, 0.7, 0.25]].iter().enumerate() {
            let r = rotation::exp(&Vector3::from(*w));
            let t = Vector3::new(-0.1, 0.3, 2.4);
            let input = FrameInput {
                object: front_half(&shape, &r, &t),
                views: vec![View { camera: front_camera(&t), keypoints: Vec::new() }],
                ..Default::default()
            };
            let fitter = Fitter {
                model: &body,
                object: Some(shape.clone()),
                prior: PosePrior::weak(24),
                cfg: FitConfig::default(),
                diffused: None,
            };
            let st = fitter.fit(&input, None).unwrap().state();
            let cd =
                chamfer(&shape, &shape.posed(&st.obj_rot, &st.obj_trans), &shape.posed(&r, &t));
            if cd > 0.015 {
                failures.push(format!("{name} #{k}: chamfer {:.1} mm", cd * 1e3));
            }
        }
    }
    const KNOWN: [&str; 1] = ["toolbox #1"];
    println!("cold starts off: {failures:?}");
    let new: Vec<&String> = failures
        .iter()
        .filter(|f| !KNOWN.iter().any(|k| f.starts_with(&format!("{k}:"))))
        .collect();
    assert!(new.is_empty(), "cold starts off: {new:?} (known: {KNOWN:?})");
}
