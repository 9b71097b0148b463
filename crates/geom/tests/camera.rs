//! Camera tests: pinhole/distortion against hand-computed values, project∘unproject round trips
//! over the whole image, resolution scaling, BEHAVE calibration files (real extrinsics of
//! reference Appendix B), ray tables.

use std::path::Path;

use behave_geom::camera::*;
use behave_geom::nalgebra::Vector3;
use behave_geom::{Camera, GeomError, Intrinsics, RayTable, Rigid, rotation};

/// Typical Azure Kinect colour-camera rational-model coefficients `[k1, k2, p1, p2, k3, k4, k5, k6]`.
const KINECT_DIST: [f64; 8] =
    [0.4583, -2.7287, 0.000889, -0.000262, 1.6217, 0.3377, -2.5512, 1.5426];

fn kinect() -> Intrinsics {
    Intrinsics { dist: KINECT_DIST, ..Intrinsics::behave_k1() }
}

#[test]
fn behave_k1_values() {
    let k = Intrinsics::behave_k1();
    assert_eq!((k.width, k.height), (2048, 1536));
    assert_eq!((k.fx, k.fy, k.cx, k.cy), (979.784, 979.840, 1018.952, 779.486));
    assert!(k.is_pinhole());
}

#[test]
fn projection_matches_hand_computed_values() {
    let k = Intrinsics::behave_k1();
    let [u, v] = k.project(&Vector3::new(0.5, -0.25, 2.0)).unwrap();
    assert!((u - (979.784 * 0.25 + 1018.952)).abs() < 1e-12);
    assert!((v - (979.840 * -0.125 + 779.486)).abs() < 1e-12);
    assert!(k.project(&Vector3::new(0.0, 0.0, 0.0)).is_none());
    assert!(k.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    assert!(k.project(&Vector3::new(f64::NAN, 0.0, 1.0)).is_none());
    // OpenCV rational model, values computed independently (Python, the formula of the OpenCV docs).
    let [u, v] = kinect().project(&Vector3::new(0.41 * 3.0, -0.27 * 3.0, 3.0)).unwrap();
    assert!((u - 1428.6790935718366).abs() < 1e-9, "{u}");
    assert!((v - 509.8194838689184).abs() < 1e-9, "{v}");
    // Pinhole projection ignores distortion.
    let p = Vector3::new(0.41, -0.27, 1.0);
    assert_eq!(kinect().project_pinhole(&p), Intrinsics::behave_k1().project(&p));
}

#[test]
fn undistort_solves_the_radial_cubic() {
    // k1 only: x_d = x (1 + k1 x²) on the x axis; x = 0.8, k1 = 0.1 gives x_d = 0.8512.
    let mut k = Intrinsics::behave_k1();
    k.dist[0] = 0.1;
    let [x, y] = k.undistort([0.8512, 0.0]).unwrap();
    assert!((x - 0.8).abs() < 1e-12 && y.abs() < 1e-15, "{x} {y}");
}

#[test]
fn unproject_project_round_trip_over_the_image() {
    let k = kinect();
    let mut worst: f64 = 0.0;
    for v in (0..k.height).step_by(8).chain([k.height - 1]) {
        for u in (0..k.width).step_by(8).chain([k.width - 1]) {
            let uv = [u as f64, v as f64];
            let p = k.unproject(uv, 2.3);
            assert!(p.iter().all(|c| c.is_finite()), "no ray at {uv:?}");
            assert!((p.z - 2.3).abs() < 1e-15);
            let back = k.project(&p).unwrap();
            worst = worst.max((back[0] - uv[0]).hypot(back[1] - uv[1]));
        }
    }
    assert!(worst < 1e-3, "worst round-trip error {worst} px");
    // And 3-D → pixels → 3-D.
    let p = Vector3::new(-0.8, 0.55, 1.7);
    let q = k.unproject(k.project(&p).unwrap(), p.z);
    assert!((p - q).norm() < 1e-9);
}

#[test]
fn scaling_keeps_pixel_footprints() {
    let k = kinect();
    let s = k.scaled(640, 480);
    assert_eq!((s.width, s.height), (640, 480));
    let (sx, sy) = (640.0 / 2048.0, 480.0 / 1536.0);
    assert!((s.fx - k.fx * sx).abs() < 1e-12 && (s.fy - k.fy * sy).abs() < 1e-12);
    for p in [Vector3::new(0.1, 0.2, 2.0), Vector3::new(-0.7, 0.4, 1.5)] {
        let a = k.project(&p).unwrap();
        let b = s.project(&p).unwrap();
        // Pixel edges coincide: u + ½ scales by sx.
        assert!(((b[0] + 0.5) - (a[0] + 0.5) * sx).abs() < 1e-9);
        assert!(((b[1] + 0.5) - (a[1] + 0.5) * sy).abs() < 1e-9);
    }
    // The image's outer edge maps to the outer edge.
    assert!(((s.cx + 0.5) / 640.0 - (k.cx + 0.5) / 2048.0).abs() < 1e-12);
    let back = s.scaled(2048, 1536);
    assert!((back.cx - k.cx).abs() < 1e-9 && (back.fy - k.fy).abs() < 1e-9);
}

#[test]
fn camera_world_projection() {
    let r = rotation::exp(&Vector3::new(0.0, std::f64::consts::PI, 0.0));
    let cam = Camera::new(Intrinsics::behave_k1(), Rigid::new(r, Vector3::new(0.0, 0.0, 4.0)));
    // A camera at z = 4 looking back along −z sees the world point (0, 0, 2) at its centre, 2 m away.
    let p = cam.world_to_cam(&Vector3::new(0.0, 0.0, 2.0));
    assert!((p - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    let [u, v] = cam.project_world(&Vector3::new(0.0, 0.0, 2.0)).unwrap();
    assert!((u - 1018.952).abs() < 1e-9 && (v - 779.486).abs() < 1e-9);
    assert!(cam.project_world(&Vector3::new(0.0, 0.0, 5.0)).is_none());
    assert!((cam.cam_to_world_point(&p) - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    assert!((cam.axis() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
}

/// A rotation (row-major) and a translation.
type Pose = ([f64; 9], [f64; 3]);

/// Reference Appendix B: (date, k0, k2, k3) rotations (row-major) and translations.
fn appendix_b() -> Vec<(&'static str, Vec<Pose>)> {
    let id = ([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0; 3]);
    vec![
        (
            "Date04",
            vec![
                (
                    [
                        -0.10153006011608547,
                        0.019336641206071023,
                        -0.9946445300707627,
                        -0.011282787658231578,
                        0.9997243968707996,
                        0.02058710771274921,
                        0.9947684884411452,
                        0.013312573311902049,
                        -0.10128390689705759,
                    ],
                    [2.4029417954677847, 0.0006033381196006956, 2.3380179860610997],
                ),
                id,
                (
                    [
                        -0.017350607889147076,
                        -0.026920036050998547,
                        0.9994870024492014,
                        0.00019428987272378874,
                        0.9996373713560952,
                        0.026927458842665578,
                        -0.9998494479957091,
                        0.0006613979823255235,
                        -0.017339085771358613,
                    ],
                    [-2.3940588412022525, -0.1613792875051818, 2.3802714351100476],
                ),
                (
                    [
                        -0.9981333653659891,
                        -0.015666431144359776,
                        0.05902836503211517,
                        -0.013929478981873385,
                        0.9994611058176012,
                        0.029723182419673092,
                        -0.05946221118037236,
                        0.028845465727886644,
                        -0.9978137023254812,
                    ],
                    [-0.08189590808177183, -0.10562289543456643, 4.5437411730360555],
                ),
            ],
        ),
        (
            "Date03",
            vec![
                (
                    [
                        0.0474064217091424,
                        -0.009122383458866162,
                        -0.9988340269037521,
                        0.03170146783561972,
                        0.9994683077189502,
                        -0.007623568881195128,
                        0.9983724996802564,
                        -0.03130309865570115,
                        0.04767040902645254,
                    ],
                    [2.0346436516706716, 0.15098991250346783, 1.9081762437475864],
                ),
                id,
                (
                    [
                        -0.05503728305632398,
                        -0.06289408322381485,
                        0.9965014961199079,
                        -0.05425386983381036,
                        0.9967281872221686,
                        0.059911922059518126,
                        -0.9970092352038844,
                        -0.050766673046848176,
                        -0.058269458774904456,
                    ],
                    [-2.433083212764053, -0.11688068364320307, 2.2651873033288368],
                ),
                (
                    [
                        -0.9975029504614801,
                        -0.05057702292283562,
                        -0.04929329135802324,
                        -0.04867391090404321,
                        0.9980501745867711,
                        -0.03907300096770227,
                        0.051173374111438255,
                        -0.03657613647693955,
                        -0.9980197753664364,
                    ],
                    [-0.1568367955944705, 0.09637531452186283, 4.1251535116391835],
                ),
            ],
        ),
    ]
}

#[test]
fn real_behave_extrinsics_ring_the_capture_volume() {
    let dir = tempfile::tempdir().unwrap();
    for (date, cams) in appendix_b() {
        let mut rigs = Vec::new();
        for (k, (r, t)) in cams.iter().enumerate() {
            let path = dir.path().join(date).join(k.to_string()).join("config.json");
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            // As BEHAVE's (Python json.dump) files: one line, comma + space separators.
            let text =
                format!("{{\"rotation\": {:?}, \"translation\": {:?}}}", r.to_vec(), t.to_vec());
            std::fs::write(&path, text).unwrap();
            let rig = read_config_json(&path).unwrap();
            assert_eq!(rotation::to_row_major(&rig.r), *r);
            assert_eq!([rig.t.x, rig.t.y, rig.t.z], *t);
            rigs.push(rig);
        }
        // Least-squares point nearest to the four optical axes (centre t, direction R e_z).
        let mut a = behave_geom::nalgebra::Matrix3::zeros();
        let mut b = Vector3::zeros();
        for rig in &rigs {
            let d = rig.r.column(2).into_owned();
            let proj = behave_geom::nalgebra::Matrix3::identity() - d * d.transpose();
            a += proj;
            b += proj * rig.t;
        }
        let c = a.try_inverse().unwrap() * b;
        assert!(
            c.z > 1.8 && c.z < 2.6 && c.x.abs() < 0.5 && c.y.abs() < 0.5,
            "{date}: volume centre {c}"
        );
        for (k, rig) in rigs.iter().enumerate() {
            let to_c = c - rig.t;
            let dist = to_c.norm();
            assert!(dist > 1.5 && dist < 3.0, "{date} k{k}: {dist} m from the centre");
            let cos = to_c.dot(&rig.r.column(2)) / dist;
            assert!(
                cos > 15f64.to_radians().cos(),
                "{date} k{k}: looks {:.1}° off the centre",
                cos.acos().to_degrees()
            );
            // The centre is in front of every camera and projects into the image.
            let cam = Camera::new(Intrinsics::behave_k1(), *rig);
            let [u, v] = cam.project_world(&c).unwrap();
            assert!(u > 0.0 && u < 2048.0 && v > 0.0 && v < 1536.0, "{date} k{k}: ({u}, {v})");
        }
    }
}

#[test]
fn config_json_round_trip_is_exact() {
    let rig = Rigid::from_axis_angle(
        &Vector3::new(0.1, -2.0, 0.7),
        Vector3::new(0.123456789012345, -2.5, 4.0),
    );
    let back = parse_config_json(&config_json(&rig), Path::new("x.json")).unwrap();
    assert_eq!(back, rig);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a/b/config.json");
    write_config_json(&path, &rig).unwrap();
    assert_eq!(read_config_json(&path).unwrap(), rig);
}

#[test]
fn calibration_json_round_trip_and_behave_layout() {
    let k = kinect().scaled(1280, 720);
    let text = calibration_json(&k);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["color", "depth", "color_to_depth", "depth_to_color"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let ocv: Vec<f64> = serde_json::from_value(v["color"]["opencv"].clone()).unwrap();
    assert_eq!(ocv.len(), 12);
    assert_eq!(&ocv[..4], &[k.fx, k.fy, k.cx, k.cy]);
    assert_eq!(&ocv[4..], &KINECT_DIST);
    assert_eq!(parse_calibration_json(&text, Path::new("c.json")).unwrap(), k);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("calibration.json");
    write_calibration_json(&path, &k).unwrap();
    assert_eq!(read_calibration_json(&path).unwrap(), k);
    // A hand-written file in BEHAVE's layout with extra keys, Python literals and 8 opencv values
    // (a mild lens: the calibration check refuses models that fold over within the image).
    let behave = r#"{"color": {"width": 2048, "height": 1536, "fx": 979.784, "fy": 979.84, "cx": 1018.952,
        "cy": 779.486, "codx": 0.0, "cody": 0.0, "metric_radius": NaN,
        "opencv": [979.784, 979.84, 1018.952, 779.486, 0.1, -0.05, 0.001, -0.0002]},
        "depth": {"width": 640, "height": 576}, "color_to_depth": {"rotation": [1,0,0,0,1,0,0,0,1], "translation": [0,0,0]}}"#;
    let k2 = parse_calibration_json(behave, Path::new("c.json")).unwrap();
    assert_eq!(k2.dist, [0.1, -0.05, 0.001, -0.0002, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!((k2.width, k2.fy), (2048, 979.84));
    // 14 OpenCV coefficients with zero thin-prism/tilt terms are accepted.
    let fourteen = behave.replace("-0.0002]", "-0.0002, 0.01, 0.02, 0.03, 0.04, 0, 0, 0, 0, 0, 0]");
    let k3 = parse_calibration_json(&fourteen, Path::new("c.json")).unwrap();
    assert_eq!(k3.dist, [0.1, -0.05, 0.001, -0.0002, 0.01, 0.02, 0.03, 0.04]);
}

#[test]
fn file_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope/config.json");
    match read_config_json(&missing) {
        Err(GeomError::Io { path, .. }) => assert_eq!(path, missing),
        other => panic!("{other:?}"),
    }
    let bad = dir.path().join("calibration.json");
    std::fs::write(
        &bad,
        r#"{"color": {"width": 2048, "height": 1536, "fx": 1, "fy": 1, "cx": 1}}"#,
    )
    .unwrap();
    let e = read_calibration_json(&bad).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("calibration.json") && msg.contains("color.cy"), "{msg}");
    // Non-orthonormal rotation names `rotation`.
    let cfg = dir.path().join("config.json");
    std::fs::write(&cfg, r#"{"rotation": [1,0,0,0,1,0,0,0.1,1], "translation": [0,0,0]}"#).unwrap();
    let msg = read_config_json(&cfg).unwrap_err().to_string();
    assert!(
        msg.contains("config.json") && msg.contains("rotation") && msg.contains("not a rotation"),
        "{msg}"
    );
}

#[test]
fn ray_table_matches_iterative_unprojection() {
    let k = kinect().scaled(128, 96);
    let table = RayTable::from_intrinsics(&k);
    assert_eq!(table.rays.len(), 128 * 96);
    for v in 0..96 {
        for u in 0..128 {
            let p = table.unproject(u, v, 1.5).unwrap();
            let [pu, pv] = k.project(&Vector3::new(p[0], p[1], p[2])).unwrap();
            assert!(
                (pu - u as f64).abs() < 1e-3 && (pv - v as f64).abs() < 1e-3,
                "({u}, {v}) -> ({pu}, {pv})"
            );
        }
    }
    assert!(table.unproject(128, 0, 1.0).is_none());
    assert!(table.unproject(0, 96, 1.0).is_none());
    assert!(table.unproject(3, 3, 0.0).is_none());
    assert!(table.unproject(3, 3, f64::NAN).is_none());
    // Pinhole table is ((u − cx)/fx, (v − cy)/fy).
    let pin = Intrinsics::pinhole(8, 6, 10.0, 12.0, 3.5, 2.5);
    let t = RayTable::from_intrinsics(&pin);
    let r = t.ray(7, 1).unwrap();
    assert!((r[0] - 0.35).abs() < 1e-7 && (r[1] + 0.125).abs() < 1e-7);
    // NaN entries (no ray) give None; wrong sizes are errors.
    let mut rays = t.rays.clone();
    rays[6 * 8 - 1] = [f32::NAN, f32::NAN];
    let t2 = RayTable::from_rays(8, 6, rays).unwrap();
    assert!(t2.unproject(7, 5, 1.0).is_none());
    assert!(t2.unproject(6, 5, 1.0).is_some());
    assert!(RayTable::from_rays(8, 5, t.rays.clone()).is_err());
}
