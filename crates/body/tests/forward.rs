//! Forward pass and Jacobians against analytic cases and central finite differences.

use behave_body::synthetic::{self, SyntheticSpec};
use behave_body::{Body, BodyError, BodyParams};
use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn small() -> Body {
    let b = synthetic::body(&SyntheticSpec::small());
    b.validate().unwrap();
    b
}

fn random_params(body: &Body, seed: u64, scale: f64) -> BodyParams {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    BodyParams {
        pose: (0..body.pose_dim()).map(|_| rng.random_range(-scale..scale)).collect(),
        betas: (0..body.num_betas).map(|_| rng.random_range(-2.0..2.0)).collect(),
        trans: [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(1.0..3.0),
        ],
    }
}

#[test]
fn rest_pose_is_template_plus_trans() {
    let body = small();
    let mut p = BodyParams::zeros(&body);
    p.trans = [0.5, -0.25, 2.0];
    let out = body.forward(&p).unwrap();
    for (v, t) in out.vertices.iter().zip(&body.v_template) {
        for c in 0..3 {
            assert!((v[c] - t[c] - p.trans[c]).abs() < 1e-12);
        }
    }
    for (j, row) in body.j_regressor.iter().enumerate() {
        for c in 0..3 {
            let want: f64 = row.iter().map(|&(v, w)| w * body.v_template[v as usize][c]).sum();
            assert!((out.joints[j][c] - want - p.trans[c]).abs() < 1e-12);
        }
    }
}

#[test]
fn root_rotation_is_rigid_about_root_joint() {
    // Only the root rotates: no pose-corrective term (joints ≥ 1 only), so the whole body turns
    // rigidly about the root joint J_0 (no recentering): y = R (v − J_0) + J_0 + t.
    let body = small();
    let mut p = BodyParams::zeros(&body);
    p.pose[..3].copy_from_slice(&[0.3, -1.1, 0.7]);
    p.betas = vec![0.5, -1.0, 0.25];
    p.trans = [0.1, 0.2, 0.3];
    let shaped =
        body.forward(&BodyParams { pose: vec![0.0; body.pose_dim()], ..p.clone() }).unwrap();
    let out = body.forward(&p).unwrap();
    let r = behave_geom::rotation::exp(&Vector3::new(0.3, -1.1, 0.7));
    let t = Vector3::from(p.trans);
    let j0 = Vector3::from(shaped.joints[0]) - t;
    for (a, b) in shaped.vertices.iter().zip(&out.vertices) {
        let want = r * (Vector3::from(*a) - t - j0) + j0 + t;
        assert!((want - Vector3::from(*b)).norm() < 1e-12);
    }
}

#[test]
fn single_joint_rotation_moves_only_its_subtree() {
    // Rotating the left elbow (18) about its own joint: vertices weighted only to joints outside
    // the subtree {18, 20, 22} keep their rest pose (the body has pose correctives, so turn them off).
    let mut body = small();
    body.posedirs.clear();
    let mut p = BodyParams::zeros(&body);
    p.pose[3 * 18..3 * 18 + 3].copy_from_slice(&[0.0, 0.0, 1.2]);
    let out = body.forward(&p).unwrap();
    let sub = [18u16, 20, 22];
    let r = Matrix3::from(behave_geom::rotation::exp(&Vector3::new(0.0, 0.0, 1.2)));
    let j18 = Vector3::from(out.joints[18]);
    for (v, w) in body.weights.iter().enumerate() {
        let t = Vector3::from(body.v_template[v]);
        let y = Vector3::from(out.vertices[v]);
        if w.iter().all(|(j, _)| !sub.contains(j)) {
            assert!((y - t).norm() < 1e-12, "vertex {v} moved");
        } else if w.iter().all(|(j, _)| sub.contains(j)) {
            assert!((y - (r * (t - j18) + j18)).norm() < 1e-12, "vertex {v} not rigid");
        }
    }
    // The wrist joint is carried around the elbow.
    let rest = body.forward(&BodyParams::zeros(&body)).unwrap();
    let want = r * (Vector3::from(rest.joints[20]) - j18) + j18;
    assert!((want - Vector3::from(out.joints[20])).norm() < 1e-12);
}

#[test]
fn bad_params_are_errors_naming_the_field() {
    let body = small();
    let mut p = BodyParams::zeros(&body);
    p.pose.pop();
    let e = body.forward(&p).unwrap_err();
    assert!(matches!(e, BodyError::InvalidParams { field: "pose", .. }), "{e}");
    let mut p = BodyParams::zeros(&body);
    p.betas = vec![0.0; body.num_betas + 1];
    let e = body.forward(&p).unwrap_err();
    assert!(matches!(e, BodyError::InvalidParams { field: "betas", .. }), "{e}");
    let mut p = BodyParams::zeros(&body);
    p.trans[1] = f64::NAN;
    let e = body.forward_jacobian(&p, &[0]).unwrap_err();
    assert!(matches!(e, BodyError::InvalidParams { field: "trans", .. }), "{e}");
    assert!(e.to_string().contains("trans"));
    let mut p = BodyParams::zeros(&body);
    p.pose[7] = f64::INFINITY;
    assert!(body.forward_batch(&[BodyParams::zeros(&body), p]).is_err());
    let e = body.forward_jacobian(&BodyParams::zeros(&body), &[u32::MAX]).unwrap_err();
    assert!(e.to_string().contains("out of range"));
}

#[test]
fn fewer_betas_mean_zero_padding() {
    let body = small();
    let mut p = random_params(&body, 3, 0.5);
    p.betas.truncate(3);
    let mut q = p.clone();
    q.betas.resize(body.num_betas, 0.0);
    assert_eq!(body.forward(&p).unwrap(), body.forward(&q).unwrap());
}

#[test]
fn batch_matches_single() {
    let body = small();
    let ps: Vec<BodyParams> = (0..7).map(|s| random_params(&body, s, 1.0)).collect();
    let batch = body.forward_batch(&ps).unwrap();
    for (p, b) in ps.iter().zip(&batch) {
        assert_eq!(&body.forward(p).unwrap(), b);
    }
    let mesh = body.mesh(&batch[0]);
    assert_eq!(mesh.faces, body.faces);
    assert_eq!(mesh.vertices[5][1], batch[0].vertices[5][1] as f32);
}

/// Central finite differences of (selected vertices, joints) w.r.t. all parameters.
fn finite_differences(body: &Body, p: &BodyParams, ids: &[u32]) -> (DMatrix<f64>, DMatrix<f64>) {
    let nj = body.num_joints();
    let k = body.num_betas;
    let np = 3 * nj + k + 3;
    let mut full = p.clone();
    full.betas.resize(k, 0.0);
    let mut jv = DMatrix::zeros(3 * ids.len(), np);
    let mut jj = DMatrix::zeros(3 * nj, np);
    let h = 1e-6;
    for col in 0..np {
        let eval = |delta: f64| {
            let mut q = full.clone();
            if col < 3 * nj {
                q.pose[col] += delta;
            } else if col < 3 * nj + k {
                q.betas[col - 3 * nj] += delta;
            } else {
                q.trans[col - 3 * nj - k] += delta;
            }
            body.forward(&q).unwrap()
        };
        let (a, b) = (eval(h), eval(-h));
        for (i, &v) in ids.iter().enumerate() {
            for c in 0..3 {
                jv[(3 * i + c, col)] =
                    (a.vertices[v as usize][c] - b.vertices[v as usize][c]) / (2.0 * h);
            }
        }
        for j in 0..nj {
            for c in 0..3 {
                jj[(3 * j + c, col)] = (a.joints[j][c] - b.joints[j][c]) / (2.0 * h);
            }
        }
    }
    (jv, jj)
}

/// Largest `|a − b|` over the matrix, relative to the largest `|b|`.
fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    (a - b).abs().max() / b.abs().max().max(1e-12)
}

#[test]
fn jacobian_matches_finite_differences() {
    for (with_pd, seed) in [(true, 11u64), (false, 12), (true, 13)] {
        let mut body = small();
        if !with_pd {
            body.posedirs.clear();
        }
        let p = random_params(&body, seed, 1.2);
        let ids: Vec<u32> = (0..body.num_vertices() as u32).step_by(7).collect();
        let (posed, jv, jj) = body.forward_jacobian(&p, &ids).unwrap();
        let full = body.forward(&p).unwrap();
        for (i, &v) in ids.iter().enumerate() {
            for c in 0..3 {
                assert!((posed.vertices[i][c] - full.vertices[v as usize][c]).abs() < 1e-12);
            }
        }
        assert_eq!(posed.joints, full.joints);
        let (fv, fj) = finite_differences(&body, &p, &ids);
        let ev = rel_err(&jv, &fv);
        let ej = rel_err(&jj, &fj);
        assert!(ev < 1e-4, "vertex Jacobian rel err {ev}");
        assert!(ej < 1e-4, "joint Jacobian rel err {ej}");
        // Per column too (betas columns are small next to pose columns).
        for col in 0..jv.ncols() {
            let e = (jv.column(col) - fv.column(col)).abs().max();
            let s = fv.column(col).abs().max();
            assert!(e <= 1e-4 * s.max(1e-3), "column {col}: err {e} scale {s}");
        }
    }
}

#[test]
fn jacobian_at_zero_pose_and_empty_selection() {
    let body = small();
    let p = BodyParams::zeros(&body);
    let (posed, jv, jj) = body.forward_jacobian(&p, &[]).unwrap();
    assert!(posed.vertices.is_empty());
    assert_eq!(jv.shape(), (0, BodyParams::dim(&body)));
    let (_, fj) = finite_differences(&body, &p, &[]);
    assert!(rel_err(&jj, &fj) < 1e-4);
    let ids = [0u32, 100, 413];
    let (_, jv, _) = body.forward_jacobian(&p, &ids).unwrap();
    let (fv, _) = finite_differences(&body, &p, &ids);
    assert!(rel_err(&jv, &fv) < 1e-4);
}

#[test]
fn validate_names_the_broken_field() {
    let good = small();
    let check = |f: &dyn Fn(&mut Body), field: &str| {
        let mut b = good.clone();
        f(&mut b);
        match b.validate() {
            Err(BodyError::InvalidModel { field: got, .. }) => assert_eq!(got, field),
            other => panic!("expected error on {field}, got {other:?}"),
        }
    };
    check(&|b| b.faces[3][1] = 1_000_000, "faces");
    check(&|b| b.v_template[2][0] = f64::NAN, "v_template");
    check(
        &|b| {
            b.shapedirs.pop();
        },
        "shapedirs",
    );
    check(
        &|b| {
            b.posedirs.pop();
        },
        "posedirs",
    );
    check(
        &|b| {
            b.j_regressor.pop();
        },
        "j_regressor",
    );
    check(&|b| b.j_regressor[1][0].0 = 99_999, "j_regressor");
    check(&|b| b.weights[4][0].1 += 0.1, "weights");
    check(&|b| b.weights[4][0].0 = 40, "weights");
    check(
        &|b| {
            b.weights.pop();
        },
        "weights",
    );
    check(&|b| b.parents[0] = 0, "parents");
    check(&|b| b.parents[5] = 7, "parents");
    check(
        &|b| {
            b.joint_names.pop();
        },
        "joint_names",
    );
    check(&|b| b.part_labels = Some(vec![0; 3]), "part_labels");
    check(&|b| b.part_labels = Some(vec![14; b.num_vertices()]), "part_labels");
    check(&|b| b.keypoints = Some(vec![]), "keypoints");
}
