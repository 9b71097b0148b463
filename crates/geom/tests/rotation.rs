//! Rotation tests against independent truth: nalgebra's own Rodrigues, central finite
//! differences, geometric properties and local optimality.

use behave_geom::nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use behave_geom::rotation::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

fn random_axis(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 0.1 && n < 1.0 {
            return v / n;
        }
    }
}

/// Angles covering the series region, its boundary, the log branch switch at 2π/3 and near π.
fn angles() -> Vec<f64> {
    vec![
        0.0,
        1e-15,
        1e-12,
        1e-8,
        1e-5,
        1e-3,
        0.05,
        0.0999999,
        0.1,
        0.1000001,
        0.5,
        1.0,
        2.0,
        2.0 * PI / 3.0 - 1e-9,
        2.0 * PI / 3.0 + 1e-9,
        2.5,
        3.0,
        PI - 1e-3,
        PI - 1e-6,
        PI - 3e-7,
        PI - 1e-9,
    ]
}

#[test]
fn exp_matches_nalgebra_and_is_a_rotation() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for &a in &angles() {
        for _ in 0..5 {
            let w = random_axis(&mut rng) * a;
            let r = exp(&w);
            let truth = Rotation3::from_scaled_axis(w).into_inner();
            assert!((r - truth).abs().max() < 1e-14, "angle {a}: {r} vs {truth}");
            assert!((r.transpose() * r - Matrix3::identity()).abs().max() < 1e-14);
            assert!((r.determinant() - 1.0).abs() < 1e-14);
        }
    }
    // Geometric meaning: the axis is fixed, a perpendicular vector turns by the angle.
    let w = Vector3::new(0.0, 0.0, 0.7);
    let r = exp(&w);
    assert!((r * Vector3::z() - Vector3::z()).norm() < 1e-15);
    assert!((r * Vector3::x() - Vector3::new(0.7f64.cos(), 0.7f64.sin(), 0.0)).norm() < 1e-15);
}

#[test]
fn log_exp_round_trip_including_near_pi() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for &a in &angles() {
        for _ in 0..20 {
            let w = random_axis(&mut rng) * a;
            let back = log(&exp(&w));
            assert!(
                (back - w).norm() < 1e-12,
                "angle {a}: {w} -> {back} (err {:e})",
                (back - w).norm()
            );
        }
    }
    // Exactly π: either sign of the axis is right; the rotation must be reproduced.
    for _ in 0..20 {
        let w = random_axis(&mut rng) * PI;
        let r = exp(&w);
        let back = log(&r);
        assert!((back.norm() - PI).abs() < 1e-12);
        assert!((exp(&back) - r).abs().max() < 1e-12);
        assert!(back.cross(&w).norm() < 1e-9);
    }
    // Angles above π come back as the equivalent rotation with angle 2π − θ.
    let w = Vector3::new(0.0, 4.0, 0.0);
    let back = log(&exp(&w));
    assert!((back - Vector3::new(0.0, 4.0 - 2.0 * PI, 0.0)).norm() < 1e-12);
    assert_eq!(log(&Matrix3::identity()), Vector3::zeros());
}

#[test]
fn derivative_matches_central_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let h = 1e-6;
    let mut ws = vec![Vector3::zeros()];
    for &a in &angles() {
        ws.push(random_axis(&mut rng) * a);
    }
    ws.push(Vector3::new(PI, 0.0, 0.0));
    ws.push(random_axis(&mut rng) * 5.0);
    for w in ws {
        let d = exp_derivative(&w);
        for (i, di) in d.iter().enumerate() {
            let e = Vector3::ith(i, h);
            let fd = (exp(&(w + e)) - exp(&(w - e))) / (2.0 * h);
            let err = (di - fd).abs().max();
            assert!(err < 1e-8, "w = {w}, i = {i}: analytic {di} vs fd {fd} (err {err:e})");
        }
    }
    // At zero the derivative is the generator [e_i]×.
    let d = exp_derivative(&Vector3::zeros());
    for (i, di) in d.iter().enumerate() {
        assert_eq!(*di, hat(&Vector3::ith(i, 1.0)));
    }
}

#[test]
fn quaternions_match_nalgebra() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for &a in &angles() {
        for _ in 0..5 {
            let w = random_axis(&mut rng) * a;
            let r = exp(&w);
            let q = to_quaternion(&r);
            let nq = UnitQuaternion::from_scaled_axis(w);
            let s = if nq.w < 0.0 { -1.0 } else { 1.0 };
            let truth = [nq.w * s, nq.i * s, nq.j * s, nq.k * s];
            for k in 0..4 {
                assert!((q[k] - truth[k]).abs() < 1e-12, "angle {a}: {q:?} vs {truth:?}");
            }
            assert!((from_quaternion(&q) - r).abs().max() < 1e-14);
            let q2 = axis_angle_to_quaternion(&w);
            for k in 0..4 {
                assert!((q2[k] - truth[k]).abs() < 1e-12, "angle {a}: {q2:?} vs {truth:?}");
            }
            if a < PI - 1e-6 {
                assert!((quaternion_to_axis_angle(&q) - w).norm() < 1e-9);
            }
        }
    }
    // Not-normalised input is normalised; degenerate input gives the identity.
    assert!(
        (from_quaternion(&[2.0, 0.0, 0.0, 2.0]) - exp(&Vector3::new(0.0, 0.0, PI / 2.0)))
            .abs()
            .max()
            < 1e-15
    );
    assert_eq!(from_quaternion(&[0.0; 4]), Matrix3::identity());
}

#[test]
fn so3_projection_is_nearest_rotation() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for trial in 0..50 {
        let r = exp(&(random_axis(&mut rng) * rng.random_range(0.0..PI)));
        let noise = Matrix3::from_fn(|_, _| rng.random_range(-0.2..0.2));
        // Every fifth case is a reflection, which the determinant fix must turn into a rotation.
        let flip = if trial % 5 == 0 {
            Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0))
        } else {
            Matrix3::identity()
        };
        let m = r * flip + noise;
        let p = project_to_so3(&m);
        assert!((p.transpose() * p - Matrix3::identity()).abs().max() < 1e-12);
        assert!((p.determinant() - 1.0).abs() < 1e-12);
        // Local optimality: no nearby rotation is closer to m.
        let best = (m - p).norm();
        for _ in 0..30 {
            let q = exp(&(random_axis(&mut rng) * 1e-3)) * p;
            assert!((m - q).norm() >= best - 1e-12);
        }
    }
    let r = exp(&Vector3::new(0.3, -1.0, 2.0));
    assert!((project_to_so3(&r) - r).abs().max() < 1e-14);
    assert!((project_to_so3(&(r * 3.0)) - r).abs().max() < 1e-14);
    assert_eq!(project_to_so3(&Matrix3::repeat(f64::NAN)), Matrix3::identity());
}

#[test]
fn row_major_helpers() {
    let a = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
    let m = from_row_major(&a);
    assert_eq!(m[(0, 1)], 1.0);
    assert_eq!(m[(1, 0)], 3.0);
    assert_eq!(m[(2, 1)], 7.0);
    assert_eq!(to_row_major(&m), a);
    let v = Vector3::new(1.0, -2.0, 0.5);
    let x = Vector3::new(0.3, 0.1, -4.0);
    assert!((hat(&v) * x - v.cross(&x)).norm() < 1e-15);
    assert_eq!(vee(&hat(&v)), v);
    assert!((angle_between(&exp(&v), &exp(&(v * 1.1))) - 0.1 * v.norm()).abs() < 1e-12);
}
