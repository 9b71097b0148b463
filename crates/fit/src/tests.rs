//! Crate-level tests of the solver and the parameter terms on the toy body.

use nalgebra::Vector3;

use crate::config::TermConfig;
use crate::model::BodyModel;
use crate::params::{Blocks, State};
use crate::prior::PosePrior;
use crate::robust::Loss;
use crate::solver::{Problem, SolverConfig, solve};
use crate::terms::points::{Keypoints3d, VertexTargets};
use crate::terms::priors::{JointLimits, PosePriorTerm, ShapePrior, TemporalBody, TemporalObject};
use crate::testutil::{ToyBody, fd_check};

fn tc(w: f64) -> TermConfig {
    TermConfig { weight: w, loss: Loss::L2 }
}

fn truth_state(body: &ToyBody) -> State {
    let l = body.layout();
    let mut s = State::zeros(&l);
    let vals = [0.3, -0.2, 0.1, 0.4, 0.0, -0.3, -0.2, 0.5, 0.1, 0.1, -0.4, 0.2];
    let n = 3 * l.joints;
    s.body[..n].copy_from_slice(&vals[..n]);
    s.body[l.betas_start()] = 0.5;
    s.body[l.betas_start() + 1] = -0.7;
    s.body[l.trans_start()..].copy_from_slice(&[0.1, -0.2, 2.3]);
    s.obj_rot = behave_geom::rotation::exp(&Vector3::new(0.2, 0.1, -0.3));
    s.obj_trans = Vector3::new(0.3, 0.0, 2.0);
    s
}

#[test]
fn solver_recovers_known_body_from_noise_free_vertices_and_joints() {
    let body = ToyBody::new(4);
    let truth = truth_state(&body);
    let posed = body.forward(&truth.body).unwrap();
    let targets = posed.vertices.iter().enumerate().map(|(i, v)| (i as u32, *v)).collect();
    let kp: Vec<_> = body.keypoints().to_vec();
    let joints: Vec<_> = (0..kp.len())
        .map(|k| {
            let e = crate::model::Eval::new(&body, &truth, true, None).unwrap();
            crate::terms::points::keypoint_position(&e, &kp[k]).map(|p| (p, 1.0))
        })
        .collect();
    let mut p = Problem::new(&body, Blocks::body_only());
    p.add(VertexTargets::new(targets, tc(1.0)));
    p.add(Keypoints3d::new(kp, joints, tc(1.0)));
    let mut init = State::zeros(&body.layout());
    init.body[body.layout().trans_start() + 2] = 2.0;
    let cfg = SolverConfig { max_iters: 50, rel_tol: 1e-14, step_tol: 1e-12, ..Default::default() };
    let (s, rep) = solve(&mut p, init, &cfg).unwrap();
    let err = s.body.iter().zip(&truth.body).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(err < 1e-6, "max param error {err}, report {rep:?}");
    assert!(rep.final_cost < 1e-12 && rep.initial_cost > 1e-2);
    assert_eq!(rep.terms.len(), 2);
}

#[test]
fn frozen_blocks_do_not_move() {
    let body = ToyBody::new(3);
    let truth = truth_state(&body);
    let posed = body.forward(&truth.body).unwrap();
    let targets = posed.vertices.iter().enumerate().map(|(i, v)| (i as u32, *v)).collect();
    let mut p =
        Problem::new(&body, Blocks { betas: false, body_pose: false, ..Blocks::body_only() });
    p.add(VertexTargets::new(targets, tc(1.0)));
    let init = State::zeros(&body.layout());
    let (s, _) = solve(&mut p, init.clone(), &SolverConfig::default()).unwrap();
    let l = body.layout();
    assert_eq!(&s.body[3..l.trans_start()], &init.body[3..l.trans_start()]);
    assert!(s.body[l.trans_start() + 2] > 1.0, "translation should move towards the data");
}

#[test]
fn robust_loss_resists_outliers() {
    let body = ToyBody::new(2);
    let truth = truth_state(&body);
    let posed = body.forward(&truth.body).unwrap();
    let mut targets: Vec<(u32, [f64; 3])> =
        posed.vertices.iter().enumerate().map(|(i, v)| (i as u32, *v)).collect();
    targets[0].1[0] += 1.0; // one gross outlier
    targets[9].1[2] -= 1.5;
    let run = |loss| {
        let mut p =
            Problem::new(&body, Blocks { betas: false, body_pose: false, ..Blocks::body_only() });
        p.add(VertexTargets::new(targets.clone(), TermConfig { weight: 1.0, loss }));
        let mut init = truth.clone();
        init.body[body.layout().trans_start()] += 0.05;
        let (s, _) =
            solve(&mut p, init, &SolverConfig { max_iters: 50, ..Default::default() }).unwrap();
        let t = body.layout().trans_start();
        (0..3).map(|c| (s.body[t + c] - truth.body[t + c]).powi(2)).sum::<f64>().sqrt()
    };
    let l2 = run(Loss::L2);
    let gm = run(Loss::GemanMcClure { sigma: 0.05 });
    assert!(gm < 1e-4 && l2 > 0.05, "GM error {gm}, L2 error {l2}");
}

#[test]
fn parameter_term_jacobians_match_finite_differences() {
    let body = ToyBody::new(3);
    let s = truth_state(&body);
    let l = body.layout();
    let samples: Vec<Vec<f64>> = (0..10)
        .map(|k| (0..9).map(|i| ((k * 7 + i * 3) % 11) as f64 * 0.05 - 0.2).collect())
        .collect();
    let prior = PosePrior::estimate(&samples, "test").unwrap();
    let mut prev = s.body.clone();
    prev.iter_mut().for_each(|x| *x += 0.05);
    let terms: Vec<Box<dyn crate::solver::Term>> = vec![
        Box::new(PosePriorTerm::new(&prior, 3, tc(1.0)).unwrap()),
        Box::new(JointLimits::new(&prior, tc(1.0))),
        Box::new(ShapePrior::new(tc(1.0))),
        Box::new(TemporalBody::new(prev, tc(1.0))),
        Box::new(TemporalObject::new(
            behave_geom::rotation::exp(&Vector3::new(0.1, 0.2, 0.3)),
            Vector3::new(0.0, 0.1, 2.0),
            tc(1.0),
        )),
    ];
    for t in &terms {
        let err = fd_check(t.as_ref(), &body, &s, Blocks::all());
        assert!(err < 1e-6, "{}: FD mismatch {err}", t.name());
    }
    assert!(PosePriorTerm::new(&prior, 4, tc(1.0)).is_err());
    let _ = l;
}
