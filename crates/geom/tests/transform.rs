//! Transform and Procrustes tests: known transforms recovered, residual optimality, error cases.

use behave_geom::nalgebra::{Matrix3, Vector3};
use behave_geom::rotation::{exp, log};
use behave_geom::{GeomError, Rigid, Similarity};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn cloud(rng: &mut ChaCha8Rng, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            [rng.random_range(-0.5..0.5), rng.random_range(-0.9..0.9), rng.random_range(1.5..2.5)]
        })
        .collect()
}

fn v(p: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

fn known() -> Similarity {
    Similarity { s: 1.37, r: exp(&Vector3::new(0.4, -1.2, 2.1)), t: Vector3::new(0.3, -0.2, 1.1) }
}

fn sse(t: &Similarity, src: &[[f64; 3]], dst: &[[f64; 3]]) -> f64 {
    src.iter().zip(dst).map(|(a, b)| (t.apply(&v(a)) - v(b)).norm_squared()).sum()
}

#[test]
fn similarity_fit_recovers_known_transform_from_noisy_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let src = cloud(&mut rng, 2000);
    let truth = known();
    let noise = Normal::new(0.0, 0.002).unwrap();
    let dst: Vec<[f64; 3]> = src
        .iter()
        .map(|p| {
            let q = truth.apply(&v(p));
            [
                q.x + noise.sample(&mut rng),
                q.y + noise.sample(&mut rng),
                q.z + noise.sample(&mut rng),
            ]
        })
        .collect();
    let fit = Similarity::fit(&src, &dst).unwrap();
    assert!((fit.s - truth.s).abs() < 2e-3, "scale {}", fit.s);
    assert!(log(&(fit.r.transpose() * truth.r)).norm() < 2e-3);
    assert!((fit.t - truth.t).norm() < 5e-3, "t {}", fit.t);
    assert!((fit.r.determinant() - 1.0).abs() < 1e-12);
    // Least squares: perturbing any parameter does not lower the residual.
    let best = sse(&fit, &src, &dst);
    for k in 0..7 {
        for sign in [-1.0, 1.0] {
            let mut p = fit;
            let e = 1e-4 * sign;
            match k {
                0 => p.s += e,
                1..=3 => p.r = exp(&Vector3::ith(k - 1, e)) * p.r,
                _ => p.t[k - 4] += e,
            }
            assert!(sse(&p, &src, &dst) >= best);
        }
    }
}

#[test]
fn similarity_fit_exact_and_inverse() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let src = cloud(&mut rng, 50);
    let truth = known();
    let dst: Vec<[f64; 3]> = src.iter().map(|p| truth.apply(&v(p)).into()).collect();
    let fit = Similarity::fit(&src, &dst).unwrap();
    assert!((fit.s - truth.s).abs() < 1e-12);
    assert!((fit.r - truth.r).abs().max() < 1e-12);
    assert!((fit.t - truth.t).norm() < 1e-11);
    // Fitting the other way gives the inverse.
    let back = Similarity::fit(&dst, &src).unwrap();
    let inv = truth.inverse();
    assert!((back.s - inv.s).abs() < 1e-12 && (back.t - inv.t).norm() < 1e-11);
    // Three points are enough.
    let fit3 = Similarity::fit(&src[..3], &dst[..3]).unwrap();
    assert!((fit3.s - truth.s).abs() < 1e-10);
}

#[test]
fn reflection_is_fixed_not_fitted() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let src = cloud(&mut rng, 100);
    // Mirror image: the best proper rotation cannot reproduce it, and must still be a rotation.
    let dst: Vec<[f64; 3]> = src.iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let fit = Similarity::fit(&src, &dst).unwrap();
    assert!((fit.r.determinant() - 1.0).abs() < 1e-12);
    assert!((fit.r.transpose() * fit.r - Matrix3::identity()).abs().max() < 1e-12);
    let rigid = Rigid::fit(&src, &dst).unwrap();
    assert!((rigid.r.determinant() - 1.0).abs() < 1e-12);
}

#[test]
fn rigid_fit_recovers_rigid_transform() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    let src = cloud(&mut rng, 300);
    let truth = Rigid::from_axis_angle(&Vector3::new(-0.3, 2.9, 0.2), Vector3::new(1.0, 2.0, -0.5));
    let dst: Vec<[f64; 3]> = src.iter().map(|p| truth.apply(&v(p)).into()).collect();
    let fit = Rigid::fit(&src, &dst).unwrap();
    assert!((fit.r - truth.r).abs().max() < 1e-12);
    assert!((fit.t - truth.t).norm() < 1e-11);
}

#[test]
fn bad_inputs_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let src = cloud(&mut rng, 10);
    let mut nan = src.clone();
    nan[4][1] = f64::NAN;
    let same = vec![[1.0, 2.0, 3.0]; 10];
    type Case<'a> = (&'a [[f64; 3]], &'a [[f64; 3]], &'a str);
    let cases: Vec<Case> = vec![
        (&src, &src[..9], "9 target"),
        (&src[..2], &src[..2], "at least 3"),
        (&nan, &src, "source point 4"),
        (&src, &nan, "target point 4"),
        (&same, &src, "coincide"),
        (&src, &same, "scale"),
        (&[], &[], "at least 3"),
    ];
    for (a, b, msg) in cases {
        match Similarity::fit(a, b) {
            Err(e @ GeomError::Invalid(_)) => {
                assert!(e.to_string().contains(msg), "{e} should mention {msg}")
            }
            other => panic!("expected error mentioning {msg}, got {other:?}"),
        }
    }
    assert!(Rigid::fit(&src, &src[..5]).is_err());
    assert!(Rigid::fit(&nan, &src).is_err());
}

#[test]
fn apply_inverse_compose() {
    let a = Rigid::from_axis_angle(&Vector3::new(0.1, 0.2, -0.3), Vector3::new(1.0, 0.0, 2.0));
    let b = Rigid::from_axis_angle(&Vector3::new(-1.0, 0.5, 0.3), Vector3::new(0.0, -1.0, 0.5));
    let p = Vector3::new(0.3, -0.7, 1.9);
    assert!((a.compose(&b).apply(&p) - a.apply(&b.apply(&p))).norm() < 1e-14);
    assert!((a.inverse().apply(&a.apply(&p)) - p).norm() < 1e-14);
    let id = a.compose(&a.inverse());
    assert!((id.r - Matrix3::identity()).abs().max() < 1e-15 && id.t.norm() < 1e-15);
    assert_eq!(Rigid::identity().apply(&p), p);
    let m = a.to_matrix4() * p.push(1.0);
    assert!((m.xyz() - a.apply(&p)).norm() < 1e-15);
    assert!((a.axis_angle() - Vector3::new(0.1, 0.2, -0.3)).norm() < 1e-14);

    let s = known();
    let s2 = Similarity { s: 0.5, r: b.r, t: b.t };
    assert!((s.compose(&s2).apply(&p) - s.apply(&s2.apply(&p))).norm() < 1e-14);
    assert!((s.inverse().apply(&s.apply(&p)) - p).norm() < 1e-14);
    let m = s.to_matrix4() * p.push(1.0);
    assert!((m.xyz() - s.apply(&p)).norm() < 1e-14);
    assert_eq!(s.rigid().apply(&p), s.r * p + s.t);
    let f = s.apply_f32(&[0.3, -0.7, 1.9]);
    let q = s.apply(&Vector3::new(0.3f32 as f64, -0.7f32 as f64, 1.9f32 as f64));
    assert_eq!(f, [q.x as f32, q.y as f32, q.z as f32]);
    assert_eq!(Similarity::identity().apply(&p), p);
}
