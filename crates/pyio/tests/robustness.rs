//! Hostile input: truncations, byte flips, forbidden globals, malformed opcodes, reference
//! bombs and deep nesting must all give errors (never a panic, a hang or a huge allocation).

use behave_pyio::{Error, NdArray, Value, npy, npz, pickle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

fn fixture_bytes(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name);
    std::fs::read(p).unwrap()
}

const PICKLES: [&str; 12] = [
    "arrays_np1_p2.pkl",
    "arrays_np1_p5.pkl",
    "arrays_np2_p0.pkl",
    "arrays_np2_p2.pkl",
    "arrays_np2_p4.pkl",
    "arrays_np2_p5.pkl",
    "smpl_like_np2_p0.pkl",
    "smpl_like_np2_p1.pkl",
    "smpl_like_np2_p2.pkl",
    "py2_p0.pkl",
    "py2_p2.pkl",
    "rust_general.pkl",
];

#[test]
fn every_truncation_of_a_pickle_is_an_error() {
    for name in PICKLES {
        let b = fixture_bytes(name);
        assert!(pickle::load(&b).is_ok(), "{name}");
        for cut in 0..b.len() {
            assert!(pickle::load(&b[..cut]).is_err(), "{name} cut at {cut} parsed");
        }
    }
}

#[test]
fn random_byte_flips_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut errors = 0usize;
    let mut total = 0usize;
    for name in PICKLES {
        let b = fixture_bytes(name);
        for _ in 0..400 {
            let mut m = b.clone();
            for _ in 0..rng.random_range(1..4) {
                let i = rng.random_range(0..m.len());
                m[i] = if rng.random_bool(0.5) {
                    rng.random()
                } else {
                    m[i] ^ (1 << rng.random_range(0..8))
                };
            }
            total += 1;
            errors += pickle::load(&m).is_err() as usize;
        }
    }
    // Many flips land in payload bytes and still parse; a good share must be caught.
    assert!(errors > total / 10, "{errors} of {total} corrupted pickles rejected");
}

#[test]
fn corrupt_npz_and_npy_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for name in ["plain.npz", "compressed.npz", "contact_official.npz", "rust_contact.npz"] {
        let b = fixture_bytes(name);
        for cut in (0..b.len()).step_by(7) {
            assert!(npz::read_bytes(&b[..cut]).is_err(), "{name} cut at {cut}");
        }
        for _ in 0..300 {
            let mut m = b.clone();
            let i = rng.random_range(0..m.len());
            m[i] ^= 1 << rng.random_range(0..8);
            let _ = npz::read_bytes(&m);
        }
    }
    let b = fixture_bytes("be_fortran_f4.npy");
    for _ in 0..500 {
        let mut m = b.clone();
        let i = rng.random_range(0..m.len());
        m[i] = rng.random();
        let _ = npy::from_bytes(&m);
    }
}

fn err(bytes: &[u8]) -> String {
    match pickle::load(bytes) {
        Ok(v) => panic!("parsed: {v:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn forbidden_globals_are_named() {
    let e = pickle::load(b"cos\nsystem\n(S'echo hi'\ntR.").unwrap_err();
    assert!(
        matches!(&e, Error::UnsupportedGlobal { module, name, .. } if module == "os" && name == "system")
    );
    assert!(e.to_string().contains("`os.system`"), "{e}");
    // Protocol 4 STACK_GLOBAL spelling.
    let e = err(b"\x80\x04\x8c\x08builtins\x8c\x04eval\x93.");
    assert!(e.contains("`builtins.eval`"), "{e}");
    assert!(err(b"\x80\x02cnumpy\nload\n.").contains("`numpy.load`"));
    assert!(err(b"\x80\x02csubprocess\nPopen\n.").contains("subprocess.Popen"));
    // An allow-listed class cannot be called with arbitrary arguments.
    assert!(err(b"\x80\x02cchumpy.ch\nCh\n)R.").contains("chumpy.ch.Ch"));
}

#[test]
fn malformed_opcode_streams_error() {
    let cases: [(&[u8], &str); 14] = [
        (b"", "truncated"),
        (b"\x80\x02", "truncated"),
        (b"\x80\x06N.", "protocol 6"),
        (b"\x80\x02.", "underflow"),
        (b"\x80\x02t.", "MARK"),
        (b"\x80\x02h\x05.", "memo key 5"),
        (b"\x80\x02\xff.", "unknown opcode 0xff"),
        (b"\x80\x05\x97.", "out-of-band"),
        (b"\x80\x05C\x01a\x98.", "out-of-band"),
        (b"\x80\x02U\x01aQ.", "persistent"),
        (b"\x80\x02\x82\x01.", "extension"),
        (b"\x80\x04\x8d\xff\xff\xff\xff\xff\xff\xff\x7f.", "truncated"),
        (b"\x80\x02X\xff\xff\xff\xff.", "truncated"),
        (b"\x80\x02K\x01K\x02a.", "non-list"),
    ];
    for (bytes, want) in cases {
        let e = err(bytes);
        assert!(e.contains(want), "{bytes:?}: `{e}` lacks `{want}`");
    }
    // Within a MARK, opcodes cannot reach below it.
    assert!(err(b"\x80\x02N(\x85.").contains("underflow"));
    // ...but POP on an empty segment pops the MARK itself, as CPython does.
    assert_eq!(pickle::load(b"\x80\x02N(0\x85.").unwrap(), Value::Tuple(vec![Value::None]));
}

#[test]
fn recursion_bombs_and_deep_nesting_error() {
    // A list that contains itself.
    assert!(err(b"\x80\x02]q\x00h\x00a.").contains("recursive"));
    // 10 references per level, 40 levels: 10^40 elements if expanded.
    let mut b = b"\x80\x02]q\x00".to_vec();
    for i in 1..40u8 {
        b.push(b'(');
        for _ in 0..10 {
            b.extend_from_slice(&[b'h', i - 1]);
        }
        b.extend_from_slice(&[b'l', b'q', i]);
    }
    b.push(b'.');
    assert!(err(&b).contains("expand"), "bomb");
    // Nesting deeper than MAX_DEPTH.
    let mut deep = b"\x80\x02".to_vec();
    deep.extend(std::iter::repeat_n(b']', 100_000));
    deep.extend(std::iter::repeat_n(b'a', 99_999));
    deep.push(b'.');
    assert!(err(&deep).contains("deeper"));
}

#[test]
fn unsupported_dtypes_and_inconsistent_arrays_are_named() {
    // A numpy array whose payload is one byte short of its (2,) f8 shape.
    let good =
        pickle::dump_arrays(&[("a", &NdArray::from_f64(&[2], vec![1.0, 2.0]).unwrap())]).unwrap();
    assert!(pickle::load(&good).is_ok());
    let text = String::from_utf8_lossy(&good).to_string();
    assert!(text.contains("numpy.core.multiarray"));
    // The same pickle with the dtype `f8` replaced by complex `c8`: named, not guessed.
    let pos = good.windows(2).position(|w| w == b"f8").unwrap();
    let mut complex = good.clone();
    complex[pos] = b'c';
    let e = err(&complex);
    assert!(e.contains("numpy dtype `c8` is not supported"), "{e}");
    // A payload one element short of the shape.
    let short =
        pickle::dump_arrays(&[("a", &NdArray::from_f64(&[1], vec![1.0]).unwrap())]).unwrap();
    let k = short.windows(4).position(|w| w == [b'(', b'K', 1, b't']).unwrap() + 2;
    let mut wrong = short.clone();
    wrong[k] = 2; // shape (2,) but 8 payload bytes
    assert!(err(&wrong).contains("payload has 8 bytes"), "{}", err(&wrong));
    // Writing a value kind pickle cannot express is an error, not a guess.
    let sparse = behave_pyio::CscMatrix::new(1, 1, vec![0, 0], vec![], vec![]).unwrap();
    assert!(pickle::dumps(&Value::Sparse(sparse)).is_err());
}
