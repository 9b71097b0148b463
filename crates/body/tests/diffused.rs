//! The diffused body against the surface model, analytic cases and finite differences.

use behave_body::diffused::DiffusedBody;
use behave_body::synthetic::{self, SyntheticSpec};
use behave_body::{Body, BodyParams};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn setup(res: usize) -> (Body, DiffusedBody) {
    let body = synthetic::body(&SyntheticSpec::small());
    let d = DiffusedBody::new(&body, res, 0.05).unwrap();
    (body, d)
}

fn params(body: &Body, seed: u64, scale: f64) -> BodyParams {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    BodyParams {
        pose: (0..body.pose_dim()).map(|_| r.random_range(-scale..scale)).collect(),
        betas: (0..body.num_betas).map(|_| r.random_range(-1.0..1.0)).collect(),
        trans: [0.1, -0.2, 2.0],
    }
}

fn random_points(d: &DiffusedBody, n: usize, seed: u64) -> Vec<[f64; 3]> {
    let (lo, hi) = d.bounds();
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| std::array::from_fn(|c| r.random_range(lo[c]..hi[c]))).collect()
}

#[test]
fn rest_params_are_identity_and_root_rotation_is_rigid() {
    let (body, d) = setup(16);
    let pts = random_points(&d, 200, 1);
    // Zero pose, zero betas: every diffused point stays put (interpolated weights sum to 1).
    let out = d.pose_points(&pts, &BodyParams::zeros(&body)).unwrap();
    for (a, b) in pts.iter().zip(&out) {
        assert!((Vector3::from(*a) - Vector3::from(*b)).norm() < 1e-12);
    }
    // Root rotation only: rigid about the root joint, for off-surface points too.
    let mut p = BodyParams::zeros(&body);
    p.pose[..3].copy_from_slice(&[0.4, 0.2, -0.9]);
    p.trans = [1.0, 2.0, 3.0];
    let out = d.pose_points(&pts, &p).unwrap();
    let j0 = Vector3::from(body.forward(&BodyParams::zeros(&body)).unwrap().joints[0]);
    let r = behave_geom::rotation::exp(&Vector3::new(0.4, 0.2, -0.9));
    for (a, b) in pts.iter().zip(&out) {
        let want = r * (Vector3::from(*a) - j0) + j0 + Vector3::from(p.trans);
        assert!((want - Vector3::from(*b)).norm() < 1e-12);
    }
}

#[test]
fn surface_vertices_match_forward_within_grid_error() {
    // Tolerance = the grid interpolation error: attributes at a vertex are trilinearly
    // interpolated from nodes up to one cell (here ≈ 2.6 cm at 64³ over 1.6 m) away, whose closest
    // surface points may lie on a neighbouring limb near joints. Measured on this thin-tube body:
    // median 1.2 mm, p90 7 mm, max 2 cm (the open body, below, is far better).
    let (body, d) = setup(64);
    let p = params(&body, 3, 0.5);
    let posed = body.forward(&p).unwrap();
    let got = d.pose_points(&body.v_template, &p).unwrap();
    let mut err: Vec<f64> = posed
        .vertices
        .iter()
        .zip(&got)
        .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b)).norm())
        .collect();
    err.sort_by(f64::total_cmp);
    let median = err[err.len() / 2];
    let p90 = err[err.len() * 9 / 10];
    eprintln!(
        "diffused vs forward: median {median:.2e} m, p90 {p90:.2e} m, max {:.2e} m",
        err[err.len() - 1]
    );
    assert!(median < 2e-3, "median {median}");
    assert!(p90 < 1e-2, "p90 {p90}");
}

#[test]
fn jacobians_match_finite_differences() {
    let (body, d) = setup(12);
    let p = params(&body, 5, 0.8);
    let pts = random_points(&d, 25, 2);
    let jac = d.pose_points_jacobian(&pts, &p).unwrap();
    assert_eq!(jac.points, d.pose_points(&pts, &p).unwrap());
    let h = 1e-6;
    let mut full = p.clone();
    full.betas.resize(body.num_betas, 0.0);
    let np = BodyParams::dim(&body);
    let nj = body.num_joints();
    let k = body.num_betas;
    let mut max_err = 0.0f64;
    let mut max_val = 0.0f64;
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
            d.pose_points(&pts, &q).unwrap()
        };
        let (a, b) = (eval(h), eval(-h));
        for i in 0..pts.len() {
            for r in 0..3 {
                let fd = (a[i][r] - b[i][r]) / (2.0 * h);
                max_err = max_err.max((fd - jac.d_params[(3 * i + r, col)]).abs());
                max_val = max_val.max(fd.abs());
            }
        }
    }
    assert!(max_err < 1e-4 * max_val, "params: err {max_err}, scale {max_val}");
    // Canonical point: random points are inside cells almost surely; use a step far below the cell.
    let mut max_err = 0.0f64;
    let mut max_val = 0.0f64;
    let h = 1e-7;
    for (i, c) in pts.iter().enumerate() {
        for a in 0..3 {
            let mut cp = *c;
            let mut cm = *c;
            cp[a] += h;
            cm[a] -= h;
            let yp = d.pose_points(&[cp], &p).unwrap()[0];
            let ym = d.pose_points(&[cm], &p).unwrap()[0];
            for r in 0..3 {
                let fd = (yp[r] - ym[r]) / (2.0 * h);
                max_err = max_err.max((fd - jac.d_canonical[i][r][a]).abs());
                max_val = max_val.max(fd.abs());
            }
        }
    }
    assert!(max_err < 1e-4 * max_val, "canonical: err {max_err}, scale {max_val}");
}

#[test]
fn continuous_across_cell_boundaries() {
    let (body, d) = setup(10);
    let p = params(&body, 8, 0.8);
    let (lo, hi) = d.bounds();
    let step: Vec<f64> = (0..3).map(|c| (hi[c] - lo[c]) / 9.0).collect();
    let mut r = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..50 {
        let axis = r.random_range(0..3);
        let mut c: [f64; 3] = std::array::from_fn(|a| r.random_range(lo[a] + 0.01..hi[a] - 0.01));
        // Put c exactly on an interior grid plane along `axis`.
        let cell = r.random_range(1..9) as f64;
        c[axis] = lo[axis] + cell * step[axis];
        let eps = 1e-9;
        let mut a = c;
        let mut b = c;
        a[axis] -= eps;
        b[axis] += eps;
        let y = d.pose_points(&[a, b], &p).unwrap();
        let gap = (Vector3::from(y[0]) - Vector3::from(y[1])).norm();
        assert!(gap < 1e-7, "gap {gap} across the plane");
    }
    // Outside the grid the lookup clamps; still finite.
    let far = d.pose_points(&[[100.0, -50.0, 3.0]], &p).unwrap();
    assert!(far[0].iter().all(|x| x.is_finite()));
    assert!(d.pose_points(&[[f64::NAN, 0.0, 0.0]], &p).is_err());
    assert!(DiffusedBody::new(&body, 1, 0.1).is_err());
}

#[test]
fn open_body_surface_vertices_match_forward() {
    // The open body at the default 64³ grid (cells ≈ 2.9 cm): same check as above on a real body.
    let body = behave_body::open::load(behave_body::Gender::Female).unwrap();
    let d = DiffusedBody::with_defaults(&body).unwrap();
    let p = params(&body, 21, 0.4);
    let posed = body.forward(&p).unwrap();
    let ids: Vec<usize> = (0..body.num_vertices()).step_by(5).collect();
    let pts: Vec<[f64; 3]> = ids.iter().map(|&v| body.v_template[v]).collect();
    let got = d.pose_points(&pts, &p).unwrap();
    let mut err: Vec<f64> = ids
        .iter()
        .zip(&got)
        .map(|(&v, b)| (Vector3::from(posed.vertices[v]) - Vector3::from(*b)).norm())
        .collect();
    err.sort_by(f64::total_cmp);
    let median = err[err.len() / 2];
    let p90 = err[err.len() * 9 / 10];
    let p99 = err[err.len() * 99 / 100];
    eprintln!(
        "open body diffused vs forward: median {median:.2e} m, p90 {p90:.2e} m, p99 {p99:.2e} m"
    );
    assert!(median < 5e-4, "median {median}");
    assert!(p90 < 2e-3, "p90 {p90}");
    assert!(p99 < 1e-2, "p99 {p99}");
}
