//! Finite-difference checks of every energy's Jacobian on the body crate's synthetic body
//! (exact analytic body Jacobians) and a real object template.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::config::TermConfig;
use crate::geometry::ObjectShape;
use crate::model::{BodyModel, Eval};
use crate::params::{Blocks, State};
use crate::robust::Loss;
use crate::solver::Term;
use crate::terms::body_surface::{BodyToScan, ScanToBody};
use crate::terms::keypoints2d::{Keypoints2d, View};
use crate::terms::object::{ObjectToScan, Penetration, ScanToObject};
use crate::terms::points::Keypoints3d;
use crate::testutil::{body_state, fd_check, ring, synthetic_body};

fn tc() -> TermConfig {
    TermConfig { weight: 1.0, loss: Loss::L2 }
}

fn perturbed_points(p: &[[f64; 3]], amp: f64) -> Vec<[f64; 3]> {
    p.iter()
        .enumerate()
        .map(|(i, x)| {
            let f = i as f64;
            [
                x[0] + amp * (f * 1.3).sin(),
                x[1] + amp * (f * 0.7).cos(),
                x[2] + amp * (f * 2.1).sin(),
            ]
        })
        .collect()
}

fn object() -> Arc<ObjectShape> {
    let m = behave_synth::objects::build("boxmedium").unwrap();
    ObjectShape::from_mesh("boxmedium", &m.simplified.mesh).unwrap()
}

fn prepared(mut t: impl Term + 'static, body: &dyn BodyModel, s: &State) -> Box<dyn Term> {
    let e = Eval::new(body, s, true, None).unwrap();
    t.prepare(&e).unwrap();
    Box::new(t)
}

#[test]
fn every_energy_jacobian_matches_finite_differences() {
    let body = synthetic_body();
    let s = body_state(&body, 3);
    let posed = BodyModel::forward(&body, &s.body).unwrap();
    let cams = ring([0.0, 0.3, 2.4]);
    let scan = perturbed_points(&posed.vertices, 0.01);
    let faces = body.faces.clone();
    let obj = object();
    let obj_scan = perturbed_points(&obj.posed(&s.obj_rot, &s.obj_trans), 0.005);
    let kp: Vec<[f64; 3]> =
        crate::testutil::synthetic_body().keypoints.unwrap().iter().map(|_| [0.0; 3]).collect();
    let views: Vec<View> = cams
        .iter()
        .map(|c| View {
            camera: c.clone(),
            keypoints: kp.iter().enumerate().map(|(i, _)| [300.0 + i as f64, 200.0, 0.8]).collect(),
        })
        .collect();
    // Put the object into the body so that penetration has residuals.
    let mut s_pen = s.clone();
    s_pen.obj_trans = Vector3::from(posed.joints[0]);
    let nv = BodyModel::num_vertices(&body);
    let defs = BodyModel::keypoints(&body).to_vec();
    let tri: Vec<_> = (0..defs.len()).map(|i| Some(([0.1 * i as f64, 0.5, 2.3], 0.7))).collect();
    let cases: Vec<(Box<dyn Term>, State, Blocks)> = vec![
        (
            prepared(ScanToBody::new(scan.clone(), faces.clone(), tc()), &body, &s),
            s.clone(),
            Blocks::body_only(),
        ),
        (
            prepared(
                BodyToScan::new(
                    scan.clone(),
                    faces.clone(),
                    nv,
                    200,
                    cams.clone(),
                    Some(obj.clone()),
                    tc(),
                )
                .unwrap(),
                &body,
                &s,
            ),
            s.clone(),
            Blocks::body_only(),
        ),
        (
            prepared(Keypoints2d::new(defs.clone(), views, 0.3, tc()), &body, &s),
            s.clone(),
            Blocks::body_only(),
        ),
        (prepared(Keypoints3d::new(defs, tri, tc()), &body, &s), s.clone(), Blocks::body_only()),
        (
            prepared(ScanToObject::new(obj_scan.clone(), obj.clone(), tc()), &body, &s),
            s.clone(),
            Blocks::object_only(),
        ),
        (
            prepared(
                ObjectToScan::new(obj_scan, obj.clone(), 300, cams, true, tc()).unwrap(),
                &body,
                &s,
            ),
            s.clone(),
            Blocks::object_only(),
        ),
        (prepared(Penetration::new(obj, faces, 400, tc()), &body, &s_pen), s_pen, Blocks::all()),
    ];
    for (t, st, blocks) in &cases {
        let err = fd_check(t.as_ref(), &body, st, *blocks);
        assert!(err < 1e-5, "{}: Jacobian differs from finite differences by {err}", t.name());
    }
}
