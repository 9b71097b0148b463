//! `behave track`: fit the body and the object to every frame ("fit to input", paper §5) and
//! write BEHAVE-layout fits that `behave eval --pred` reads.

use std::path::PathBuf;

use anyhow::Context;
use behave_fit::FitConfig;
use behave_fit::prior::PosePrior;
use behave_fit::track::{Bodies, TrackOptions, track};

/// Arguments of `behave track`.
#[derive(clap::Args, Debug)]
pub struct TrackArgs {
    /// Dataset root (with `sequences/`, `calibs/`, `objects/`).
    pub dataset: PathBuf,
    /// Only this sequence (repeatable); default: every sequence.
    #[arg(long = "seq")]
    pub seq: Vec<String>,
    /// Method: `fit-input` (fit the body and object templates directly to the input).
    #[arg(long, default_value = "fit-input")]
    pub method: String,
    /// Output root (default: `<DATASET>/recon`).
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
    if args.method != "fit-input" {
        anyhow::bail!("unknown method `{}`; available: fit-input", args.method);
    }
    let cfg = match &args.config {
        Some(p) => FitConfig::load(p)?,
        None => FitConfig::default(),
    };
    let body =
        Bodies::resolve(&args.model).with_context(|| format!("body model `{}`", args.model))?;
    let prior = PosePrior::for_joints(body.num_joints());
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let out = args.out.clone().unwrap_or_else(|| args.dataset.join("recon"));
    let sequences = if args.seq.is_empty() { None } else { Some(args.seq.clone()) };
    let opts =
        TrackOptions { method: args.method.clone(), out, force: args.force, cfg, sequences, shard };
    Ok((body, prior, opts))
}

/// Runs `behave track`.
pub fn run_track(args: TrackArgs) -> anyhow::Result<()> {
    let capture = behave_data::Capture::open(&args.dataset)?;
    let (body, prior, opts) = prepare(&args)?;
    println!("pose prior: {}", prior.source);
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
