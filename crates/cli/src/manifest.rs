//! The manifest of a prediction root: `PRED/manifest.json`, written by `behave track`, read by
//! `behave eval`, `behave render` and `behave contacts --pred` for their defaults, so that what
//! was tracked is what gets scored and drawn.

use std::path::Path;

use anyhow::{Context, bail};
use serde::{Deserialize, Serialize};

/// File name of the manifest inside a prediction root.
pub const MANIFEST: &str = "manifest.json";

/// What produced a prediction root.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Tracking method, also the fit folder under `person/` and `<cat>/` (`fit-input`, `behave`).
    pub method: String,
    /// Network weights of `behave`: `shipped` or the path given to `--weights`; absent for
    /// `fit-input`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights: Option<String>,
    /// Body model spec the fits were made with (`open`, `open-male`, ..., or a model file).
    pub model: String,
    /// The full fitting configuration used (the `--config` file merged over the defaults).
    pub config: serde_json::Value,
    /// Version of `behave` that wrote it.
    pub version: String,
    /// Samples per predicted contact file and how that number was chosen.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contacts: Option<String>,
    /// Checksum of the weights file ([`file_checksum`]; `shipped` for the embedded weights),
    /// so that other weights under the same path are noticed; absent for `fit-input`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weights_checksum: Option<String>,
    /// Checksum of the body model file when `model` names one ([`file_checksum`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_checksum: Option<String>,
}

impl Manifest {
    /// Reads `root/manifest.json`: `Ok(None)` when there is none, an error naming the file when
    /// it is unreadable.
    pub fn read(root: &Path) -> anyhow::Result<Option<Manifest>> {
        let path = root.join(MANIFEST);
        if !path.is_file() {
            return Ok(None);
        }
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        let m = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a prediction manifest", path.display()))?;
        Ok(Some(m))
    }

    /// Writes `root/manifest.json` atomically.
    pub fn write(&self, root: &Path) -> anyhow::Result<()> {
        let path = root.join(MANIFEST);
        let text = serde_json::to_string_pretty(self)?;
        behave_jobs::atomic_write(&path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))
    }
}

/// File in a simulated dataset root (`behave synth --out`) recording what made it.
pub const SYNTH_RECORD: &str = "synth.json";

/// Checksum of a file's bytes (FNV-1a 64, hex; [`behave_jobs::fnv1a_hex`]), for
/// the records: weights and model files are identified by content, not by path.
pub fn file_checksum(path: &Path) -> anyhow::Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(behave_jobs::fnv1a_hex(&bytes))
}

/// The top-level keys whose values differ between two JSON objects (all of them when either
/// is not an object), sorted.
pub fn differing_keys(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    let (Some(a), Some(b)) = (old.as_object(), new.as_object()) else {
        return vec!["<record>".into()];
    };
    let mut keys: Vec<String> =
        a.keys().chain(b.keys()).filter(|k| a.get(*k) != b.get(*k)).cloned().collect();
    keys.sort();
    keys.dedup();
    keys
}

/// Guards a batch output root against mixing outputs of different parameters: `record` (a JSON
/// object of everything that determines the content, including the program version) is compared
/// with `root/file` from an earlier run. A difference is an error naming the differing keys,
/// unless `force` (every output is then rewritten). `existing` says whether the root already
/// holds outputs; such a root without a record is refused too (it was made by something else,
/// or by a version before records), again unless `force`. On success the record is written, before
/// any output, so that a run killed early is guarded as well.
pub fn check_and_write_record(
    root: &Path,
    file: &str,
    record: &serde_json::Value,
    existing: bool,
    force: bool,
) -> anyhow::Result<()> {
    let path = root.join(file);
    if !force {
        if path.is_file() {
            let bytes =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            let old: serde_json::Value = serde_json::from_slice(&bytes)
                .with_context(|| format!("{}: not a parameter record", path.display()))?;
            let diff = differing_keys(&old, record);
            if !diff.is_empty() {
                let show = |v: &serde_json::Value, k: &str| {
                    v.get(k).map_or("(absent)".to_string(), |x| x.to_string())
                };
                let lines: Vec<String> = diff
                    .iter()
                    .map(|k| format!("  {k}: was {}, now {}", show(&old, k), show(record, k)))
                    .collect();
                bail!(
                    "{} was made with other parameters ({}):\n{}\nits outputs would be mixed \
                     with new ones; pass --force to rewrite everything, or choose another --out",
                    root.display(),
                    path.display(),
                    lines.join("\n")
                );
            }
        } else if existing {
            bail!(
                "{} already holds outputs but no {file} recording how they were made; pass \
                 --force to rewrite everything, or choose another --out",
                root.display()
            );
        }
    }
    let text = serde_json::to_string_pretty(record)?;
    behave_jobs::atomic_write(&path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Removes the temporary files a killed run left under `root` ([`behave_jobs::stale`]) and
/// prints what it removed.
pub fn clean_stale_tmp(root: &Path) {
    let removed = behave_jobs::stale::remove_stale_tmp(root);
    if !removed.is_empty() {
        println!(
            "removed {} stale temporary file(s) left by an interrupted run under {}",
            removed.len(),
            root.display()
        );
        for p in removed.iter().take(5) {
            println!("  {}", p.display());
        }
    }
}

/// The fit folder and body model to read a prediction root with.
#[derive(Debug, Clone, PartialEq)]
pub struct Defaults {
    /// Fit folder of the person (and object, unless `--obj-fit`).
    pub fit: String,
    /// Body model spec.
    pub model: String,
    /// Where the choice came from, for the report (`manifest.json (method behave)`, ...).
    pub origin: String,
}

/// Resolves `--fit` / `--model` against the manifest of `pred` (a prediction root). With a
/// manifest, an absent `--fit` is its method and an absent `--model` its body model, and a
/// `--model` that names another body model is an error (the fits were made with the manifest's).
/// Without one, `--fit` defaults to `fit02` (the dataset's own layout) and `--model` to `open`.
pub fn resolve(pred: &Path, fit: Option<&str>, model: Option<&str>) -> anyhow::Result<Defaults> {
    match Manifest::read(pred)? {
        Some(m) => {
            if let Some(model) = model
                && model != m.model
            {
                bail!(
                    "--model `{model}` disagrees with {}: the fits were made with `{}`; \
                     leave --model out to use it",
                    pred.join(MANIFEST).display(),
                    m.model
                );
            }
            Ok(Defaults {
                fit: fit.unwrap_or(&m.method).to_string(),
                model: m.model.clone(),
                origin: format!("{} (method {})", pred.join(MANIFEST).display(), m.method),
            })
        }
        None => Ok(Defaults {
            fit: fit.unwrap_or("fit02").to_string(),
            model: model.unwrap_or("open").to_string(),
            origin: "no manifest.json: dataset layout defaults".into(),
        }),
    }
}

/// A hint for a prediction root without a manifest whose `fit` folder holds nothing: the method
/// folders that do exist under the first frame.
pub fn fit_hint(pred: &Path, seq: &str, fit: &str) -> Option<String> {
    let seq_dir = pred.join(seq);
    let first = std::fs::read_dir(&seq_dir)
        .ok()?
        .flatten()
        .filter(|e| e.path().join("person").is_dir())
        .map(|e| e.path())
        .min()?;
    let found: Vec<String> = std::fs::read_dir(first.join("person"))
        .ok()?
        .flatten()
        .filter(|e| e.path().is_dir())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| n != fit)
        .collect();
    (!found.is_empty()).then(|| {
        format!(
            "{} has no `person/{fit}` fits but has {}; pass --fit {}",
            first.display(),
            found.iter().map(|f| format!("`person/{f}`")).collect::<Vec<_>>().join(", "),
            found[0]
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_defaults_and_conflicts() {
        let dir = tempfile::tempdir().unwrap();
        let d = resolve(dir.path(), None, None).unwrap();
        assert_eq!((d.fit.as_str(), d.model.as_str()), ("fit02", "open"));
        let m = Manifest {
            method: "behave".into(),
            weights: Some("shipped".into()),
            model: "open".into(),
            config: serde_json::json!({}),
            version: "0".into(),
            contacts: None,
            weights_checksum: None,
            model_checksum: None,
        };
        m.write(dir.path()).unwrap();
        assert_eq!(Manifest::read(dir.path()).unwrap().unwrap(), m);
        let d = resolve(dir.path(), None, None).unwrap();
        assert_eq!((d.fit.as_str(), d.model.as_str()), ("behave", "open"));
        assert_eq!(resolve(dir.path(), Some("x"), Some("open")).unwrap().fit, "x");
        let e = resolve(dir.path(), None, Some("open-female")).unwrap_err().to_string();
        assert!(e.contains("disagrees") && e.contains("`open`"), "{e}");
    }

    #[test]
    fn records_refuse_other_parameters_unless_forced() {
        let dir = tempfile::tempdir().unwrap();
        let a = serde_json::json!({"seed": 0, "resolution": "640x480", "version": "1"});
        let b = serde_json::json!({"seed": 1, "resolution": "640x480", "version": "1"});
        check_and_write_record(dir.path(), SYNTH_RECORD, &a, false, false).unwrap();
        check_and_write_record(dir.path(), SYNTH_RECORD, &a, true, false).unwrap();
        let e = check_and_write_record(dir.path(), SYNTH_RECORD, &b, true, false).unwrap_err();
        let e = e.to_string();
        assert!(e.contains("seed: was 0, now 1") && e.contains("--force"), "{e}");
        assert!(!e.contains("resolution"), "only differing keys are listed: {e}");
        check_and_write_record(dir.path(), SYNTH_RECORD, &b, true, true).unwrap();
        let back: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(SYNTH_RECORD)).unwrap()).unwrap();
        assert_eq!(back, b, "--force rewrites the record");
        let other = tempfile::tempdir().unwrap();
        let e = check_and_write_record(other.path(), SYNTH_RECORD, &a, true, false).unwrap_err();
        assert!(e.to_string().contains("no synth.json"), "{e}");
    }
}
