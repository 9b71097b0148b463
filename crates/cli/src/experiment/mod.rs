//! `behave experiment`: the paper's Table 1 and its ablations on a dataset's test split.
//!
//! Each row of [`rows::ROWS`] is tracked into `<out>/rows/<row>/pred`, timed (wall and process
//! CPU seconds) and evaluated with one protocol into `<out>/rows/<row>/eval.json`. A row whose
//! `fingerprint.json` matches what it would be computed from (dataset, split, protocol, method,
//! full configuration, network weights, body model, program version) is reused; a row with another
//! fingerprint is recomputed. The report ([`report`]) compares every row with the baseline frame
//! by frame (paired differences, bootstrap intervals, Wilcoxon signed-rank tests) and is written
//! as `<out>/report.md` and `<out>/report.json`, with the per-frame error CDFs of all rows as
//! `<out>/error_cdf.png`.

pub mod benchmark;
pub mod report;
pub mod rows;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use behave_fit::FitConfig;
use behave_fit::prior::PosePrior;
use behave_fit::track::{Bodies, Method, TrackOptions, track};
use serde::{Deserialize, Serialize};

/// What a row's results were computed from; equal fingerprints mean reusable results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// Row name.
    pub row: String,
    /// Method.
    pub method: String,
    /// Dataset root (as given).
    pub dataset: String,
    /// Split.
    pub split: String,
    /// Evaluation protocol.
    pub protocol: String,
    /// Body model argument.
    pub model: String,
    /// FNV-1a 64 of the network weights' bytes (`shipped` when the embedded weights are used;
    /// empty for `fit-input`).
    pub weights: String,
    /// The full fitting configuration (JSON).
    pub config: serde_json::Value,
    /// behave-rs version.
    pub version: String,
}

/// Timing and counts of one tracked row.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RowRun {
    /// Frames tracked.
    pub frames: usize,
    /// Frames that failed to fit.
    pub failed: usize,
    /// Wall-clock seconds of tracking.
    pub wall_s: f64,
    /// Process CPU seconds of tracking (all threads).
    pub cpu_s: f64,
}

impl RowRun {
    /// Frames per wall-clock second.
    pub fn fps(&self) -> f64 {
        if self.wall_s > 0.0 { self.frames as f64 / self.wall_s } else { f64::NAN }
    }
    /// CPU seconds per frame.
    pub fn cpu_per_frame(&self) -> f64 {
        if self.frames > 0 { self.cpu_s / self.frames as f64 } else { f64::NAN }
    }
}

/// A finished row: its definition, run and evaluation.
#[derive(Debug, Clone)]
pub struct RowResult {
    /// The row.
    pub row: rows::Row,
    /// How it ran.
    pub run: RowRun,
    /// Whether it was reused from an earlier run.
    pub reused: bool,
    /// The evaluation report.
    pub eval: behave_eval::Report,
}

/// Everything the experiment needs besides the rows.
pub struct Setup {
    /// Dataset root.
    pub dataset: PathBuf,
    /// Output folder.
    pub out: PathBuf,
    /// Split to evaluate (`test`).
    pub split: String,
    /// Protocol name (`behave`, `chore`, `window:N`).
    pub protocol: String,
    /// Body model argument (`open`, a file, ...).
    pub model: String,
    /// Network weights (`None`: the shipped weights).
    pub weights: Option<PathBuf>,
    /// Base configuration the rows start from.
    pub base: FitConfig,
}

/// FNV-1a 64-bit hash, hex: a stable checksum for fingerprints (not cryptographic).
pub use behave_jobs::fnv1a_hex;

impl Setup {
    fn fingerprint(&self, row: &rows::Row, cfg: &FitConfig) -> anyhow::Result<Fingerprint> {
        let weights = match (row.method, &self.weights) {
            ("fit-input", _) => String::new(),
            (_, None) => "shipped".into(),
            (_, Some(p)) => {
                // A run folder (as `--weights` accepts) stands for its `model.bpk`.
                let file = if p.is_dir() { p.join("model.bpk") } else { p.clone() };
                fnv1a_hex(
                    &std::fs::read(&file)
                        .with_context(|| format!("reading weights {}", file.display()))?,
                )
            }
        };
        Ok(Fingerprint {
            row: row.name.into(),
            method: row.method.into(),
            dataset: self.dataset.display().to_string(),
            split: self.split.clone(),
            protocol: self.protocol.clone(),
            model: self.model.clone(),
            weights,
            config: serde_json::to_value(cfg)?,
            version: env!("CARGO_PKG_VERSION").into(),
        })
    }

    fn method(&self, name: &str) -> anyhow::Result<Method> {
        Ok(match name {
            "fit-input" => Method::FitInput,
            _ => {
                Method::Behave(Arc::new(crate::cmd_net::load_predictor(self.weights.as_deref())?.0))
            }
        })
    }

    /// The sequences of the split (all when the dataset has no split file), as `behave eval`
    /// selects them.
    pub fn sequences(&self, capture: &behave_data::Capture) -> anyhow::Result<Vec<String>> {
        let split = capture.split().context("reading split.json")?;
        Ok(match (self.split.as_str(), split) {
            ("all", _) | ("test" | "train", None) => capture.sequences.clone(),
            ("test", Some(s)) => s.test,
            ("train", Some(s)) => s.train,
            (other, _) => anyhow::bail!("unknown split `{other}` (test, train, all)"),
        })
    }

    /// Runs (or reuses) one row.
    pub fn run_row(
        &self,
        capture: &behave_data::Capture,
        row: &rows::Row,
        force: bool,
    ) -> anyhow::Result<RowResult> {
        let cfg = rows::config(row, &self.base);
        cfg.validate().map_err(|e| anyhow::anyhow!("row {}: configuration: {e}", row.name))?;
        let dir = self.out.join("rows").join(row.name);
        let fp = self.fingerprint(row, &cfg)?;
        let fp_path = dir.join("fingerprint.json");
        let run_path = dir.join("run.json");
        let eval_path = dir.join("eval.json");
        if !force && let Some(done) = read_finished(&fp_path, &run_path, &eval_path, &fp) {
            return Ok(RowResult { row: *row, run: done.0, reused: true, eval: done.1 });
        }
        if dir.exists() {
            std::fs::remove_dir_all(&dir)
                .with_context(|| format!("clearing the stale row {}", dir.display()))?;
        }
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        behave_jobs::atomic_write(&fp_path, serde_json::to_string_pretty(&fp)?.as_bytes())?;
        let pred = dir.join("pred");
        let run = self.track_row(capture, row, cfg, &pred)?;
        let eval = self.evaluate(&pred, row.method)?;
        behave_jobs::atomic_write(&eval_path, serde_json::to_string_pretty(&eval)?.as_bytes())?;
        // Written last: its presence marks the row finished.
        behave_jobs::atomic_write(&run_path, serde_json::to_string_pretty(&run)?.as_bytes())?;
        Ok(RowResult { row: *row, run, reused: false, eval })
    }

    fn track_row(
        &self,
        capture: &behave_data::Capture,
        row: &rows::Row,
        cfg: FitConfig,
        pred: &Path,
    ) -> anyhow::Result<RowRun> {
        let bodies =
            Bodies::resolve(&self.model).with_context(|| format!("body model `{}`", self.model))?;
        let prior = PosePrior::for_joints(bodies.num_joints());
        let opts = TrackOptions {
            method: self.method(row.method)?,
            out: pred.to_path_buf(),
            force: false,
            cfg,
            sequences: Some(self.sequences(capture)?),
            shard: behave_jobs::Shard::default(),
        };
        let (t0, c0) = (Instant::now(), behave_geom::timing::cpu_secs());
        let mut run = RowRun::default();
        for s in track(capture, &bodies, &prior, &opts)? {
            let s = s?;
            run.frames += s.fitted + s.resumed;
            run.failed += s.failed.len();
        }
        // Predicted contacts, as `behave track` writes them (the 2 cm rule on the fitted meshes
        // for fit-input, the network's contacts for behave), so every row scores contacts.
        let rule = match opts.method.predictor() {
            Some(p) => crate::pred_contacts::Rule::Network(p),
            None => crate::pred_contacts::Rule::Distance,
        };
        let body_for = |s: &behave_data::Sequence| Ok(bodies.for_gender(s.gender()).clone());
        crate::pred_contacts::write_sequences(
            capture,
            opts.sequences.as_deref().unwrap_or_default(),
            pred,
            opts.method.name(),
            &body_for,
            rule,
            None,
            behave_data::contacts::CONTACT_THRESHOLD,
            false,
            &|| {},
        )?;
        run.wall_s = t0.elapsed().as_secs_f64();
        run.cpu_s = behave_geom::timing::cpu_secs() - c0;
        Ok(run)
    }

    fn evaluate(&self, pred: &Path, method: &str) -> anyhow::Result<behave_eval::Report> {
        let mut ec = behave_eval::EvalConfig::new(pred, &self.dataset, method);
        ec.split = self.split.clone();
        ec.protocol = behave_eval::Protocol::parse(&self.protocol).map_err(anyhow::Error::msg)?;
        if self.model != "open" {
            ec.model = Some(self.model.clone());
        }
        behave_eval::evaluate(&ec).with_context(|| format!("evaluating {}", pred.display()))
    }
}

/// A row's earlier results when its fingerprint matches and it finished.
fn read_finished(
    fp_path: &Path,
    run_path: &Path,
    eval_path: &Path,
    want: &Fingerprint,
) -> Option<(RowRun, behave_eval::Report)> {
    let fp: Fingerprint = serde_json::from_slice(&std::fs::read(fp_path).ok()?).ok()?;
    if &fp != want {
        return None;
    }
    let run: RowRun = serde_json::from_slice(&std::fs::read(run_path).ok()?).ok()?;
    let eval = serde_json::from_slice(&std::fs::read(eval_path).ok()?).ok()?;
    Some((run, eval))
}
