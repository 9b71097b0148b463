//! PLY tests: write → read identity, hand-written files in every encoding, bad input gives
//! errors naming file and field, and random corruption never panics.

use std::path::Path;

use behave_geom::ply::{self, PlyFormat};
use behave_geom::{GeomError, TriMesh};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn name() -> &'static Path {
    Path::new("mesh.ply")
}

fn sample_mesh(colors: bool) -> TriMesh {
    let mut m = TriMesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, -0.0, 0.1],
            [0.333_333_34, 1e-30, -3.4e38],
            [1e-40, 123456.79, -0.5],
            [std::f32::consts::PI, -2.0, 7.25],
        ],
        vec![[0, 1, 2], [0, 2, 3], [3, 4, 0]],
    );
    if colors {
        m.colors = Some(vec![[0, 0, 0], [255, 128, 1], [10, 20, 30], [1, 2, 3], [200, 100, 50]]);
    }
    m
}

fn field_of(r: behave_geom::Result<TriMesh>) -> String {
    match r {
        Err(GeomError::Field { path, field, .. }) => {
            assert_eq!(path, name());
            field
        }
        other => panic!("expected a field error, got {other:?}"),
    }
}

#[test]
fn write_read_identity() {
    let dir = tempfile::tempdir().unwrap();
    for fmt in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
        for colors in [false, true] {
            let m = sample_mesh(colors);
            let back = ply::from_bytes(&ply::to_bytes(&m, fmt), name()).unwrap();
            assert_eq!(back, m, "{fmt:?} colors={colors}");
            // Bit-exact coordinates (PartialEq treats -0.0 == 0.0).
            for (a, b) in back.vertices.iter().flatten().zip(m.vertices.iter().flatten()) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
            let pc = TriMesh::point_cloud(m.vertices.clone(), m.colors.clone());
            let back = ply::from_bytes(&ply::to_bytes(&pc, fmt), name()).unwrap();
            assert_eq!(back, pc);
            let path = dir.path().join(format!("sub/{fmt:?}{colors}.ply"));
            ply::write(&path, &m, fmt).unwrap();
            assert_eq!(ply::read(&path).unwrap(), m);
        }
    }
    let empty = TriMesh::default();
    assert_eq!(ply::from_bytes(&ply::to_bytes(&empty, PlyFormat::Ascii), name()).unwrap(), empty);
    let header = String::from_utf8_lossy(
        &ply::to_bytes(&sample_mesh(true), PlyFormat::BinaryLittleEndian)[..260],
    )
    .to_string();
    assert!(header.contains("property list uchar int vertex_indices\nend_header\n"), "{header}");
}

#[test]
fn reads_ascii_with_extra_properties_elements_and_polygons() {
    let text = "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info x\r\n\
        element vertex 4\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\n\
        property float nx\r\nproperty uchar red\r\nproperty uchar green\r\nproperty uchar blue\r\nproperty uchar alpha\r\n\
        element face 1\r\nproperty uchar flags\r\nproperty list uchar uint vertex_index\r\n\
        element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n\
        0 0 0 1 255 0 0 9\r\n1 0 0 1 0 255 0 9\r\n1 1 0.5 1 0 0 255 9\r\n0 1 0 1 1 2 3 9\r\n\
        7 4 0 1 2 3\r\n0 1\r\n";
    let m = ply::from_bytes(text.as_bytes(), name()).unwrap();
    assert_eq!(m.vertices[2], [1.0, 1.0, 0.5]);
    assert_eq!(m.faces, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.colors.unwrap()[3], [1, 2, 3]);
}

fn push_be_f64(out: &mut Vec<u8>, x: f64) {
    out.extend_from_slice(&x.to_be_bytes());
}

#[test]
fn reads_binary_big_endian_and_float_colours() {
    let mut b = b"ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
        property double z\nproperty float red\nproperty float green\nproperty float blue\n\
        element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for (i, p) in [[0.5, 1.5, 2.5], [-1.0, 0.0, 3.0], [2.0, 2.0, 2.0]].iter().enumerate() {
        for &x in p {
            push_be_f64(&mut b, x);
        }
        for c in [1.0f32, 0.5, 0.0] {
            b.extend_from_slice(&(c * i as f32 / 2.0).to_be_bytes());
        }
    }
    b.push(3);
    for k in [2i32, 1, 0] {
        b.extend_from_slice(&k.to_be_bytes());
    }
    let m = ply::from_bytes(&b, name()).unwrap();
    assert_eq!(m.vertices, vec![[0.5, 1.5, 2.5], [-1.0, 0.0, 3.0], [2.0, 2.0, 2.0]]);
    assert_eq!(m.faces, vec![[2, 1, 0]]);
    assert_eq!(m.colors.unwrap(), vec![[0, 0, 0], [128, 64, 0], [255, 128, 0]]);
}

#[test]
fn bad_input_names_the_field() {
    let good = String::from_utf8(ply::to_bytes(&sample_mesh(false), PlyFormat::Ascii)).unwrap();
    let cases: Vec<(String, &str)> = vec![
        (good.replace("ply\n", "plx\n"), "header line 1"),
        (good.replace("format ascii 1.0\n", ""), "header"),
        (good.replace("ascii", "utf8"), "header line 2"),
        (good.replace("property float y", "property quad y"), "header line 6"),
        (good.replace("end_header\n", ""), "header line 10"),
        (good.replace("end_header\n", "").lines().take(9).collect::<Vec<_>>().join("\n"), "header"),
        (good.replace("element vertex 5", "element vertex 6"), "element vertex 5"),
        (
            good.replace("element vertex 5", "element vertex 4"),
            "element face 0 property vertex_indices",
        ),
        (good.replace("-2 7.25", "-2"), "element vertex 4 property z"),
        (good.replace("-2 7.25", "-2 7.25 1"), "element vertex 4"),
        (good.replace("element face 3", "element face 2"), "data"),
        (good.replace("element face 3", "element face 4"), "element face 3"),
        (good.replace("3 3 4 0", "3 3 5 0"), "element face"),
        (good.replace("3 3 4 0", "3 3 -1 0"), "element face 2 property vertex_indices"),
        (good.replace("3 3 4 0", "2 3 4"), "element face 2 property vertex_indices"),
        (good.replace("3 3 4 0", "4 3 4 0"), "element face 2 property vertex_indices"),
        (good.replace("property float x\n", ""), "element vertex property x"),
        (good.replace("-2 7.25", "nan 7.25"), "vertex 4"),
        (good.replace("-2 7.25", "x 7.25"), "element vertex 4 property y"),
        (
            good.replace("property list uchar int vertex_indices", "property list uchar int idx"),
            "element face property vertex_indices",
        ),
        (good.replace("element vertex 5", "element vertex many"), "header line 4"),
        ("".to_string(), "header"),
    ];
    for (text, field) in cases {
        assert_eq!(field_of(ply::from_bytes(text.as_bytes(), name())), field, "{text}");
    }
    // The file name is part of the message.
    let e = ply::from_bytes(b"ply\n", Path::new("/data/k1.mocap.ply")).unwrap_err().to_string();
    assert!(e.contains("/data/k1.mocap.ply"), "{e}");
    let e = ply::read(Path::new("/nonexistent/x.ply")).unwrap_err();
    assert!(matches!(e, GeomError::Io { .. }) && e.to_string().contains("/nonexistent/x.ply"));
    // NaN coordinates are refused when writing, too.
    let mut m = sample_mesh(false);
    m.vertices[1][2] = f32::NAN;
    let dir = tempfile::tempdir().unwrap();
    assert!(ply::write(&dir.path().join("a.ply"), &m, PlyFormat::Ascii).is_err());
    assert!(!dir.path().join("a.ply").exists());
}

#[test]
fn truncated_binary_is_an_error_at_every_length() {
    let bytes = ply::to_bytes(&sample_mesh(true), PlyFormat::BinaryLittleEndian);
    for len in 0..bytes.len() {
        let r = ply::from_bytes(&bytes[..len], name());
        assert!(r.is_err(), "accepted a file cut at {len} of {} bytes", bytes.len());
    }
    // Binary NaN coordinate names the vertex.
    let mut m = sample_mesh(false);
    m.vertices[2][0] = f32::NAN;
    let mut bytes = ply::to_bytes(&sample_mesh(false), PlyFormat::BinaryLittleEndian);
    let start = bytes.len() - 3 * 13 - 5 * 12;
    bytes[start + 2 * 12..start + 2 * 12 + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(field_of(ply::from_bytes(&bytes, name())), "vertex 2");
}

#[test]
fn random_corruption_never_panics() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let seeds = [
        ply::to_bytes(&sample_mesh(true), PlyFormat::BinaryLittleEndian),
        ply::to_bytes(&sample_mesh(true), PlyFormat::Ascii),
    ];
    let mut ok = 0;
    for i in 0..3000 {
        let mut b = seeds[i % 2].clone();
        match i % 3 {
            0 => {
                for _ in 0..rng.random_range(1..8) {
                    let k = rng.random_range(0..b.len());
                    b[k] = rng.random();
                }
            }
            1 => {
                let k = rng.random_range(0..b.len());
                b.truncate(k);
                b.extend((0..rng.random_range(0..64)).map(|_| rng.random::<u8>()));
            }
            _ => {
                b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n".to_vec();
                b.extend((0..rng.random_range(0..200)).map(|_| rng.random::<u8>()));
            }
        }
        if let Ok(m) = ply::from_bytes(&b, name()) {
            m.validate().unwrap();
            ok += 1;
        }
    }
    assert!(ok < 3000);
}
