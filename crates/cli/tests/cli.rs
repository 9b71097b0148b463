//! End-to-end tests of the `behave` binary, one group per item of issue #19 ("the CLI a
//! researcher can trust"): each wrong-default case now does the right thing or fails with a
//! message that says what to do. Tiny captures (2 sequences × 2 frames at 160×120).

mod common;
mod e2e;

use common::*;

// ---- 1. Evaluate and render what was tracked, and say what was scored.

#[test]
fn item1_eval_and_render_follow_the_manifest() {
    let cap = capture();
    let pred = tracked();
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(pred.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["method"], "fit-input");
    assert_eq!(m["model"], "open");
    assert!(m["config"]["solver"].is_object() && m["version"].is_string(), "{m}");
    // eval without --fit scores the tracked fits (it used to look for fit02), says what it scored.
    let dir = scratch("item1");
    let json = dir.join("eval.json");
    let r = ok(
        &dir,
        &["eval", "--pred", s(&pred), "--data", s(&cap), "--split", "all", "--json", s(&json)],
    );
    assert!(r.stdout.contains("Frames: 4 evaluated, 0 missing"), "{}", r.stdout);
    assert!(r.stdout.contains("Scored: 4 from per-frame files; body model `open`"), "{}", r.stdout);
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(j["scored_from"]["per-frame files"], 4);
    assert!(j["body_model"].as_str().unwrap().contains("manifest.json"), "{}", j["body_model"]);
    // Adding frames of another body model to a tracked root is refused (nothing is written).
    let r = fails(&dir, &["track", s(&cap), "--out", s(&pred), "--model", "open-male"]);
    assert!(
        r.stderr.contains("was tracked with body model `open`") && r.stderr.contains("--force"),
        "{}",
        r.stderr
    );
    // A body model that disagrees with the manifest is an error.
    let r = fails(&dir, &["eval", "--pred", s(&pred), "--data", s(&cap), "--model", "open-female"]);
    assert!(
        r.stderr.contains("disagrees") && r.stderr.contains("leave --model out"),
        "{}",
        r.stderr
    );
    // Parameters only (the sequence npz files, no manifest): the report says so, and names the
    // body model that posed them.
    let npz_root = dir.join("npz_only");
    for seq in [SEQ_A, SEQ_B] {
        std::fs::create_dir_all(npz_root.join(seq)).unwrap();
        for f in ["smpl_fit_all.npz", "object_fit_all.npz"] {
            std::fs::copy(pred.join(seq).join(f), npz_root.join(seq).join(f)).unwrap();
        }
    }
    let r = ok(
        &dir,
        &[
            "eval",
            "--pred",
            s(&npz_root),
            "--data",
            s(&cap),
            "--split",
            "all",
            "--model",
            "open-female",
        ],
    );
    assert!(
        r.stdout.contains("Scored: 4 from sequence npz; body model `open-female`"),
        "{}",
        r.stdout
    );
    assert!(r.stderr.contains("posed from the sequence npz"), "{}", r.stderr);
    // render without --fit draws the tracked fits.
    let out = dir.join("pics");
    let r = ok(
        &dir,
        &[
            "render",
            s(&cap),
            "--seq",
            SEQ_A,
            "--pred",
            s(&pred),
            "--out",
            s(&out),
            "--frames",
            "t0003.000",
        ],
    );
    assert!(out.join(format!("{SEQ_A}_t0003.000.png")).is_file(), "{}", r.all());
    // Without a manifest a wrong --fit fails with a hint naming the folders that exist.
    std::fs::create_dir_all(dir.join("nomanifest")).unwrap();
    let copy = dir.join("nomanifest");
    copy_tree(&pred.join(SEQ_A), &copy.join(SEQ_A));
    let r = fails(&dir, &["render", s(&cap), "--seq", SEQ_A, "--pred", s(&copy), "--out", s(&out)]);
    assert!(r.stderr.contains("pass --fit fit-input"), "{}", r.stderr);
}

fn copy_tree(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_tree(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

// ---- 2. Contacts end to end.

#[test]
fn item2_track_writes_contacts_and_eval_scores_them() {
    let cap = capture();
    let pred = tracked();
    let folder = "boxmedium";
    for seq in [SEQ_A, SEQ_B] {
        for f in ["t0003.000", "t0004.000"] {
            let p = pred
                .join(seq)
                .join(f)
                .join(folder)
                .join("fit-input")
                .join(format!("{folder}_fit_contact.npz"));
            assert!(p.is_file(), "{}", p.display());
        }
    }
    let dir = scratch("item2");
    let json = dir.join("eval.json");
    let r = ok(
        &dir,
        &["eval", "--pred", s(&pred), "--data", s(&cap), "--split", "all", "--json", s(&json)],
    );
    assert!(r.stdout.contains("Contacts (2 cm matching"), "{}", r.stdout);
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let c = &j["overall"]["contact"];
    assert!(c["f1"].is_number() && c["precision"].is_number() && c["recall"].is_number(), "{c}");
    // Like for like: as many object samples as the ground-truth files (10,000 in the simulator,
    // as the official compute_contacts.py).
    let read = |p: std::path::PathBuf| behave_data::contacts::read_contacts(&p).unwrap();
    let p = read(pred.join(SEQ_A).join("t0003.000/boxmedium/fit-input/boxmedium_fit_contact.npz"));
    let g = read(
        cap.join("sequences")
            .join(SEQ_A)
            .join("t0003.000/boxmedium/fit01/boxmedium_fit_contact.npz"),
    );
    assert_eq!(p.object_points.len(), g.object_points.len());
    assert_eq!(g.object_points.len(), 10_000);
}

#[test]
fn item2_contacts_are_like_for_like_and_truth_scores_near_the_ceiling() {
    let cap = capture();
    let dir = scratch("item2b");
    // The ground truth pushed through the post-pass: person fit02 + object fit01 meshes as a
    // prediction root with one method folder.
    let root = dir.join("pred");
    let folder = "boxmedium";
    for seq in [SEQ_A, SEQ_B] {
        for f in ["t0003.000", "t0004.000"] {
            let src = cap.join("sequences").join(seq).join(f);
            let dst = root.join(seq).join(f);
            std::fs::create_dir_all(dst.join("person/gt")).unwrap();
            std::fs::create_dir_all(dst.join(folder).join("gt")).unwrap();
            std::fs::copy(
                src.join("person/fit02/person_fit.ply"),
                dst.join("person/gt/person_fit.ply"),
            )
            .unwrap();
            std::fs::copy(
                src.join(folder).join("fit01").join(format!("{folder}_fit.ply")),
                dst.join(folder).join("gt").join(format!("{folder}_fit.ply")),
            )
            .unwrap();
        }
    }
    let r = ok(&dir, &["contacts", s(&cap), "--pred", s(&root), "--fit", "gt"]);
    assert!(r.stdout.contains("4 written"), "{}", r.all());
    let json = dir.join("e.json");
    ok(
        &dir,
        &[
            "eval",
            "--pred",
            s(&root),
            "--data",
            s(&cap),
            "--split",
            "all",
            "--fit",
            "gt",
            "--json",
            s(&json),
        ],
    );
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let c = &j["overall"]["contact"];
    // Same meshes, same sample count, other sample positions (another seed): the predicted
    // and true contact counts agree (they were ~10x apart with 10,000 vs 2,000 samples) and the
    // scores sit near the ceiling of the 2 cm matching.
    let (p, t) = (c["predicted"].as_f64().unwrap(), c["truth"].as_f64().unwrap());
    assert!(t > 50.0 && (p / t - 1.0).abs() < 0.3, "{c}");
    assert!(c["precision"].as_f64().unwrap() > 0.8 && c["recall"].as_f64().unwrap() > 0.8, "{c}");
}

#[test]
fn item2_behave_method_writes_network_contacts() {
    let cap = capture();
    let dir = scratch("item2c");
    let r = ok(&dir, &["track", s(&cap), "--method", "behave", "--seq", SEQ_B, "--out", "pb"]);
    assert!(r.stdout.contains("the network's contacts"), "{}", r.stdout);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("pb/manifest.json")).unwrap()).unwrap();
    assert_eq!((m["method"].as_str(), m["weights"].as_str()), (Some("behave"), Some("shipped")));
    let p = dir.join("pb").join(SEQ_B).join("t0003.000/boxmedium/behave/boxmedium_fit_contact.npz");
    assert!(p.is_file(), "{}", p.display());
    let r =
        ok(&dir, &["eval", "--pred", "pb", "--data", s(&cap), "--split", "all", "--seq", SEQ_B]);
    assert!(r.stdout.contains("Contacts (2 cm matching"), "{}", r.stdout);
}

// ---- 3. `predict` like `track`.

#[test]
fn item3_predict_defaults_and_weights_folders() {
    let cap = capture();
    let dir = scratch("item3");
    // The shipped weights are the default.
    let r = ok(&dir, &["predict", s(&cap), "--seq", SEQ_B, "--out", "p.ply", "--points", "20000"]);
    assert!(
        r.stdout.contains("network: shipped weights") && dir.join("p.ply").is_file(),
        "{}",
        r.all()
    );
    assert!(!r.stderr.contains("degenerate"), "{}", r.stderr);
    // --weights takes a run folder; a 1-epoch tiny run is degenerate and says so.
    ok(
        &dir,
        &[
            "train",
            "--data",
            s(&cap),
            "--config",
            "tiny",
            "--epochs",
            "1",
            "--points",
            "500",
            "--out",
            "run",
        ],
    );
    let r = ok(
        &dir,
        &[
            "predict",
            s(&cap),
            "--seq",
            SEQ_B,
            "--out",
            "q.ply",
            "--points",
            "20000",
            "--weights",
            "run",
        ],
    );
    assert!(r.stdout.contains("run/model.bpk"), "{}", r.all());
    assert!(r.stderr.contains("degenerate"), "{}", r.stderr);
    let r =
        fails(&dir, &["predict", s(&cap), "--seq", SEQ_B, "--out", "q.ply", "--weights", "nope"]);
    assert!(r.stderr.contains("no such weights file"), "{}", r.stderr);
}

// ---- 4. Training that cannot destroy a run.

#[test]
fn item4_train_refuses_to_overwrite_and_explains_empty_sets() {
    let cap = capture();
    let dir = scratch("item4");
    let r = ok(
        &dir,
        &[
            "train",
            "--data",
            s(&cap),
            "--config",
            "tiny",
            "--epochs",
            "1",
            "--points",
            "500",
            "--out",
            "run",
        ],
    );
    // No validation frames is reported as such (the capture's split has no test sequence).
    assert!(r.stderr.contains("no validation frames"), "{}", r.stderr);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/metrics.json")).unwrap()).unwrap();
    assert_eq!(m["validation"]["status"], "no validation frames");
    assert_eq!(m["loss"], "per query point");
    let before = std::fs::read(dir.join("run/model.bpk")).unwrap();
    let r = fails(
        &dir,
        &[
            "train",
            "--data",
            s(&cap),
            "--config",
            "tiny",
            "--epochs",
            "1",
            "--points",
            "500",
            "--out",
            "run",
        ],
    );
    assert!(r.stderr.contains("not empty") && r.stderr.contains("--resume"), "{}", r.stderr);
    assert_eq!(std::fs::read(dir.join("run/model.bpk")).unwrap(), before, "the run was changed");
    ok(
        &dir,
        &[
            "train",
            "--data",
            s(&cap),
            "--config",
            "tiny",
            "--epochs",
            "2",
            "--points",
            "500",
            "--out",
            "run",
            "--resume",
        ],
    );
    // The input frame is part of the run: a resume in another frame is refused, naming it.
    let base = ["train", "--data", s(&cap), "--config", "tiny", "--points", "500", "--epochs"];
    let r = fails(
        &dir,
        &[&base[..], &["3", "--out", "run", "--resume", "--input-frame", "camera"]].concat(),
    );
    assert!(r.stderr.contains("input frame") && r.stderr.contains("Camera"), "{}", r.stderr);
    let r =
        fails(&dir, &[&base[..], &["1", "--out", "run9", "--input-frame", "sideways"]].concat());
    assert!(r.stderr.contains("--input-frame `sideways`"), "{}", r.stderr);
    // A warm start from that run (the default human-object frame) into the camera frame; the
    // frame goes with the weights.
    ok(
        &dir,
        &[&base[..], &["1", "--out", "warm", "--input-frame", "camera", "--init", "run/model.bpk"]]
            .concat(),
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("warm/model.json")).unwrap()).unwrap();
    assert_eq!(m["input_frame"], "camera", "{m}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/model.json")).unwrap()).unwrap();
    assert_eq!(m["input_frame"], "human-object", "the default frame: {m}");
    // 0 training sequences: said why, and what to do.
    let cap2 = synth(&dir, "cap2");
    let split: serde_json::Value =
        serde_json::from_slice(&std::fs::read(cap2.join("split.json")).unwrap()).unwrap();
    let all = split["train"].clone();
    std::fs::write(
        cap2.join("split.json"),
        serde_json::json!({"train": [], "test": all}).to_string(),
    )
    .unwrap();
    let r = fails(
        &dir,
        &["train", "--data", "cap2", "--config", "tiny", "--epochs", "1", "--out", "run2"],
    );
    assert!(r.stderr.contains("has 0 training sequences"), "{}", r.stderr);
}

// ---- 5. One vocabulary.

#[test]
fn item5_frames_seq_and_model_vocabulary() {
    let cap = capture();
    let dir = scratch("item5");
    // Lists of names for lift (it took only ranges), ranges for render (it took only names).
    let r = ok(&dir, &["lift", s(&cap), "--frames", "t0003.000", "--out", "l1"]);
    assert!(r.stdout.contains("lift: 2 done"), "{}", r.stdout);
    assert!(dir.join("l1").join(SEQ_A).join("t0003.000/person/person.ply").is_file());
    assert!(!dir.join("l1").join(SEQ_A).join("t0004.000").exists());
    let pred = tracked();
    let out = dir.join("pics");
    ok(
        &dir,
        &[
            "render",
            s(&cap),
            "--seq",
            SEQ_A,
            "--pred",
            s(&pred),
            "--out",
            s(&out),
            "--frames",
            "4..4",
        ],
    );
    assert!(out.join(format!("{SEQ_A}_t0004.000.png")).is_file());
    assert!(!out.join(format!("{SEQ_A}_t0003.000.png")).exists());
    // Unknown --seq / --frame list the valid ones.
    for args in [
        vec!["lift", s(&cap), "--seq", "nope", "--out", "l2"],
        vec!["track", s(&cap), "--seq", "nope", "--out", "p2"],
        vec!["info", s(&cap), "--seq", "nope"],
        vec!["predict", s(&cap), "--seq", "nope", "--out", "x.ply"],
    ] {
        let r = fails(&dir, &args);
        assert!(r.stderr.contains("`nope`") && r.stderr.contains(SEQ_A), "{args:?}: {}", r.stderr);
    }
    let r = fails(&dir, &["contacts", s(&cap), "--frames", "t0009.000", "--out", "c"]);
    assert!(
        r.stderr.contains("no frame `t0009.000`") && r.stderr.contains("t0003.000"),
        "{}",
        r.stderr
    );
    let r = fails(&dir, &["predict", s(&cap), "--seq", SEQ_A, "--frame", "t9", "--out", "x.ply"]);
    assert!(r.stderr.contains("t0003.000"), "{}", r.stderr);
    // `--model smplh` names the accepted models and where SMPL-H comes from.
    for cmd in [vec!["body", "info"], vec!["contacts", s(&cap)], vec!["track", s(&cap)]] {
        let mut args = cmd.clone();
        args.extend(["--model", "smplh"]);
        let r = fails(&dir, &args);
        assert!(
            r.stderr.contains("open-female") && r.stderr.contains("mano.is.tue.mpg.de"),
            "{args:?}: {}",
            r.stderr
        );
    }
    // Every --model help lists the accepted names.
    for cmd in [
        vec!["track"],
        vec!["eval"],
        vec!["render"],
        vec!["contacts"],
        vec!["train"],
        vec!["body", "info"],
        vec!["body", "export"],
        vec!["body", "pose"],
    ] {
        let mut args = cmd.clone();
        args.push("--help");
        let r = ok(&dir, &args);
        assert!(
            r.stdout.contains("open-neutral") && r.stdout.contains("each sequence's gender"),
            "{cmd:?}"
        );
    }
    // JSON says "world" like the tables.
    let json = dir.join("e.json");
    ok(
        &dir,
        &["eval", "--pred", s(&pred), "--data", s(&cap), "--split", "all", "--json", s(&json)],
    );
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert!(j["overall"]["smpl_v2v_cm"]["world"]["mean"].is_number(), "{}", j["overall"]);
    assert!(j["overall"]["smpl_v2v_cm"].get("unaligned").is_none());
    assert!(j["per_frame"][0]["errors"]["obj_v2v_world"].is_number());
}

// ---- 6. Progress and where things went.

#[test]
fn item6_progress_lines_without_colour_and_out_folders() {
    let cap = capture();
    let dir = scratch("item6");
    // Not a terminal: periodic plain log lines, no ANSI codes.
    let mut c = behave_cmd(&dir);
    c.args(["lift", s(&cap), "--out", "lifted"]).env("BEHAVE_PROGRESS_SECS", "0");
    let r = run(c);
    assert!(r.ok, "{}", r.all());
    assert!(r.stderr.lines().any(|l| l.trim_start().starts_with("lift [")), "{}", r.stderr);
    assert!(!r.all().contains('\u{1b}'), "ANSI codes in {:?}", r.all());
    assert!(r.stdout.contains("wrote to lifted"), "{}", r.stdout);
    // --out leaves the (possibly read-only) dataset untouched.
    assert!(dir.join("lifted").join(SEQ_B).join("t0004.000/boxmedium/boxmedium.ply").is_file());
    assert!(!cap.join("sequences").join(SEQ_B).join("t0004.000/person/person.ply").exists());
    let r = ok(&dir, &["contacts", s(&cap), "--out", "contacts"]);
    assert!(r.stdout.contains("wrote to contacts"), "{}", r.stdout);
    assert!(
        dir.join("contacts")
            .join(SEQ_A)
            .join("t0003.000/boxmedium/fit01/boxmedium_fit_contact.npz")
            .is_file()
    );
    // NO_COLOR also holds for warnings through the log.
    let mut c = behave_cmd(&dir);
    c.args(["-v", "info", s(&cap)]).env("NO_COLOR", "1");
    let r = run(c);
    assert!(!r.all().contains('\u{1b}'), "{:?}", r.all());
}

// ---- 7. Configuration you can see.

#[test]
fn item7_print_config_and_empty_config() {
    let dir = scratch("item7");
    let r = ok(&dir, &["track", "--print-config"]);
    assert!(
        r.stdout.contains("[solver]") && r.stdout.contains("# Maximum outer iterations"),
        "{}",
        r.stdout
    );
    std::fs::write(dir.join("cfg.toml"), &r.stdout).unwrap();
    std::fs::write(dir.join("empty.toml"), "").unwrap();
    std::fs::write(dir.join("empty.json"), "\n").unwrap();
    let cap = capture();
    for cfg in ["cfg.toml", "empty.toml", "empty.json"] {
        let r = ok(
            &dir,
            &["track", s(&cap), "--seq", SEQ_A, "--out", &format!("p-{cfg}"), "--config", cfg],
        );
        assert!(r.stdout.contains("2 fitted"), "{cfg}: {}", r.stdout);
    }
}

// ---- 8. `info` that helps.

#[test]
fn item8_info_rate_openpose_nesting_and_plurals() {
    let dir = scratch("item8");
    let cap = synth(&dir, "capture");
    let r = ok(&dir, &["info", "capture"]);
    assert!(r.stdout.contains("1 fps"), "{}", r.stdout);
    assert!(!r.stdout.contains("30 fps"), "{}", r.stdout);
    assert!(r.stdout.contains("1 object (boxmedium)"), "{}", r.stdout);
    let r = ok(&dir, &["info", "capture", "--seq", SEQ_A]);
    assert!(r.stdout.contains("1 sequence,"), "{}", r.stdout);
    // A missing OpenPose file is flagged.
    let f = cap.join("sequences").join(SEQ_A).join("t0003.000");
    let op = std::fs::read_dir(&f)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| p.to_string_lossy().ends_with(".color.json"))
        .expect("an OpenPose file");
    std::fs::remove_file(&op).unwrap();
    let r = ok(&dir, &["info", "capture"]);
    let name = op.file_name().unwrap().to_string_lossy().into_owned();
    assert!(r.stdout.contains(&name) && r.stdout.contains("missing (1)"), "{}", r.stdout);
    assert!(r.stdout.contains("1 problem found"), "{}", r.stdout);
    // A folder that holds a dataset suggests it; an unknown --seq exits non-zero.
    let r = fails(&dir, &["info", "."]);
    assert!(r.stderr.contains("capture"), "{}", r.stderr);
    fails(&dir, &["info", "capture", "--seq", "nope"]);
}

// ---- 9. Body commands.

#[test]
fn item9_body_export_build_open_and_help() {
    let dir = scratch("item9");
    ok(&dir, &["body", "export", "--model", "open-male", "--out", "exported.npz"]);
    let r = ok(&dir, &["body", "info", "--model", "exported.npz", "--json"]);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["gender"], "Male", "{j}");
    // The open body has no pose correctives: no zero block (the file used to be ~77 MB).
    let size = std::fs::metadata(dir.join("exported.npz")).unwrap().len();
    assert!(size < 10_000_000, "{size} bytes");
    assert_eq!(j["pose_correctives"], false);
    // build-open needs --out (it wrote into the current directory).
    let r = fails(&dir, &["body", "build-open", "--wheel", "x.whl"]);
    assert!(r.stderr.contains("--out"), "{}", r.stderr);
    assert!(!dir.join("crates").exists());
    // --help has the same shape in every subcommand: a description, Usage, Options.
    for cmd in [
        vec!["demo"],
        vec!["synth"],
        vec!["info"],
        vec!["lift"],
        vec!["contacts"],
        vec!["track"],
        vec!["eval"],
        vec!["render"],
        vec!["plot"],
        vec!["train"],
        vec!["predict"],
        vec!["body"],
        vec!["body", "info"],
        vec!["body", "export"],
        vec!["body", "pose"],
        vec!["body", "build-open"],
    ] {
        let mut args = cmd.clone();
        args.push("--help");
        let r = ok(&dir, &args);
        let first = r.stdout.lines().next().unwrap_or("");
        assert!(!first.is_empty() && !first.starts_with("Usage"), "{cmd:?}: no description");
        assert!(r.stdout.contains(&format!("Usage: behave {}", cmd.join(" "))), "{cmd:?}");
        assert!(r.stdout.contains("Options:"), "{cmd:?}");
        // The global options come last, under their own heading, in every subcommand.
        let (opts, global) = (r.stdout.find("\nOptions:"), r.stdout.find("\nGlobal options:"));
        assert!(opts.is_some() && global.is_some() && opts < global, "{cmd:?}:\n{}", r.stdout);
        assert!(!r.stdout[..global.unwrap()].contains("--threads"), "{cmd:?}");
    }
}
