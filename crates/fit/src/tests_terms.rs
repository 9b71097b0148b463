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

/// Which loss each term of [`cases`] gets.
#[derive(Clone, Copy)]
enum Losses {
    /// Plain least squares everywhere.
    L2,
    /// The defaults of `config::Terms` (Geman–McClure σ = 5 cm on the scan terms, Huber δ = 10
    /// px / 10 cm on the keypoints; penetration, L2 by default, gets Geman–McClure σ = 5 cm).
    Default,
    /// Thresholds below the test residuals (Huber δ = 5 mm / 2 px, Geman–McClure σ = 5 mm), so
    /// most groups sit in the robust regime (linear / saturating) rather than the quadratic one.
    Tight,
}

impl Losses {
    fn of(self, term: &str) -> TermConfig {
        let d = crate::config::Terms::default();
        let loss = match (self, term) {
            (Losses::L2, _) => Loss::L2,
            (Losses::Default, "scan_to_body") => d.scan_to_body.loss,
            (Losses::Default, "body_to_scan") => d.body_to_scan.loss,
            (Losses::Default, "keypoints_2d") => d.keypoints_2d.loss,
            (Losses::Default, "keypoints_3d") => d.keypoints_3d.loss,
            (Losses::Default, "obj_scan_to_mesh") => d.obj_scan_to_mesh.loss,
            (Losses::Default, "obj_mesh_to_scan") => d.obj_mesh_to_scan.loss,
            (Losses::Default, _) => Loss::GemanMcClure { sigma: 0.05 },
            (Losses::Tight, "keypoints_2d") => Loss::Huber { delta: 2.0 },
            (Losses::Tight, "keypoints_3d") => Loss::Huber { delta: 0.005 },
            (Losses::Tight, _) => Loss::GemanMcClure { sigma: 0.005 },
        };
        TermConfig { weight: 1.0, loss }
    }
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

/// A prepared term with its state and free blocks.
type Case = (Box<dyn Term>, State, Blocks);

/// Every energy of the tracker on the synthetic body, each with its state and free blocks.
fn cases(losses: Losses) -> (behave_body::Body, Vec<Case>) {
    let tc = |name: &str| losses.of(name);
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
    let cases: Vec<Case> = vec![
        (
            prepared(ScanToBody::new(scan.clone(), faces.clone(), tc("scan_to_body")), &body, &s),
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
                    tc("body_to_scan"),
                )
                .unwrap(),
                &body,
                &s,
            ),
            s.clone(),
            Blocks::body_only(),
        ),
        (
            prepared(Keypoints2d::new(defs.clone(), views, 0.3, tc("keypoints_2d")), &body, &s),
            s.clone(),
            Blocks::body_only(),
        ),
        (
            prepared(Keypoints3d::new(defs, tri, tc("keypoints_3d")), &body, &s),
            s.clone(),
            Blocks::body_only(),
        ),
        (
            prepared(
                ScanToObject::new(obj_scan.clone(), obj.clone(), tc("obj_scan_to_mesh")),
                &body,
                &s,
            ),
            s.clone(),
            Blocks::object_only(),
        ),
        (
            prepared(
                ObjectToScan::new(obj_scan, obj.clone(), 300, cams, true, tc("obj_mesh_to_scan"))
                    .unwrap(),
                &body,
                &s,
            ),
            s.clone(),
            Blocks::object_only(),
        ),
        (
            prepared(Penetration::new(obj, faces, 400, tc("penetration")), &body, &s_pen),
            s_pen,
            Blocks::all(),
        ),
    ];
    (body, cases)
}

#[test]
fn every_energy_jacobian_matches_finite_differences() {
    for losses in [Losses::L2, Losses::Default, Losses::Tight] {
        let (body, cases) = cases(losses);
        for (t, st, blocks) in &cases {
            let err = fd_check(t.as_ref(), &body, st, *blocks);
            assert!(
                err < 1e-5,
                "{} ({:?}): Jacobian differs from finite differences by {err}",
                t.name(),
                t.loss()
            );
        }
    }
}

/// The robust cost `w Σ_g ρ(‖r_g‖²)` of one term at `state` (associations of its last prepare).
fn robust_cost(t: &dyn Term, body: &dyn BodyModel, state: &State) -> f64 {
    let layout = body.layout();
    let e = Eval::new(body, state, t.uses_body(), None).unwrap();
    let mut r = crate::solver::Residuals::new(layout.total(), false);
    t.evaluate(&e, &mut r).unwrap();
    let d = t.dim().max(1);
    let loss = t.loss();
    let sum: f64 = r.r.chunks(d).map(|g| loss.rho(g.iter().map(|x| x * x).sum())).sum();
    t.weight() * sum
}

/// With the robust losses the solver's IRLS gradient (`Σ w ρ'(s) Jᵀr` of the normal equations)
/// is half the gradient of the robust cost `w Σ ρ(‖r‖²)`, checked by central differences for
/// every energy, with the default and with tight Huber / Geman–McClure thresholds. (A loss whose
/// weight did not match its cost, or a term whose residual grouping `dim` did not match the loss'
/// groups, would fail here.)
#[test]
fn robust_irls_gradient_matches_finite_differences_of_the_robust_cost() {
    for losses in [Losses::Default, Losses::Tight] {
        let (body, cases) = cases(losses);
        let layout = body.layout();
        for (t, st, blocks) in &cases {
            assert!(!matches!(t.loss(), Loss::L2), "{}", t.name());
            let active = blocks.active(&layout);
            let mut col_map = vec![usize::MAX; layout.total()];
            for (k, &i) in active.iter().enumerate() {
                col_map[i] = k;
            }
            let mut ids = Vec::new();
            t.vertices_needed(&mut ids);
            ids.sort_unstable();
            ids.dedup();
            let mut e = Eval::new(&body, st, t.uses_body(), Some(&ids)).unwrap();
            e.with_jacobian = true;
            let mut r = crate::solver::Residuals::new(layout.total(), true);
            t.evaluate(&e, &mut r).unwrap();
            // Some groups must be beyond the loss' quadratic zone, or this checks only L2.
            let d = t.dim().max(1);
            let w: Vec<f64> =
                r.r.chunks(d).map(|g| t.loss().weight(g.iter().map(|x| x * x).sum())).collect();
            let robust = w.iter().filter(|&&x| x < 0.99).count();
            if matches!(losses, Losses::Tight) {
                assert!(robust * 2 > w.len(), "{}: {robust} of {} robust", t.name(), w.len());
            }
            let (_, g) = crate::solver::normal_equations(
                std::slice::from_ref(t),
                std::slice::from_ref(&r),
                &col_map,
                active.len(),
            );
            let h = 1e-6;
            let mut worst: f64 = 0.0;
            for (k, &i) in active.iter().enumerate() {
                let mut dx = vec![0.0; layout.total()];
                dx[i] = h;
                let cp = robust_cost(t.as_ref(), &body, &st.apply_full(&layout, &dx));
                dx[i] = -h;
                let cm = robust_cost(t.as_ref(), &body, &st.apply_full(&layout, &dx));
                let fd = (cp - cm) / (2.0 * h);
                worst = worst.max((fd - 2.0 * g[k]).abs() / (1.0 + fd.abs()));
            }
            assert!(worst < 1e-5, "{} ({:?}): gradient off by {worst}", t.name(), t.loss());
        }
    }
}
