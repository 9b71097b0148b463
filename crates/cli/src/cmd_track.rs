//! `behave track`: fit the body and the object to every frame and write BEHAVE-layout fits that
//! `behave eval --pred` reads. Methods: `fit-input` (the templates fitted to the input, paper §5)
//! and `behave` (the same plus the network-guided terms of BEHAVE's fitting, §6.1 of the format
//! reference: predicted correspondences, predicted object distance, predicted object axes).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use behave_fit::FitConfig;
use behave_fit::prior::PosePrior;
use behave_fit::track::{Bodies, Method, TrackOptions, track};

/// Arguments of `behave track`.
#[derive(clap::Args, Debug)]
pub struct TrackArgs {
    /// Dataset root (with `sequences/`, `calibs/`, `objects/`).
    #[arg(required_unless_present = "print_config")]
    pub dataset: Option<PathBuf>,
    /// Only this sequence (repeatable); default: every sequence.
    #[arg(long = "seq")]
    pub seq: Vec<String>,
    /// Method: `fit-input` (fit the body and object templates directly to the input) or
    /// `behave` (also run the network once per frame and add its guided terms).
    #[arg(long, default_value = "fit-input")]
    pub method: String,
    /// Network weights for `--method behave`: a run folder of `behave train` or its `model.bpk`
    /// (with the `model.json` sidecar); default: the weights shipped in the binary.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Output root (default: `<DATASET>/recon` for `fit-input`, `<DATASET>/recon-behave` for
    /// `behave`: the per-sequence npz files carry no method name, so methods need their own roots).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, default_value = "open", help = crate::models::MODEL_HELP)]
    pub model: String,
    /// Shard `i/n` of the sequence list (else SLURM_ARRAY_TASK_ID/COUNT or JOB_COMPLETION_INDEX).
    #[arg(long)]
    pub shard: Option<String>,
    /// Refit frames whose outputs exist.
    #[arg(long)]
    pub force: bool,
    /// Fitting configuration (TOML or JSON; missing fields take the defaults, an empty file
    /// means all defaults; `--print-config` shows them).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the full default fitting configuration as TOML (a comment per field) and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// Reads `--config`: an empty (or whitespace-only) file means the defaults.
pub fn load_config(path: Option<&std::path::Path>) -> anyhow::Result<FitConfig> {
    let Some(p) = path else { return Ok(FitConfig::default()) };
    let text =
        std::fs::read_to_string(p).with_context(|| format!("reading --config {}", p.display()))?;
    if text.trim().is_empty() {
        return Ok(FitConfig::default());
    }
    Ok(FitConfig::load(p)?)
}

/// Options shared with `behave demo`: parse the method, config and model.
pub fn prepare(args: &TrackArgs) -> anyhow::Result<(Bodies, PosePrior, TrackOptions)> {
    let method = match (args.method.as_str(), &args.weights) {
        ("fit-input", None) => Method::FitInput,
        ("fit-input", Some(_)) => anyhow::bail!("--weights applies to --method behave only"),
        ("behave", w) => Method::Behave(Arc::new(crate::cmd_net::load_predictor(w.as_deref())?.0)),
        (m, _) => anyhow::bail!("unknown method `{m}`; available: fit-input, behave"),
    };
    let cfg = load_config(args.config.as_deref())?;
    crate::models::check(&args.model)?;
    let body =
        Bodies::resolve(&args.model).with_context(|| format!("body model `{}`", args.model))?;
    let prior = PosePrior::for_joints(body.num_joints());
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let default_out = match method {
        Method::FitInput => "recon",
        Method::Behave(_) => "recon-behave",
    };
    let dataset = args.dataset.as_deref().context("a dataset root is required")?;
    let out = args.out.clone().unwrap_or_else(|| dataset.join(default_out));
    let sequences = if args.seq.is_empty() { None } else { Some(args.seq.clone()) };
    let opts = TrackOptions { method, out, force: args.force, cfg, sequences, shard };
    Ok((body, prior, opts))
}

/// Runs `behave track`.
pub fn run_track(args: TrackArgs) -> anyhow::Result<()> {
    if args.print_config {
        print!("{}", crate::config_toml::commented(&FitConfig::default())?);
        return Ok(());
    }
    let dataset = args.dataset.clone().context("a dataset root is required")?;
    let capture = behave_data::Capture::open(&dataset)?;
    crate::select::sequences(&capture, &args.seq)?;
    let (body, prior, opts) = prepare(&args)?;
    let manifest = manifest_for(&args, &opts)?;
    check_existing(&opts, &manifest)?;
    // Recorded before any frame is written, so a run killed early is guarded too.
    manifest.write(&opts.out)?;
    crate::manifest::clean_stale_tmp(&opts.out);
    println!("pose prior: {}", prior.source);
    if let Some(p) = opts.method.predictor() {
        let c = p.config();
        println!("network: `{}` ({}^3 input), {} parts", c.name, c.resolution, c.num_parts);
    }
    report_skipped(&capture, &opts);
    let results = track(&capture, &body, &prior, &opts)?;
    let mut failed = 0;
    for r in results {
        match r {
            Ok(s) => {
                let per = s.seconds / s.fitted.max(1) as f64;
                println!(
                    "{}: {} frames, {} fitted ({:.2} s/frame), {} resumed, {} partial, {} suspect, \
                     {} failed",
                    s.name,
                    s.frames,
                    s.fitted,
                    per,
                    s.resumed,
                    s.partial,
                    s.suspect.len(),
                    s.failed.len()
                );
                for (f, e) in &s.partial_frames {
                    println!("  partial {f}: {e}");
                }
                for (f, e) in &s.suspect {
                    println!("  suspect {f}: {e}");
                }
                for (f, e) in &s.failed {
                    println!("  failed {f}: {e}");
                }
                failed += s.failed.len();
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    let c = finish(&capture, &args, &opts, &body)?;
    println!("{c}");
    failed += c.failed().len();
    println!("wrote fits, contacts and manifest.json to {}", opts.out.display());
    if failed > 0 {
        anyhow::bail!("{failed} frames or sequences failed");
    }
    Ok(())
}

/// Prints what tracking will skip: sequence folders without `info.json` and sub-folders of the
/// selected sequences that are not named like BEHAVE frames.
fn report_skipped(capture: &behave_data::Capture, opts: &TrackOptions) {
    let seq_root = capture.root.join(behave_data::layout::SEQUENCES_DIR);
    if opts.sequences.is_none()
        && let Ok(rd) = std::fs::read_dir(&seq_root)
    {
        let mut lacking: Vec<String> = rd
            .flatten()
            .filter(|e| e.path().is_dir())
            .filter(|e| !e.path().join(behave_data::layout::INFO_FILE).is_file())
            .map(|e| e.path().display().to_string())
            .collect();
        lacking.sort();
        for l in lacking {
            println!("skipped sequence folder {l}: no {}", behave_data::layout::INFO_FILE);
        }
    }
    let names = opts.sequences.clone().unwrap_or_else(|| capture.sequences.clone());
    for name in opts.shard.select(&names) {
        if let Ok(seq) = capture.sequence(&name) {
            for f in seq.odd_folders() {
                println!("{name}: skipped folder `{f}`: not named like a BEHAVE frame (t0003.000)");
            }
        }
    }
}

/// The manifest of a tracking run with these arguments.
pub fn manifest_for(
    args: &TrackArgs,
    opts: &TrackOptions,
) -> anyhow::Result<crate::manifest::Manifest> {
    Ok(crate::manifest::Manifest {
        method: opts.method.name().to_string(),
        weights: match (&opts.method, &args.weights) {
            (Method::FitInput, _) => None,
            (Method::Behave(_), Some(w)) => Some(w.display().to_string()),
            (Method::Behave(_), None) => Some("shipped".into()),
        },
        model: args.model.clone(),
        config: serde_json::to_value(&opts.cfg)?,
        version: env!("CARGO_PKG_VERSION").to_string(),
        contacts: Some(
            "object samples per frame = the frame's ground-truth contact file's (else 10000)"
                .into(),
        ),
        weights_checksum: match (&opts.method, &args.weights) {
            (Method::FitInput, _) => None,
            (Method::Behave(_), None) => Some("shipped".into()),
            (Method::Behave(_), Some(w)) => {
                let file = if w.is_dir() { w.join("model.bpk") } else { w.clone() };
                Some(crate::manifest::file_checksum(&file)?)
            }
        },
        model_checksum: {
            let p = std::path::Path::new(&args.model);
            if p.is_file() { Some(crate::manifest::file_checksum(p)?) } else { None }
        },
    })
}

/// Refuses to add frames to a prediction root that was tracked with another method, body
/// model, weights or configuration (its resumed frames would not match the new ones), unless
/// `--force` refits every frame.
pub fn check_existing(opts: &TrackOptions, new: &crate::manifest::Manifest) -> anyhow::Result<()> {
    let Some(old) = crate::manifest::Manifest::read(&opts.out)? else { return Ok(()) };
    if opts.force {
        return Ok(());
    }
    let what = if old.method != new.method {
        Some(format!("method `{}`", old.method))
    } else if old.model != new.model {
        Some(format!("body model `{}`", old.model))
    } else if old.weights != new.weights {
        Some(format!("weights `{}`", old.weights.as_deref().unwrap_or("none")))
    } else if old.weights_checksum.is_some() && old.weights_checksum != new.weights_checksum {
        Some("other weights under the same path (checksum differs)".to_string())
    } else if old.model_checksum.is_some() && old.model_checksum != new.model_checksum {
        Some("another body model file under the same path (checksum differs)".to_string())
    } else if old.config != new.config {
        Some("another fitting configuration".to_string())
    } else {
        None
    };
    match what {
        Some(w) => anyhow::bail!(
            "{} was tracked with {w} ({}); pass --force to refit every frame, or choose another --out",
            opts.out.display(),
            opts.out.join(crate::manifest::MANIFEST).display()
        ),
        None if old.version != new.version => {
            eprintln!(
                "warning: {} was tracked by behave {}, this is {}; resumed frames keep the old fits",
                opts.out.display(),
                old.version,
                new.version
            );
            Ok(())
        }
        None => Ok(()),
    }
}

/// After tracking: writes `manifest.json` into the prediction root and the predicted contacts of
/// every fitted frame (module [`crate::pred_contacts`]: the network's contacts for `behave`,
/// BEHAVE's 2 cm rule on the fits for `fit-input`).
pub fn finish(
    capture: &behave_data::Capture,
    args: &TrackArgs,
    opts: &TrackOptions,
    bodies: &Bodies,
) -> anyhow::Result<ContactsDone> {
    let method = opts.method.name();
    let manifest = manifest_for(args, opts)?;
    manifest.write(&opts.out)?;
    let seqs = match &opts.sequences {
        Some(s) => s.clone(),
        None => capture.sequences.clone(),
    };
    let seqs = opts.shard.select(&seqs);
    let rule = match opts.method.predictor() {
        Some(p) => crate::pred_contacts::Rule::Network(p),
        None => crate::pred_contacts::Rule::Distance,
    };
    let n: usize =
        seqs.iter().filter_map(|s| capture.sequence(s).ok()).map(|s| s.frames.len()).sum();
    let pb = behave_jobs::progress::bar(n as u64, "contacts");
    let body_for = |s: &behave_data::Sequence| Ok(bodies.for_gender(s.gender()).clone());
    let s = crate::pred_contacts::write_sequences(
        capture,
        &seqs,
        &opts.out,
        method,
        &body_for,
        rule,
        None,
        behave_data::contacts::CONTACT_THRESHOLD,
        opts.force,
        &|| pb.inc(1),
    )?;
    pb.finish_and_clear();
    Ok(ContactsDone { summary: s, rule: opts.method.predictor().is_some() })
}

/// What [`finish`] did, printable.
pub struct ContactsDone {
    summary: crate::pred_contacts::Summary,
    rule: bool,
}

impl ContactsDone {
    /// The failures.
    pub fn failed(&self) -> &[String] {
        &self.summary.failed
    }
}

impl std::fmt::Display for ContactsDone {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.summary;
        let how = if self.rule {
            "the network's contacts (predicted within 2 cm of both surfaces)"
        } else {
            "BEHAVE's 2 cm rule on the fitted meshes"
        };
        let samples = match s.samples {
            Some((a, b)) if a == b => format!(", {a} object samples each"),
            Some((a, b)) => format!(", {a}-{b} object samples"),
            None => String::new(),
        };
        write!(
            f,
            "contacts: {} written ({how}{samples}), {} already there, {} frames without fits",
            s.written, s.skipped, s.no_fit
        )?;
        for e in &s.failed {
            write!(f, "\n  failed {e}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(method: &str, weights: Option<PathBuf>) -> TrackArgs {
        TrackArgs {
            dataset: Some(PathBuf::from("/nonexistent")),
            seq: Vec::new(),
            method: method.into(),
            weights,
            out: None,
            model: "open-male".into(),
            shard: Some("0/1".into()),
            force: false,
            config: None,
            print_config: false,
        }
    }

    #[test]
    fn methods_and_weights_are_checked() {
        let e = prepare(&args("behav", None)).unwrap_err().to_string();
        assert!(e.contains("unknown method `behav`"), "{e}");
        let e = prepare(&args("fit-input", Some("w.bpk".into()))).unwrap_err().to_string();
        assert!(e.contains("--weights"), "{e}");
        let (_, _, o) = prepare(&args("fit-input", None)).unwrap();
        assert_eq!(o.out, PathBuf::from("/nonexistent/recon"));
        // A weights file that is not one of this network's (lite sidecar, foreign bytes), and one
        // without its sidecar.
        let dir = std::env::temp_dir().join(format!("behave-track-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let w = dir.join("model.bpk");
        std::fs::write(&w, b"not burnpack").unwrap();
        let e = format!("{:#}", prepare(&args("behave", Some(w.clone()))).err().unwrap());
        assert!(e.contains("--weights") && e.contains("sidecar"), "{e}");
        let lite = serde_json::to_string(&behave_net::NetConfig::lite()).unwrap();
        std::fs::write(dir.join("model.json"), lite).unwrap();
        let e = format!("{:#}", prepare(&args("behave", Some(w))).err().unwrap());
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(e.contains("--weights") && e.contains("not a weights file"), "{e}");
    }
}
