//! A full-size SMPL-H file in the licensed files' layout, written here with random values (the
//! licensed values are never used): a Python-2 protocol-2 pickle with `str` keys, chumpy `Ch`
//! objects for `v_template` / `shapedirs` / `posedirs`, a scipy `csc_matrix` `J_regressor`,
//! 6,890 vertices, 52 joints on SMPL-H's kinematic tree (22 body joints + 15 per hand), 459
//! non-zero `posedirs` columns, and the `hands_components*` / `hands_mean*` / `hands_coeffs*`
//! keys of the MANO release. Its forward pass is compared with the naive SMPL of `naive/mod.rs`
//! (pose correctives and finger joints included) and its Jacobians with finite differences.

mod naive;

use behave_body::{BodyKind, BodyParams, Gender};
use behave_pyio::{NdArray, Value};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;

const NV: usize = 6890;
const NJ: usize = 52;
const NB: usize = 10;
const NP: usize = 9 * (NJ - 1);
const NF: usize = 13_776;
/// SMPL-H's parents: SMPL's first 22 joints, then three joints per finger, the left hand's
/// fingers on the left wrist (20), the right hand's on the right wrist (21).
const PARENTS: [i64; NJ] = [
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, // body
    20, 22, 23, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, // left fingers
    21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, // right fingers
];

/// The dense arrays of the random model.
struct Model {
    arrays: BTreeMap<String, NdArray>,
    jr: Vec<f64>,
}

fn model(seed: u64) -> Model {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    // A body-sized cloud: 1.7 m tall, 0.5 m wide, 0.3 m deep.
    let v: Vec<f64> = (0..NV)
        .flat_map(|_| {
            [r.random_range(-0.25..0.25), r.random_range(-1.2..0.5), r.random_range(-0.15..0.15)]
        })
        .collect();
    let s: Vec<f64> = (0..NV * 3 * NB).map(|_| r.random_range(-0.01..0.01)).collect();
    let p: Vec<f64> = (0..NV * 3 * NP).map(|_| r.random_range(-0.002..0.002)).collect();
    // Each joint: a convex combination of 4 vertices.
    let mut jr = vec![0.0; NJ * NV];
    for j in 0..NJ {
        let w: Vec<f64> = (0..4).map(|_| r.random_range(0.1..1.0)).collect();
        let sum: f64 = w.iter().sum();
        for x in w {
            jr[j * NV + r.random_range(0..NV)] += x / sum;
        }
    }
    // Each vertex skinned to 3 joints; every 10th vertex to a finger joint (22..52) mainly.
    let mut weights = vec![0.0; NV * NJ];
    for i in 0..NV {
        let w: Vec<f64> = (0..3).map(|_| r.random_range(0.1..1.0)).collect();
        let sum: f64 = w.iter().sum();
        for (k, x) in w.into_iter().enumerate() {
            let j =
                if i % 10 == 0 && k == 0 { r.random_range(22..NJ) } else { r.random_range(0..NJ) };
            weights[i * NJ + j] += x / sum;
        }
    }
    let f: Vec<u32> = (0..NF)
        .flat_map(|_| {
            let a = r.random_range(0..NV as u32);
            let b = (a + 1 + r.random_range(0..NV as u32 - 2)) % NV as u32;
            let mut c = r.random_range(0..NV as u32);
            while c == a || c == b {
                c = (c + 1) % NV as u32;
            }
            [a, b, c]
        })
        .collect();
    let kt: Vec<i64> = PARENTS
        .iter()
        .map(|&p| if p < 0 { 4_294_967_295 } else { p })
        .chain(0..NJ as i64)
        .collect();
    let mut arrays = BTreeMap::new();
    let mut put = |k: &str, a: NdArray| {
        arrays.insert(k.to_string(), a);
    };
    put("v_template", NdArray::from_f64(&[NV, 3], v).unwrap());
    put("shapedirs", NdArray::from_f64(&[NV, 3, NB], s).unwrap());
    put("posedirs", NdArray::from_f64(&[NV, 3, NP], p).unwrap());
    put("J_regressor", NdArray::from_f64(&[NJ, NV], jr.clone()).unwrap());
    put("weights", NdArray::from_f64(&[NV, NJ], weights).unwrap());
    put("kintree_table", NdArray::from_i64(&[2, NJ], kt).unwrap());
    put("f", NdArray::from_u32(&[NF, 3], f).unwrap());
    Model { arrays, jr }
}

/// Body of a protocol-2 pickle value, without the `PROTO` header and the `STOP`.
fn inner(v: &Value) -> Vec<u8> {
    let b = behave_pyio::pickle::dumps(v).unwrap();
    b[2..b.len() - 1].to_vec()
}

fn arr(a: &NdArray) -> Vec<u8> {
    inner(&Value::Array(a.clone()))
}

/// A py2 `str` (SHORT_BINSTRING), as the licensed files' keys and short strings.
fn py2_str(s: &str) -> Vec<u8> {
    let mut o = vec![b'U', s.len() as u8];
    o.extend(s.as_bytes());
    o
}

/// `copy_reg._reconstructor(module.class, object, None)` followed by `BUILD` with a state dict
/// with py2 `str` keys.
fn reconstructed(module: &str, class: &str, state: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut o = b"ccopy_reg\n_reconstructor\n(".to_vec();
    o.extend(format!("c{module}\n{class}\n").as_bytes());
    o.extend(b"c__builtin__\nobject\nNtR}(");
    for (k, v) in state {
        o.extend(py2_str(k));
        o.extend(v);
    }
    o.extend(b"ub");
    o
}

fn chumpy(a: &NdArray) -> Vec<u8> {
    reconstructed("chumpy.ch", "Ch", &[("x", arr(a)), ("_itr", b"N".to_vec())])
}

/// The pickle bytes.
fn pickle(m: &Model, rng_seed: u64) -> Vec<u8> {
    let a = &m.arrays;
    // CSC of the dense regressor (column-major non-zeros).
    let (mut data, mut indices, mut indptr) = (Vec::new(), Vec::new(), vec![0i32]);
    for c in 0..NV {
        for row in 0..NJ {
            let x = m.jr[row * NV + c];
            if x != 0.0 {
                data.push(x);
                indices.push(row as i32);
            }
        }
        indptr.push(data.len() as i32);
    }
    let n = data.len();
    // `_shape` = (52, 6890): BININT1 52, BININT2 6890, TUPLE2.
    let mut shape = vec![b'K', NJ as u8, b'M'];
    shape.extend((NV as u16).to_le_bytes());
    shape.push(0x86);
    let csc = reconstructed(
        "scipy.sparse.csc",
        "csc_matrix",
        &[
            ("_shape", shape),
            ("data", arr(&NdArray::from_f64(&[n], data).unwrap())),
            ("indices", arr(&NdArray::from_i32(&[n], indices).unwrap())),
            ("indptr", arr(&NdArray::from_i32(&[NV + 1], indptr).unwrap())),
            ("format", py2_str("csc")),
            ("maxprint", b"K\x32".to_vec()),
        ],
    );
    // MANO's hand PCA keys (unused by a body model, present in the licensed SMPL-H files).
    let mut r = ChaCha8Rng::seed_from_u64(rng_seed);
    let mut noise = |shape: &[usize]| {
        let n: usize = shape.iter().product();
        NdArray::from_f64(shape, (0..n).map(|_| r.random_range(-1.0..1.0)).collect::<Vec<f64>>())
            .unwrap()
    };
    let hands: Vec<(String, Vec<u8>)> = ["l", "r"]
        .iter()
        .flat_map(|side| {
            [
                (format!("hands_components{side}"), arr(&noise(&[45, 45]))),
                (format!("hands_mean{side}"), arr(&noise(&[45]))),
                (format!("hands_coeffs{side}"), arr(&noise(&[30, 45]))),
            ]
        })
        .collect();
    let regressed: Vec<f64> = {
        let v = a["v_template"].to_f64().unwrap();
        let v = &v;
        (0..NJ)
            .flat_map(|j| {
                let row = &m.jr[j * NV..(j + 1) * NV];
                (0..3).map(move |c| (0..NV).map(|i| row[i] * v[i * 3 + c]).sum::<f64>())
            })
            .collect()
    };
    let mut entries: Vec<(String, Vec<u8>)> = vec![
        ("J_regressor_prior".into(), csc.clone()),
        ("f".into(), arr(&a["f"])),
        ("J_regressor".into(), csc),
        ("kintree_table".into(), arr(&a["kintree_table"])),
        ("J".into(), arr(&NdArray::from_f64(&[NJ, 3], regressed).unwrap())),
        ("weights_prior".into(), arr(&a["weights"])),
        ("weights".into(), arr(&a["weights"])),
        (
            "vert_sym_idxs".into(),
            arr(&NdArray::from_i64(&[NV], (0..NV as i64).collect::<Vec<_>>()).unwrap()),
        ),
        ("posedirs".into(), chumpy(&a["posedirs"])),
        ("pose_training_info".into(), {
            let mut d = b"}(".to_vec();
            d.extend(py2_str("gender"));
            d.extend(py2_str("male"));
            d.push(b'u');
            d
        }),
        ("bs_style".into(), py2_str("lbs")),
        ("v_template".into(), chumpy(&a["v_template"])),
        ("shapedirs".into(), chumpy(&a["shapedirs"])),
        ("bs_type".into(), py2_str("lrotmin")),
    ];
    entries.extend(hands);
    let mut o = vec![0x80, 2, b'}', b'('];
    for (k, v) in entries {
        o.extend(py2_str(&k));
        o.extend(v);
    }
    o.extend(b"u.");
    o
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn random_params(seed: u64) -> BodyParams {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    BodyParams {
        pose: (0..3 * NJ).map(|_| r.random_range(-0.7..0.7)).collect(),
        betas: (0..NB).map(|_| r.random_range(-2.0..2.0)).collect(),
        trans: [r.random_range(-1.0..1.0), r.random_range(-1.0..1.0), r.random_range(1.0..3.0)],
    }
}

#[test]
fn full_size_smplh_pickle_matches_naive_smpl_and_finite_differences() {
    let m = model(21);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("SMPLH_MALE.pkl");
    std::fs::write(&path, pickle(&m, 22)).unwrap();
    let body = behave_body::load(&path).unwrap();
    assert_eq!((body.kind, body.gender), (BodyKind::SmplH, Gender::Male));
    assert_eq!((body.num_vertices(), body.num_joints(), body.num_betas), (NV, NJ, NB));
    assert_eq!(body.faces.len(), NF);
    assert_eq!(body.parents[1..], PARENTS[1..].iter().map(|&p| p as i32).collect::<Vec<_>>()[..]);
    assert_eq!(body.posedirs.len(), NV * 3 * NP, "the pose correctives are kept");
    assert_eq!(body.pose_dim(), 156);

    // Forward pass against the naive SMPL on the raw arrays, for random poses with finger
    // rotations; and the pose correctives matter (several mm) so they are really compared.
    let mut no_pd = m.arrays.clone();
    no_pd.remove("posedirs");
    for seed in 0..2 {
        let p = random_params(seed);
        let posed = body.forward(&p).unwrap();
        let (nv, nj) = naive::naive_smpl(&m.arrays, &p.pose, &p.betas, p.trans);
        let dv = posed.vertices.iter().zip(&nv).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
        let dj = posed.joints.iter().zip(&nj).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
        assert!(dv < 1e-6 && dj < 1e-6, "seed {seed}: vertices {dv} m, joints {dj} m");
        let (flat, _) = naive::naive_smpl(&no_pd, &p.pose, &p.betas, p.trans);
        let corr = nv.iter().zip(&flat).map(|(a, b)| dist(a, b)).fold(0.0, f64::max);
        assert!(corr > 5e-3, "pose correctives move vertices by only {corr} m");
        // The finger joints hang off the wrists: zeroing the wrist and finger rotations moves
        // the finger joints, not the arm's joints.
        let mut q = p.clone();
        for x in &mut q.pose[3 * 20..] {
            *x = 0.0;
        }
        let (_, nj0) = naive::naive_smpl(&m.arrays, &q.pose, &q.betas, q.trans);
        let posed0 = body.forward(&q).unwrap();
        for (j, (a, b)) in posed0.joints.iter().zip(&nj0).enumerate() {
            assert!(dist(a, b) < 1e-6, "joint {j}");
        }
        let finger_moved =
            (23..NJ).map(|j| dist(&posed.joints[j], &posed0.joints[j])).fold(0.0, f64::max);
        assert!(finger_moved > 1e-3, "finger joints do not depend on the hand pose");
        assert!(dist(&posed.joints[19], &posed0.joints[19]) < 1e-12, "elbow moved with the hand");
    }

    // Exact Jacobians against central differences: hand-skinned and other vertices, columns of
    // body joints, wrists, fingers of both hands, betas and translation.
    let p = random_params(7);
    let ids: Vec<u32> = (0..NV as u32).step_by(173).chain([0, 10, 20, 30, 6880]).collect();
    let (_, jv, jj) = body.forward_jacobian(&p, &ids).unwrap();
    let ncol = 3 * NJ + NB + 3;
    assert_eq!(jv.ncols(), ncol);
    let joints_checked = [0usize, 1, 16, 18, 20, 21, 22, 24, 34, 36, 37, 45, 51];
    let mut cols: Vec<usize> = joints_checked.iter().flat_map(|&j| 3 * j..3 * j + 3).collect();
    cols.extend(3 * NJ..ncol);
    let h = 1e-6;
    let mut fv = DMatrix::zeros(jv.nrows(), cols.len());
    let mut fj = DMatrix::zeros(jj.nrows(), cols.len());
    for (k, &col) in cols.iter().enumerate() {
        let at = |d: f64| {
            let mut q = p.clone();
            if col < 3 * NJ {
                q.pose[col] += d;
            } else if col < 3 * NJ + NB {
                q.betas[col - 3 * NJ] += d;
            } else {
                q.trans[col - 3 * NJ - NB] += d;
            }
            body.forward(&q).unwrap()
        };
        let (a, b) = (at(h), at(-h));
        for (i, &v) in ids.iter().enumerate() {
            for c in 0..3 {
                fv[(3 * i + c, k)] =
                    (a.vertices[v as usize][c] - b.vertices[v as usize][c]) / (2.0 * h);
            }
        }
        for j in 0..NJ {
            for c in 0..3 {
                fj[(3 * j + c, k)] = (a.joints[j][c] - b.joints[j][c]) / (2.0 * h);
            }
        }
    }
    for (k, &col) in cols.iter().enumerate() {
        for (an, fd, what) in [(&jv, &fv, "vertex"), (&jj, &fj, "joint")] {
            let e = (an.column(col) - fd.column(k)).abs().max();
            let s = fd.column(k).abs().max();
            assert!(e <= 1e-5 * s.max(1e-3), "{what} Jacobian column {col}: err {e}, scale {s}");
        }
    }
    // Finger columns are non-trivial for some checked vertex (the hand-skinned ones).
    let c45 = cols.iter().position(|&c| c == 3 * 45).unwrap();
    assert!(fv.column(c45).abs().max() > 1e-4);
}
