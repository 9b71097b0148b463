//! Absurd arguments, fitting configurations and weights files: usage errors naming the option
//! or field, before any work starts.

use super::*;

/// Cases in this module.
pub const CASE_COUNT: usize = BOUNDS + CONFIG + WEIGHTS;
const BOUNDS: usize = 22;
const CONFIG: usize = 5;
const WEIGHTS: usize = 3;

#[test]
fn argument_bounds() {
    let dir = scratch("bounds");
    let mut c = Cases::default();
    let cases: [(&str, &[&str], &str); BOUNDS] = [
        ("--threads 100000", &["info", "x", "--threads", "100000"], "--threads"),
        ("--threads 0", &["info", "x", "--threads", "0"], "--threads"),
        (
            "synth --frames 1000000000",
            &["synth", "--out", "o", "--frames", "1000000000"],
            "--frames",
        ),
        ("synth --frames 1e9", &["synth", "--out", "o", "--frames", "1e9"], "--frames"),
        ("synth --sequences 0", &["synth", "--out", "o", "--sequences", "0"], "--sequences"),
        (
            "synth --sequences 99999999",
            &["synth", "--out", "o", "--sequences", "99999999"],
            "--sequences",
        ),
        (
            "synth --resolution 100000x100000",
            &["synth", "--out", "o", "--resolution", "100000x100000"],
            "--resolution",
        ),
        ("synth --fps nan", &["synth", "--out", "o", "--fps", "nan"], "--fps"),
        ("contacts --threshold nan", &["contacts", "x", "--threshold", "nan"], "--threshold"),
        ("contacts --threshold -1", &["contacts", "x", "--threshold=-1"], "--threshold"),
        ("contacts --threshold inf", &["contacts", "x", "--threshold", "inf"], "--threshold"),
        ("contacts --samples 0", &["contacts", "x", "--samples", "0"], "--samples"),
        ("contacts --samples 1e12", &["contacts", "x", "--samples", "1000000000000"], "--samples"),
        ("lift --voxel nan", &["lift", "x", "--voxel", "nan"], "--voxel"),
        ("lift --voxel -1", &["lift", "x", "--voxel=-1"], "--voxel"),
        ("lift --voxel 0", &["lift", "x", "--voxel", "0"], "--voxel"),
        ("lift --voxel inf", &["lift", "x", "--voxel", "inf"], "--voxel"),
        (
            "eval --chamfer-samples 0",
            &["eval", "--pred", "x", "--chamfer-samples", "0"],
            "--chamfer-samples",
        ),
        (
            "eval --chamfer-samples 1e11",
            &["eval", "--pred", "x", "--chamfer-samples", "100000000000"],
            "--chamfer-samples",
        ),
        ("train --points 0", &["train", "--data", "x", "--out", "o", "--points", "0"], "--points"),
        (
            "predict --points 1e9",
            &["predict", "x", "--seq", "s", "--out", "o", "--points", "1000000000"],
            "--points",
        ),
        ("train --lr nan", &["train", "--data", "x", "--out", "o", "--lr", "nan"], "--lr"),
    ];
    for (name, args, needle) in cases {
        c.check(name, &dir, args, Exit::Fail, &[needle]);
    }
    c.finish(BOUNDS);
}

#[test]
fn fit_configs() {
    let dir = scratch("configs");
    let cap = Cap::new(&dir, "cap");
    let mut c = Cases::default();
    let case = |c: &mut Cases, name: &str, text: &str, exit: Exit, needles: &[&str]| {
        let p = dir.join(format!("{}.toml", name.replace([' ', '='], "_")));
        std::fs::write(&p, text).unwrap();
        // `--model nosuch` fails right after the configuration is read, so a configuration
        // that is accepted ends in that error, and nothing is tracked.
        let o = behave(&dir, &["track", cap.r(), "--config", s(&p), "--model", "nosuch"]);
        c.verify(name, &o, exit, needles);
        o
    };
    case(
        &mut c,
        "lambda0 = -1",
        "[solver]\nlambda0 = -1.0\n",
        Exit::Fail,
        &["solver.lambda0", ".toml"],
    );
    case(
        &mut c,
        "weight = nan",
        "[terms.scan_to_body]\nweight = nan\n",
        Exit::Fail,
        &["terms.scan_to_body", "weight___nan.toml"],
    );
    case(
        &mut c,
        "max_body_points = 0",
        "[sampling]\nmax_body_points = 0\n",
        Exit::Fail,
        &["sampling.max_body_points"],
    );
    case(
        &mut c,
        "loss kind misspelt",
        "[terms.scan_to_body]\nweight = 1.0\nloss = { kind = \"geman\", sigma = 0.05 }\n",
        Exit::Fail,
        &["terms.scan_to_body", "geman_mcclure"],
    );
    // The docs' own example: accepted (the run then stops at `--model nosuch`, not at the loss).
    let o = case(
        &mut c,
        "docs example geman_mcclure",
        "[solver]\nmax_iters = 15\n[terms.scan_to_body]\nweight = 1.0\nloss = { kind = \"geman_mcclure\", sigma = 0.05 }\n",
        Exit::Fail,
        &["--model `nosuch`"],
    );
    assert!(!o.text.contains("loss"), "geman_mcclure must be accepted:\n{}", o.text);
    c.finish(CONFIG);
}

#[test]
fn weights_files() {
    let dir = scratch("weights");
    let cap = Cap::new(&dir, "cap");
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../net/assets");
    let mut c = Cases::default();
    let case = |c: &mut Cases, name: &str, damage: &dyn Fn(&Path), needles: &[&str]| {
        let w = dir.join(name.replace(' ', "_"));
        std::fs::create_dir_all(&w).unwrap();
        std::fs::copy(assets.join("lite.bpk"), w.join("model.bpk")).unwrap();
        std::fs::copy(assets.join("lite.json"), w.join("model.json")).unwrap();
        damage(&w);
        let args = ["track", cap.r(), "--method", "behave", "--weights", s(&w), "--out", "o"];
        c.check(name, &dir, &args, Exit::Fail, needles);
    };
    case(
        &mut c,
        "one flipped byte",
        &|w| {
            let p = w.join("model.bpk");
            let mut b = std::fs::read(&p).unwrap();
            let i = b.len() * 2 / 3;
            b[i] ^= 0x10;
            std::fs::write(&p, b).unwrap();
        },
        &["model.bpk", "checksum", "weights_checksum"],
    );
    case(
        &mut c,
        "no sidecar",
        &|w| std::fs::remove_file(w.join("model.json")).unwrap(),
        &["model.json", "sidecar"],
    );
    case(
        &mut c,
        "checksum not a string",
        &|w| edit_json(&w.join("model.json"), |v| v["weights_checksum"] = 7.into()),
        &["model.json", "weights_checksum"],
    );
    c.finish(WEIGHTS);
}
