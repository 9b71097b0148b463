//! Tests of the committed open body (they need no wheel) and, when `BEHAVE_ANNY_WHEEL` points to
//! the anny 0.6.2 wheel, of the converter itself.

use super::*;
use crate::{BodyParams, KeypointSource};
use rand::SeedableRng;

const GENDERS: [Gender; 3] = [Gender::Male, Gender::Female, Gender::Neutral];

/// (left, right) SMPL joint pairs.
const PAIRS: [(usize, usize); 9] =
    [(1, 2), (4, 5), (7, 8), (10, 11), (13, 14), (16, 17), (18, 19), (20, 21), (22, 23)];

fn bodies() -> Vec<(Body, OpenAsset)> {
    GENDERS.iter().map(|&g| (load(g).unwrap(), load_asset(g).unwrap())).collect()
}

fn shaped(b: &Body, betas: &[f64]) -> Vec<[f64; 3]> {
    let k = b.num_betas;
    (0..b.num_vertices())
        .map(|v| {
            let mut p = b.v_template[v];
            for (c, pc) in p.iter_mut().enumerate() {
                for (kk, beta) in betas.iter().enumerate() {
                    *pc += b.shapedirs[(v * 3 + c) * k + kk] * beta;
                }
            }
            p
        })
        .collect()
}

fn regress(b: &Body, v: &[[f64; 3]]) -> Vec<[f64; 3]> {
    b.j_regressor
        .iter()
        .map(|row| {
            let mut p = [0.0; 3];
            for &(i, w) in row {
                for c in 0..3 {
                    p[c] += w * v[i as usize][c];
                }
            }
            p
        })
        .collect()
}

fn stored_joints(a: &OpenAsset, betas: &[f64]) -> Vec<[f64; 3]> {
    let k = a.num_betas;
    (0..a.j_template.len())
        .map(|j| {
            let mut p = a.j_template[j].map(f64::from);
            for (c, pc) in p.iter_mut().enumerate() {
                for (kk, beta) in betas.iter().enumerate() {
                    *pc += a.j_shapedirs[(j * 3 + c) * k + kk] as f64 * beta;
                }
            }
            p
        })
        .collect()
}

#[test]
fn embedded_bodies_load_and_validate() {
    for ((b, a), g) in bodies().iter().zip(GENDERS) {
        assert_eq!(b.name, name(g));
        assert_eq!(b.kind, BodyKind::Open);
        assert_eq!(b.gender, g);
        assert_eq!(b.num_vertices(), 13_718);
        assert_eq!(b.faces.len(), 27_420);
        assert_eq!(b.parents, rig::SMPL_PARENTS.to_vec());
        assert_eq!(b.joint_names[16], "left_shoulder");
        assert!(b.num_betas >= 10 && b.posedirs.is_empty());
        assert!(b.faces.iter().flatten().all(|&i| (i as usize) < b.num_vertices()));
        b.validate().unwrap();
        let meta: serde_json::Value = serde_json::from_str(&a.metadata).unwrap();
        let err = meta["heldout_mean_vertex_error_mm"].as_f64().unwrap();
        assert!(err > 0.0 && err <= 1.0, "{}: PCA error {err} mm", b.name);
        assert!(meta["license"].as_str().unwrap().contains("CC0"));
    }
}

#[test]
fn heights_feet_and_tpose_are_plausible() {
    for (b, _) in bodies() {
        let j = regress(&b, &b.v_template);
        let ys: Vec<f64> = b.v_template.iter().map(|p| p[1]).collect();
        let (ymin, ymax) = (
            ys.iter().copied().fold(f64::MAX, f64::min),
            ys.iter().copied().fold(f64::MIN, f64::max),
        );
        let h = ymax - ymin;
        if b.gender != Gender::Neutral {
            assert!((1.6..=1.95).contains(&h), "{} height {h}", b.name);
        }
        // Feet at the bottom: ankles a few cm above the lowest vertex, head at the top.
        for a in [7, 8] {
            assert!(j[a][1] - ymin > 0.03 && j[a][1] - ymin < 0.15, "{} ankle", b.name);
        }
        assert!(ymax - j[15][1] < 0.3 && j[15][1] > j[12][1]);
        // T-pose: shoulder → elbow → wrist → hand along ±X, at shoulder height.
        for (s, chain) in [(1.0, [16, 18, 20, 22]), (-1.0, [17, 19, 21, 23])] {
            for w in chain.windows(2) {
                let d: Vec<f64> = (0..3).map(|c| j[w[1]][c] - j[w[0]][c]).collect();
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                assert!(s * d[0] / n > 0.999, "{} bone {:?}: {d:?}", b.name, w);
            }
            assert!((j[chain[2]][1] - j[chain[0]][1]).abs() < 0.01);
            assert!(s * (j[chain[2]][0] - j[chain[0]][0]) > 0.4);
        }
        // The mesh is wide along X (arms out): span ≥ 0.85 × height.
        let xs = b.v_template.iter().map(|p| p[0]);
        let w = xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min);
        assert!(w > 0.85 * h, "{} arm span {w}", b.name);
    }
}

#[test]
fn left_right_symmetric() {
    for (b, _) in bodies() {
        for betas in [vec![0.0; b.num_betas], vec![1.5; b.num_betas]] {
            let j = regress(&b, &shaped(&b, &betas));
            for (l, r) in PAIRS {
                let d = [j[l][0] + j[r][0], j[l][1] - j[r][1], j[l][2] - j[r][2]];
                let e = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                assert!(e < 0.005, "{} joints {l}/{r}: mirror error {e}", b.name);
            }
            for c in [0, 3, 6, 9, 12, 15] {
                assert!(j[c][0].abs() < 0.005, "{} joint {c} off-centre", b.name);
            }
        }
    }
}

#[test]
fn regressor_reproduces_stored_joints_for_random_betas() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for (b, a) in bodies() {
        for t in 0..20 {
            let betas: Vec<f64> = (0..b.num_betas)
                .map(|_| if t == 0 { 0.0 } else { 2.0 * shape::normal(&mut rng) })
                .collect();
            let jr = regress(&b, &shaped(&b, &betas));
            let js = stored_joints(&a, &betas);
            for (p, q) in jr.iter().zip(&js) {
                let e = (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>().sqrt();
                assert!(e < 5e-5, "{}: regressor off by {e} m", b.name);
            }
        }
        // The forward pass at zero pose returns the template and its joints.
        let posed = b.forward(&BodyParams::zeros(&b)).unwrap();
        let jt = stored_joints(&a, &[]);
        for (p, q) in posed.joints.iter().zip(&jt) {
            assert!((0..3).all(|c| (p[c] - q[c]).abs() < 5e-5));
        }
    }
}

#[test]
fn part_labels_cover_all_parts_symmetrically() {
    for (b, _) in bodies() {
        let labels = b.part_labels.as_ref().unwrap();
        assert_eq!(labels.len(), b.num_vertices());
        let mut count = [0usize; 14];
        for &l in labels {
            count[l as usize] += 1;
        }
        assert!(count.iter().all(|&c| c > 50), "{}: {count:?}", b.name);
        for (l, r) in [(1, 6), (2, 7), (3, 8), (4, 9), (5, 10), (12, 13)] {
            let (a, c) = (count[l] as f64, count[r] as f64);
            assert!((a - c).abs() / a.max(c) < 0.05, "{}: parts {l}/{r} {a} vs {c}", b.name);
        }
        // Left parts lie at +X, right parts at −X.
        for (v, &l) in b.v_template.iter().zip(labels) {
            match l {
                1..=5 | 12 => assert!(v[0] > -0.02, "left part {l} at x {}", v[0]),
                6..=10 | 13 => assert!(v[0] < 0.02, "right part {l} at x {}", v[0]),
                _ => {}
            }
        }
    }
}

fn keypoint_positions(b: &Body) -> Vec<[f64; 3]> {
    let j = regress(b, &b.v_template);
    b.keypoints
        .as_ref()
        .unwrap()
        .iter()
        .map(|k| match k {
            KeypointSource::Joint(i) => j[*i],
            KeypointSource::Vertices(list) => {
                let mut p = [0.0; 3];
                for &(i, w) in list {
                    for (pc, v) in p.iter_mut().zip(&b.v_template[i as usize]) {
                        *pc += w * v;
                    }
                }
                p
            }
            KeypointSource::Missing => panic!("missing keypoint"),
        })
        .collect()
}

#[test]
fn body25_keypoints_are_inside_and_symmetric() {
    for (b, _) in bodies() {
        let k = keypoint_positions(&b);
        assert_eq!(k.len(), 25);
        let (lo, hi) = b.v_template.iter().fold(([f64::MAX; 3], [f64::MIN; 3]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        });
        for p in &k {
            assert!((0..3).all(|c| p[c] >= lo[c] - 1e-9 && p[c] <= hi[c] + 1e-9));
        }
        // Mirror pairs (OpenPose indices): eyes, ears, toes, heels, shoulders, ...
        for (l, r) in [(16, 15), (18, 17), (19, 22), (20, 23), (21, 24), (5, 2), (7, 4), (14, 11)] {
            let e = ((k[l][0] + k[r][0]).powi(2)
                + (k[l][1] - k[r][1]).powi(2)
                + (k[l][2] - k[r][2]).powi(2))
            .sqrt();
            assert!(e < 0.01, "{}: keypoints {l}/{r} mirror error {e}", b.name);
            assert!(k[l][0] > 0.0, "{}: left keypoint {l} not at +X", b.name);
        }
        // Nose in front of the eyes, eyes above the ears' level band, toes ahead of heels.
        assert!(k[0][2] > k[15][2] && k[0][1] < k[15][1]);
        assert!((k[17][1] - k[15][1]).abs() < 0.08);
        assert!(k[19][2] > k[21][2] + 0.15 && k[19][1] < k[14][1]);
        assert!(k[0][1] > k[1][1] && k[1][1] > k[8][1]);
    }
}

#[test]
fn load_is_deterministic_and_corrupt_assets_fail_cleanly() {
    let a = load(Gender::Male).unwrap();
    assert_eq!(a, load(Gender::Male).unwrap());
    let mut bytes = MALE.to_vec();
    bytes.truncate(bytes.len() / 2);
    assert!(asset::decode(&bytes, "cut").is_err());
    let e: BodyError = asset::decode(&[0u8; 4], "tiny").unwrap_err().into();
    assert!(e.to_string().contains("tiny"));
}

/// Needs the anny 0.6.2 wheel (not in the repo); run with
/// `BEHAVE_ANNY_WHEEL=/path/to/anny-0.6.2-py3-none-any.whl cargo test --release -p behave-body
/// converter_rebuilds -- --ignored`.
#[test]
#[ignore = "needs the anny 0.6.2 wheel: set BEHAVE_ANNY_WHEEL and run with --ignored"]
fn converter_rebuilds_from_the_wheel() {
    let wheel = std::env::var_os("BEHAVE_ANNY_WHEEL")
        .expect("set BEHAVE_ANNY_WHEEL to the anny 0.6.2 wheel to run the converter test");
    let dir = tempfile::tempdir().unwrap();
    let opt =
        BuildOptions { num_train: 40, num_test: 10, max_betas: 10, ..BuildOptions::default() };
    let rep = build_with(std::path::Path::new(&wheel), dir.path(), &opt).unwrap();
    assert_eq!((rep.num_vertices, rep.num_triangles), (13_718, 27_420));
    assert_eq!((rep.boundary_edges, rep.nonmanifold_edges), (0, 0));
    assert_eq!(rep.num_targets, 192);
    for (v, g) in rep.variants.iter().zip(GENDERS) {
        let built = asset::decode(&std::fs::read(&v.file).unwrap(), &v.name).unwrap();
        let committed = load_asset(g).unwrap();
        // Topology and skinning do not depend on sampling: identical to the committed asset.
        assert_eq!(built.faces, committed.faces);
        assert_eq!(built.weights, committed.weights);
        assert!(v.regressor_max_residual_mm < 0.05);
        to_body(&built, g).unwrap();
    }
    assert!(std::fs::read_to_string(&rep.notice).unwrap().contains("CC0"));
}

/// Load-time measurement (`cargo test --release -p behave-body open::tests::load_timing -- --ignored --nocapture`).
#[test]
#[ignore]
fn load_timing() {
    for g in GENDERS {
        let mut t: Vec<f64> = (0..15)
            .map(|_| {
                let s = std::time::Instant::now();
                std::hint::black_box(load(g).unwrap());
                s.elapsed().as_secs_f64()
            })
            .collect();
        t.sort_by(f64::total_cmp);
        eprintln!("open::load({g:?}): median {:.2} ms", 1e3 * t[t.len() / 2]);
        let s = std::time::Instant::now();
        let a = load_asset(g).unwrap();
        let t1 = s.elapsed().as_secs_f64();
        let b = to_body(&a, g).unwrap();
        let t2 = s.elapsed().as_secs_f64();
        b.validate().unwrap();
        let t3 = s.elapsed().as_secs_f64();
        eprintln!(
            "  decode {:.2} ms, to_body {:.2} ms, validate {:.2} ms",
            1e3 * t1,
            1e3 * (t2 - t1),
            1e3 * (t3 - t2)
        );
    }
}
