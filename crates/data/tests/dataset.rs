//! End-to-end tests of the BEHAVE layout: real extrinsics, a fixture written in the official
//! layout, lifting a rendered frame, contacts against brute force, and bad input.

mod common;

use behave_data::batch::{self, BatchSummary};
use behave_data::contacts::{self, ContactBody, ContactOptions};
use behave_data::layout;
use behave_data::lift::{self, LiftOptions};
use behave_data::{Capture, DataError};
use behave_geom::nalgebra::Vector3;
use behave_geom::spatial::{MeshIndex, shapes};
use behave_pyio::{NdArray, Value};

fn no_tick() {}

#[test]
fn appendix_b_extrinsics_ring_the_volume_looking_inward() {
    for (date, day) in [("Date03", &common::DAY3), ("Date04", &common::DAY4)] {
        let dir = tempfile::tempdir().unwrap();
        common::write_day(dir.path(), date, day);
        let k = behave_geom::Intrinsics::behave_k1();
        let intr = dir.path().join("calibs/intrinsics");
        for kk in 0..4 {
            behave_data::write::write_intrinsics(dir.path(), kk, &k).unwrap();
        }
        let cfg = dir.path().join("calibs").join(date).join("config");
        let cams: Vec<_> =
            (0..4).map(|kk| behave_data::calib::load_kinect(&cfg, &intr, kk).unwrap()).collect();
        let centres: Vec<Vector3<f64>> = cams.iter().map(|c| c.camera.cam_to_world.t).collect();
        for (kk, c) in cams.iter().enumerate() {
            let (r, t) = day[kk];
            for (i, ri) in r.iter().enumerate() {
                assert!((c.camera.cam_to_world.r[(i / 3, i % 3)] - ri).abs() < 1e-12);
            }
            assert_eq!(c.camera.cam_to_world.t, Vector3::from(t));
            assert!(c.rays.is_none());
        }
        assert_eq!(cams[1].camera.cam_to_world.t.norm(), 0.0, "k1 is the world");
        let mid = centres.iter().sum::<Vector3<f64>>() / 4.0;
        assert!(
            mid.z > 1.8 && mid.z < 2.6,
            "{date}: volume centre {mid:?} not ~2.2 m in front of k1"
        );
        for (kk, c) in cams.iter().enumerate() {
            let to_mid = mid - centres[kk];
            let axis = c.camera.cam_to_world.r.column(2).into_owned();
            let cos = axis.dot(&to_mid) / to_mid.norm();
            assert!(cos > 0.95, "{date} k{kk} looks away from the centre: cos {cos}");
            assert!(
                to_mid.norm() > 1.8 && to_mid.norm() < 2.8,
                "{date} k{kk} at {}",
                to_mid.norm()
            );
            // The volume centre projects near the image centre.
            let uv = c.camera.project_world(&mid).unwrap();
            assert!((uv[0] - 1024.0).abs() < 400.0 && (uv[1] - 768.0).abs() < 300.0, "{uv:?}");
        }
    }
}

#[test]
fn fixture_in_official_layout_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let fx = common::build(dir.path(), 64, 48);
    let cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.sequences, vec![common::SEQ.to_string()]);
    assert_eq!(cap.objects().unwrap(), vec!["yogaball".to_string()]);
    assert_eq!(cap.split().unwrap().unwrap().train, vec![common::SEQ.to_string()]);
    let seq = cap.sequence(common::SEQ).unwrap();
    assert_eq!(seq.frames, common::FRAMES.map(String::from).to_vec());
    assert_eq!(seq.keyframes(), vec!["t0003.000", "t0004.000"]);
    assert_eq!(seq.kinects(), vec![0, 1, 2, 3]);
    assert_eq!(seq.gender(), behave_body::Gender::Male);
    assert_eq!(layout::subject_gender("Sub01"), Some(seq.gender()));
    // Calibration through info.json's relative paths.
    let cal = seq.calibration().unwrap();
    assert_eq!(cal.len(), 4);
    for (kk, c) in cal.iter().enumerate() {
        assert!((c.camera.cam_to_world.t - fx.cameras[kk].cam_to_world.t).norm() < 1e-12);
        assert_eq!(c.camera.intrinsics.width, 64);
        assert!((c.camera.intrinsics.fx - fx.cameras[kk].intrinsics.fx).abs() < 1e-9);
    }
    // Template: centred on the mean of its vertices, posed as V = (T − c) Rᵀ + t.
    let t = cap.template("yogaball").unwrap();
    let n = fx.template_raw.vertices.len() as f64;
    for a in 0..3 {
        let mean: f64 = fx.template_raw.vertices.iter().map(|v| v[a] as f64).sum::<f64>() / n;
        assert!((t.center[a] - mean).abs() < 1e-6);
    }
    let frame = seq.frame("t0003.033");
    assert_eq!(frame.object_folder(), "sports ball");
    assert!(frame.paths.object_fit_pkl("sports ball").is_file());
    let pose = frame.object_fit().unwrap();
    for a in 0..3 {
        assert!((pose.angle[a] - fx.pose.angle[a]).abs() < 1e-6);
        assert!((pose.trans[a] - fx.pose.trans[a]).abs() < 1e-6);
    }
    let r = behave_geom::rotation::exp(&Vector3::from(fx.pose.angle));
    let posed = t.posed(&pose);
    for (v, raw) in posed.vertices.iter().zip(&fx.template_raw.vertices) {
        let q = Vector3::new(
            raw[0] as f64 - t.center[0],
            raw[1] as f64 - t.center[1],
            raw[2] as f64 - t.center[2],
        );
        let want = r * q + Vector3::from(fx.pose.trans);
        for a in 0..3 {
            assert!((v[a] as f64 - want[a]).abs() < 1e-5);
        }
    }
    let fit_ply = behave_geom::ply::read(&frame.paths.object_fit_ply("sports ball")).unwrap();
    assert_eq!(fit_ply.vertices.len(), fx.template_raw.vertices.len());
    // Person fit (float32 on disk).
    let p = frame.person_fit().unwrap();
    assert_eq!(p.pose.len(), 156);
    assert_eq!(p.betas.len(), 10);
    assert!((p.betas[0] - 0.5).abs() < 1e-7 && p.betas[2] == 0.0);
    for (a, b) in p.pose.iter().zip(&fx.params.pose) {
        assert!((a - b).abs() < 1e-6);
    }
    // Masks: JPEG for k0/k1, PNG (second fallback name) for k2/k3; the two agree with the render.
    assert!(frame.person_mask_path(0).unwrap().to_str().unwrap().ends_with("k0.person_mask.jpg"));
    assert!(frame.object_mask_path(2).unwrap().to_str().unwrap().ends_with("k2.obj_mask.png"));
    for kk in 0..4u32 {
        let cam = &fx.cameras[kk as usize];
        let rb = behave_geom::raster::render(&[(&fx.person, 1), (&fx.object_world, 2)], cam);
        let pm = frame.person_mask(kk).unwrap();
        let om = frame.object_mask(kk).unwrap();
        let bad_p = pm.data.iter().zip(&rb.instance).filter(|(m, i)| **m != (**i == 1)).count();
        let bad_o = om.data.iter().zip(&rb.instance).filter(|(m, i)| **m != (**i == 2)).count();
        let limit = if kk < 2 { 40 } else { 0 };
        assert!(bad_p <= limit && bad_o <= limit, "k{kk}: {bad_p} / {bad_o} mask pixels differ");
        let d = frame.depth(kk).unwrap();
        for (mm, z) in d.data.iter().zip(&rb.depth) {
            if z.is_finite() {
                assert!((*mm as f32 - z * 1000.0).abs() <= 0.5 + 1e-3);
            } else {
                assert_eq!(*mm, 0);
            }
        }
        assert_eq!(frame.color(kk).unwrap().width, 64);
        assert_eq!(frame.openpose(kk).unwrap().body[8], [10.0, 20.0, 0.9]);
    }
    // 30 fps npz aligned by frame_times (object lacks the middle frame).
    let smpl = seq.smpl_fit_all().unwrap().unwrap();
    let obj = seq.object_fit_all().unwrap().unwrap();
    assert_eq!(smpl.gender, behave_body::Gender::Male);
    assert_eq!(smpl.params.len(), 3);
    assert_eq!(smpl.params[1].pose.len(), 156);
    let al = behave_data::fits::align_by_frame_times(&smpl, &obj);
    let pairs: Vec<_> = al.iter().map(|a| (a.frame.as_str(), a.smpl_row, a.object_row)).collect();
    assert_eq!(pairs, vec![("t0003.000", 0, 0), ("t0004.000", 2, 1)]);
    // info: nothing missing.
    let rep = behave_data::report::capture_report(&cap, None, true, &no_tick);
    assert_eq!(rep.problems(), 0, "{rep:?}");
    assert_eq!(rep.subjects(), vec!["Sub01".to_string()]);
    assert!(rep.sequences[0].has_30fps);
    assert_eq!((rep.sequences[0].person_fits, rep.sequences[0].object_fits), (3, 3));
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

fn check_cloud_on(path: &std::path::Path, mesh: &behave_geom::TriMesh, min_points: usize) {
    let cloud = behave_geom::ply::read(path).unwrap();
    assert!(
        cloud.vertices.len() >= min_points,
        "{}: {} points",
        path.display(),
        cloud.vertices.len()
    );
    assert_eq!(cloud.colors.as_ref().map(Vec::len), Some(cloud.vertices.len()));
    let idx = MeshIndex::new(mesh).unwrap();
    let d: Vec<f32> = cloud.vertices.iter().map(|p| idx.closest(*p).distance).collect();
    let m = median(d);
    assert!(m < 0.002, "{}: median distance {m} m", path.display());
}

#[test]
fn lifted_frames_land_on_the_meshes_and_batch_is_resumable() {
    let dir = tempfile::tempdir().unwrap();
    let fx = common::build(dir.path(), 160, 120);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    let opts = batch::lift_options_for(&cap, &seq, &LiftOptions::default());
    // A yogaball's box is BEHAVE's `sports ball` cube (get_obj_name(convert=True)), 1.0 m.
    assert_eq!(opts.object_box, [1.0; 3]);
    let frames = batch::select_frames(&seq, Some((3.0, 3.5)));
    assert_eq!(frames.len(), 2);
    let s = batch::lift_sequence(&seq, &frames, &opts, false, &no_tick).unwrap();
    assert_eq!((s.done, s.skipped, s.failed.len()), (2, 0, 0), "{s:?}");
    let f = seq.frame("t0003.000");
    check_cloud_on(&f.paths.person_cloud(), &fx.person, 500);
    check_cloud_on(&f.paths.object_cloud("sports ball"), &fx.object_world, 100);
    // Colours follow the points: the person's cloud is mostly red.
    let pc = behave_geom::ply::read(&f.paths.person_cloud()).unwrap();
    let red = pc.colors.unwrap().iter().filter(|c| c[0] > 150 && c[2] < 100).count();
    assert!(red * 10 > pc.vertices.len() * 9, "{red} of {}", pc.vertices.len());
    // Resumable: a rerun skips, --force redoes.
    let s = batch::lift_sequence(&seq, &frames, &opts, false, &no_tick).unwrap();
    assert_eq!((s.done, s.skipped), (0, 2));
    let s = batch::lift_sequence(&seq, &frames[..1], &opts, true, &no_tick).unwrap();
    assert_eq!((s.done, s.skipped), (1, 0));
    // Voxel downsampling keeps the cloud on the surface with fewer points.
    let cams: Vec<_> = seq.calibration().unwrap().iter().map(lift::LiftCamera::new).collect();
    let full = lift::lift_frame(&f, &cams, &opts).unwrap();
    let vox =
        lift::lift_frame(&f, &cams, &LiftOptions { voxel: Some(0.05), ..opts.clone() }).unwrap();
    assert!(vox.person.len() < full.person.len() / 2 && !vox.person.is_empty());
}

#[test]
fn ray_table_file_is_used_when_present() {
    let dir = tempfile::tempdir().unwrap();
    let _fx = common::build(dir.path(), 32, 24);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    // A table from slightly different intrinsics (principal point 0.2 px off, within the
    // consistency tolerance) must be the one used.
    let mut k = behave_geom::Intrinsics::behave_k1().scaled(32, 24);
    k.cx += 0.2;
    let table = behave_geom::RayTable::from_intrinsics(&k);
    behave_data::write::write_ray_table(dir.path(), 2, &table).unwrap();
    let cal = seq.calibration().unwrap();
    assert!(cal[0].rays.is_none());
    assert_eq!(cal[2].rays.as_ref(), Some(&table));
    assert_eq!(cal[2].ray_table(), table);
    // A table of the wrong size is an error naming the file.
    let small = behave_geom::RayTable::from_intrinsics(
        &behave_geom::Intrinsics::behave_k1().scaled(16, 12),
    );
    behave_data::write::write_ray_table(dir.path(), 3, &small).unwrap();
    let e = seq.calibration().unwrap_err().to_string();
    assert!(e.contains("pointcloud_table.npy") && e.contains("shape"), "{e}");
    // A table of another camera (principal point 3 px off, 0.2 in normalised units) or in
    // other units (x1000) is an error naming the file and field.
    for bad in [3.0, 0.0] {
        let mut k = behave_geom::Intrinsics::behave_k1().scaled(32, 24);
        k.cx += bad;
        let mut t = behave_geom::RayTable::from_intrinsics(&k);
        if bad == 0.0 {
            t.rays.iter_mut().for_each(|r| *r = [r[0] * 1000.0, r[1] * 1000.0]);
        }
        behave_data::write::write_ray_table(dir.path(), 3, &t).unwrap();
        let e = seq.calibration().unwrap_err().to_string();
        assert!(e.contains("pointcloud_table.npy") && e.contains("rays"), "{e}");
    }
}

#[test]
fn missing_camera_corrupt_image_and_empty_masks() {
    let dir = tempfile::tempdir().unwrap();
    let fx = common::build(dir.path(), 96, 72);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    let [a, b, c] = common::FRAMES.map(|n| seq.frame(n));
    // Frame a: camera 3's depth is missing → warning, lifted from the other three views.
    std::fs::remove_file(a.depth_path(3)).unwrap();
    // Frame b: a corrupt colour image → that camera is skipped like a missing one (the frame is
    // lifted from the other three views), with a warning naming the file.
    std::fs::write(b.color_path(1), b"\xff\xd8\xff not really a jpeg").unwrap();
    // Frame c: empty masks everywhere → empty clouds, flagged.
    for kk in 0..4u32 {
        let none = vec![false; 96 * 72];
        let pm = c.person_mask_path(kk).unwrap();
        let om = c.object_mask_path(kk).unwrap();
        behave_data::write::write_mask(&pm, 96, 72, &none).unwrap();
        behave_data::write::write_mask(&om, 96, 72, &none).unwrap();
    }
    let opts = batch::lift_options_for(&cap, &seq, &LiftOptions::default());
    let s: BatchSummary =
        batch::lift_sequence(&seq, &seq.frame_list(), &opts, false, &no_tick).unwrap();
    assert_eq!(s.done, 3, "{s:?}");
    assert!(s.failed.is_empty(), "{s:?}");
    assert!(
        s.warnings.iter().any(|w| w.contains("t0003.033")
            && w.contains("k1: skipped")
            && w.contains("k1.color.jpg")),
        "{:?}",
        s.warnings
    );
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("t0003.000") && w.contains("k3") && w.contains("depth")),
        "{:?}",
        s.warnings
    );
    assert!(s.warnings.iter().any(|w| w.contains("t0004.000") && w.contains("empty person cloud")));
    check_cloud_on(&a.paths.person_cloud(), &fx.person, 300);
    assert_eq!(behave_data::report::ply_vertex_count(&c.paths.person_cloud()), Some(0));
    check_cloud_on(&b.paths.person_cloud(), &fx.person, 300);
    // behave info --deep: the missing depth, the corrupt colour image, empty masks and clouds.
    let rep = behave_data::report::capture_report(&cap, Some(common::SEQ), true, &no_tick);
    let s = &rep.sequences[0];
    assert_eq!(s.missing, vec!["t0003.000/k3.depth.png".to_string()]);
    assert_eq!(s.malformed.len(), 1, "{:?}", s.malformed);
    assert!(s.malformed[0].contains("t0003.033/k1.color.jpg"), "{:?}", s.malformed);
    assert_eq!(s.empty_masks.len(), 8, "{:?}", s.empty_masks);
    assert_eq!(s.empty_clouds.len(), 2, "{:?}", s.empty_clouds);
    // A sequence folder without info.json is reported.
    std::fs::create_dir_all(dir.path().join("sequences/Date04_Sub02_stool")).unwrap();
    let rep = behave_data::report::capture_report(
        &Capture::open(dir.path()).unwrap(),
        None,
        false,
        &no_tick,
    );
    assert_eq!(rep.broken.len(), 1, "{:?}", rep.broken);
    assert!(rep.broken[0].contains("Date04_Sub02_stool") && rep.broken[0].contains("info.json"));
    // A frame with no camera left is an error.
    let cams: Vec<_> = seq.calibration().unwrap().iter().map(lift::LiftCamera::new).collect();
    let e = lift::lift_frame(&a, &cams[3..], &opts).unwrap_err();
    assert!(matches!(e, DataError::Missing { .. }), "{e}");
}

/// Exact signed distance and closest point of an axis-aligned box.
fn box_sd(p: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> (f32, [f32; 3]) {
    let inside = (0..3).all(|a| p[a] > lo[a] && p[a] < hi[a]);
    if !inside {
        let q = [0, 1, 2].map(|a| p[a].clamp(lo[a], hi[a]));
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        return (d, q);
    }
    let mut best = (f32::INFINITY, p);
    for a in 0..3 {
        for (face, d) in [(lo[a], p[a] - lo[a]), (hi[a], hi[a] - p[a])] {
            if d < best.0 {
                let mut q = p;
                q[a] = face;
                best = (d, q);
            }
        }
    }
    (-best.0, best.1)
}

#[test]
fn contacts_match_brute_force_on_a_box_body() {
    let (lo, hi) = ([-0.2f32, -0.8, 2.1], [0.2f32, 0.8, 2.4]);
    let body = shapes::cuboid(lo, hi);
    // Vertex labels: 2 on the −x side, 11 on the +x side.
    let labels: Vec<u8> = body.vertices.iter().map(|v| if v[0] > 0.0 { 11 } else { 2 }).collect();
    let offset = [0.0, 0.0, -2.25];
    let canonical: Vec<[f64; 3]> =
        body.vertices.iter().map(|v| [0, 1, 2].map(|a| v[a] as f64 + offset[a])).collect();
    // Object: a box that sticks 3 cm into the body's +x side, and reaches 5 cm beyond it.
    let object = shapes::cuboid([0.17, -0.1, 2.15], [0.45, 0.1, 2.35]);
    let cb = ContactBody { mesh: &body, part_labels: Some(&labels), canonical: Some(&canonical) };
    let opts = ContactOptions { samples: 4000, seed: 11, ..Default::default() };
    let c = contacts::annotate(&object, &cb, &opts).unwrap();
    assert_eq!(c.object_points.len(), 4000);
    let again = contacts::annotate(&object, &cb, &opts).unwrap();
    assert_eq!(c, again, "seeded sampling is deterministic");
    // A reused index, refitted from another pose of the same topology, gives the same answer;
    // an index of another mesh is refused.
    let mut index =
        behave_geom::spatial::MeshIndex::new(&shapes::cuboid(lo, [0.5, 0.9, 2.6])).unwrap();
    index.refit(&body.vertices).unwrap();
    assert_eq!(contacts::annotate_with_index(&object, &cb, &index, &opts).unwrap(), c);
    let other =
        behave_geom::spatial::MeshIndex::new(&shapes::uv_sphere([0.0; 3], 1.0, 8, 8)).unwrap();
    assert!(contacts::annotate_with_index(&object, &cb, &other, &opts).is_err());
    let mut n_contact = 0;
    for i in 0..c.object_points.len() {
        let p = c.object_points[i];
        let (sd, q) = box_sd(p, lo, hi);
        assert!(
            (c.signed_distance[i] - sd).abs() < 1e-4,
            "sample {i}: {} vs {sd}",
            c.signed_distance[i]
        );
        if (sd - 0.02).abs() > 1e-4 {
            assert_eq!(c.label[i], sd < 0.02, "sample {i} at {p:?}, sd {sd}");
        }
        n_contact += c.label[i] as usize;
        let dq = (0..3).map(|a| (c.closest[i][a] - q[a]).powi(2)).sum::<f32>().sqrt();
        assert!(dq < 1e-3, "sample {i}: closest {:?} vs {q:?}", c.closest[i]);
        if (q[0] - hi[0]).abs() < 1e-6 {
            assert_eq!(c.parts[i], 11);
        } else if (q[0] - lo[0]).abs() < 1e-6 {
            assert_eq!(c.parts[i], 2);
        } else {
            assert!(c.parts[i] == 2 || c.parts[i] == 11);
        }
        for (a, off) in offset.iter().enumerate() {
            assert!((c.canonical[i][a] as f64 - (c.closest[i][a] as f64 + off)).abs() < 1e-5);
        }
    }
    // Samples with x < 0.22 are in contact; the sampled area fraction is known in closed form.
    assert!(n_contact > 100 && n_contact < 2000, "{n_contact}");
    // The npz round trip. The file is the official layout, restated from compute_contacts.py:
    // `np.load(f, allow_pickle=True)` has exactly one key `arr_0`, a 0-d object array whose
    // `.item()` is a dict with object_points (N,3), contact_label (N,) bool, contact_vertices (N,3).
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("sports ball_fit_contact.npz");
    contacts::write_contacts(&p, &c).unwrap();
    assert_eq!(contacts::read_contacts(&p).unwrap(), c);
    let raw = behave_pyio::npz::read(&p).unwrap();
    assert_eq!(raw.keys().collect::<Vec<_>>(), ["arr_0"]);
    assert_eq!(raw["arr_0"].shape, Vec::<usize>::new());
    let item = raw["arr_0"].item().expect("0-d object array holding the dict");
    let n = c.object_points.len();
    let get = |k: &str| match item.get(k) {
        Some(Value::Array(a)) => a.clone(),
        other => panic!("{k}: {other:?}"),
    };
    assert_eq!(get("object_points").shape, vec![n, 3]);
    assert_eq!(get("contact_vertices").shape, vec![n, 3]);
    let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
    assert_eq!(get("object_points").to_f32().unwrap(), flat(&c.object_points));
    assert_eq!(get("contact_label").data, behave_pyio::ArrayData::Bool(c.label.clone()));
    // The older behave-rs layout (named arrays) still reads.
    let named = d.path().join("named.npz");
    std::fs::write(&named, contacts::to_named_npz_bytes(&c).unwrap()).unwrap();
    assert_eq!(contacts::read_contacts(&named).unwrap(), c);
    // An official file with only the three official keys.
    let dict = Value::Dict(vec![
        (
            Value::Str("object_points".into()),
            Value::Array(NdArray::from_f32(&[n, 3], flat(&c.object_points)).unwrap()),
        ),
        (
            Value::Str("contact_label".into()),
            Value::Array(NdArray::from_bool(&[n], c.label.clone()).unwrap()),
        ),
        (
            Value::Str("contact_vertices".into()),
            Value::Array(NdArray::from_f32(&[n, 3], flat(&c.closest)).unwrap()),
        ),
    ]);
    let arr0 = behave_data::npzio::NpzEntry::Array(NdArray::object_scalar(dict));
    let official = d.path().join("official.npz");
    std::fs::write(&official, behave_data::npzio::to_bytes(&[("arr_0", &arr0)], false).unwrap())
        .unwrap();
    let o = contacts::read_contacts(&official).unwrap();
    assert_eq!(
        (o.object_points.clone(), o.label.clone(), o.closest.clone()),
        (c.object_points.clone(), c.label.clone(), c.closest.clone())
    );
    assert!(o.parts.iter().all(|&x| x == -1));
}

#[test]
fn contacts_batch_with_a_small_body() {
    let dir = tempfile::tempdir().unwrap();
    let _fx = common::build(dir.path(), 32, 24);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    let body = behave_body::synthetic::body(&behave_body::synthetic::SyntheticSpec::small());
    let frames = seq.frame_list();
    let s = batch::contacts_sequence(
        &cap,
        &seq,
        &frames,
        &body,
        &ContactOptions { samples: 500, ..Default::default() },
        false,
        &no_tick,
    )
    .unwrap();
    assert_eq!((s.done, s.failed.len()), (3, 0), "{s:?}");
    let out = frames[0].paths.object_contact_npz("sports ball");
    let c = contacts::read_contacts(&out).unwrap();
    assert_eq!(c.object_points.len(), 500);
    // Same as annotating directly with the posed body.
    let t = cap.template("yogaball").unwrap();
    let direct = contacts::annotate_frame(
        &frames[0],
        &body,
        &t,
        &ContactOptions { samples: 500, ..Default::default() },
    )
    .unwrap();
    assert_eq!(c, direct);
    let s = batch::contacts_sequence(
        &cap,
        &seq,
        &frames,
        &body,
        &ContactOptions::default(),
        false,
        &no_tick,
    )
    .unwrap();
    assert_eq!((s.done, s.skipped), (0, 3));
}

#[test]
fn bad_input_names_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let _fx = common::build(dir.path(), 32, 24);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    let f = seq.frame("t0003.000");
    // Truncated pickle.
    let pkl = f.paths.person_fit_pkl();
    let bytes = std::fs::read(&pkl).unwrap();
    std::fs::write(&pkl, &bytes[..bytes.len() / 2]).unwrap();
    let e = f.person_fit().unwrap_err().to_string();
    assert!(e.contains("person_fit.pkl"), "{e}");
    // A pickle without `trans`.
    let pose = NdArray::from_f32(&[156], vec![0.0f32; 156]).unwrap();
    let betas = NdArray::from_f32(&[10], vec![0.0f32; 10]).unwrap();
    std::fs::write(
        &pkl,
        behave_pyio::pickle::dump_arrays(&[("pose", &pose), ("betas", &betas)]).unwrap(),
    )
    .unwrap();
    let e = f.person_fit().unwrap_err().to_string();
    assert!(e.contains("person_fit.pkl") && e.contains("`trans`"), "{e}");
    // An object fit with a 2-vector angle.
    let opkl = f.paths.object_fit_pkl("sports ball");
    let two = NdArray::from_f32(&[2], vec![0.0f32; 2]).unwrap();
    let three = NdArray::from_f32(&[3], vec![0.0f32; 3]).unwrap();
    std::fs::write(
        &opkl,
        behave_pyio::pickle::dump_arrays(&[("angle", &two), ("trans", &three)]).unwrap(),
    )
    .unwrap();
    let e = f.object_fit().unwrap_err().to_string();
    assert!(e.contains("sports ball_fit.pkl") && e.contains("`angle`"), "{e}");
    // NaN in a fit.
    let nan = NdArray::from_f32(&[3], vec![0.0f32, f32::NAN, 0.0]).unwrap();
    std::fs::write(
        &opkl,
        behave_pyio::pickle::dump_arrays(&[("angle", &three), ("trans", &nan)]).unwrap(),
    )
    .unwrap();
    let e = f.object_fit().unwrap_err().to_string();
    assert!(e.contains("`trans`") && e.contains("NaN"), "{e}");
    // 30 fps npz with a wrong row width.
    let npz = seq.dir.join(layout::OBJECT_FIT_ALL);
    let bad =
        behave_data::npzio::NpzEntry::Array(NdArray::from_f32(&[2, 4], vec![0.0f32; 8]).unwrap());
    let times = behave_data::npzio::NpzEntry::Strings {
        shape: vec![2],
        values: vec!["t0003.000".into(), "t0004.000".into()],
    };
    std::fs::write(
        &npz,
        behave_data::npzio::to_bytes(
            &[("angles", &bad), ("trans", &bad), ("frame_times", &times)],
            true,
        )
        .unwrap(),
    )
    .unwrap();
    let e = seq.object_fit_all().unwrap_err().to_string();
    assert!(e.contains("object_fit_all.npz") && e.contains("`angles`"), "{e}");
    // Missing template.
    let e = cap.template("boxlarge").unwrap_err().to_string();
    assert!(e.contains("boxlarge_f1000.ply"), "{e}");
    // info.json without `cat`.
    let info = seq.dir.join(layout::INFO_FILE);
    std::fs::write(&info, r#"{"gender": "male"}"#).unwrap();
    let e = cap.sequence(common::SEQ).unwrap_err().to_string();
    assert!(e.contains("info.json") && e.contains("`cat`"), "{e}");
    // Missing calibration file.
    std::fs::write(
        &info,
        behave_data::SeqInfo::standard("Date09", "yogaball", behave_body::Gender::Male, vec![0])
            .to_json(),
    )
    .unwrap();
    let e = cap.sequence(common::SEQ).unwrap().calibration().unwrap_err().to_string();
    assert!(e.contains("Date09") && e.contains("config.json"), "{e}");
    // Not a dataset.
    assert!(Capture::open(dir.path().join("nope")).is_err());
}
