//! Temporary files left behind by a killed run (`<name>.<pid>.tmp` of [`crate::atomic_write`]).
//!
//! A kill between the write and the rename leaves the temporary sibling; the output itself is
//! never half-written, so such files are only litter, but they are reported (`behave info`) and
//! removed when a batch command starts again over the same root.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// A temporary file is removed only when it is at least this old, or its writer (the pid in its
/// name) is no longer running on this machine: a concurrent shard writing into the same root
/// (from this machine or another, over a shared file system) keeps its fresh files.
pub const STALE_AGE: Duration = Duration::from_secs(3600);

/// The pid in a `<name>.<pid>.tmp` file name, if it has that form.
pub fn tmp_pid(name: &str) -> Option<u32> {
    let stem = name.strip_suffix(".tmp")?;
    let (_, pid) = stem.rsplit_once('.')?;
    pid.parse().ok()
}

fn pid_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    let proc = Path::new("/proc");
    if proc.join("self").exists() {
        proc.join(pid.to_string()).exists()
    } else {
        // No procfs: cannot tell, so only age decides.
        true
    }
}

/// Every `*.<pid>.tmp` file under `root` (recursively, symlinks not followed), sorted.
pub fn find_tmp_files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let Ok(ft) = e.file_type() else { continue };
            let path = e.path();
            if ft.is_dir() {
                stack.push(path);
            } else if ft.is_file() && e.file_name().to_str().and_then(tmp_pid).is_some() {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// True when `path` (a `<name>.<pid>.tmp` file) is stale: its writer is not running here, or
/// it is older than [`STALE_AGE`].
pub fn is_stale(path: &Path) -> bool {
    let Some(pid) = path.file_name().and_then(|n| n.to_str()).and_then(tmp_pid) else {
        return false;
    };
    let old = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok())
        .is_some_and(|age| age >= STALE_AGE);
    old || !pid_alive(pid)
}

/// Removes the stale temporary files under `root` ([`is_stale`]) and returns the ones removed.
/// Files that cannot be removed are left (and will be reported again).
pub fn remove_stale_tmp(root: &Path) -> Vec<PathBuf> {
    find_tmp_files(root)
        .into_iter()
        .filter(|p| is_stale(p) && std::fs::remove_file(p).is_ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_tmp_files_of_dead_writers_are_removed_and_live_ones_kept() {
        assert_eq!(tmp_pid("person_fit.pkl.1234.tmp"), Some(1234));
        assert_eq!(tmp_pid("a.tmp"), None);
        assert_eq!(tmp_pid("fit.pkl"), None);
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("seq/t0001.000");
        std::fs::create_dir_all(&sub).unwrap();
        // pid 4294967 cannot exist on Linux (pid_max is at most 2^22).
        let dead = sub.join("person_fit.pkl.4294967.tmp");
        let live = sub.join(format!("k0.npz.{}.tmp", std::process::id()));
        let other = sub.join("notes.tmp");
        for p in [&dead, &live, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        assert_eq!(find_tmp_files(dir.path()), vec![live.clone(), dead.clone()]);
        assert_eq!(remove_stale_tmp(dir.path()), vec![dead.clone()]);
        assert!(!dead.exists() && live.exists() && other.exists());
        // An old file is stale whoever wrote it.
        let f = std::fs::File::options().write(true).open(&live).unwrap();
        f.set_modified(SystemTime::now() - STALE_AGE - Duration::from_secs(5)).unwrap();
        drop(f);
        assert_eq!(remove_stale_tmp(dir.path()), vec![live.clone()]);
    }
}
