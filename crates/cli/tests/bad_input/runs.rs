//! Reruns over existing outputs (only what was made with the same parameters is resumed) and
//! `behave track` on damaged captures (the console and `fit_info.json` tell the truth).

use super::*;

/// Cases in this module.
pub const CASE_COUNT: usize = SYNTH + TRACK;
const SYNTH: usize = 6;
const TRACK: usize = 9;

#[test]
fn synth_reruns() {
    let dir = scratch("synth");
    let mut c = Cases::default();
    let cap = Cap::new(&dir, "cap");
    let out = cap.r().to_string();
    // The same parameters: resumed, and a temporary file of a killed run is removed.
    let tmp = cap.frame.join("k0.depth.png.4294967.tmp");
    std::fs::write(&tmp, b"half").unwrap();
    c.check(
        "synth rerun, same parameters",
        &dir,
        &synth_args(&out, &[]),
        Exit::Ok,
        &["0 frames written, 1 skipped", "removed 1 stale temporary file"],
    );
    assert!(!tmp.exists());
    let mut a = synth_args(&out, &[]);
    let n = a.len();
    a[n - 1] = "6";
    c.check(
        "synth rerun, another seed",
        &dir,
        &a,
        Exit::Fail,
        &["synth.json", "seed: was 5, now 6", "--force"],
    );
    let mut a = synth_args(&out, &[]);
    a[8] = "96x72";
    c.check("synth rerun, another resolution", &dir, &a, Exit::Fail, &["resolution", "--force"]);
    c.check(
        "synth rerun, lens distortion added",
        &dir,
        &synth_args(&out, &["--distortion"]),
        Exit::Fail,
        &["distortion: was false, now true"],
    );
    let other = dir.join("not_synth");
    std::fs::create_dir_all(other.join("sequences")).unwrap();
    c.check(
        "synth into a folder it did not make",
        &dir,
        &synth_args(s(&other), &[]),
        Exit::Fail,
        &["no synth.json"],
    );
    let mut a = synth_args(&out, &["--force"]);
    let n = a.len();
    a[n - 2] = "6";
    c.check("synth --force with another seed", &dir, &a, Exit::Ok, &["1 frames written"]);
    c.finish(SYNTH);
}

#[test]
fn track_tells_the_truth() {
    let dir = scratch("track");
    let mut c = Cases::default();
    // A clean capture: every frame `ok`, nothing suspect.
    let cap = Cap::new(&dir, "clean");
    let out = dir.join("pred");
    let o = behave(&dir, &["track", cap.r(), "--out", s(&out)]);
    c.verify("track, clean capture", &o, Exit::Ok, &["0 partial, 0 suspect, 0 failed"]);
    // Reruns with other parameters into the same root are refused.
    let cfg = dir.join("c.toml");
    std::fs::write(&cfg, "[solver]\nmax_iters = 3\n").unwrap();
    c.check(
        "track rerun, another --config",
        &dir,
        &["track", cap.r(), "--out", s(&out), "--config", s(&cfg)],
        Exit::Fail,
        &["another fitting configuration", "--force"],
    );
    c.check(
        "track rerun, another --model",
        &dir,
        &["track", cap.r(), "--out", s(&out), "--model", "open-female"],
        Exit::Fail,
        &["body model `open`"],
    );
    c.check(
        "track rerun, another --method",
        &dir,
        &["track", cap.r(), "--out", s(&out), "--method", "behave"],
        Exit::Fail,
        &["method `fit-input`"],
    );
    // A broken keypoint file and a corrupt camera: the frame is fitted from what is left,
    // marked partial with both reasons (a corrupt camera is skipped like a missing one).
    let cap = Cap::new(&dir, "broken");
    truncate(&cap.frame.join("k0.color.json"), 0.5);
    truncate(&cap.frame.join("k1.depth.png"), 0.5);
    let out = dir.join("pred_broken");
    let o = behave(&dir, &["track", cap.r(), "--out", s(&out)]);
    c.verify(
        "track, broken keypoints",
        &o,
        Exit::Ok,
        // The frame is `partial` with its input errors listed. With k1 gone, the 80×60 view
        // holds 7 object points, too few to fit: the object is left near them (flag
        // `object_not_fitted`), not judged `suspect` for a placeholder pose.
        &["1 partial, 0 suspect", "t0003.000: ", "k0.color.json", "object_not_fitted", "0 failed"],
    );
    c.verify(
        "track, corrupt camera skipped",
        &o,
        Exit::Ok,
        &["k1: skipped", "truncated PNG", "0 failed"],
    );
    let info = std::fs::read_to_string(
        out.join(cap.seq.file_name().unwrap())
            .join(cap.frame.file_name().unwrap())
            .join("person/fit-input/fit_info.json"),
    )
    .unwrap();
    let mut ok = Cases::default();
    ok.verify(
        "fit_info.json records the input errors",
        &Out { code: Some(0), text: info.clone() },
        Exit::Ok,
        &["k0.color.json"],
    );
    if info.contains("\"status\": \"ok\"") {
        ok.failures.push("fit_info.json: a frame with broken inputs is `ok`".into());
    }
    c.failures.extend(ok.failures);
    c.count += ok.count;
    // An all-white person mask: reported, its points left out.
    let cap = Cap::new(&dir, "white");
    image::GrayImage::from_pixel(80, 60, image::Luma([255]))
        .save_with_format(cap.frame.join("k0.person_mask.jpg"), image::ImageFormat::Jpeg)
        .unwrap();
    c.check(
        "track, all-white mask",
        &dir,
        &["track", cap.r(), "--out", s(&dir.join("pred_white"))],
        Exit::Ok,
        &["1 partial", "person mask covers 100%"],
    );
    // Extrinsics in millimetres: the sequence fails naming the file and field (it used to
    // give bodies kilometres away, reported `ok`).
    let cap = Cap::new(&dir, "mm");
    edit_json(&cap.config(0), |v| {
        for i in 0..3 {
            let x = v["translation"][i].as_f64().unwrap();
            v["translation"][i] = (x * 1000.0 + 1.0).into();
        }
    });
    c.check(
        "track, calibration in millimetres",
        &dir,
        &["track", cap.r(), "--out", s(&dir.join("pred_mm"))],
        Exit::Fail,
        &["config.json", "translation"],
    );
    c.finish(TRACK);
}
