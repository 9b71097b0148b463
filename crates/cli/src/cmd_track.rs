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
    pub dataset: PathBuf,
    /// Only this sequence (repeatable); default: every sequence.
    #[arg(long = "seq")]
    pub seq: Vec<String>,
    /// Method: `fit-input` (fit the body and object templates directly to the input) or
    /// `behave` (also run the network once per frame and add its guided terms).
    #[arg(long, default_value = "fit-input")]
    pub method: String,
    /// Network weights for `--method behave` (`model.bpk` with its `model.json` sidecar, from
    /// `behave train`); default: the weights shipped in the binary.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Output root (default: `<DATASET>/recon` for `fit-input`, `<DATASET>/recon-behave` for
    /// `behave`: the per-sequence npz files carry no method name, so methods need their own roots).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Body model: `open` (the committed open body of each sequence's gender), `open-male`,
    /// `open-female`, `open-neutral`, or a model file (.pkl/.npz).
    #[arg(long, default_value = "open")]
    pub model: String,
    /// Shard `i/n` of the sequence list (else SLURM_ARRAY_TASK_ID/COUNT or JOB_COMPLETION_INDEX).
    #[arg(long)]
    pub shard: Option<String>,
    /// Refit frames whose outputs exist.
    #[arg(long)]
    pub force: bool,
    /// Fitting configuration (TOML or JSON; missing fields take the defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Options shared with `behave demo`: parse the method, config and model.
pub fn prepare(args: &TrackArgs) -> anyhow::Result<(Bodies, PosePrior, TrackOptions)> {
    let method = match (args.method.as_str(), &args.weights) {
        ("fit-input", None) => Method::FitInput,
        ("fit-input", Some(_)) => anyhow::bail!("--weights applies to --method behave only"),
        ("behave", Some(w)) => Method::Behave(Arc::new(
            behave_net::Predictor::load(w, None)
                .with_context(|| format!("--weights {}", w.display()))?,
        )),
        ("behave", None) => Method::Behave(Arc::new(
            behave_net::shipped::predictor().context("the shipped network weights")?,
        )),
        (m, _) => anyhow::bail!("unknown method `{m}`; available: fit-input, behave"),
    };
    let cfg = match &args.config {
        Some(p) => FitConfig::load(p)?,
        None => FitConfig::default(),
    };
    let body =
        Bodies::resolve(&args.model).with_context(|| format!("body model `{}`", args.model))?;
    let prior = PosePrior::for_joints(body.num_joints());
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let default_out = match method {
        Method::FitInput => "recon",
        Method::Behave(_) => "recon-behave",
    };
    let out = args.out.clone().unwrap_or_else(|| args.dataset.join(default_out));
    let sequences = if args.seq.is_empty() { None } else { Some(args.seq.clone()) };
    let opts = TrackOptions { method, out, force: args.force, cfg, sequences, shard };
    Ok((body, prior, opts))
}

/// Runs `behave track`.
pub fn run_track(args: TrackArgs) -> anyhow::Result<()> {
    let capture = behave_data::Capture::open(&args.dataset)?;
    let (body, prior, opts) = prepare(&args)?;
    println!("pose prior: {}", prior.source);
    if let Some(p) = opts.method.predictor() {
        let c = p.config();
        println!("network: `{}` ({}^3 input), {} parts", c.name, c.resolution, c.num_parts);
    }
    let results = track(&capture, &body, &prior, &opts)?;
    let mut failed = 0;
    for r in results {
        match r {
            Ok(s) => {
                let per = s.seconds / s.fitted.max(1) as f64;
                println!(
                    "{}: {} frames, {} fitted ({:.2} s/frame), {} resumed, {} partial, {} failed",
                    s.name,
                    s.frames,
                    s.fitted,
                    per,
                    s.resumed,
                    s.partial,
                    s.failed.len()
                );
                for (f, e) in &s.failed {
                    println!("  {f}: {e}");
                }
                failed += s.failed.len();
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    println!("outputs in {}", opts.out.display());
    if failed > 0 {
        anyhow::bail!("{failed} frames or sequences failed");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(method: &str, weights: Option<PathBuf>) -> TrackArgs {
        TrackArgs {
            dataset: PathBuf::from("/nonexistent"),
            seq: Vec::new(),
            method: method.into(),
            weights,
            out: None,
            model: "open-male".into(),
            shard: Some("0/1".into()),
            force: false,
            config: None,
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
