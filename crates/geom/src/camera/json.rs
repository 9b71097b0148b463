//! BEHAVE calibration files: `calibs/<Date>/config/<k>/config.json` (extrinsics, camera → world)
//! and `calibs/intrinsics/<k>/calibration.json` (intrinsics). Reference: behave_format.md §2.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde_json::{Value, json};

use super::Intrinsics;
use crate::error::{GeomError, Result};
use crate::rotation;
use crate::transform::Rigid;

/// Largest accepted `|RᵀR − I|` entry and `|det R − 1|` for a `config.json` rotation.
const ORTHO_TOL: f64 = 1e-4;

/// Largest accepted camera distance from the world origin (the k1 camera), metres: a capture
/// room. A translation written in millimetres, or a damaged one, is far outside it.
pub const MAX_CAMERA_DISTANCE_M: f64 = 20.0;

/// Largest accepted `|k1..k6|` of the OpenCV rational distortion model. Real lenses (the Azure
/// Kinect colour camera: `|k| < 3`) stay far below; `k1 = 1e6` is a damaged file.
pub const MAX_RADIAL_COEFF: f64 = 50.0;

/// Largest accepted `|p1|`, `|p2|` (tangential distortion; real lenses: below 0.01).
pub const MAX_TANGENTIAL_COEFF: f64 = 0.5;

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| GeomError::io(path, e))
}

fn parse_json(text: &str, name: &Path) -> Result<Value> {
    serde_json::from_str(&python_literals_to_null(text))
        .map_err(|e| GeomError::field(name, "<json>", format!("not valid JSON: {e}")))
}

/// Python's `json.dump` writes `NaN`, `Infinity` and `-Infinity`, which are not JSON; they become
/// `null` (outside strings) so the field reader reports them as non-numeric entries by name.
fn python_literals_to_null(text: &str) -> std::borrow::Cow<'_, str> {
    if !(text.contains("NaN") || text.contains("Infinity")) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    let mut in_str = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_str {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_str = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if c == '"' {
            in_str = true;
        }
        let lit = ["-Infinity", "Infinity", "NaN"].into_iter().find(|l| rest.starts_with(l));
        if let Some(l) = lit {
            out.push_str("null");
            rest = &rest[l.len()..];
        } else {
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    std::borrow::Cow::Owned(out)
}

/// Reads `obj[key]` as `n` finite numbers; `field` is the name used in errors.
fn numbers(obj: &Value, key: &str, field: &str, n: usize, name: &Path) -> Result<Vec<f64>> {
    let v = obj.get(key).ok_or_else(|| GeomError::field(name, field, "missing"))?;
    let arr = v
        .as_array()
        .ok_or_else(|| GeomError::field(name, field, format!("expected an array, got {v}")))?;
    if arr.len() != n {
        return Err(GeomError::field(
            name,
            field,
            format!("expected {n} numbers, got {}", arr.len()),
        ));
    }
    arr.iter()
        .enumerate()
        .map(|(i, x)| {
            let f = x.as_f64().ok_or_else(|| {
                GeomError::field(name, field, format!("entry {i} is not a number: {x}"))
            })?;
            if f.is_finite() {
                Ok(f)
            } else {
                Err(GeomError::field(name, field, format!("entry {i} is not finite")))
            }
        })
        .collect()
}

/// Reads `obj[key]` as one finite number.
fn number(obj: &Value, key: &str, field: &str, name: &Path) -> Result<f64> {
    let v = obj.get(key).ok_or_else(|| GeomError::field(name, field, "missing"))?;
    let f =
        v.as_f64().ok_or_else(|| GeomError::field(name, field, format!("not a number: {v}")))?;
    if f.is_finite() { Ok(f) } else { Err(GeomError::field(name, field, "not finite")) }
}

/// Parses the text of a `{"rotation": [9, row-major], "translation": [3]}` object (camera → world,
/// metres). `name` is the file name used in errors. Errors name the field: missing, wrong length,
/// non-numeric or non-finite entries, or a rotation that is not orthonormal with det +1 (tolerance 1e-4).
///
/// The translation must lie within [`MAX_CAMERA_DISTANCE_M`] of the origin (metres; a file in
/// millimetres is refused, naming `translation`).
pub fn parse_config_json(text: &str, name: &Path) -> Result<Rigid> {
    let v = parse_json(text, name)?;
    let t = rigid_from_value(&v, "", name)?;
    let d = t.t.norm();
    if d > MAX_CAMERA_DISTANCE_M {
        return Err(GeomError::field(
            name,
            "translation",
            format!(
                "camera {d:.3e} m from the world origin (at most {MAX_CAMERA_DISTANCE_M} m, a \
                 capture room; is it in millimetres?)"
            ),
        ));
    }
    Ok(t)
}

fn rigid_from_value(v: &Value, prefix: &str, name: &Path) -> Result<Rigid> {
    if !v.is_object() {
        let field = if prefix.is_empty() {
            "<root>".to_string()
        } else {
            prefix.trim_end_matches('.').to_string()
        };
        return Err(GeomError::field(name, field, "expected a JSON object"));
    }
    let rf = format!("{prefix}rotation");
    let tf = format!("{prefix}translation");
    let r = numbers(v, "rotation", &rf, 9, name)?;
    let t = numbers(v, "translation", &tf, 3, name)?;
    let mut a = [0.0; 9];
    a.copy_from_slice(&r);
    let r = rotation::from_row_major(&a);
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    if err > ORTHO_TOL || (det - 1.0).abs() > ORTHO_TOL {
        return Err(GeomError::field(
            name,
            rf,
            format!(
                "not a rotation: max |RᵀR − I| = {err:.3e}, det = {det:.6} (need orthonormal, det +1)"
            ),
        ));
    }
    Ok(Rigid { r, t: Vector3::new(t[0], t[1], t[2]) })
}

/// Reads a BEHAVE `config.json`: the camera → world transform (`p_world = R p_cam + t`).
pub fn read_config_json(path: &Path) -> Result<Rigid> {
    parse_config_json(&read_text(path)?, path)
}

fn rigid_value(t: &Rigid) -> Value {
    json!({ "rotation": rotation::to_row_major(&t.r).to_vec(), "translation": [t.t.x, t.t.y, t.t.z] })
}

/// The text of a BEHAVE `config.json` for a camera → world transform (rotation row-major).
/// Numbers are printed with shortest round-trip precision, so reading it back is exact.
pub fn config_json(t: &Rigid) -> String {
    let mut s = serde_json::to_string_pretty(&rigid_value(t)).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes [`config_json`] to `path` atomically.
pub fn write_config_json(path: &Path, t: &Rigid) -> Result<()> {
    behave_jobs::atomic_write(path, config_json(t).as_bytes()).map_err(job_err(path))
}

pub(crate) fn job_err(path: &Path) -> impl FnOnce(behave_jobs::JobError) -> GeomError + '_ {
    move |e| match e {
        behave_jobs::JobError::Io { source, .. } => GeomError::io(path, source),
        other => GeomError::field(path, "<write>", other.to_string()),
    }
}

/// Parses the text of a BEHAVE `calibration.json` and returns its colour intrinsics.
///
/// Reads `color.{width, height, fx, fy, cx, cy, opencv}`; `opencv` is
/// `[fx, fy, cx, cy, <OpenCV distCoeffs>]` where the coefficients (`opencv[4..]`, as BEHAVE passes
/// them to `cv2.projectPoints`) are 4, 5 or 8 values in OpenCV order `k1, k2, p1, p2[, k3[, k4, k5, k6]]`
/// (missing trailing ones are zero). Other keys are ignored. Errors name the field.
pub fn parse_calibration_json(text: &str, name: &Path) -> Result<Intrinsics> {
    let v = parse_json(text, name)?;
    let c = v.get("color").ok_or_else(|| GeomError::field(name, "color", "missing"))?;
    if !c.is_object() {
        return Err(GeomError::field(name, "color", "expected a JSON object"));
    }
    let size = |key: &str| -> Result<u32> {
        let field = format!("color.{key}");
        let f = number(c, key, &field, name)?;
        if (1.0..=1e6).contains(&f) && f.fract() == 0.0 {
            Ok(f as u32)
        } else {
            Err(GeomError::field(name, field, format!("expected a positive integer, got {f}")))
        }
    };
    let width = size("width")?;
    let height = size("height")?;
    let num = |key: &str| number(c, key, &format!("color.{key}"), name);
    let (fx, fy, cx, cy) = (num("fx")?, num("fy")?, num("cx")?, num("cy")?);
    for (k, f) in [("fx", fx), ("fy", fy)] {
        if f.is_nan() || f <= 0.0 {
            return Err(GeomError::field(
                name,
                format!("color.{k}"),
                format!("focal length must be > 0, got {f}"),
            ));
        }
    }
    let ocv = c.get("opencv").ok_or_else(|| GeomError::field(name, "color.opencv", "missing"))?;
    let len = ocv.as_array().map(|a| a.len()).unwrap_or(0);
    if ![8, 9, 12, 16, 18].contains(&len) {
        return Err(GeomError::field(
            name,
            "color.opencv",
            format!(
                "expected 12 numbers [fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6] (or 8/9/16/18), got {ocv}"
            ),
        ));
    }
    let vals = numbers(c, "opencv", "color.opencv", len, name)?;
    let n = (len - 4).min(8);
    let mut dist = [0.0; 8];
    dist[..n].copy_from_slice(&vals[4..4 + n]);
    // OpenCV's thin-prism (s1..s4) and tilt (τx, τy) terms are not modelled: accept them only as zeros.
    if let Some(i) = vals[12.min(len)..].iter().position(|&x| x != 0.0) {
        return Err(GeomError::field(
            name,
            "color.opencv",
            format!(
                "entry {} (thin-prism/tilt coefficient) is {}; only zeros are supported",
                12 + i,
                vals[12 + i]
            ),
        ));
    }
    let k = Intrinsics { width, height, fx, fy, cx, cy, dist };
    check_plausible(&k, name)?;
    Ok(k)
}

/// Checks that intrinsics describe a real camera: principal point inside the image, focal
/// lengths between 0.05× and 20× the width, distortion coefficients within
/// [`MAX_RADIAL_COEFF`] / [`MAX_TANGENTIAL_COEFF`], and a lens model that is invertible, without
/// folding over, halfway from the centre to each image corner, with a radial scale between 0.25
/// and 4 there (the corners themselves may lie outside the region a polynomial model was fitted
/// to). Errors name the field.
pub fn check_plausible(k: &Intrinsics, name: &Path) -> Result<()> {
    let (w, h) = (k.width as f64, k.height as f64);
    for (key, c, size) in [("cx", k.cx, w), ("cy", k.cy, h)] {
        if !(0.0..=size).contains(&c) {
            return Err(GeomError::field(
                name,
                format!("color.{key}"),
                format!("principal point {c} outside the image (0..{size})"),
            ));
        }
    }
    for (key, f) in [("fx", k.fx), ("fy", k.fy)] {
        if !(0.05 * w..=20.0 * w).contains(&f) {
            return Err(GeomError::field(
                name,
                format!("color.{key}"),
                format!("focal length {f} px is implausible for a {w}-pixel-wide image"),
            ));
        }
    }
    const NAMES: [&str; 8] = ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"];
    for (i, (&d, n)) in k.dist.iter().zip(NAMES).enumerate() {
        let max = if i == 2 || i == 3 { MAX_TANGENTIAL_COEFF } else { MAX_RADIAL_COEFF };
        if d.abs() > max {
            return Err(GeomError::field(
                name,
                "color.opencv",
                format!(
                    "distortion {n} = {d} (entry {}) is beyond a real lens (|{n}| ≤ {max})",
                    i + 4
                ),
            ));
        }
    }
    if !k.is_pinhole() {
        for (u, v) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
            let (u, v) = (0.5 * (u + k.cx), 0.5 * (v + k.cy));
            let xd = [(u - k.cx) / k.fx, (v - k.cy) / k.fy];
            let rd = (xd[0] * xd[0] + xd[1] * xd[1]).sqrt();
            if rd < 1e-9 {
                continue;
            }
            // The undistorted point must lie on the same side of the centre (a lens that maps
            // a ray to the opposite side, as k1 = -40 does, has folded over).
            let scale = k
                .undistort(xd)
                .filter(|x| x[0] * xd[0] + x[1] * xd[1] > 0.0)
                .map(|x| rd / (x[0] * x[0] + x[1] * x[1]).sqrt().max(1e-12));
            if !scale.is_some_and(|s| (0.25..=4.0).contains(&s)) {
                return Err(GeomError::field(
                    name,
                    "color.opencv",
                    format!(
                        "the distortion model is not invertible or scales by {scale:?} at pixel \
                         ({u}, {v}), halfway to an image corner; a real lens stays within 0.25..4"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Reads the colour intrinsics of a BEHAVE `calibration.json` (see [`parse_calibration_json`]).
pub fn read_calibration_json(path: &Path) -> Result<Intrinsics> {
    parse_calibration_json(&read_text(path)?, path)
}

/// `metric_radius` of an Azure Kinect colour (PhotoVideo) camera: its factory calibration
/// (`MetricRadius` in the device's calibration JSON, read by the Azure Kinect SDK) carries 0 for the
/// colour camera, i.e. "no limit on the radius of the distortion model".
pub const COLOR_METRIC_RADIUS: f64 = 0.0;

/// `metric_radius` of an Azure Kinect depth camera: the factory calibration carries
/// `MetricRadius: 1.7399997711181641` (normalised image-plane units, the radius up to which the
/// distortion model is valid) on every device; BEHAVE's `calibration.json` copies it as `metric_radius`.
pub const DEPTH_METRIC_RADIUS: f64 = 1.739999771118164;

fn intrinsics_value(k: &Intrinsics, metric_radius: f64) -> Value {
    let mut opencv = vec![k.fx, k.fy, k.cx, k.cy];
    opencv.extend_from_slice(&k.dist);
    json!({
        "width": k.width, "height": k.height,
        "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
        "codx": 0.0, "cody": 0.0,
        "metric_radius": metric_radius,
        "opencv": opencv,
    })
}

/// The text of a BEHAVE-style `calibration.json` for colour intrinsics `k`.
///
/// Besides `color` it writes the keys BEHAVE's files have: `depth` (the same intrinsics, since
/// BEHAVE's released depth maps are registered to the colour camera at colour resolution),
/// and `color_to_depth` / `depth_to_color` (identity, for the same reason). Both sections carry
/// `codx`, `cody` and `metric_radius` ([`COLOR_METRIC_RADIUS`], [`DEPTH_METRIC_RADIUS`]): the
/// official `KinectCalib` (behave-dataset `data/kinect_calib.py`) reads `metric_radius` whenever
/// `codx` is present. Reading ([`parse_calibration_json`]) does not need them.
pub fn calibration_json(k: &Intrinsics) -> String {
    let ident = rigid_value(&Rigid::identity());
    let v = json!({
        "color": intrinsics_value(k, COLOR_METRIC_RADIUS),
        "depth": intrinsics_value(k, DEPTH_METRIC_RADIUS),
        "color_to_depth": ident,
        "depth_to_color": ident,
    });
    let mut s = serde_json::to_string_pretty(&v).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes [`calibration_json`] to `path` atomically.
pub fn write_calibration_json(path: &Path, k: &Intrinsics) -> Result<()> {
    behave_jobs::atomic_write(path, calibration_json(k).as_bytes()).map_err(job_err(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("cfg.json")
    }

    #[test]
    fn errors_name_field() {
        let cases = [
            (r#"{"translation": [0,0,0]}"#, "rotation"),
            (r#"{"rotation": [1,0,0,0,1,0,0,0], "translation": [0,0,0]}"#, "rotation"),
            (r#"{"rotation": [1,0,0,0,1,0,0,0,"x"], "translation": [0,0,0]}"#, "rotation"),
            (r#"{"rotation": [1,0,0,0,1,0,0,0,1], "translation": [0,0]}"#, "translation"),
            (r#"{"rotation": [2,0,0,0,1,0,0,0,1], "translation": [0,0,0]}"#, "rotation"),
            (r#"{"rotation": [-1,0,0,0,1,0,0,0,1], "translation": [0,0,0]}"#, "rotation"),
            (r#"{"rotation": [1,0,0,0,1,0,0,0,1], "translation": [0,NaN,0]}"#, "translation"),
            (r#"{"rotation": [1,0,0,0,1,0,0,0,1], "translation": [0,0,0"#, "<json>"),
            (r#"[1,2]"#, "<root>"),
        ];
        for (text, field) in cases {
            match parse_config_json(text, p()) {
                Err(GeomError::Field { path, field: f, .. }) => {
                    assert_eq!(path, p(), "{text}");
                    assert_eq!(f, field, "{text}");
                }
                other => panic!("{text}: expected field error, got {other:?}"),
            }
        }
    }

    /// The official `KinectCalib.__init__` restated: when `codx` is in both `color` and `depth`, it
    /// reads `codx`, `cody` and `metric_radius` of both unconditionally (a `KeyError` otherwise),
    /// and the intrinsics from `width, height, fx, fy, cx, cy, opencv[4:]`.
    #[test]
    fn calibration_has_official_keys() {
        let k = Intrinsics::behave_k1();
        let v: Value = serde_json::from_str(&calibration_json(&k)).unwrap();
        for (sec, radius) in [("color", COLOR_METRIC_RADIUS), ("depth", DEPTH_METRIC_RADIUS)] {
            let c = &v[sec];
            assert!(c.get("codx").is_some(), "{sec}");
            for key in ["codx", "cody", "metric_radius"] {
                assert!(c[key].as_f64().is_some(), "{sec}.{key}");
            }
            assert_eq!(c["metric_radius"].as_f64(), Some(radius));
            assert_eq!(c["fx"].as_f64(), Some(k.fx));
            let ocv = c["opencv"].as_array().unwrap();
            assert_eq!(ocv[4].as_f64(), Some(k.dist[0]));
        }
        for key in ["color_to_depth", "depth_to_color"] {
            assert_eq!(v[key]["rotation"].as_array().unwrap().len(), 9);
        }
        // A file without metric_radius (older behave-rs captures) still reads.
        let mut w = v.clone();
        for sec in ["color", "depth"] {
            w[sec].as_object_mut().unwrap().remove("metric_radius");
        }
        assert_eq!(parse_calibration_json(&w.to_string(), p()).unwrap(), k);
    }

    #[test]
    fn calibration_errors_name_field() {
        let good = calibration_json(&Intrinsics::behave_k1());
        assert!(parse_calibration_json(&good, p()).is_ok());
        let v: Value = serde_json::from_str(&good).unwrap();
        let mutate = |f: &dyn Fn(&mut Value)| {
            let mut w = v.clone();
            f(&mut w);
            w.to_string()
        };
        let cases: Vec<(String, &str)> = vec![
            (mutate(&|w| drop(w.as_object_mut().unwrap().remove("color"))), "color"),
            (mutate(&|w| drop(w["color"].as_object_mut().unwrap().remove("fx"))), "color.fx"),
            (mutate(&|w| w["color"]["fy"] = json!("a")), "color.fy"),
            (mutate(&|w| w["color"]["width"] = json!(-3)), "color.width"),
            (mutate(&|w| w["color"]["opencv"] = json!([1, 2, 3])), "color.opencv"),
            (mutate(&|w| w["color"]["opencv"][7] = json!(null)), "color.opencv"),
            (
                mutate(&|w| {
                    w["color"]["opencv"] = json!([1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0])
                }),
                "color.opencv",
            ),
        ];
        for (text, field) in cases {
            match parse_calibration_json(&text, p()) {
                Err(GeomError::Field { field: f, .. }) => assert_eq!(f, field, "{text}"),
                other => panic!("{text}: expected field error, got {other:?}"),
            }
        }
    }
}
