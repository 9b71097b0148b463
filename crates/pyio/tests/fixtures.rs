//! Reads the committed Python-written fixtures (see `tests/fixtures/make_fixtures.py`) and checks
//! every value bit for bit against the generating formulas, recomputed here.

use behave_pyio::{ArrayData, DType, NdArray, SparseFormat, Value, npy, npz, pickle};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

/// The generator's `f(n) = arange(n) * 0.1 - 0.25`.
fn f(n: usize) -> Vec<f64> {
    (0..n).map(|i| i as f64 * 0.1 - 0.25).collect()
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn arr<'a>(d: &'a Value, key: &str) -> &'a NdArray {
    match d.get(key) {
        Some(Value::Array(a)) => a,
        other => panic!("`{key}`: expected an array, got {other:?}"),
    }
}

fn assert_f64(a: &NdArray, shape: &[usize], expected: &[f64]) {
    assert_eq!(a.shape, shape);
    assert_eq!(a.dtype(), DType::F64);
    assert_eq!(bits(a.as_f64().unwrap()), bits(expected));
}

/// C-order values of `f(n).reshape(shape)` after numpy slicing is applied by `pick`.
fn check_arrays(d: &Value) {
    assert_f64(arr(d, "f8"), &[2, 3], &f(6));
    // Fortran-order sources come back in C order with the same logical values.
    assert_f64(arr(d, "f8_fortran"), &[3, 4], &f(12));
    assert_f64(arr(d, "f8_3d_fortran"), &[2, 3, 4], &f(24));
    let f4 = arr(d, "f4");
    assert_eq!(f4.shape, vec![4]);
    let want: Vec<u32> = f(4).iter().map(|&x| (x as f32).to_bits()).collect();
    assert_eq!(f4.as_f32().unwrap().iter().map(|x| x.to_bits()).collect::<Vec<_>>(), want);
    let special = [f64::NAN, -0.0, f64::INFINITY, f64::NEG_INFINITY, 1e-300, 5e-324];
    assert_f64(arr(d, "f8_special"), &[6], &special);
    assert_f64(arr(d, "f8_be"), &[3, 2], &f(6));
    let ibe = arr(d, "i4_be_fortran");
    assert_eq!((ibe.shape.as_slice(), &ibe.data), (&[2, 3][..], &ArrayData::I32((0..6).collect())));
    let ints: [(&str, ArrayData, Vec<usize>); 9] = [
        ("i8", ArrayData::I64(vec![-3, 1 << 40, -(1 << 62), 7]), vec![2, 2]),
        ("i4", ArrayData::I32(vec![-1, i32::MAX, i32::MIN]), vec![3]),
        ("i2", ArrayData::I16(vec![-32768, 32767, 5]), vec![3]),
        ("i1", ArrayData::I8(vec![-128, 127, 0]), vec![3]),
        ("u8", ArrayData::U64(vec![0, u64::MAX, 12345]), vec![3]),
        ("u4", ArrayData::U32(vec![4294967295, 0, 7]), vec![3]),
        ("u2", ArrayData::U16(vec![65535, 1]), vec![2]),
        ("u1", ArrayData::U8(vec![255, 0, 17]), vec![3]),
        ("b1", ArrayData::Bool(vec![true, false, true]), vec![3]),
    ];
    for (k, data, shape) in ints {
        let a = arr(d, k);
        assert_eq!(a.data, data, "{k}");
        assert_eq!(a.shape, shape, "{k}");
    }
    assert_f64(arr(d, "scalar0d"), &[], &[2.5]);
    assert_f64(arr(d, "empty"), &[0, 3], &[]);
    let g = f(12);
    assert_f64(arr(d, "noncontig"), &[3, 2], &[g[0], g[2], g[4], g[6], g[8], g[10]]);
    let obj = arr(d, "obj");
    assert_eq!(obj.shape, vec![3]);
    assert_eq!(obj.as_objects().unwrap(), &[Value::Int(1), Value::Str("a".into()), Value::None]);
    assert_eq!(d.get("np_f64"), Some(&Value::Float(1.25)));
    assert_eq!(d.get("np_f32"), Some(&Value::Float(-0.5)));
    assert_eq!(d.get("np_i64"), Some(&Value::Int(-7)));
    assert_eq!(d.get("np_u32"), Some(&Value::Int(4_000_000_000)));
    assert_eq!(d.get("np_bool"), Some(&Value::Bool(true)));
    assert_eq!(d.get("int"), Some(&Value::Int(5)));
    let mut big = vec![0u8; 9];
    big[8] = 0x40; // 2**70 little endian
    assert_eq!(d.get("bigint"), Some(&Value::BigInt(big)));
    assert_eq!(d.get("neg"), Some(&Value::Int(-123456789012)));
    assert_eq!(d.get("float").and_then(Value::as_f64).map(f64::to_bits), Some(0.1f64.to_bits()));
    assert_eq!(d.get("str").and_then(Value::as_str), Some("h\u{e9}llo"));
    assert_eq!(d.get("bytes").and_then(Value::as_bytes), Some(&b"\x00\xffab"[..]));
    assert_eq!(
        d.get("list"),
        Some(&Value::List(vec![Value::Int(1), Value::Float(2.0), Value::Str("x".into())]))
    );
    assert_eq!(
        d.get("tuple"),
        Some(&Value::Tuple(vec![Value::Int(1), Value::Tuple(vec![Value::Int(2), Value::Int(3)])]))
    );
    assert_eq!(d.get("none"), Some(&Value::None));
    assert_eq!(d.get("true"), Some(&Value::Bool(true)));
    assert_eq!(d.get("set"), Some(&Value::Set(vec![Value::Int(3)])));
    assert_eq!(d.get("frozenset"), Some(&Value::Set(vec![Value::Int(4)])));
    assert_eq!(d.get("odict").map(Value::keys), Some(vec!["b", "a"]));
    assert_eq!(d.get("odict").and_then(|o| o.get("a")), Some(&Value::Int(2)));
    assert_eq!(d.get("bytearray").and_then(Value::as_bytes), Some(&b"xy"[..]));
    assert_f64(arr(d, "shared_a"), &[3], &f(3));
    assert_f64(arr(d, "shared_b"), &[3], &f(3));
}

const ARRAY_FIXTURES: [&str; 6] = [
    "arrays_np1_p2.pkl",
    "arrays_np1_p5.pkl",
    "arrays_np2_p0.pkl",
    "arrays_np2_p2.pkl",
    "arrays_np2_p4.pkl",
    "arrays_np2_p5.pkl",
];

#[test]
fn numpy_arrays_and_python_values_in_every_protocol() {
    for name in ARRAY_FIXTURES {
        let d = pickle::load_file(fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_arrays(&d);
    }
}

#[test]
fn smpl_like_files_with_chumpy_and_scipy() {
    for name in [
        "smpl_like_np1_p2.pkl",
        "smpl_like_np2_p0.pkl",
        "smpl_like_np2_p1.pkl",
        "smpl_like_np2_p2.pkl",
    ] {
        let d = pickle::load_file(fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_f64(arr(&d, "v_template"), &[2, 3], &f(6));
        // chumpy Ch -> its `x` array.
        assert_f64(arr(&d, "shapedirs"), &[2, 3, 2], &f(12));
        // Other chumpy classes stay generic objects with their state.
        let Some(Value::Object { class, state }) = d.get("select") else { panic!("select") };
        assert_eq!(class, "chumpy.reordering.Select");
        assert_f64(arr(state, "a"), &[2, 3, 2], &f(12));
        assert_eq!(arr(state, "idxs").to_i64().unwrap(), vec![0, 2]);
        let dense = [0.0, 1.5, 0.0, 2.0, 0.0, -3.0];
        for (key, fmt) in [("J_regressor", SparseFormat::Csc), ("csr", SparseFormat::Csr)] {
            let Some(Value::Sparse(m)) = d.get(key) else { panic!("{name}: {key}") };
            assert_eq!((m.nrows, m.ncols, m.source, m.nnz()), (2, 3, fmt, 3));
            assert_f64(&m.to_dense().unwrap(), &[2, 3], &dense);
        }
        let Some(Value::Sparse(coo)) = d.get("coo") else { panic!("coo") };
        assert_eq!(coo.source, SparseFormat::Coo);
        // Duplicate (0, 2) entries are summed, as scipy's todense does.
        assert_f64(&coo.to_dense().unwrap(), &[2, 3], &[0.0, 0.0, 1.5, 2.0, 0.0, 0.0]);
        let kt = arr(&d, "kintree_table");
        assert_eq!(kt.to_i64().unwrap(), vec![4294967295, 0, 0, 1]);
        assert_eq!(arr(&d, "f").data, ArrayData::U32(vec![0, 1, 1]));
        assert_eq!(d.get("bs_style").and_then(Value::as_str), Some("lbs"));
    }
}

#[test]
fn python2_pickles_decode_strings_as_latin1() {
    let d = pickle::load_file(fixture("py2_p2.pkl")).unwrap();
    assert_eq!(d.get("caf\u{e9}").and_then(Value::as_str), Some("na\u{ef}ve"));
    assert_eq!(d.get("bs_style").and_then(Value::as_str), Some("caf\u{e9}"));
    assert_f64(arr(&d, "arr"), &[2, 2], &f(4));
    let d = pickle::load_file(fixture("py2_p0.pkl")).unwrap();
    assert_f64(arr(&d, "arr"), &[3], &f(3));
    assert_eq!(d.get("name").and_then(Value::as_str), Some("caf\u{e9}"));
}

fn check_plain_npz(m: &std::collections::BTreeMap<String, NdArray>) {
    assert_eq!(m.keys().collect::<Vec<_>>(), ["a", "b", "c"]);
    assert_f64(&m["a"], &[2, 3], &f(6));
    assert_eq!(m["b"].data, ArrayData::U32(vec![1, 2, 3]));
    // '>i8' Fortran-order (3, 2) arange.
    assert_eq!(
        (m["c"].shape.as_slice(), &m["c"].data),
        (&[3, 2][..], &ArrayData::I64((0..6).collect()))
    );
}

#[test]
fn npz_plain_compressed_and_official_contact_layout() {
    check_plain_npz(&npz::read(fixture("plain.npz")).unwrap());
    check_plain_npz(&npz::read(fixture("compressed.npz")).unwrap());
    let bytes = std::fs::read(fixture("compressed.npz")).unwrap();
    check_plain_npz(&npz::read_bytes(&bytes).unwrap());

    let c = npz::read(fixture("contact_official.npz")).unwrap();
    let arr0 = &c["arr_0"];
    assert_eq!(arr0.shape, Vec::<usize>::new());
    let dict = arr0.item().expect("0-d object array");
    assert_f64(arr(dict, "object_points"), &[2, 3], &f(6));
    assert_eq!(arr(dict, "contact_label").data, ArrayData::Bool(vec![true, false]));
    let plus1: Vec<f64> = f(6).iter().map(|x| x + 1.0).collect();
    assert_f64(arr(dict, "contact_vertices"), &[2, 3], &plus1);

    let a = npy::read(fixture("be_fortran_f4.npy")).unwrap();
    assert_eq!(a.shape, vec![2, 3]);
    let want: Vec<f32> = f(6).iter().map(|&x| x as f32).collect();
    assert_eq!(a.as_f32().unwrap(), want.as_slice());
}

#[test]
fn lazy_npz_reader_and_errors_name_file_and_key() {
    let mut r = npz::NpzReader::open(fixture("plain.npz")).unwrap();
    assert_eq!(r.keys(), ["a", "b", "c"]);
    assert!(r.contains("b") && !r.contains("zz"));
    assert_eq!(r.read("b").unwrap().data, ArrayData::U32(vec![1, 2, 3]));
    let e = r.read("zz").unwrap_err().to_string();
    assert!(e.contains("plain.npz") && e.contains("`zz`"), "{e}");
    let e = npz::read(fixture("nope.npz")).unwrap_err().to_string();
    assert!(e.contains("nope.npz"), "{e}");
    // A truncated archive is an error naming the file.
    let bytes = std::fs::read(fixture("compressed.npz")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = npz::read(&cut).unwrap_err().to_string();
    assert!(e.contains("cut.npz"), "{e}");
}
