//! Damaged files of every kind the readers take: pickles, npz/npy, calibration, images,
//! keypoints, PLY/OBJ, contact files and the dataset layout. Most are checked with
//! `behave info --deep` (which decodes everything and must exit non-zero on a problem) or
//! `behave body info --model F` (a model file).

use super::*;

/// Cases in this module (each test asserts its share through [`Cases::finish`]).
pub const CASE_COUNT: usize = PICKLE + NPZ + CALIB + IMAGES + OTHER;
const PICKLE: usize = 10;
const NPZ: usize = 9;
const CALIB: usize = 14;
const IMAGES: usize = 11;
const OTHER: usize = 16;

// ---- pickle opcodes (protocol 2), for hand-made payloads.
fn unicode(s: &str) -> Vec<u8> {
    let mut v = vec![b'X'];
    v.extend((s.len() as u32).to_le_bytes());
    v.extend(s.as_bytes());
    v
}
fn int(i: i32) -> Vec<u8> {
    let mut v = vec![b'J'];
    v.extend(i.to_le_bytes());
    v
}
fn long(x: i64) -> Vec<u8> {
    let mut v = vec![0x8a, 8];
    v.extend(x.to_le_bytes());
    v
}
fn float(x: f64) -> Vec<u8> {
    let mut v = vec![b'G'];
    v.extend(x.to_be_bytes());
    v
}
fn list_of(items: &[Vec<u8>]) -> Vec<u8> {
    let mut v = vec![b']', b'('];
    for i in items {
        v.extend(i);
    }
    v.push(b'e');
    v
}

/// A scipy COO matrix pickle with the given declared shape and one entry (as in the issue:
/// ~130 bytes declaring (24, 1e11)).
fn coo_pickle(rows: i64, cols: i64) -> Vec<u8> {
    let mut p = vec![0x80, 2];
    p.extend(b"cscipy.sparse.coo\ncoo_matrix\n)\x81}(");
    p.extend(unicode("_shape"));
    p.push(b'(');
    p.extend(long(rows));
    p.extend(long(cols));
    p.push(b't');
    p.extend(unicode("data"));
    p.extend(list_of(&[float(1.0)]));
    p.extend(unicode("row"));
    p.extend(list_of(&[int(0)]));
    p.extend(unicode("col"));
    p.extend(list_of(&[int(0)]));
    p.extend(b"ub.");
    p
}

#[test]
fn pickles() {
    let dir = scratch("pickles");
    let mut c = Cases::default();
    let model = |name: &str, bytes: &[u8]| {
        let p = dir.join(format!("{name}.pkl"));
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let m = model("coo_huge", &coo_pickle(24, 100_000_000_000));
    assert!(std::fs::metadata(&m).unwrap().len() < 200);
    c.check(
        "coo (24, 1e11)",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["coo_huge.pkl", "_shape"],
    );
    let m = model("coo_neg", &coo_pickle(-5, 3));
    c.check(
        "coo negative shape",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["coo_neg.pkl", "_shape"],
    );
    let good = coo_pickle(24, 30);
    let m = model("truncated", &good[..good.len() / 2]);
    c.check(
        "truncated pickle",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["truncated.pkl", "truncated"],
    );
    let m = model("os_system", b"\x80\x02cos\nsystem\nX\x02\x00\x00\x00ls\x85R.");
    c.check(
        "code-executing global",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["os_system.pkl", "os.system"],
    );
    let mut deep = vec![0x80, 2];
    deep.extend(std::iter::repeat_n(b']', 100_000));
    deep.extend(std::iter::repeat_n(b'a', 99_999));
    deep.push(b'.');
    let m = model("deep", &deep);
    c.check(
        "100,000 nested lists",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["deep.pkl", "nesting deeper"],
    );
    // 5 million empty lists in one flat list: a 10 MB file that used to take gigabytes.
    let mut many = vec![0x80, 2, b']', b'('];
    many.extend(std::iter::repeat_n(b']', 5_000_000));
    many.extend(b"e.");
    let m = model("many", &many);
    c.check(
        "5 million objects",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["many.pkl", "objects"],
    );
    let m = model("empty", b"");
    c.check("empty pickle", &dir, &["body", "info", "--model", s(&m)], Exit::Fail, &["empty.pkl"]);
    let m = model("binunicode_4g", b"\x80\x02X\xff\xff\xff\xffabc.");
    c.check(
        "BINUNICODE of 4 GiB declared",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["binunicode_4g.pkl", "truncated"],
    );
    // Shared references: one 1000-element list referenced 1000 times per level, 3 levels.
    let mut bomb = vec![0x80, 2, b']', b'('];
    bomb.extend(std::iter::repeat_n(b'N', 1000));
    bomb.extend(b"eq\x00");
    for lvl in 1..4u8 {
        bomb.extend(b"](");
        for _ in 0..1000 {
            bomb.extend([b'h', lvl - 1]);
        }
        bomb.extend([b'e', b'q', lvl]);
    }
    bomb.push(b'.');
    let m = model("refbomb", &bomb);
    c.check(
        "shared-reference bomb",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["refbomb.pkl", "shared references"],
    );
    let m = model("not_a_dict", b"\x80\x02K\x07.");
    c.check(
        "pickle of an int",
        &dir,
        &["body", "info", "--model", s(&m)],
        Exit::Fail,
        &["not_a_dict.pkl"],
    );
    c.finish(PICKLE);
}

/// A zip archive with one deflated entry `name` holding `data`; when `declared` is given, its
/// local and central headers are patched to claim that many uncompressed bytes (a zip bomb's
/// header, without making the test inflate gigabytes).
fn zip_with(name: &str, data: &[u8], declared: Option<u32>) -> Vec<u8> {
    use std::io::Write;
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let o = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    w.start_file(name, o).unwrap();
    w.write_all(data).unwrap();
    let mut z = w.finish().unwrap().into_inner();
    if let Some(n) = declared {
        let lh = z.windows(4).position(|w| w == b"PK\x03\x04").unwrap();
        z[lh + 22..lh + 26].copy_from_slice(&n.to_le_bytes());
        let cd = z.windows(4).rposition(|w| w == b"PK\x01\x02").unwrap();
        z[cd + 24..cd + 28].copy_from_slice(&n.to_le_bytes());
    }
    z
}

/// An npy header for `descr` and `shape`, padded as numpy pads it.
fn npy_header(descr: &str, shape: &str) -> Vec<u8> {
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (h.len() + 11) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut v = b"\x93NUMPY\x01\x00".to_vec();
    v.extend((h.len() as u16).to_le_bytes());
    v.extend(h.as_bytes());
    v
}

#[test]
fn npz_and_npy() {
    let dir = scratch("npz");
    let mut c = Cases::default();
    let deep = |cap: &Cap| vec!["info".to_string(), "--deep".into(), cap.r().into()];
    let run = |c: &mut Cases, name: &str, cap: &Cap, needles: &[&str]| {
        let a = deep(cap);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        c.check(name, &dir, &a, Exit::Fail, needles);
    };
    // Zip bombs: a member declaring 3 GiB (refused before inflating), and one whose header
    // claims far more than its compressed data can hold.
    let cap = Cap::new(&dir, "bomb");
    let npz = cap.seq.join("smpl_fit_all.npz");
    std::fs::write(&npz, zip_with("poses.npy", &vec![0u8; 1 << 20], Some(3 << 30))).unwrap();
    run(&mut c, "npz member declaring 3 GiB", &cap, &["smpl_fit_all.npz", "over the limit"]);
    let cap = Cap::new(&dir, "ratio");
    let z = zip_with("poses.npy", &npy_header("<f8", "(4,)"), Some(200 << 20));
    std::fs::write(cap.seq.join("smpl_fit_all.npz"), &z).unwrap();
    run(&mut c, "npz size header lies", &cap, &["smpl_fit_all.npz", "zip bomb"]);
    let cap = Cap::new(&dir, "trunc");
    truncate(&cap.seq.join("object_fit_all.npz"), 0.5);
    run(&mut c, "truncated npz", &cap, &["object_fit_all.npz"]);
    let cap = Cap::new(&dir, "garbage");
    std::fs::write(cap.seq.join("object_fit_all.npz"), zip_with("angles.npy", b"garbage", None))
        .unwrap();
    run(&mut c, "npz member not npy", &cap, &["object_fit_all.npz", "angles"]);
    // Ray tables.
    let tab = |cap: &Cap| cap.intrinsics(1, "pointcloud_table.npy");
    let cap = Cap::new(&dir, "tab_trunc");
    truncate(&tab(&cap), 0.7);
    run(&mut c, "truncated ray table", &cap, &["pointcloud_table.npy", "truncated"]);
    let cap = Cap::new(&dir, "tab_huge");
    std::fs::write(tab(&cap), npy_header("<f4", "(100000, 100000, 2)")).unwrap();
    run(&mut c, "ray table declaring 20 billion entries", &cap, &["pointcloud_table.npy", "needs"]);
    let cap = Cap::new(&dir, "tab_nan");
    let mut t = npy_header("<f4", "(60, 80, 2)");
    t.extend(std::iter::repeat_n(f32::NAN.to_le_bytes(), 60 * 80 * 2).flatten());
    std::fs::write(tab(&cap), &t).unwrap();
    run(&mut c, "NaN ray table (used to drop the camera)", &cap, &["pointcloud_table.npy", "rays"]);
    let cap = Cap::new(&dir, "tab_scaled");
    let b = std::fs::read(tab(&cap)).unwrap();
    let hl = u16::from_le_bytes([b[8], b[9]]) as usize + 10;
    let mut scaled = b[..hl].to_vec();
    for ch in b[hl..].chunks_exact(4) {
        let x = f32::from_le_bytes(ch.try_into().unwrap()) * 1000.0;
        scaled.extend(x.to_le_bytes());
    }
    std::fs::write(tab(&cap), &scaled).unwrap();
    run(
        &mut c,
        "ray table x1000 (used to drop the camera)",
        &cap,
        &["pointcloud_table.npy", "differs from calibration.json"],
    );
    let cap = Cap::new(&dir, "tab_shape");
    let mut t = npy_header("<f4", "(60, 80, 3)");
    t.extend(vec![0u8; 60 * 80 * 3 * 4]);
    std::fs::write(tab(&cap), &t).unwrap();
    run(&mut c, "ray table of shape (H, W, 3)", &cap, &["pointcloud_table.npy", "shape"]);
    c.finish(NPZ);
}

#[test]
fn calibrations() {
    let dir = scratch("calib");
    let mut c = Cases::default();
    let mut case = |name: &str,
                    file: &dyn Fn(&Cap) -> PathBuf,
                    edit: &dyn Fn(&mut serde_json::Value),
                    needles: &[&str]| {
        let cap = Cap::new(&dir, &name.replace([' ', '/', '='], "_"));
        let p = file(&cap);
        edit_json(&p, |v| edit(v));
        let mut n = vec![p.file_name().unwrap().to_str().unwrap()];
        n.extend(needles);
        c.check(name, &dir, &["info", "--deep", cap.r()], Exit::Fail, &n);
    };
    // Kinect 0: kinect 1 is the world origin, its translation is zero.
    let cfg = |c: &Cap| c.config(0);
    let cal = |c: &Cap| c.intrinsics(1, "calibration.json");
    case("translation 1e30", &cfg, &|v| v["translation"][0] = 1e30.into(), &["translation"]);
    case(
        "translation in millimetres",
        &cfg,
        &|v| {
            for i in 0..3 {
                let x = v["translation"][i].as_f64().unwrap();
                v["translation"][i] = (x * 1000.0 + 1.0).into();
            }
        },
        &["translation", "millimetres"],
    );
    case("rotation not orthonormal", &cfg, &|v| v["rotation"][0] = 2.0.into(), &["rotation"]);
    case(
        "rotation entry null",
        &cfg,
        &|v| v["rotation"][4] = serde_json::Value::Null,
        &["rotation"],
    );
    case(
        "translation missing",
        &cfg,
        &|v| {
            v.as_object_mut().unwrap().remove("translation");
        },
        &["translation", "missing"],
    );
    case(
        "distortion k1 = 1e6",
        &cal,
        &|v| v["color"]["opencv"][4] = 1e6.into(),
        &["color.opencv", "k1"],
    );
    case(
        "tangential p1 = 5",
        &cal,
        &|v| v["color"]["opencv"][6] = 5.0.into(),
        &["color.opencv", "p1"],
    );
    case(
        "k1 = -40 (not invertible)",
        &cal,
        &|v| v["color"]["opencv"][4] = (-40.0).into(),
        &["color.opencv"],
    );
    case("negative focal length", &cal, &|v| v["color"]["fx"] = (-500.0).into(), &["color.fx"]);
    case("focal length 1e9", &cal, &|v| v["color"]["fy"] = 1e9.into(), &["color.fy"]);
    case("principal point outside", &cal, &|v| v["color"]["cx"] = 5000.0.into(), &["color.cx"]);
    case("width 0", &cal, &|v| v["color"]["width"] = 0.into(), &["color.width"]);
    case(
        "opencv of 5 numbers",
        &cal,
        &|v| v["color"]["opencv"] = serde_json::json!([1, 2, 3, 4, 5]),
        &["color.opencv"],
    );
    let cap = Cap::new(&dir, "badjson");
    let p = cap.intrinsics(0, "calibration.json");
    truncate(&p, 0.5);
    c.check(
        "truncated calibration.json",
        &dir,
        &["info", "--deep", cap.r()],
        Exit::Fail,
        &["calibration.json", "not valid JSON"],
    );
    c.finish(CALIB);
}

#[test]
fn images() {
    let dir = scratch("images");
    let mut c = Cases::default();
    let mut case = |name: &str, file: &str, damage: &dyn Fn(&Path), needles: &[&str]| {
        let cap = Cap::new(&dir, &name.replace([' ', '/'], "_"));
        let p = cap.frame.join(file);
        damage(&p);
        let mut n = vec![file];
        n.extend(needles);
        c.check(name, &dir, &["info", "--deep", cap.r()], Exit::Fail, &n);
    };
    let half = |p: &Path| truncate(p, 0.5);
    case("person mask JPEG cut in half", "k0.person_mask.jpg", &half, &["truncated JPEG"]);
    case("colour JPEG cut in half", "k1.color.jpg", &half, &["truncated JPEG"]);
    case("depth PNG cut in half", "k0.depth.png", &half, &["truncated PNG"]);
    let white = |p: &Path| {
        let img = image::GrayImage::from_pixel(80, 60, image::Luma([255]));
        img.save_with_format(p, image::ImageFormat::Jpeg).unwrap();
    };
    case("all-white person mask", "k0.person_mask.jpg", &white, &["covers 100%"]);
    case("all-white object mask", "k1.obj_rend_mask.jpg", &white, &["covers 100%"]);
    let small = |p: &Path| {
        let img = image::GrayImage::from_pixel(40, 30, image::Luma([0]));
        img.save_with_format(p, image::ImageFormat::Jpeg).unwrap();
    };
    case(
        "mask of another size",
        "k0.person_mask.jpg",
        &small,
        &["40×30", "calibration.json says 80×60"],
    );
    let depth8 = |p: &Path| {
        image::GrayImage::from_pixel(80, 60, image::Luma([9]))
            .save_with_format(p, image::ImageFormat::Png)
            .unwrap();
    };
    case("8-bit depth PNG", "k1.depth.png", &depth8, &["16-bit"]);
    case(
        "garbage depth",
        "k0.depth.png",
        &|p| std::fs::write(p, b"not an image at all").unwrap(),
        &[],
    );
    case("zero-byte colour image", "k0.color.jpg", &|p| std::fs::write(p, b"").unwrap(), &[]);
    let huge = |p: &Path| {
        // A valid PNG signature and IHDR declaring 100000×100000 pixels, then IEND.
        let mut b = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend(100_000u32.to_be_bytes());
        ihdr.extend(100_000u32.to_be_bytes());
        ihdr.extend([16, 0, 0, 0, 0]);
        b.extend(13u32.to_be_bytes());
        b.extend(&ihdr);
        b.extend(crc(&ihdr).to_be_bytes());
        b.extend([0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82]);
        std::fs::write(p, b).unwrap();
    };
    case("PNG declaring 100000×100000", "k1.depth.png", &huge, &["100000×100000"]);
    let gif = |p: &Path| {
        image::RgbImage::new(80, 60).save_with_format(p, image::ImageFormat::Gif).unwrap();
    };
    case("GIF named .jpg", "k1.color.jpg", &gif, &["unsupported image format"]);
    c.finish(IMAGES);
}

/// CRC-32 of PNG chunks (type + data).
fn crc(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

#[test]
fn keypoints_meshes_contacts_layout() {
    let dir = scratch("other");
    let mut c = Cases::default();
    let deep = |c: &mut Cases, name: &str, cap: &Cap, needles: &[&str]| {
        c.check(name, &dir, &["info", "--deep", cap.r()], Exit::Fail, needles);
    };
    // OpenPose.
    let cap = Cap::new(&dir, "op_trunc");
    truncate(&cap.frame.join("k0.color.json"), 0.5);
    deep(&mut c, "truncated keypoints", &cap, &["k0.color.json", "openpose"]);
    let cap = Cap::new(&dir, "op_count");
    edit_json(&cap.frame.join("k1.color.json"), |v| {
        v["body_joints"] = serde_json::json!([1, 2, 3])
    });
    deep(&mut c, "keypoints of wrong count", &cap, &["k1.color.json", "body_joints"]);
    let cap = Cap::new(&dir, "op_type");
    std::fs::write(cap.frame.join("k1.color.json"), b"[1, 2, 3]").unwrap();
    deep(&mut c, "keypoints not an object", &cap, &["k1.color.json"]);
    // Ground-truth fit PLYs and the object template.
    let ply = |cap: &Cap| cap.frame.join("person/fit02/person_fit.ply");
    let cap = Cap::new(&dir, "ply_trunc");
    truncate(&ply(&cap), 0.6);
    deep(&mut c, "truncated ground-truth PLY", &cap, &["person_fit.ply"]);
    let cap = Cap::new(&dir, "ply_huge");
    std::fs::write(
        ply(&cap),
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
    )
    .unwrap();
    deep(&mut c, "PLY declaring 1e12 vertices", &cap, &["person_fit.ply"]);
    let cap = Cap::new(&dir, "ply_nan");
    std::fs::write(
        ply(&cap),
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\nnan 0 0\n0 1 0\n0 0 1\n3 0 1 2\n",
    )
    .unwrap();
    deep(&mut c, "PLY with NaN vertices", &cap, &["person_fit.ply", "non-finite"]);
    let cap = Cap::new(&dir, "ply_face");
    std::fs::write(
        ply(&cap),
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n0 1 0\n0 0 1\n3 0 1 7\n",
    )
    .unwrap();
    deep(&mut c, "PLY face index out of range", &cap, &["person_fit.ply"]);
    let obj = |cap: &Cap| {
        let d = cap.root.join("objects/boxmedium");
        std::fs::read_dir(&d).unwrap().flatten().map(|e| e.path()).find(|p| {
            p.extension().is_some_and(|e| e == "ply") && p.to_str().unwrap().contains("_f")
        })
    };
    let cap = Cap::new(&dir, "tmpl");
    if let Some(t) = obj(&cap) {
        std::fs::write(&t, b"ply\nformat ascii 1.0\nelement vertex 1\nend_header\n").unwrap();
    }
    deep(&mut c, "broken object template", &cap, &["boxmedium"]);
    let cap = Cap::new(&dir, "tmpl_gone");
    std::fs::remove_dir_all(cap.root.join("objects/boxmedium")).unwrap();
    deep(&mut c, "missing object template", &cap, &["boxmedium"]);
    // Contact files.
    let contact = |cap: &Cap| {
        let d = cap.frame.join("boxmedium/fit01");
        d.join("boxmedium_fit_contact.npz")
    };
    let cap = Cap::new(&dir, "contact_garbage");
    std::fs::write(contact(&cap), b"PK\x03\x04 not really a zip").unwrap();
    deep(&mut c, "garbage contact npz", &cap, &["boxmedium_fit_contact.npz"]);
    let cap = Cap::new(&dir, "contact_bomb");
    let npy = npy_header("|b1", "(4000000000,)");
    std::fs::write(contact(&cap), zip_with("arr_0.npy", &npy, Some(u32::MAX - 1))).unwrap();
    deep(&mut c, "contact npz bomb", &cap, &["boxmedium_fit_contact.npz"]);
    // Layout.
    let cap = Cap::new(&dir, "no_info");
    std::fs::create_dir_all(cap.root.join("sequences/Date03_Sub01_chairwood_sit/t0003.000"))
        .unwrap();
    deep(&mut c, "sequence without info.json", &cap, &["Date03_Sub01_chairwood_sit", "info.json"]);
    let cap = Cap::new(&dir, "odd_frame");
    std::fs::create_dir_all(cap.seq.join("t0004.0001")).unwrap();
    deep(&mut c, "frame folder t0004.0001", &cap, &["t0004.0001", "not named like a BEHAVE frame"]);
    let cap = Cap::new(&dir, "tmp_left");
    std::fs::write(cap.frame.join("k0.depth.png.4294967.tmp"), b"half").unwrap();
    deep(&mut c, "stale temporary file", &cap, &["k0.depth.png.4294967.tmp", "interrupted run"]);
    let cap = Cap::new(&dir, "info_bad");
    truncate(&cap.seq.join("info.json"), 0.5);
    deep(&mut c, "truncated info.json", &cap, &["info.json"]);
    let cap = Cap::new(&dir, "info_gender");
    edit_json(&cap.seq.join("info.json"), |v| v["gender"] = "robot".into());
    deep(&mut c, "unknown gender", &cap, &["info.json", "gender"]);
    c.finish(OTHER);
}
