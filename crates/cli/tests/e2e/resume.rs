//! Resuming after real interruptions (issue #21, item 7): a frame left half written by a killed
//! run (some outputs there, its completion marker not) plus a leftover temporary file of
//! `behave_jobs::atomic_write` (`<file>.<pid>.tmp` with garbage), for `synth`, `lift` and
//! `track`; the rerun completes the frame to exactly the bytes of an uninterrupted run. And
//! `track --shard i/n` run for real: the union of the shards equals one unsharded run.

use crate::common::*;
use crate::copy_tree;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every file under `dir` (relative path → bytes), temporary files excluded.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else if !p.to_string_lossy().ends_with(".tmp") {
                out.insert(p.strip_prefix(base).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Asserts that two trees hold the same files with the same bytes.
#[track_caller]
fn same_tree(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &BTreeMap<PathBuf, Vec<u8>>| f.keys().cloned().collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "{} vs {}", a.display(), b.display());
    for (k, v) in &fa {
        assert!(v == &fb[k], "{} differs", k.display());
    }
}

/// The temporary file a killed `atomic_write` of `path` leaves behind (another pid), with
/// garbage in it.
fn leftover_tmp(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap().to_os_string();
    name.push(".4242.tmp");
    let tmp = path.with_file_name(name);
    std::fs::write(&tmp, b"half a file").unwrap();
    tmp
}

#[test]
fn synth_resumes_a_half_written_frame() {
    let reference = capture();
    let dir = scratch("resume-synth");
    let cap = synth(&dir, "cap");
    // Kill in the middle of SEQ_A's last frame: the marker (person fit, written last) and a
    // depth image not written yet, one of them half-way through its temporary file.
    let f = cap.join("sequences").join(SEQ_A).join("t0004.000");
    let depth = f.join("k2.depth.png");
    let tmp = leftover_tmp(&depth);
    std::fs::remove_file(&depth).unwrap();
    std::fs::remove_file(f.join("person/fit02/person_fit.pkl")).unwrap();
    std::fs::remove_file(f.join("person/fit02/person_fit.ply")).unwrap();
    let r = synth_again(&dir);
    assert!(r.stdout.contains("1 frames written, 3 skipped"), "{}", r.stdout);
    // A killed run's stale temporary file is removed by the rerun (issue #18).
    assert!(!tmp.exists(), "the stale temporary file of a killed run is removed");
    same_tree(&reference.join("sequences"), &cap.join("sequences"));
}

/// Reruns [`synth`]'s command on `dir/cap`.
fn synth_again(dir: &Path) -> Run {
    ok(dir, &synth_args("cap"))
}

#[test]
fn lift_resumes_a_half_written_frame() {
    let cap = capture();
    let dir = scratch("resume-lift");
    ok(&dir, &["lift", s(&cap), "--out", "full"]);
    ok(&dir, &["lift", s(&cap), "--out", "cut"]);
    // Killed after the person cloud of SEQ_B/t0003 and during its object cloud.
    let f = dir.join("cut").join(SEQ_B).join("t0003.000");
    let obj = f.join("boxmedium/boxmedium.ply");
    leftover_tmp(&obj);
    std::fs::remove_file(&obj).unwrap();
    let r = ok(&dir, &["lift", s(&cap), "--out", "cut"]);
    assert!(r.stdout.contains("lift: 1 done, 3 skipped"), "{}", r.stdout);
    same_tree(&dir.join("full"), &dir.join("cut"));
}

#[test]
fn track_resumes_a_half_written_frame() {
    let cap = capture();
    let full = tracked();
    let dir = scratch("resume-track");
    // The state of a run killed while writing SEQ_A's last frame: its person fit there, the
    // object fit half written (a temporary file), fit_info.json (the marker, written last) and
    // the sequence npz files not yet.
    let cut = dir.join("cut");
    copy_tree(&full.join(SEQ_A), &cut.join(SEQ_A));
    std::fs::copy(full.join("manifest.json"), cut.join("manifest.json")).unwrap();
    let f = cut.join(SEQ_A).join("t0004.000");
    std::fs::remove_file(f.join("person/fit-input/fit_info.json")).unwrap();
    let obj = f.join("boxmedium/fit-input/boxmedium_fit.pkl");
    leftover_tmp(&obj);
    std::fs::remove_file(&obj).unwrap();
    std::fs::remove_file(f.join("boxmedium/fit-input/boxmedium_fit_contact.npz")).unwrap();
    for n in ["smpl_fit_all.npz", "object_fit_all.npz"] {
        std::fs::remove_file(cut.join(SEQ_A).join(n)).unwrap();
    }
    let r = ok(&dir, &["track", s(&cap), "--seq", SEQ_A, "--out", "cut"]);
    assert!(
        r.stdout.contains("2 frames, 1 fitted") && r.stdout.contains("1 resumed"),
        "{}",
        r.stdout
    );
    same_tree(&full.join(SEQ_A), &cut.join(SEQ_A));
}

#[test]
fn track_shards_union_equals_one_run() {
    let cap = capture();
    let full = tracked();
    let dir = scratch("shards");
    let r0 = ok(&dir, &["track", s(&cap), "--shard", "0/2", "--out", "sharded"]);
    // Shard 0 of the sorted sequence list owns the first sequence only.
    let seqs = behave_data::Capture::open(&cap).unwrap().sequences;
    assert!(dir.join("sharded").join(&seqs[0]).join("smpl_fit_all.npz").is_file(), "{}", r0.all());
    assert!(!dir.join("sharded").join(&seqs[1]).join("t0003.000/person").exists(), "{}", r0.all());
    ok(&dir, &["track", s(&cap), "--shard", "1/2", "--out", "sharded"]);
    for seq in &seqs {
        same_tree(&full.join(seq), &dir.join("sharded").join(seq));
    }
}
