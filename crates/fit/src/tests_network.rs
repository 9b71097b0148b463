//! Tests of the network-guided machinery with exact fields: finite-difference checks of the new
//! terms, the distance grid interpolant, the oracle guidance's rotation, and recovery of a
//! perturbed body and object from ground-truth fields (the "network" replaced by the truth).

use std::sync::Arc;

use behave_body::diffused::DiffusedBody;
use behave_geom::rotation;
use nalgebra::Vector3;

use crate::config::{FitConfig, TermConfig};
use crate::geometry::{ObjectShape, to_f32};
use crate::guidance::{
    self, ContactPoint, DistanceGrid, Guidance, HumanPoint, NetworkConfig, Truth,
};
use crate::model::{BodyModel, Eval};
use crate::params::{Blocks, State};
use crate::robust::Loss;
use crate::solver::{Problem, SolverConfig, Term, solve};
use crate::terms::network::{BodyCorrespondence, Contacts, ObjectDistance, template_samples};
use crate::testutil::{body_state, fd_check, synthetic_body};

fn tc() -> TermConfig {
    TermConfig { weight: 1.0, loss: Loss::L2 }
}

fn object(name: &str) -> Arc<ObjectShape> {
    let m = behave_synth::objects::build(name).unwrap();
    ObjectShape::from_mesh(name, &m.simplified.mesh).unwrap()
}

/// Canonical positions of surface samples of the rest body, and the samples' posed positions.
fn body_samples(body: &behave_body::Body, s: &State, n: usize) -> Vec<HumanPoint> {
    let posed = BodyModel::forward(body, &s.body).unwrap();
    let mesh = behave_geom::TriMesh::new(to_f32(&posed.vertices), body.faces.clone());
    let smp = mesh.sample_surface(n, 3);
    smp.points
        .iter()
        .zip(smp.faces.iter().zip(&smp.barys))
        .map(|(p, (f, b))| {
            let face = body.faces[*f as usize];
            let mut c = [0.0; 3];
            for k in 0..3 {
                let v = body.v_template[face[k] as usize];
                (0..3).for_each(|a| c[a] += b[k] as f64 * v[a]);
            }
            HumanPoint { position: p.map(|x| x as f64), canonical: c, dist: 0.0, confidence: 1.0 }
        })
        .collect()
}

#[test]
fn distance_grid_is_exact_for_linear_fields_and_extends_outside() {
    let f = |p: &[f64; 3]| 0.3 + 2.0 * p[0] - 1.0 * p[1] + 0.5 * p[2];
    let (step, nodes) = DistanceGrid::nodes_of([-0.5, 0.0, 1.5], [0.5, 0.8, 2.5], 7);
    let g =
        DistanceGrid::new([-0.5, 0.0, 1.5], step, [7; 3], nodes.iter().map(f).collect()).unwrap();
    for p in [[0.13, 0.41, 1.77], [-0.49, 0.79, 2.49], [0.0, 0.0, 2.0]] {
        let (v, grad) = g.sample(&p);
        assert!((v - f(&p)).abs() < 1e-12, "{v} vs {}", f(&p));
        assert!((Vector3::from(grad) - Vector3::new(2.0, -1.0, 0.5)).norm() < 1e-9, "{grad:?}");
    }
    // 0.3 m beyond the +x face: the face value plus the distance, slope +1 along x.
    let (v, grad) = g.sample(&[0.8, 0.4, 2.0]);
    assert!((v - (f(&[0.5, 0.4, 2.0]) + 0.3)).abs() < 1e-12);
    assert!((Vector3::from(grad) - Vector3::new(1.0, -1.0, 0.5)).norm() < 1e-9, "{grad:?}");
    assert!(
        DistanceGrid::new(
            [0.0; 3],
            [0.1; 3],
            [2; 3],
            vec![0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]
        )
        .is_err()
    );
    assert!(DistanceGrid::new([0.0; 3], [0.1; 3], [2; 3], vec![0.0; 7]).is_err());
}

#[test]
fn network_term_jacobians_match_finite_differences() {
    let body = synthetic_body();
    let s = body_state(&body, 3);
    let diffused = Arc::new(DiffusedBody::new(&body, 24, 0.1).unwrap());
    // Points off the body (3-D mode with d = 0, distance mode with d = 3 cm) and canonical
    // correspondences on and off the rest surface.
    let mut pts = body_samples(&body, &s, 60);
    for (i, h) in pts.iter_mut().enumerate() {
        let f = i as f64;
        h.position = [
            h.position[0] + 0.02 * (f * 1.3).sin(),
            h.position[1] + 0.02 * (f * 0.7).cos(),
            h.position[2] + 0.02 * (f * 2.1).sin(),
        ];
        h.canonical[0] += 0.01 * (f * 0.3).cos();
        h.dist = if i % 2 == 0 { 0.0 } else { 0.03 };
        h.confidence = 0.5 + 0.5 * (f * 0.9).sin().abs();
    }
    let corr = BodyCorrespondence::new(diffused.clone(), pts.clone(), 0.01, tc());
    let err = fd_check(&corr, &body, &s, Blocks::body_only());
    assert!(err < 1e-5, "network_corr: FD mismatch {err}");

    let obj = object("toolbox");
    let c = Vector3::new(0.3, 0.1, 2.0);
    let (step, nodes) = DistanceGrid::nodes_of([0.0, -0.2, 1.7], [0.6, 0.4, 2.3], 9);
    let field = |p: &[f64; 3]| ((Vector3::from(*p) - c).norm() - 0.1).abs() + 0.3 * p[0] * p[1];
    let grid = Arc::new(
        DistanceGrid::new([0.0, -0.2, 1.7], step, [9; 3], nodes.iter().map(field).collect())
            .unwrap(),
    );
    // Enlarge the template so some samples fall outside the grid.
    let mut samples = template_samples(&obj, 200);
    samples.iter_mut().for_each(|x| *x = x.map(|v| v * 1.8));
    let od = ObjectDistance::new(samples, grid, tc());
    let err = fd_check(&od, &body, &s, Blocks::object_only());
    assert!(err < 1e-5, "network_object: FD mismatch {err}");

    let posed_obj = obj.posed(&s.obj_rot, &s.obj_trans);
    let contacts: Vec<ContactPoint> = pts
        .iter()
        .step_by(3)
        .zip(posed_obj.iter().step_by(5))
        .map(|(h, o)| ContactPoint {
            position: std::array::from_fn(|a| 0.5 * (h.position[a] + o[a])),
            canonical: h.canonical,
        })
        .collect();
    let mut ct = Contacts::new(diffused, obj, contacts, tc());
    ct.prepare(&Eval::new(&body, &s, true, None).unwrap()).unwrap();
    let err = fd_check(&ct, &body, &s, Blocks::all());
    assert!(err < 1e-5, "network_contact: FD mismatch {err}");
}

#[test]
fn distance_mode_residual_norm_is_distance_error() {
    let body = synthetic_body();
    let s = body_state(&body, 4);
    let diffused = Arc::new(DiffusedBody::new(&body, 24, 0.1).unwrap());
    let mut h = body_samples(&body, &s, 1)[0];
    let y = diffused
        .pose_points(&[h.canonical], &crate::model::to_params(&body, &s.body).unwrap())
        .unwrap()[0];
    // p 5 cm from the posed correspondence, predicted 2 cm away: residual norm 3 cm.
    h.position = [y[0] + 0.05, y[1], y[2]];
    h.dist = 0.02;
    let t = BodyCorrespondence::new(diffused, vec![h], 0.01, tc());
    let e = Eval::new(&body, &s, false, None).unwrap();
    let mut out = crate::solver::Residuals::new(e.layout.total(), false);
    t.evaluate(&e, &mut out).unwrap();
    let n = out.r.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((n - 0.03).abs() < 1e-9, "residual norm {n}");
}

fn capsule_truth() -> (behave_body::Body, State, Arc<ObjectShape>) {
    let body = behave_synth::capsule::capsule_body(behave_body::Gender::Male);
    let mut s = body_state(&body, 8);
    s.obj_rot = rotation::exp(&Vector3::new(0.4, -0.9, 0.3));
    s.obj_trans = Vector3::new(0.35, 0.9, 2.2);
    (body, s, object("toolbox"))
}

fn mean_vertex_error(body: &behave_body::Body, a: &State, b: &State) -> f64 {
    let (va, vb) =
        (BodyModel::forward(body, &a.body).unwrap(), BodyModel::forward(body, &b.body).unwrap());
    va.vertices
        .iter()
        .zip(&vb.vertices)
        .map(|(x, y)| (Vector3::from(*x) - Vector3::from(*y)).norm())
        .sum::<f64>()
        / va.vertices.len() as f64
}

fn object_error(obj: &ObjectShape, a: &State, b: &State) -> f64 {
    let (pa, pb) = (obj.posed(&a.obj_rot, &a.obj_trans), obj.posed(&b.obj_rot, &b.obj_trans));
    pa.iter().zip(&pb).map(|(x, y)| (Vector3::from(*x) - Vector3::from(*y)).norm()).sum::<f64>()
        / pa.len() as f64
}

/// The oracle guidance of a capsule body + toolbox frame observed as clean surface samples.
fn oracle_frame(body: &behave_body::Body, s: &State, obj: &ObjectShape) -> Guidance {
    let posed = BodyModel::forward(body, &s.body).unwrap();
    let bmesh = behave_geom::TriMesh::new(to_f32(&posed.vertices), body.faces.clone());
    let omesh = obj.mesh(&s.obj_rot, &s.obj_trans);
    let person: Vec<[f64; 3]> =
        bmesh.sample_surface(4000, 1).points.iter().map(|p| p.map(|x| x as f64)).collect();
    // Only the half of the object facing −z is observed (a partial view).
    let object: Vec<[f64; 3]> = omesh
        .sample_surface(3000, 2)
        .points
        .iter()
        .map(|p| p.map(|x| x as f64))
        .filter(|p| p[2] < s.obj_trans.z)
        .collect();
    let truth = Truth {
        body: &bmesh,
        body_canonical: &body.v_template,
        object: &omesh,
        object_rotation: s.obj_rot,
    };
    guidance::oracle(&truth, &person, &object, Some(obj), &NetworkConfig::default()).unwrap()
}

#[test]
fn exact_fields_recover_a_perturbed_body_and_object() {
    let (body, truth, obj) = capsule_truth();
    let g = oracle_frame(&body, &truth, &obj);
    assert!(
        g.human.len() > 1000 && g.object_grid.is_some() && g.queries <= 30_000,
        "{}",
        g.queries
    );
    // The predicted axes give the true rotation of an asymmetric object.
    let r = g.object_rotation(&obj, None).unwrap();
    assert!(
        (r - truth.obj_rot).norm() < 1e-3,
        "rotation from axes off by {}",
        (r - truth.obj_rot).norm()
    );

    let l = BodyModel::layout(&body);
    let mut start = truth.clone();
    for (i, x) in start.body[..3 * l.joints].iter_mut().enumerate() {
        *x += 0.12 * ((i as f64) * 1.7).sin();
    }
    start.body[l.trans_start()] += 0.05;
    start.body[l.trans_start() + 2] -= 0.04;
    start.obj_rot = rotation::exp(&Vector3::new(0.15, -0.1, 0.12)) * truth.obj_rot;
    start.obj_trans += Vector3::new(0.04, -0.03, 0.05);

    let diffused = Arc::new(DiffusedBody::new(&body, 48, 0.1).unwrap());
    let cfg = FitConfig::default();
    let solver = SolverConfig { max_iters: 30, ..Default::default() };
    let mut p = Problem::new(&body, Blocks { betas: false, ..Blocks::body_only() });
    // The term is off by default (weak shipped correspondences); test it at its design weight.
    let corr = crate::config::TermConfig { weight: 5e3, ..cfg.terms.extra("network_corr") };
    p.add(BodyCorrespondence::new(diffused, g.human.clone(), 0.01, corr));
    let (fit, _) = solve(&mut p, start.clone(), &solver).unwrap();
    let (before, after) =
        (mean_vertex_error(&body, &start, &truth), mean_vertex_error(&body, &fit, &truth));
    assert!(after < 0.2 * before && after < 0.01, "body v2v {before:.4} -> {after:.4} m");

    let samples = template_samples(&obj, cfg.network.object_samples);
    let mut p = Problem::new(&body, Blocks::object_only());
    p.add(ObjectDistance::new(
        samples,
        g.object_grid.clone().unwrap(),
        cfg.terms.extra("network_object"),
    ));
    let (fit, _) = solve(&mut p, start.clone(), &solver).unwrap();
    let (before, after) = (object_error(&obj, &start, &truth), object_error(&obj, &fit, &truth));
    assert!(after < 0.25 * before && after < 0.015, "object v2v {before:.4} -> {after:.4} m");
}

#[test]
fn fitter_uses_the_network_rotation_hypothesis_and_reports_it() {
    let (body, truth, obj) = capsule_truth();
    let g = oracle_frame(&body, &truth, &obj);
    let posed = obj.posed(&truth.obj_rot, &truth.obj_trans);
    let input = crate::frame::FrameInput {
        object: posed.iter().copied().filter(|p| p[2] < truth.obj_trans.z).collect(),
        network: guidance::NetworkInput::Ready(Arc::new(g)),
        views: crate::testutil::ring([0.35, 0.9, 2.2])
            .into_iter()
            .map(|c| crate::terms::keypoints2d::View { camera: c, keypoints: Vec::new() })
            .collect(),
        ..Default::default()
    };
    let fitter = crate::frame::Fitter {
        model: &body,
        object: Some(obj.clone()),
        prior: crate::prior::PosePrior::weak(24),
        cfg: FitConfig::default(),
        diffused: None,
    };
    let fit = fitter.fit(&input, None).unwrap();
    assert!(fit.status.flags.iter().any(|f| f == "network"), "{:?}", fit.status.flags);
    let err = object_error(&obj, &fit.state(), &truth);
    assert!(err < 0.01, "object v2v {err} m; flags {:?}", fit.status.flags);
    let terms: Vec<&str> =
        fit.object_report.as_ref().unwrap().terms.iter().map(|t| t.name.as_str()).collect();
    assert!(terms.contains(&"network_object"), "{terms:?}");
}

/// For an object with a continuous symmetry only the axis row of the predicted orientation is
/// defined: the hypothesis maps the template's axis onto the predicted one whatever the other
/// rows hold (NaN or garbage), and among those rotations it is the one nearest the previous pose.
#[test]
fn network_rotation_of_an_axis_symmetric_object_uses_only_the_axis_row() {
    use behave_geom::symmetry::Continuous;
    let obj = object("trashbin");
    let Continuous::Axis { axis } = obj.symmetry.continuous else {
        panic!("trashbin: {}", obj.symmetry.describe())
    };
    let u = Vector3::from(axis).normalize();
    let truth = rotation::exp(&Vector3::new(0.3, 1.1, -0.4));
    let canonical = behave_net::targets::canonical_axes(&to_f32(&obj.vertices));
    let posed = behave_net::targets::posed_axes(&canonical, &truth);
    let row = (0..3)
        .max_by(|&i, &j| {
            let d = |k: usize| canonical.row(k).transpose().dot(&u).abs();
            d(i).total_cmp(&d(j))
        })
        .unwrap();
    let flip = obj.symmetry.rotations.len() > 1;
    let lands = |r: &nalgebra::Matrix3<f64>| {
        let (a, b) = (r * u, truth * u);
        if flip { (a - b).norm().min((a + b).norm()) } else { (a - b).norm() }
    };
    for garbage in [f64::NAN, 0.7] {
        let mut axes = [garbage; 9];
        (0..3).for_each(|k| axes[3 * row + k] = posed[3 * row + k] as f64);
        let g = Guidance { object_axes: Some(axes), ..Default::default() };
        // A first frame: the axis lands on the truth's.
        let r = g.object_rotation(&obj, None).unwrap();
        assert!(lands(&r) < 1e-4, "axis off by {} (other rows {garbage})", lands(&r));
        assert!((r.determinant() - 1.0).abs() < 1e-9);
        // While tracking: of all rotations that place the bin like the truth (truth · A(θ)),
        // the hypothesis is the one nearest the previous pose (brute force over θ).
        let prev = rotation::exp(&Vector3::new(0.1, 1.6, -0.1));
        let r = g.object_rotation(&obj, Some(&prev)).unwrap();
        assert!(lands(&r) < 1e-4, "axis off by {} with a previous pose", lands(&r));
        let got = rotation::angle_between(&r, &prev);
        let best = (0..3600)
            .map(|k| {
                let th = k as f64 * std::f64::consts::TAU / 3600.0;
                rotation::angle_between(&(truth * rotation::exp(&(u * th))), &prev)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(got <= best + 1e-3, "{got} rad from the previous pose, nearest equivalent {best}");
        assert!(got < rotation::angle_between(&truth, &prev), "not nearer than the truth's pick");
    }
    // A ball: the axes say nothing.
    let g = Guidance { object_axes: Some(posed.map(|x| x as f64)), ..Default::default() };
    assert!(g.object_rotation(&object("yogaball"), None).is_none());
}

#[test]
fn extra_terms_are_validated_by_name() {
    let c = FitConfig::parse(
        "[terms.extra.network_corr]\nweight = 2.0\n[network]\ngrid_res = 20\n",
        true,
    )
    .unwrap();
    c.validate().unwrap();
    assert_eq!(c.terms.extra("network_corr").weight, 2.0);
    assert_eq!(c.terms.extra("network_object"), FitConfig::default().terms.extra("network_object"));
    assert_eq!(c.network.grid_res, 20);
    let bad = FitConfig::parse("[terms.extra.network_cor]\nweight = 2.0\n", true).unwrap();
    let e = bad.validate().unwrap_err();
    assert!(e.contains("network_cor") && e.contains("unknown"), "{e}");
    let bad = FitConfig::parse("[network]\ngrid_res = 1\n", true).unwrap();
    assert!(bad.validate().unwrap_err().contains("network.grid_res"));
}
