//! "Independent implementation": export a body to a standard SMPL npz, then pose it with a
//! second, deliberately naive SMPL implementation written straight from the formula
//! (`naive/mod.rs`: dense matrices, 4×4 homogeneous transforms, no code shared with the crate),
//! and compare with
//! `Body::forward` to 1e-5 m for random poses and shapes.

mod naive;

use behave_body::synthetic::{self, SyntheticSpec};
use behave_body::{Body, BodyParams, Gender};
use naive::naive_smpl;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn compare(body: &Body, seeds: std::ops::Range<u64>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exported.npz");
    behave_body::export::write_npz(body, &path, true).unwrap();
    let arrays = behave_pyio::npz::read(&path).unwrap();
    for key in ["v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f", "gender"]
    {
        assert!(arrays.contains_key(key), "{key}");
    }
    // No all-zero pose-corrective block for a body without correctives.
    assert_eq!(arrays.contains_key("posedirs"), !body.posedirs.is_empty());
    let reloaded = behave_body::load(&path).unwrap();
    assert_eq!(reloaded.gender, body.gender, "the exported gender reads back");
    // The export round-trips bit for bit (exact zeros are dropped from the sparse rows).
    assert_eq!(reloaded.v_template, body.v_template);
    assert_eq!(reloaded.faces, body.faces);
    assert_eq!(reloaded.parents, body.parents);
    assert_eq!(reloaded.shapedirs, body.shapedirs);
    assert_eq!(reloaded.posedirs, body.posedirs);
    let nz = |rows: &Vec<Vec<(u32, f64)>>| -> Vec<Vec<(u32, f64)>> {
        rows.iter()
            .map(|r| {
                let mut r: Vec<_> = r.iter().copied().filter(|e| e.1 != 0.0).collect();
                r.sort_by_key(|e| e.0);
                r
            })
            .collect()
    };
    assert_eq!(nz(&reloaded.j_regressor), nz(&body.j_regressor));
    let nzw = |rows: &Vec<Vec<(u16, f64)>>| -> Vec<Vec<(u16, f64)>> {
        rows.iter()
            .map(|r| {
                let mut r: Vec<_> = r.iter().copied().filter(|e| e.1 != 0.0).collect();
                r.sort_by_key(|e| e.0);
                r
            })
            .collect()
    };
    assert_eq!(nzw(&reloaded.weights), nzw(&body.weights));
    for seed in seeds {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let p = BodyParams {
            pose: (0..body.pose_dim()).map(|_| r.random_range(-0.8..0.8)).collect(),
            betas: (0..body.num_betas).map(|_| r.random_range(-2.0..2.0)).collect(),
            trans: [
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
            ],
        };
        let (nv_, nj_) = naive_smpl(&arrays, &p.pose, &p.betas, p.trans);
        for posed in [body.forward(&p).unwrap(), reloaded.forward(&p).unwrap()] {
            let dv = posed.vertices.iter().zip(&nv_).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
            let dj = posed.joints.iter().zip(&nj_).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
            assert!(
                dv < 1e-5 && dj < 1e-5,
                "{}: seed {seed}: max vertex diff {dv} m, joint diff {dj} m",
                body.name
            );
        }
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn synthetic_body_matches_naive_smpl() {
    compare(&synthetic::body(&SyntheticSpec::small()), 0..4);
}

#[test]
fn open_bodies_match_naive_smpl() {
    for g in [Gender::Male, Gender::Female] {
        let body = behave_body::open::load(g).unwrap();
        compare(&body, 10..12);
    }
}
