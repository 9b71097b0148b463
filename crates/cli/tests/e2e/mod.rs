//! The built `behave` binary through the whole chain a user runs (issue #21, item 1): synth →
//! info → lift → contacts → track (`fit-input` and `behave`) → eval → render → plot → predict →
//! body info / export, checking exit codes, the files written and their key contents; the
//! failure cases (unknown sequence, bad shard, non-empty output root); `behave demo --quick`;
//! and (item 7) resuming after real interruptions and `track --shard i/n` for real.

mod resume;

use crate::common::*;
use behave_geom::ply;
use behave_geom::spatial::MeshIndex;
use std::path::{Path, PathBuf};

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

fn frame_dir(root: &Path, seq: &str, f: &str) -> PathBuf {
    root.join(seq).join(f)
}

/// Decoded size of a PNG.
fn png_size(p: &Path) -> (u32, u32) {
    let img = image::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    (img.width(), img.height())
}

/// Median distance (m) of `points` to `mesh`.
fn median_distance(points: &[[f32; 3]], mesh: &behave_geom::TriMesh) -> f32 {
    let idx = MeshIndex::new(mesh).unwrap();
    let mut d: Vec<f32> = points.iter().map(|&p| idx.closest(p).distance).collect();
    d.sort_by(f32::total_cmp);
    d[d.len() / 2]
}

/// The shared `behave`-method tracking of [`capture`] into `ROOT/pred-behave` (shipped weights).
fn tracked_behave() -> PathBuf {
    static PRED: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PRED.get_or_init(|| {
        let cap = capture();
        let r = root();
        ok(&r, &["track", s(&cap), "--method", "behave", "--out", "pred-behave"]);
        r.join("pred-behave")
    })
    .clone()
}

#[test]
fn chain_synth_to_body_export_writes_what_it_says() {
    let cap = capture();
    let dir = scratch("chain");
    let gt = |seq: &str, f: &str| cap.join("sequences").join(seq).join(f);
    // synth: BEHAVE layout with both sequences, 2 frames each, 4 Kinects, split and difficulty.
    for seq in [SEQ_A, SEQ_B] {
        for f in ["t0003.000", "t0004.000"] {
            for k in 0..4 {
                for ext in ["color.jpg", "depth.png"] {
                    assert!(
                        gt(seq, f).join(format!("k{k}.{ext}")).is_file(),
                        "{seq}/{f} k{k}.{ext}"
                    );
                }
            }
            assert!(gt(seq, f).join("person/fit02/person_fit.pkl").is_file());
            assert!(gt(seq, f).join("boxmedium/fit01/boxmedium_fit.pkl").is_file());
        }
    }
    assert!(json(&cap.join("split.json"))["train"].as_array().unwrap().len() == 2);
    assert!(cap.join("difficulty.json").is_file());

    // info: the counts of what is there, no problems.
    let r = ok(&dir, &["info", s(&cap)]);
    assert!(r.stdout.contains("2 sequences, 4 frames"), "{}", r.stdout);
    assert!(r.stdout.contains("2 train and 0 test sequences"), "{}", r.stdout);
    assert!(r.stdout.contains("no problems found"), "{}", r.stdout);
    let r = ok(&dir, &["info", s(&cap), "--deep"]);
    assert!(r.stdout.contains("no problems found"), "{}", r.stdout);

    // lift: fused clouds per frame that lie on the ground-truth surfaces. Measured medians:
    // person 2.2 cm (the simulator's default clothing lifts the surface off the body by 1–3
    // cm), object 0.26 cm (sensor noise only); limits 3.5 cm and 1 cm.
    let r = ok(&dir, &["lift", s(&cap), "--out", "lifted"]);
    assert!(r.stdout.contains("lift: 4 done, 0 skipped"), "{}", r.stdout);
    let lifted = frame_dir(&dir.join("lifted"), SEQ_A, "t0003.000");
    let person = ply::read(&lifted.join("person/person.ply")).unwrap();
    let object = ply::read(&lifted.join("boxmedium/boxmedium.ply")).unwrap();
    assert!(person.vertices.len() > 200 && object.vertices.len() > 50);
    let gt_body = ply::read(&gt(SEQ_A, "t0003.000").join("person/fit02/person_fit.ply")).unwrap();
    let gt_obj =
        ply::read(&gt(SEQ_A, "t0003.000").join("boxmedium/fit01/boxmedium_fit.ply")).unwrap();
    let (dp, dobj) =
        (median_distance(&person.vertices, &gt_body), median_distance(&object.vertices, &gt_obj));
    assert!(
        dp < 0.035 && dobj < 0.01,
        "lifted clouds off the truth: person {dp} m, object {dobj} m"
    );

    // contacts: BEHAVE's 2 cm rule, checked against distances computed here.
    let r = ok(&dir, &["contacts", s(&cap), "--out", "contacts"]);
    assert!(r.stdout.contains("contacts: 4 done, 0 skipped"), "{}", r.stdout);
    let c = behave_data::contacts::read_contacts(
        &frame_dir(&dir.join("contacts"), SEQ_A, "t0003.000")
            .join("boxmedium/fit01/boxmedium_fit_contact.npz"),
    )
    .unwrap();
    assert_eq!(c.object_points.len(), 10_000);
    let body_idx = MeshIndex::new(&gt_body).unwrap();
    let disagree = c
        .object_points
        .iter()
        .zip(&c.label)
        .filter(|(p, l)| {
            let d = body_idx.closest(**p).distance;
            // Points within 1 mm of the 2 cm boundary may go either way (f32 and sampling).
            (d - 0.02).abs() > 1e-3 && (d < 0.02) != **l
        })
        .count();
    assert_eq!(disagree, 0, "contact labels disagree with the 2 cm rule");
    let obj_idx = MeshIndex::new(&gt_obj).unwrap();
    assert!(c.object_points.iter().all(|p| obj_idx.closest(*p).distance < 1e-4));

    // track, both methods: per-frame fits, fit_info, sequence npz, manifest, contacts.
    let pi = tracked();
    let pb = tracked_behave();
    for (root, method) in [(&pi, "fit-input"), (&pb, "behave")] {
        let m = json(&root.join("manifest.json"));
        assert_eq!(m["method"], method);
        for seq in [SEQ_A, SEQ_B] {
            for f in ["t0003.000", "t0004.000"] {
                let d = frame_dir(root, seq, f);
                let info = json(&d.join(format!("person/{method}/fit_info.json")));
                assert_eq!(info["status"], "ok", "{seq}/{f} {method}: {info}");
                let p = behave_data::fits::read_person_fit(
                    &d.join(format!("person/{method}/person_fit.pkl")),
                )
                .unwrap();
                assert_eq!(p.pose.len(), 156);
                let mesh = ply::read(&d.join(format!("person/{method}/person_fit.ply"))).unwrap();
                assert_eq!(mesh.vertices.len(), gt_body.vertices.len());
                assert!(d.join(format!("boxmedium/{method}/boxmedium_fit.pkl")).is_file());
                assert!(d.join(format!("boxmedium/{method}/boxmedium_fit_contact.npz")).is_file());
            }
            let all =
                behave_data::fits::read_smpl_fit_all(&root.join(seq).join("smpl_fit_all.npz"))
                    .unwrap();
            assert_eq!(all.frame_times, ["t0003.000", "t0004.000"]);
        }
    }

    // eval, both methods: every frame scored, errors of a working tracker (the accuracy
    // thresholds proper are in crates/fit/tests/accuracy.rs).
    let mut jsons = Vec::new();
    for (root, method) in [(&pi, "fit-input"), (&pb, "behave")] {
        let out = dir.join(format!("{method}.json"));
        let r = ok(
            &dir,
            &["eval", "--pred", s(root), "--data", s(&cap), "--split", "all", "--json", s(&out)],
        );
        assert!(r.stdout.contains("Frames: 4 evaluated, 0 missing"), "{}", r.stdout);
        let j = json(&out);
        assert_eq!(j["frames_evaluated"], 4);
        let smpl = j["overall"]["smpl_v2v_cm"]["aligned"]["mean"].as_f64().unwrap();
        let obj = j["overall"]["obj_chamfer_cm"]["aligned"]["mean"].as_f64().unwrap();
        assert!(
            smpl > 0.05 && smpl < 8.0 && obj > 0.05 && obj < 10.0,
            "{method}: {}",
            j["overall"]
        );
        assert!(j["overall"]["contact"]["f1"].is_number());
        jsons.push(format!("{method}={}", out.display()));
    }

    // render: one overlay per frame asked for, a real image.
    let r = ok(
        &dir,
        &[
            "render",
            s(&cap),
            "--seq",
            SEQ_A,
            "--pred",
            s(&pb),
            "--out",
            "pics",
            "--frames",
            "t0004.000",
        ],
    );
    let png = dir.join("pics").join(format!("{SEQ_A}_t0004.000.png"));
    let (w, h) = png_size(&png);
    assert!(w >= 160 && h >= 120, "{w}x{h}: {}", r.all());

    // plot: the three figures of both methods.
    ok(&dir, &["plot", "--json", &jsons[0], "--json", &jsons[1], "--out", "figs"]);
    for f in ["frame_curves.png", "object_bars.png", "error_cdf.png"] {
        let (w, h) = png_size(&dir.join("figs").join(f));
        assert!(w > 100 && h > 100, "{f}: {w}x{h}");
    }

    // predict: the network's answers at query points, as a point cloud.
    let r =
        ok(&dir, &["predict", s(&cap), "--seq", SEQ_A, "--out", "pred.ply", "--points", "3000"]);
    let cloud = ply::read(&dir.join("pred.ply")).unwrap_or_else(|e| panic!("{e}: {}", r.all()));
    assert!(!cloud.vertices.is_empty() && cloud.vertices.iter().flatten().all(|x| x.is_finite()));

    // body info / export: the exported file is the same body.
    let r = ok(&dir, &["body", "info", "--model", "open-female", "--json"]);
    let info: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    ok(&dir, &["body", "export", "--model", "open-female", "--out", "female.npz"]);
    let exported = behave_body::load(dir.join("female.npz")).unwrap();
    let open = behave_body::open::load(behave_body::Gender::Female).unwrap();
    assert_eq!(exported.v_template, open.v_template);
    assert_eq!(exported.faces, open.faces);
    assert_eq!(info["vertices"], open.num_vertices(), "{info}");
}

#[test]
fn failures_say_what_is_wrong() {
    let cap = capture();
    let pred = tracked();
    let dir = scratch("failures");
    // Unknown sequence, where a sequence is named.
    for args in [
        vec!["eval", "--pred", s(&pred), "--data", s(&cap), "--split", "all", "--seq", "nope"],
        vec!["render", s(&cap), "--seq", "nope", "--pred", s(&pred), "--out", "r"],
        vec!["contacts", s(&cap), "--seq", "nope", "--out", "c"],
    ] {
        let r = fails(&dir, &args);
        assert!(r.stderr.contains("nope"), "{args:?}: {}", r.stderr);
    }
    // Bad shards: refused before anything is written.
    for bad in ["2/2", "x", "1/0", "3"] {
        let r = fails(&dir, &["track", s(&cap), "--shard", bad, "--out", "shard"]);
        assert!(r.stderr.contains(bad) && r.stderr.contains("shard"), "{bad}: {}", r.stderr);
        assert!(!dir.join("shard").join(SEQ_A).exists(), "{bad}: something was tracked");
    }
    // A non-empty output root: export refuses it (and names --force), track refuses a root
    // tracked with another method, train refuses a run folder (cli.rs item 4).
    std::fs::create_dir_all(dir.join("busy")).unwrap();
    std::fs::write(dir.join("busy/notes.txt"), "keep me").unwrap();
    let r = fails(
        &dir,
        &["export", "--pred", s(&pred), "--data", s(&cap), "--format", "chore", "--out", "busy"],
    );
    assert!(r.stderr.contains("not empty") && r.stderr.contains("--force"), "{}", r.stderr);
    assert_eq!(std::fs::read_dir(dir.join("busy")).unwrap().count(), 1);
    let r = fails(&dir, &["track", s(&cap), "--method", "behave", "--out", s(&pred)]);
    assert!(r.stderr.contains("was tracked with method `fit-input`"), "{}", r.stderr);
}

/// `behave demo --quick`: the README's main job, small, end to end.
#[test]
fn demo_quick_runs_end_to_end() {
    let dir = scratch("demo");
    let r = ok(&dir, &["demo", "--quick", "--out", "d"]);
    assert!(r.stdout.contains("(--quick)") && r.stdout.contains("done in"), "{}", r.stdout);
    let d = dir.join("d");
    let m = json(&d.join("metrics.json"));
    for method in ["fit-input", "behave"] {
        assert_eq!(m[method]["frames_evaluated"], 3, "{method}");
        let v = m[method]["overall"]["smpl_v2v_cm"]["aligned"]["mean"].as_f64().unwrap();
        assert!(v > 0.05 && v < 8.0, "{method}: SMPL v2v {v} cm");
    }
    let pics: Vec<String> = std::fs::read_dir(d.join("pictures"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    for want in ["_fit-input.gif", "_behave.gif", "error_cdf.png", "frame_curves.png"] {
        assert!(pics.iter().any(|p| p.ends_with(want)), "{want} not in {pics:?}");
    }
    assert_eq!(pics.iter().filter(|p| p.ends_with("_behave.png")).count(), 3, "{pics:?}");
    let glb = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .find(|e| e.path().extension().is_some_and(|x| x == "glb"))
        .expect("a .glb");
    assert_eq!(&std::fs::read(glb.path()).unwrap()[..4], b"glTF");
}
