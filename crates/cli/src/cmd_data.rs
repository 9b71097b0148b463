//! `behave info`, `behave lift`, `behave contacts`: survey a BEHAVE-layout dataset, lift masked
//! RGB-D to fused point clouds, and annotate contacts. Parallel (rayon), with progress bars,
//! resumable (finished outputs are skipped unless `--force`) and atomic (every output goes
//! through `behave_jobs::atomic_write`). A failing frame does not stop the batch: the failures
//! are listed at the end and the exit status is non-zero.

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::{Context, bail};
use behave_data::batch::{self, BatchSummary};
use behave_data::contacts::ContactOptions;
use behave_data::lift::LiftOptions;
use behave_data::{Capture, Sequence};

/// `behave info DATASET [--seq S] [--deep]`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Dataset root (holding `sequences/`, `calibs/`, `objects/`).
    dataset: PathBuf,
    /// Only this sequence.
    #[arg(long)]
    seq: Option<String>,
    /// Also decode every image (empty masks, corrupt files) and parse fits, keypoints and npz.
    #[arg(long)]
    deep: bool,
    /// List every problem instead of the first few per sequence.
    #[arg(long)]
    all: bool,
}

/// `behave lift DATASET [--seq S] [--frames a..b] [--force]`.
#[derive(clap::Args, Debug)]
pub struct LiftArgs {
    /// Dataset root.
    dataset: PathBuf,
    /// Only this sequence.
    #[arg(long)]
    seq: Option<String>,
    /// Frame range in seconds or frame names, inclusive: `3..10`, `t0003.000..t0010.000`, `5..`.
    #[arg(long)]
    frames: Option<String>,
    /// Recompute frames whose clouds already exist.
    #[arg(long)]
    force: bool,
    /// Voxel size for downsampling, metres (default: keep every point).
    #[arg(long)]
    voxel: Option<f32>,
    /// Skip BEHAVE's median-box filter.
    #[arg(long)]
    no_filter: bool,
    /// Process only shard `i/n` of the frames (else from Slurm / Kubernetes array variables).
    #[arg(long)]
    shard: Option<String>,
}

/// `behave contacts DATASET [--seq S] [--model open|PATH] [--force]`.
#[derive(clap::Args, Debug)]
pub struct ContactsArgs {
    /// Dataset root.
    dataset: PathBuf,
    /// Only this sequence.
    #[arg(long)]
    seq: Option<String>,
    /// Body model: `open` (the open body of each sequence's gender), `open-male`, `open-female`,
    /// or an SMPL-H / SMPL `.pkl` / `.npz` file.
    #[arg(long, default_value = "open")]
    model: String,
    /// Frame range (as for `behave lift`).
    #[arg(long)]
    frames: Option<String>,
    /// Samples on the object surface (BEHAVE: 10000).
    #[arg(long, default_value_t = behave_data::contacts::CONTACT_SAMPLES)]
    samples: usize,
    /// Contact threshold on the signed distance, metres (BEHAVE: 0.02).
    #[arg(long, default_value_t = behave_data::contacts::CONTACT_THRESHOLD)]
    threshold: f32,
    /// Sampling seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Recompute frames whose contact file already exists.
    #[arg(long)]
    force: bool,
    /// Process only shard `i/n` of the frames.
    #[arg(long)]
    shard: Option<String>,
}

/// Parses `a..b` (seconds or frame names; either end may be empty) into an inclusive range.
fn parse_range(s: &str) -> anyhow::Result<(f64, f64)> {
    let (a, b) = s.split_once("..").with_context(|| format!("--frames `{s}`: expected `a..b`"))?;
    let end = |x: &str, default: f64| -> anyhow::Result<f64> {
        let x = x.trim();
        if x.is_empty() {
            return Ok(default);
        }
        let x = x.strip_prefix('t').unwrap_or(x);
        x.parse::<f64>().with_context(|| format!("--frames `{s}`: `{x}` is not a time in seconds"))
    };
    let (a, b) = (end(a, f64::NEG_INFINITY)?, end(b, f64::INFINITY)?);
    if a > b {
        bail!("--frames `{s}`: empty range");
    }
    Ok((a, b))
}

fn open_sequences(capture: &Capture, only: Option<&str>) -> anyhow::Result<Vec<Sequence>> {
    let names: Vec<&String> =
        capture.sequences.iter().filter(|n| only.is_none_or(|o| o == n.as_str())).collect();
    if names.is_empty() {
        match only {
            Some(o) => bail!("{}: no sequence `{o}` (with an info.json)", capture.root.display()),
            None => bail!("{}: no sequences", capture.root.display()),
        }
    }
    names.into_iter().map(|n| capture.sequence(n).map_err(anyhow::Error::from)).collect()
}

fn print_summary(what: &str, s: &BatchSummary) -> anyhow::Result<()> {
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{what}: {} done, {} skipped (already done), {} failed",
        s.done,
        s.skipped,
        s.failed.len()
    );
    if !s.failed.is_empty() {
        eprintln!("failed frames:");
        for f in &s.failed {
            eprintln!("  {}: {}", f.frame, f.error);
        }
        bail!("{} of {} frames failed", s.failed.len(), s.done + s.skipped + s.failed.len());
    }
    Ok(())
}

/// Runs `behave info`.
pub fn run_info(args: InfoArgs) -> anyhow::Result<()> {
    let capture = Capture::open(&args.dataset)?;
    let total: usize = capture
        .sequences
        .iter()
        .filter(|n| args.seq.as_deref().is_none_or(|o| o == n.as_str()))
        .filter_map(|n| std::fs::read_dir(capture.paths().sequence_dir(n)).ok().map(|d| d.count()))
        .sum();
    let pb = behave_jobs::progress::bar(total as u64, "info");
    let tick = || pb.inc(1);
    let rep = behave_data::report::capture_report(&capture, args.seq.as_deref(), args.deep, &tick);
    pb.finish_and_clear();
    let limit = if args.all { usize::MAX } else { 5 };
    println!("dataset {}", capture.root.display());
    println!(
        "{} sequences, {} frames ({} keyframes), objects folder: {} ({}), subjects: {}",
        rep.sequences.len(),
        rep.sequences.iter().map(|s| s.frames).sum::<usize>(),
        rep.sequences.iter().map(|s| s.keyframes).sum::<usize>(),
        rep.objects.len(),
        rep.objects.join(", "),
        rep.subjects().join(", ")
    );
    match (&rep.split, &rep.split_error) {
        (Some((tr, te)), _) => println!("split.json: {tr} train, {te} test"),
        (None, Some(e)) => println!("split.json: {e}"),
        (None, None) => println!("split.json: absent"),
    }
    let list = |label: &str, items: &[String]| {
        if items.is_empty() {
            return;
        }
        println!("    {label} ({}):", items.len());
        for i in items.iter().take(limit) {
            println!("      {i}");
        }
        if items.len() > limit {
            println!("      ... {} more (--all)", items.len() - limit);
        }
    };
    for s in &rep.sequences {
        println!(
            "  {}: {} frames ({} keyframes), cameras {:?}, object {}, {} {}, fits {} person / {} object{}",
            s.name,
            s.frames,
            s.keyframes,
            s.kinects,
            s.object,
            s.subject.as_deref().unwrap_or("?"),
            s.gender,
            s.person_fits,
            s.object_fits,
            if s.has_30fps { ", 30 fps npz" } else { "" }
        );
        if let Some(e) = &s.calibration_error {
            println!("    calibration: {e}");
        }
        list("missing", &s.missing);
        list("malformed", &s.malformed);
        list("empty masks", &s.empty_masks);
        list("empty clouds", &s.empty_clouds);
    }
    for b in rep.broken.iter().chain(&rep.bad_templates) {
        println!("  error: {b}");
    }
    let n = rep.problems();
    if n > 0 {
        println!("{n} problems found");
    } else {
        println!(
            "no problems found{}",
            if args.deep { "" } else { " (quick check; --deep decodes masks and fits)" }
        );
    }
    Ok(())
}

/// Runs `behave lift`.
pub fn run_lift(args: LiftArgs) -> anyhow::Result<()> {
    let capture = Capture::open(&args.dataset)?;
    let range = args.frames.as_deref().map(parse_range).transpose()?;
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let base =
        LiftOptions { voxel: args.voxel, no_filter: args.no_filter, ..LiftOptions::default() };
    let seqs = open_sequences(&capture, args.seq.as_deref())?;
    let work: Vec<_> =
        seqs.iter().map(|s| (s, shard.select(&batch::select_frames(s, range)))).collect();
    let pb = behave_jobs::progress::bar(work.iter().map(|(_, f)| f.len() as u64).sum(), "lift");
    let tick = || pb.inc(1);
    let mut total = BatchSummary::default();
    for (seq, frames) in work {
        let opts = batch::lift_options_for(&capture, seq, &base);
        match batch::lift_sequence(seq, &frames, &opts, args.force, &tick) {
            Ok(s) => total.merge(s),
            Err(e) => {
                pb.inc(frames.len() as u64);
                total.failed.extend(frames.iter().map(|f| batch::FrameFailure {
                    frame: format!("{}/{}", seq.name, f.name),
                    error: e.to_string(),
                }));
            }
        }
    }
    pb.finish_and_clear();
    print_summary("lift", &total)
}

/// Runs `behave contacts`.
pub fn run_contacts(args: ContactsArgs) -> anyhow::Result<()> {
    let capture = Capture::open(&args.dataset)?;
    let range = args.frames.as_deref().map(parse_range).transpose()?;
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let opts = ContactOptions { samples: args.samples, threshold: args.threshold, seed: args.seed };
    let seqs = open_sequences(&capture, args.seq.as_deref())?;
    let work: Vec<_> =
        seqs.iter().map(|s| (s, shard.select(&batch::select_frames(s, range)))).collect();
    let pb = behave_jobs::progress::bar(work.iter().map(|(_, f)| f.len() as u64).sum(), "contacts");
    let tick = || pb.inc(1);
    let mut bodies: HashMap<String, behave_body::Body> = HashMap::new();
    let mut total = BatchSummary::default();
    for (seq, frames) in work {
        // `open` follows each sequence's gender, as BEHAVE's SMPL-H fits do.
        let spec = if args.model == "open" {
            format!("open-{}", behave_data::layout::gender_str(seq.gender()))
        } else {
            args.model.clone()
        };
        if !bodies.contains_key(&spec) {
            let b = behave_body::resolve(&spec)
                .with_context(|| format!("loading body model `{spec}`"))?;
            bodies.insert(spec.clone(), b);
        }
        let body = &bodies[&spec];
        match batch::contacts_sequence(&capture, seq, &frames, body, &opts, args.force, &tick) {
            Ok(s) => total.merge(s),
            Err(e) => {
                pb.inc(frames.len() as u64);
                total.failed.extend(frames.iter().map(|f| batch::FrameFailure {
                    frame: format!("{}/{}", seq.name, f.name),
                    error: e.to_string(),
                }));
            }
        }
    }
    pb.finish_and_clear();
    print_summary("contacts", &total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_range("3..10").unwrap(), (3.0, 10.0));
        assert_eq!(parse_range("t0003.000..t0004.033").unwrap(), (3.0, 4.033));
        assert_eq!(parse_range("5..").unwrap(), (5.0, f64::INFINITY));
        assert!(parse_range("10..3").is_err());
        assert!(parse_range("3-10").is_err());
        assert!(parse_range("a..b").is_err());
    }
}
