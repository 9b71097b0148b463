//! Shared fixture of the CLI tests: the built `behave` binary run on tiny simulated captures
//! (2 sequences × 2 frames at 160×120), tracked once per test binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The output of one `behave` run.
pub struct Run {
    /// Exit status was success.
    pub ok: bool,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

impl Run {
    /// Stdout and stderr together (for messages that may go to either).
    pub fn all(&self) -> String {
        format!("{}\n{}", self.stdout, self.stderr)
    }
}

fn to_run(o: Output) -> Run {
    Run {
        ok: o.status.success(),
        stdout: String::from_utf8_lossy(&o.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&o.stderr).into_owned(),
    }
}

/// Runs `behave ARGS` in `dir` with progress hidden and colour off.
pub fn behave_in(dir: &Path, args: &[&str]) -> Run {
    let o = Command::new(env!("CARGO_BIN_EXE_behave"))
        .args(args)
        .current_dir(dir)
        .env("BEHAVE_NO_PROGRESS", "1")
        .env("NO_COLOR", "1")
        .env_remove("RUST_LOG")
        .output()
        .expect("run behave");
    to_run(o)
}

/// [`behave_in`] with a command built by the caller (extra environment).
pub fn behave_cmd(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_behave"));
    c.current_dir(dir).env_remove("RUST_LOG").env_remove("BEHAVE_NO_PROGRESS");
    c
}

/// Runs `behave` and returns the output of a command built by [`behave_cmd`].
pub fn run(mut c: Command) -> Run {
    to_run(c.output().expect("run behave"))
}

/// Asserts success and returns the run.
#[track_caller]
pub fn ok(dir: &Path, args: &[&str]) -> Run {
    let r = behave_in(dir, args);
    assert!(r.ok, "behave {args:?} failed:\n{}", r.all());
    r
}

/// Asserts failure and returns the run.
#[track_caller]
pub fn fails(dir: &Path, args: &[&str]) -> Run {
    let r = behave_in(dir, args);
    assert!(!r.ok, "behave {args:?} should have failed:\n{}", r.all());
    r
}

/// A fresh scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The per-process root of all test files.
pub fn root() -> PathBuf {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("behave-cli-tests-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    })
    .clone()
}

/// Sequence names of the capture ([`capture`]).
pub const SEQ_A: &str = "Date19_Sub06_boxmedium_move";
/// The other sequence.
pub const SEQ_B: &str = "Date19_Sub04_boxmedium_push";

/// The `behave synth` arguments of the tiny capture `name` (2 sequences × 2 frames, 160×120,
/// boxmedium).
pub fn synth_args(name: &str) -> Vec<&str> {
    vec![
        "synth",
        "--out",
        name,
        "--sequences",
        "2",
        "--frames",
        "2",
        "--resolution",
        "160x120",
        "--objects",
        "boxmedium",
        // No test sequence (Sub08 is not drawn): `train` reports no validation frames.
        "--split",
        "subjects:8",
    ]
}

/// Simulates a tiny capture into `dir/name` ([`synth_args`]).
pub fn synth(dir: &Path, name: &str) -> PathBuf {
    ok(dir, &synth_args(name));
    dir.join(name)
}

/// The shared capture (read only: tests that change files make their own).
pub fn capture() -> PathBuf {
    static CAP: OnceLock<PathBuf> = OnceLock::new();
    CAP.get_or_init(|| synth(&root(), "capture")).clone()
}

/// The shared `fit-input` tracking of [`capture`] into `ROOT/pred` (default `behave track`).
pub fn tracked() -> PathBuf {
    static PRED: OnceLock<PathBuf> = OnceLock::new();
    PRED.get_or_init(|| {
        let cap = capture();
        let r = root();
        ok(&r, &["track", cap.to_str().unwrap(), "--out", "pred"]);
        r.join("pred")
    })
    .clone()
}

/// A path as `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
