//! # behave-jobs
//!
//! Plumbing for long batch runs, shared by every pipeline stage:
//! - [`atomic_write`]: write a file through a temporary sibling and a rename, so a killed run never
//!   leaves a half-written output behind and a rerun can trust every file that exists;
//! - [`Shard`]: split a list of work items over cluster array jobs (`--shard i/n`, Slurm, Kubernetes);
//! - [`progress`]: an `indicatif` progress bar with the project's style that stays quiet when not on a terminal;
//! - [`stale`]: finding and removing the temporary files a killed run left behind.

use std::io::Write;
use std::path::{Path, PathBuf};

pub mod stale;

/// FNV-1a 64-bit hash of `bytes`, as 16 hex digits: a stable content checksum for records,
/// fingerprints and weights sidecars (not cryptographic; any single changed byte changes it,
/// since every step of the hash is a bijection of its state).
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// I/O failure on a path.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A malformed shard specification.
    #[error("bad shard `{0}`: expected `i/n` with 0 <= i < n")]
    BadShard(String),
}

/// Writes `bytes` to `path` atomically: the data goes to `path.<pid>.tmp` in the same folder, is
/// flushed to disk, and is then renamed over `path`. Parent folders are created.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), JobError> {
    atomic_write_with(path, |f| f.write_all(bytes))
}

/// Like [`atomic_write`], but the content is produced by `write` into the temporary file.
pub fn atomic_write_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> Result<(), JobError> {
    let io = |source| JobError::Io { path: path.to_path_buf(), source };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let mut tmp_name = path.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut w = std::io::BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// One shard of a work list: item `k` belongs to this shard when `k % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's index, `0 <= index < count`.
    pub index: usize,
    /// Number of shards, `>= 1`.
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl Shard {
    /// Parses `"i/n"`.
    pub fn parse(s: &str) -> Result<Shard, JobError> {
        let bad = || JobError::BadShard(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The shard from an explicit `--shard` value, else from the cluster environment:
    /// `SLURM_ARRAY_TASK_ID` / `SLURM_ARRAY_TASK_COUNT` (Slurm array jobs) or
    /// `JOB_COMPLETION_INDEX` with `JOB_COMPLETION_COUNT` (Kubernetes Indexed Jobs; the count
    /// may also come from `--shard`-less `BEHAVE_SHARD_COUNT`), else the single shard `0/1`.
    pub fn from_args_or_env(arg: Option<&str>) -> Result<Shard, JobError> {
        Self::from_lookup(arg, |k| std::env::var(k).ok())
    }

    /// [`Shard::from_args_or_env`] with an explicit environment lookup (testable).
    pub fn from_lookup(
        arg: Option<&str>,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Shard, JobError> {
        if let Some(a) = arg {
            return Shard::parse(a);
        }
        let pair = |i: &str, n: &str| -> Option<Result<Shard, JobError>> {
            let iv = env(i)?;
            let nv = env(n)?;
            Some(Shard::parse(&format!("{iv}/{nv}")))
        };
        if let Some(s) = pair("SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_COUNT") {
            return s;
        }
        if let Some(s) = pair("JOB_COMPLETION_INDEX", "JOB_COMPLETION_COUNT") {
            return s;
        }
        if let Some(s) = pair("JOB_COMPLETION_INDEX", "BEHAVE_SHARD_COUNT") {
            return s;
        }
        Ok(Shard::default())
    }

    /// Whether item number `k` of the work list belongs to this shard.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }

    /// The items of `items` that belong to this shard, in order.
    pub fn select<T: Clone>(&self, items: &[T]) -> Vec<T> {
        items.iter().enumerate().filter(|(k, _)| self.owns(*k)).map(|(_, t)| t.clone()).collect()
    }
}

pub mod progress {
    //! Progress bars with the project's style: a live bar on a terminal; elsewhere (a log file,
    //! CI, a pipe) a plain log line every [`LOG_INTERVAL_S`] seconds (`BEHAVE_PROGRESS_SECS`
    //! overrides), never ANSI codes. `BEHAVE_NO_PROGRESS` hides both.
    use std::io::IsTerminal;
    use std::sync::Mutex;
    use std::time::{Duration, Instant};

    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle, TermLike};

    /// Seconds between two progress log lines when stderr is not a terminal.
    pub const LOG_INTERVAL_S: f64 = 10.0;

    /// True when output may use ANSI colours: stderr is a terminal and `NO_COLOR` is unset or
    /// empty (<https://no-color.org>).
    pub fn colour_allowed() -> bool {
        std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()) && std::io::stderr().is_terminal()
    }

    /// A draw target that turns redraws into plain stderr lines, at most one per interval.
    #[derive(Debug)]
    struct LogLines {
        interval: Duration,
        state: Mutex<(String, Option<Instant>)>,
    }

    impl TermLike for LogLines {
        fn width(&self) -> u16 {
            40
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.write_str(s)
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            if let Ok(mut st) = self.state.lock() {
                if !st.0.is_empty() && !s.is_empty() {
                    st.0.push(' ');
                }
                st.0.push_str(s.trim());
            }
            Ok(())
        }
        fn clear_line(&self) -> std::io::Result<()> {
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            let Ok(mut st) = self.state.lock() else { return Ok(()) };
            let line = std::mem::take(&mut st.0);
            let due = st.1.is_none_or(|t| t.elapsed() >= self.interval);
            if !line.trim().is_empty() && due {
                eprintln!("{}", line.trim());
                st.1 = Some(Instant::now());
            }
            Ok(())
        }
    }

    fn log_interval() -> Duration {
        let s = std::env::var("BEHAVE_PROGRESS_SECS")
            .ok()
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .unwrap_or(LOG_INTERVAL_S);
        Duration::from_secs_f64(s)
    }

    /// A progress bar over `len` items labelled `what`, with elapsed time, rate and ETA.
    /// Draws to stderr: live on a terminal, else as periodic log lines (module doc); hidden
    /// when `BEHAVE_NO_PROGRESS` is set.
    pub fn bar(len: u64, what: &str) -> ProgressBar {
        let pb = ProgressBar::new(len);
        if std::env::var_os("BEHAVE_NO_PROGRESS").is_some() {
            pb.set_draw_target(ProgressDrawTarget::hidden());
        } else if !std::io::stderr().is_terminal() {
            let t = LogLines { interval: log_interval(), state: Mutex::new((String::new(), None)) };
            pb.set_draw_target(ProgressDrawTarget::term_like_with_hz(Box::new(t), 1));
        }
        let style = ProgressStyle::with_template(
            "{prefix:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} ({per_sec}, eta {eta}) {msg}",
        )
        .expect("static template is valid");
        pb.set_style(style);
        pb.set_prefix(what.to_string());
        pb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a/b/out.txt");
        atomic_write(&p, b"one").unwrap();
        atomic_write(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap()).unwrap().collect();
        assert_eq!(names.len(), 1, "temporary file left behind");
    }

    #[test]
    fn failed_write_keeps_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("out.txt");
        atomic_write(&p, b"old").unwrap();
        let r = atomic_write_with(&p, |_| Err(std::io::Error::other("killed")));
        assert!(r.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn shard_parsing_and_env() {
        assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
        assert!(Shard::parse("4/4").is_err());
        assert!(Shard::parse("x").is_err());
        assert!(Shard::parse("0/0").is_err());
        let env = |k: &str| match k {
            "SLURM_ARRAY_TASK_ID" => Some("2".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("3".to_string()),
            _ => None,
        };
        assert_eq!(Shard::from_lookup(None, env).unwrap(), Shard { index: 2, count: 3 });
        assert_eq!(Shard::from_lookup(Some("0/2"), env).unwrap(), Shard { index: 0, count: 2 });
        let k8s = |k: &str| match k {
            "JOB_COMPLETION_INDEX" => Some("1".to_string()),
            "JOB_COMPLETION_COUNT" => Some("2".to_string()),
            _ => None,
        };
        assert_eq!(Shard::from_lookup(None, k8s).unwrap(), Shard { index: 1, count: 2 });
        assert_eq!(Shard::from_lookup(None, |_| None).unwrap(), Shard::default());
    }

    #[test]
    fn shards_partition_items() {
        let items: Vec<usize> = (0..10).collect();
        let mut all: Vec<usize> =
            (0..3).flat_map(|i| Shard { index: i, count: 3 }.select(&items)).collect();
        all.sort();
        assert_eq!(all, items);
    }
}
