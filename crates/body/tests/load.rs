//! Loaders against synthetic SMPL-format files written here (npz plain / compressed, and a
//! hand-assembled protocol-2 pickle with numpy arrays, a scipy csc matrix and chumpy objects):
//! every array must come back bit for bit; broken files must give errors naming file and key.

use behave_body::{BodyKind, Gender, load};
use behave_pyio::{NdArray, Value};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

const NV: usize = 30;
const NJ: usize = 24;
const K: usize = 10;
const NP: usize = 9 * (NJ - 1);
const PARENTS: [i32; 24] =
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21];

/// A tiny random model in SMPL's array layout.
struct Tiny {
    v: Vec<f64>,
    s: Vec<f64>,
    p: Vec<f64>,
    jr: Vec<f64>,
    w: Vec<f64>,
    f: Vec<u32>,
}

fn tiny(seed: u64) -> Tiny {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let v = (0..NV * 3).map(|_| r.random_range(-1.0..1.0)).collect();
    let s = (0..NV * 3 * K).map(|_| r.random_range(-0.1..0.1)).collect();
    let p = (0..NV * 3 * NP).map(|_| r.random_range(-0.01..0.01)).collect();
    let mut jr = vec![0.0; NJ * NV];
    for j in 0..NJ {
        let a = r.random_range(0..NV);
        let b = (a + 1 + r.random_range(0..NV - 1)) % NV;
        let t: f64 = r.random_range(0.1..0.9);
        jr[j * NV + a] = t;
        jr[j * NV + b] = 1.0 - t;
    }
    let mut w = vec![0.0; NV * NJ];
    for i in 0..NV {
        let a = r.random_range(0..NJ);
        let b = (a + 3) % NJ;
        let t: f64 = r.random_range(0.0..1.0);
        w[i * NJ + a] = t;
        w[i * NJ + b] = 1.0 - t;
    }
    let f = (0..40 * 3).map(|_| r.random_range(0..NV as u32)).collect();
    Tiny { v, s, p, jr, w, f }
}

fn kintree_u32() -> Vec<u32> {
    PARENTS.iter().map(|&p| p as u32).chain(0..NJ as u32).collect()
}

fn arrays(t: &Tiny) -> Vec<(&'static str, NdArray)> {
    vec![
        ("v_template", NdArray::from_f64(&[NV, 3], t.v.clone()).unwrap()),
        ("shapedirs", NdArray::from_f64(&[NV, 3, K], t.s.clone()).unwrap()),
        ("posedirs", NdArray::from_f64(&[NV, 3, NP], t.p.clone()).unwrap()),
        ("J_regressor", NdArray::from_f64(&[NJ, NV], t.jr.clone()).unwrap()),
        ("weights", NdArray::from_f64(&[NV, NJ], t.w.clone()).unwrap()),
        ("kintree_table", NdArray::from_u32(&[2, NJ], kintree_u32()).unwrap()),
        ("f", NdArray::from_u32(&[40, 3], t.f.clone()).unwrap()),
    ]
}

fn write_npz(path: &Path, items: &[(&'static str, NdArray)], compressed: bool) {
    let refs: Vec<(&str, &NdArray)> = items.iter().map(|(k, a)| (*k, a)).collect();
    behave_pyio::npz::write(path, &refs, compressed).unwrap();
}

fn check_bits(body: &behave_body::Body, t: &Tiny) {
    assert_eq!(body.num_vertices(), NV);
    assert_eq!(body.kind, BodyKind::Smpl);
    let v: Vec<f64> = body.v_template.iter().flatten().copied().collect();
    assert!(v.iter().zip(&t.v).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(body.num_betas, K);
    assert!(body.shapedirs.iter().zip(&t.s).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(body.shapedirs.len(), t.s.len());
    assert_eq!(body.posedirs.len(), t.p.len());
    assert!(body.posedirs.iter().zip(&t.p).all(|(a, b)| a.to_bits() == b.to_bits()));
    let mut jr = vec![0.0; NJ * NV];
    for (j, row) in body.j_regressor.iter().enumerate() {
        for &(i, x) in row {
            jr[j * NV + i as usize] = x;
        }
    }
    assert!(jr.iter().zip(&t.jr).all(|(a, b)| a.to_bits() == b.to_bits()));
    let mut w = vec![0.0; NV * NJ];
    for (i, row) in body.weights.iter().enumerate() {
        for &(j, x) in row {
            w[i * NJ + j as usize] = x;
        }
    }
    assert!(w.iter().zip(&t.w).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(body.parents, PARENTS.to_vec());
    let f: Vec<u32> = body.faces.iter().flatten().copied().collect();
    assert_eq!(f, t.f);
    assert_eq!(body.joint_names[18], "left_elbow");
    assert_eq!(body.part_labels.as_ref().map(|l| l.len()), Some(NV));
}

#[test]
fn npz_plain_and_compressed_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(1);
    for compressed in [false, true] {
        let path = dir.path().join(format!("SMPL_FEMALE_{compressed}.npz"));
        write_npz(&path, &arrays(&t), compressed);
        let body = load(&path).unwrap();
        check_bits(&body, &t);
        assert_eq!(body.gender, Gender::Female);
    }
}

#[test]
fn npz_float32_int64_and_minus_one_root() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(2);
    let mut items = arrays(&t);
    let v32: Vec<f32> = t.v.iter().map(|&x| x as f32).collect();
    items[0].1 = NdArray::from_f32(&[NV, 3], v32.clone()).unwrap();
    let kt: Vec<i64> = PARENTS.iter().map(|&p| p as i64).chain(0..NJ as i64).collect();
    items[5].1 = NdArray::from_i64(&[2, NJ], kt).unwrap();
    items[6].1 =
        NdArray::from_i64(&[40, 3], t.f.iter().map(|&x| x as i64).collect::<Vec<_>>()).unwrap();
    let path = dir.path().join("basicmodel_m_lbs_10_207_0_v1.1.0.npz");
    write_npz(&path, &items, true);
    let body = load(&path).unwrap();
    assert_eq!(body.gender, Gender::Male);
    let v: Vec<f64> = body.v_template.iter().flatten().copied().collect();
    assert!(v.iter().zip(&v32).all(|(a, b)| *a == *b as f64));
    assert_eq!(body.parents, PARENTS.to_vec());
}

/// Body of a protocol-2 pickle value, without the `PROTO` header and the `STOP`.
fn inner(v: &Value) -> Vec<u8> {
    let b = behave_pyio::pickle::dumps(v).unwrap();
    b[2..b.len() - 1].to_vec()
}

fn unicode(s: &str) -> Vec<u8> {
    let mut o = vec![b'X'];
    o.extend((s.len() as u32).to_le_bytes());
    o.extend(s.as_bytes());
    o
}

/// `copy_reg._reconstructor(module.class, object, None)` followed by `BUILD` with a state dict.
fn reconstructed(module: &str, class: &str, state: &[(&str, Vec<u8>)]) -> Vec<u8> {
    let mut o = b"ccopy_reg\n_reconstructor\n(".to_vec();
    o.extend(format!("c{module}\n{class}\n").as_bytes());
    o.extend(b"c__builtin__\nobject\nNtR}(");
    for (k, v) in state {
        o.extend(unicode(k));
        o.extend(v);
    }
    o.extend(b"ub");
    o
}

fn arr(a: &NdArray) -> Vec<u8> {
    inner(&Value::Array(a.clone()))
}

/// A SMPL-style pickle: chumpy `shapedirs` and `posedirs`, csc `J_regressor`, int64 `f`,
/// py2 byte-string keys, `pose_training_info` naming the gender.
fn smpl_pickle(t: &Tiny, drop: Option<&str>) -> Vec<u8> {
    let items = arrays(t);
    let get = |k: &str| items.iter().find(|x| x.0 == k).unwrap().1.clone();
    // CSC of the dense regressor.
    let (mut data, mut indices, mut indptr) = (Vec::new(), Vec::new(), vec![0i32]);
    for c in 0..NV {
        for r in 0..NJ {
            let x = t.jr[r * NV + c];
            if x != 0.0 {
                data.push(x);
                indices.push(r as i32);
            }
        }
        indptr.push(data.len() as i32);
    }
    let n = data.len();
    let csc = reconstructed(
        "scipy.sparse.csc",
        "csc_matrix",
        &[
            ("_shape", b"K\x18K\x1e\x86".to_vec()),
            ("data", arr(&NdArray::from_f64(&[n], data).unwrap())),
            ("indices", arr(&NdArray::from_i32(&[n], indices).unwrap())),
            ("indptr", arr(&NdArray::from_i32(&[NV + 1], indptr).unwrap())),
            ("format", unicode("csc")),
            ("maxprint", b"K\x32".to_vec()),
        ],
    );
    let chumpy =
        |a: &NdArray| reconstructed("chumpy.ch", "Ch", &[("x", arr(a)), ("_itr", b"N".to_vec())]);
    let f64s: Vec<i64> = t.f.iter().map(|&x| x as i64).collect();
    let mut entries: Vec<(&str, Vec<u8>)> = vec![
        ("v_template", arr(&get("v_template"))),
        ("shapedirs", chumpy(&get("shapedirs"))),
        ("posedirs", chumpy(&get("posedirs"))),
        ("J_regressor", csc),
        ("weights", arr(&get("weights"))),
        (
            "kintree_table",
            arr(&NdArray::from_i64(
                &[2, NJ],
                kintree_u32().iter().map(|&x| x as i64).collect::<Vec<_>>(),
            )
            .unwrap()),
        ),
        ("f", arr(&NdArray::from_i64(&[40, 3], f64s).unwrap())),
        ("bs_style", b"U\x03lbs".to_vec()),
        ("pose_training_info", b"}(U\x06genderU\x06femaleu".to_vec()),
    ];
    entries.retain(|e| Some(e.0) != drop);
    let mut o = vec![0x80, 2, b'}', b'('];
    for (k, v) in entries {
        // py2 `str` keys: SHORT_BINSTRING.
        o.push(b'U');
        o.push(k.len() as u8);
        o.extend(k.as_bytes());
        o.extend(v);
    }
    o.extend(b"u.");
    o
}

#[test]
fn pickle_with_chumpy_and_csc_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(3);
    let path = dir.path().join("model.pkl");
    std::fs::write(&path, smpl_pickle(&t, None)).unwrap();
    let body = load(&path).unwrap();
    check_bits(&body, &t);
    assert_eq!(body.gender, Gender::Female, "gender from pose_training_info");
}

#[test]
fn missing_keys_name_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(4);
    for key in ["v_template", "shapedirs", "J_regressor", "weights", "kintree_table", "f"] {
        let path = dir.path().join(format!("no_{key}.pkl"));
        std::fs::write(&path, smpl_pickle(&t, Some(key))).unwrap();
        let e = load(&path).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(&format!("no_{key}.pkl")), "{e}");
        let items: Vec<_> = arrays(&t).into_iter().filter(|x| x.0 != key).collect();
        let path = dir.path().join(format!("no_{key}.npz"));
        write_npz(&path, &items, false);
        let e = load(&path).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains("missing"), "{e}");
    }
}

#[test]
fn wrong_shapes_are_errors_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(5);
    let cases: Vec<(&str, NdArray)> = vec![
        ("v_template", NdArray::from_f64(&[NV, 2], vec![0.0; NV * 2]).unwrap()),
        ("shapedirs", NdArray::from_f64(&[NV - 1, 3, K], vec![0.0; (NV - 1) * 3 * K]).unwrap()),
        ("posedirs", NdArray::from_f64(&[NV, 3, 10], vec![0.0; NV * 30]).unwrap()),
        ("J_regressor", NdArray::from_f64(&[NJ, NV + 1], vec![0.0; NJ * (NV + 1)]).unwrap()),
        ("weights", NdArray::from_f64(&[NV, NJ - 1], vec![0.0; NV * (NJ - 1)]).unwrap()),
        ("kintree_table", NdArray::from_i64(&[2, 23], vec![0; 46]).unwrap()),
        ("f", NdArray::from_u32(&[2, 3], vec![0, 1, 99, 0, 1, 2]).unwrap()),
        ("kintree_table", NdArray::from_i64(&[2, NJ], vec![5; 48]).unwrap()),
    ];
    for (i, (key, bad)) in cases.into_iter().enumerate() {
        let mut items = arrays(&t);
        items.iter_mut().find(|x| x.0 == key).unwrap().1 = bad;
        let path = dir.path().join(format!("bad{i}.npz"));
        write_npz(&path, &items, false);
        let e = load(&path).unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(&format!("bad{i}.npz")), "{e}");
    }
    // Weights that do not sum to 1.
    let mut items = arrays(&t);
    let mut w = t.w.clone();
    w[0] += 0.5;
    items[4].1 = NdArray::from_f64(&[NV, NJ], w).unwrap();
    let path = dir.path().join("badw.npz");
    write_npz(&path, &items, false);
    let e = load(&path).unwrap_err().to_string();
    assert!(e.contains("weights") && e.contains("badw.npz"), "{e}");
}

#[test]
fn corrupt_and_truncated_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let t = tiny(6);
    let pkl = smpl_pickle(&t, None);
    let npz = behave_pyio::npz::to_bytes(
        &arrays(&t).iter().map(|(k, a)| (*k, a)).collect::<Vec<_>>(),
        true,
    )
    .unwrap();
    for (ext, bytes) in [("pkl", &pkl), ("npz", &npz)] {
        for cut in [0, 1, 7, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
            let path = dir.path().join(format!("cut{cut}.{ext}"));
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let e = load(&path).unwrap_err().to_string();
            assert!(e.contains(&format!("cut{cut}.{ext}")), "{e}");
        }
        let mut garbled = bytes.clone();
        for b in garbled.iter_mut().skip(40).step_by(97) {
            *b ^= 0x5a;
        }
        let path = dir.path().join(format!("garbled.{ext}"));
        std::fs::write(&path, &garbled).unwrap();
        // Must not panic; a garbled zip fails its CRC / structure checks.
        let res = load(&path);
        if ext == "npz" {
            assert!(res.is_err());
        }
    }
    let e = load(dir.path().join("nothing.npz")).unwrap_err().to_string();
    assert!(e.contains("nothing.npz"));
    let e = load(dir.path().join("model.obj")).unwrap_err().to_string();
    assert!(e.contains("extension"));
    // A pickle that is not a dict.
    let path = dir.path().join("list.pkl");
    std::fs::write(&path, behave_pyio::pickle::dumps(&Value::List(vec![])).unwrap()).unwrap();
    assert!(load(&path).unwrap_err().to_string().contains("dict"));
}

#[test]
fn smplh_and_smplx_kinds_and_beta_selection() {
    let dir = tempfile::tempdir().unwrap();
    let mut r = ChaCha8Rng::seed_from_u64(9);
    for (nj, total, want_k, kind) in [
        (52usize, 16usize, 16usize, BodyKind::SmplH),
        (55, 400, 10, BodyKind::SmplX),
        (55, 20, 10, BodyKind::SmplX),
    ] {
        let nv = 12;
        let np = 9 * (nj - 1);
        let s: Vec<f64> = (0..nv * 3 * total).map(|_| r.random_range(-0.1..0.1)).collect();
        let mut parents: Vec<i64> = vec![4294967295];
        parents.extend((1..nj as i64).map(|j| j - 1));
        let kt: Vec<i64> = parents.into_iter().chain(0..nj as i64).collect();
        let mut w = vec![0.0; nv * nj];
        for i in 0..nv {
            w[i * nj + i % nj] = 1.0;
        }
        let mut jr = vec![0.0; nj * nv];
        for j in 0..nj {
            jr[j * nv + j % nv] = 1.0;
        }
        let items: Vec<(&'static str, NdArray)> = vec![
            ("v_template", NdArray::from_f64(&[nv, 3], vec![0.5; nv * 3]).unwrap()),
            ("shapedirs", NdArray::from_f64(&[nv, 3, total], s.clone()).unwrap()),
            ("posedirs", NdArray::from_f64(&[nv, 3, np], vec![0.0; nv * 3 * np]).unwrap()),
            ("J_regressor", NdArray::from_f64(&[nj, nv], jr).unwrap()),
            ("weights", NdArray::from_f64(&[nv, nj], w).unwrap()),
            ("kintree_table", NdArray::from_i64(&[2, nj], kt).unwrap()),
            ("f", NdArray::from_u32(&[1, 3], vec![0, 1, 2]).unwrap()),
        ];
        let path = dir.path().join(format!("neutral_{nj}_{total}.npz"));
        write_npz(&path, &items, true);
        let body = load(&path).unwrap();
        assert_eq!(body.kind, kind);
        assert_eq!(body.gender, Gender::Neutral);
        assert_eq!(body.num_betas, want_k);
        assert!(body.posedirs.is_empty(), "all-zero posedirs are dropped");
        for v in 0..nv {
            for c in 0..3 {
                for b in 0..want_k {
                    assert_eq!(
                        body.shapedirs[(v * 3 + c) * want_k + b],
                        s[(v * 3 + c) * total + b]
                    );
                }
            }
        }
        if kind == BodyKind::SmplX {
            let opts = behave_body::LoadOptions { num_betas: Some(4), num_expressions: 3 };
            let b = behave_body::load_with(&path, &opts).unwrap();
            assert_eq!(b.num_betas, 7);
            let off = if total > 300 { 300 } else { total / 2 };
            assert_eq!(b.shapedirs[5], s[off + 1]);
            assert_eq!(b.shapedirs[3], s[3]);
        }
        let joints = body.forward(&behave_body::BodyParams::zeros(&body)).unwrap().joints;
        assert_eq!(joints.len(), nj);
    }
}

#[test]
fn resolve_open_names_and_paths() {
    assert_eq!(behave_body::resolve("open").unwrap().gender, Gender::Neutral);
    assert_eq!(behave_body::resolve("open-male").unwrap().gender, Gender::Male);
    let f = behave_body::resolve("open-female").unwrap();
    assert_eq!((f.gender, f.kind), (Gender::Female, BodyKind::Open));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("SMPL_NEUTRAL.npz");
    write_npz(&path, &arrays(&tiny(7)), true);
    let b = behave_body::resolve(path.to_str().unwrap()).unwrap();
    assert_eq!((b.kind, b.gender), (BodyKind::Smpl, Gender::Neutral));
    assert!(behave_body::resolve("open-robot").is_err());
}
