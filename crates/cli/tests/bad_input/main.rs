//! The bad-input suite of issue #18: damaged files of every kind the `behave` binary reads,
//! absurd calibrations and arguments, and reruns with other parameters, all generated here at
//! run time (no binary blobs). Every case asserts: no panic, no abort (the process exits with a
//! status, not a signal), the expected exit status, and a message naming the file and field;
//! the formerly silent-wrong cases assert that the problem is now reported.
//!
//! Cases run against copies of one tiny simulated capture (1 sequence × 1 frame, 2 Kinects,
//! 80×60); only a few cases run `behave track`. `cases_total` checks the suite has ≥ 80 cases.

#[path = "../common/mod.rs"]
mod common;

mod args;
mod files;
mod runs;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Cases checked so far in this process (each [`Cases::check`] adds one).
pub static CASES: AtomicUsize = AtomicUsize::new(0);

/// One finished `behave` run.
pub struct Out {
    /// Exit code; `None` when killed by a signal (an abort).
    pub code: Option<i32>,
    /// Stdout and stderr together.
    pub text: String,
}

/// Runs `behave ARGS` in `dir` (one worker thread, no progress bars, no colour).
pub fn behave(dir: &Path, args: &[&str]) -> Out {
    let o = Command::new(env!("CARGO_BIN_EXE_behave"))
        .arg("--threads")
        .arg("1")
        .args(args)
        .current_dir(dir)
        .env("BEHAVE_NO_PROGRESS", "1")
        .env("NO_COLOR", "1")
        .env_remove("RUST_LOG")
        .output()
        .expect("run behave");
    Out {
        code: o.status.code(),
        text: format!(
            "{}\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    }
}

/// Collects case failures so one test reports all of its broken cases at once.
#[derive(Default)]
pub struct Cases {
    failures: Vec<String>,
    count: usize,
}

/// What a case expects of the exit status.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Exit {
    /// Exit code 0.
    Ok,
    /// A non-zero exit code (an error reported, not a signal).
    Fail,
}

impl Cases {
    /// Runs `behave ARGS` in `dir` and checks: no panic or abort, the exit status, and that
    /// the output contains every one of `needles` (file names, field names, reasons).
    pub fn check(&mut self, name: &str, dir: &Path, args: &[&str], exit: Exit, needles: &[&str]) {
        let o = behave(dir, args);
        self.verify(name, &o, exit, needles);
    }

    /// [`Cases::check`] for a run made by the caller.
    pub fn verify(&mut self, name: &str, o: &Out, exit: Exit, needles: &[&str]) {
        CASES.fetch_add(1, Ordering::SeqCst);
        self.count += 1;
        let mut why = Vec::new();
        match o.code {
            None => why.push("killed by a signal (abort)".to_string()),
            Some(c) if (c == 0) != (exit == Exit::Ok) => {
                why.push(format!("exit code {c}, expected {exit:?}"))
            }
            Some(_) => {}
        }
        for bad in ["panicked at", "memory allocation of", "RUST_BACKTRACE"] {
            if o.text.contains(bad) {
                why.push(format!("output contains `{bad}`"));
            }
        }
        for n in needles {
            if !o.text.contains(n) {
                why.push(format!("output lacks `{n}`"));
            }
        }
        if !why.is_empty() {
            self.failures.push(format!(
                "case `{name}`: {}\n--- output:\n{}",
                why.join("; "),
                o.text
            ));
        }
    }

    /// Panics with every failed case, and when the number of cases run is not `expected` (so
    /// the per-module `CASE_COUNT` totals that [`cases_total`] adds up cannot drift).
    #[track_caller]
    pub fn finish(self, expected: usize) {
        assert!(self.failures.is_empty(), "{}", self.failures.join("\n\n"));
        assert_eq!(self.count, expected, "cases run by this test");
    }
}

/// A fresh scratch folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    common::scratch(&format!("bad-{name}"))
}

/// The `behave synth` arguments of the 80×60, 2-camera, 1-frame capture the cases use, plus
/// `extra`.
pub fn synth_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "synth",
        "--out",
        out,
        "--sequences",
        "1",
        "--frames",
        "1",
        "--resolution",
        "80x60",
        "--kinects",
        "0,1",
        "--objects",
        "boxmedium",
        "--seed",
        "5",
    ];
    a.extend(extra);
    a
}

/// The tiny capture every case copies (built once per test process).
pub fn base() -> PathBuf {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let dir = common::scratch("bad-base");
        let o = behave(&dir, &synth_args("cap", &[]));
        assert_eq!(o.code, Some(0), "{}", o.text);
        dir.join("cap")
    })
    .clone()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), &dst).unwrap();
        }
    }
}

/// A writable copy of [`base`] under `dir/name`, with its paths.
pub struct Cap {
    /// Dataset root.
    pub root: PathBuf,
    /// The only sequence folder.
    pub seq: PathBuf,
    /// The only frame folder.
    pub frame: PathBuf,
}

impl Cap {
    /// Copies the base capture.
    pub fn new(dir: &Path, name: &str) -> Cap {
        let root = dir.join(name);
        copy_dir(&base(), &root);
        let seqs = root.join("sequences");
        let seq = std::fs::read_dir(&seqs).unwrap().flatten().next().unwrap().path();
        let frame = std::fs::read_dir(&seq)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.is_dir())
            .unwrap();
        Cap { root, seq, frame }
    }
    /// `calibs/Date*/config/<k>/config.json`.
    pub fn config(&self, k: u32) -> PathBuf {
        let calibs = self.root.join("calibs");
        let date = std::fs::read_dir(&calibs)
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|p| p.file_name().unwrap() != "intrinsics")
            .unwrap();
        date.join("config").join(k.to_string()).join("config.json")
    }
    /// `calibs/intrinsics/<k>/<file>`.
    pub fn intrinsics(&self, k: u32, file: &str) -> PathBuf {
        self.root.join("calibs/intrinsics").join(k.to_string()).join(file)
    }
    /// The dataset root as `&str`.
    pub fn r(&self) -> &str {
        self.root.to_str().unwrap()
    }
}

/// A path as `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Truncates the file at `p` to `keep` of its length (0..1).
pub fn truncate(p: &Path, keep: f64) {
    let b = std::fs::read(p).unwrap();
    std::fs::write(p, &b[..(b.len() as f64 * keep) as usize]).unwrap();
}

/// Edits a JSON file in place.
pub fn edit_json(p: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    f(&mut v);
    std::fs::write(p, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
}

#[test]
fn cases_total() {
    // Each module's tests assert that they ran exactly their share (`Cases::finish`).
    let n = files::CASE_COUNT + args::CASE_COUNT + runs::CASE_COUNT;
    assert!(n >= 80, "the suite has {n} cases, issue #18 asks for at least 80");
}
