//! `behave info`, `behave lift`, `behave contacts`: survey a BEHAVE-layout dataset, lift masked
//! RGB-D to fused point clouds, and annotate contacts. Parallel (rayon), with progress bars,
//! resumable (finished outputs are skipped unless `--force`) and atomic (every output goes
//! through `behave_jobs::atomic_write`). A failing frame does not stop the batch: the failures
//! are listed at the end and the exit status is non-zero.

use std::collections::HashMap;
use std::path::PathBuf;

use anyhow::bail;
use behave_data::batch::{self, BatchSummary};
use behave_data::contacts::ContactOptions;
use behave_data::lift::LiftOptions;
use behave_data::{Capture, Sequence};

/// `behave info DATASET [--seq S] [--deep]`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Dataset root (holding `sequences/`, `calibs/`, `objects/`); a folder that holds a
    /// dataset (such as `demo_out`) gets a suggestion.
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

/// `behave lift DATASET [--seq S] [--frames a..b] [--out DIR] [--force]`.
#[derive(clap::Args, Debug)]
pub struct LiftArgs {
    /// Dataset root.
    dataset: PathBuf,
    /// Only this sequence (repeatable).
    #[arg(long)]
    seq: Vec<String>,
    /// Frames: names and/or inclusive ranges of seconds or names, comma-separated
    /// (`3..10`, `t0003.000..t0010.000`, `5..`, `t0003.000,t0005.000`).
    #[arg(long)]
    frames: Option<String>,
    /// Write the clouds under `OUT/<seq>/<frame>/` instead of into the dataset (for read-only
    /// storage); default: the dataset's frame folders.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Recompute frames whose clouds already exist.
    #[arg(long)]
    force: bool,
    /// Voxel size for downsampling, metres, in (0, 1] (default: keep every point).
    #[arg(long, value_parser = crate::limits::f32_in(0.0, 1.0, true))]
    voxel: Option<f32>,
    /// Skip BEHAVE's median-box filter.
    #[arg(long)]
    no_filter: bool,
    /// Process only shard `i/n` of the frames (else from Slurm / Kubernetes array variables).
    #[arg(long)]
    shard: Option<String>,
}

/// `behave contacts DATASET [--seq S] [--pred PRED] [--model open|PATH] [--out DIR] [--force]`.
#[derive(clap::Args, Debug)]
pub struct ContactsArgs {
    /// Dataset root.
    dataset: PathBuf,
    /// Only this sequence (repeatable).
    #[arg(long)]
    seq: Vec<String>,
    /// A prediction root (from `behave track`): annotate its fitted meshes
    /// (`PRED/<seq>/<frame>/person/<fit>/person_fit.ply` and the object's) with BEHAVE's rule
    /// and write `<cat>_fit_contact.npz` beside the object fit, where `behave eval` scores it.
    /// Default: annotate the dataset's own fits (`person/fit02`, `<cat>/fit01`).
    #[arg(long)]
    pred: Option<PathBuf>,
    /// Fit folder in `--pred` (default: the method in `PRED/manifest.json`).
    #[arg(long, requires = "pred")]
    fit: Option<String>,
    /// Body model; with `--pred` the default is the one in `PRED/manifest.json`.
    #[arg(long, help = crate::models::MODEL_HELP)]
    model: Option<String>,
    /// Frames (as for `behave lift`).
    #[arg(long)]
    frames: Option<String>,
    /// Samples on the object surface. Default: BEHAVE's 10000 for the dataset's fits; with
    /// `--pred`, as many as the frame's ground-truth contact file has (so predicted and true
    /// contact counts compare), else 10000.
    #[arg(long, value_parser = crate::limits::usize_in(1, crate::limits::MAX_SAMPLES))]
    samples: Option<usize>,
    /// Write the contact files under `OUT/<seq>/<frame>/<cat>/fit01/` instead of into the
    /// dataset (for read-only storage; not with `--pred`, which writes into PRED).
    #[arg(long, conflicts_with = "pred")]
    out: Option<PathBuf>,
    /// Contact threshold on the signed distance, metres, in (0, 1] (BEHAVE: 0.02).
    #[arg(long, default_value_t = behave_data::contacts::CONTACT_THRESHOLD,
          value_parser = crate::limits::f32_in(0.0, 1.0, true))]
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

fn open_sequences(capture: &Capture, only: &[String]) -> anyhow::Result<Vec<Sequence>> {
    crate::select::sequences(capture, only)?
        .iter()
        .map(|n| capture.sequence(n).map_err(anyhow::Error::from))
        .collect()
}

/// `n thing` / `n things`.
pub fn plural(n: usize, thing: &str) -> String {
    if n == 1 { format!("{n} {thing}") } else { format!("{n} {thing}s") }
}

/// Opens a capture; a folder that is no dataset but holds one (`demo_out/capture`) is an error
/// that names it.
pub fn open_capture(root: &std::path::Path) -> anyhow::Result<Capture> {
    let inner = || -> Option<PathBuf> {
        std::fs::read_dir(root)
            .ok()?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.join("sequences").is_dir())
            .min()
    };
    match Capture::open(root) {
        Ok(c) if !c.sequences.is_empty() => Ok(c),
        other => match inner() {
            Some(d) => bail!(
                "{} is not a dataset root (no sequences/<name>/info.json); it contains one: try `{}`",
                root.display(),
                d.display()
            ),
            None => Ok(other?),
        },
    }
}

fn print_summary(what: &str, s: &BatchSummary, where_: &str) -> anyhow::Result<()> {
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    println!(
        "{what}: {} done, {} skipped (already done), {} failed",
        s.done,
        s.skipped,
        s.failed.len()
    );
    println!("wrote to {where_}");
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
    let capture = open_capture(&args.dataset)?;
    if let Some(s) = &args.seq {
        crate::select::sequences(&capture, std::slice::from_ref(s))?;
    }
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
        "{}, {} ({}), objects folder: {} ({}), subjects: {}",
        plural(rep.sequences.len(), "sequence"),
        plural(rep.sequences.iter().map(|s| s.frames).sum::<usize>(), "frame"),
        plural(rep.sequences.iter().map(|s| s.keyframes).sum::<usize>(), "keyframe"),
        plural(rep.objects.len(), "object"),
        rep.objects.join(", "),
        rep.subjects().join(", ")
    );
    match (&rep.split, &rep.split_error) {
        (Some((tr, te)), _) => println!(
            "split.json: {} train and {} test {}",
            tr,
            te,
            if *te == 1 { "sequence" } else { "sequences" }
        ),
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
        let fps = match s.fps {
            Some(f) if (f - f.round()).abs() < 0.05 => format!("{:.0} fps", f),
            Some(f) => format!("{f:.2} fps"),
            None => "frame rate unknown".into(),
        };
        println!(
            "  {}: {} ({}, {fps}), cameras {:?}, object {}, {} {}, fits {} person / {} object{}",
            s.name,
            plural(s.frames, "frame"),
            plural(s.keyframes, "keyframe"),
            s.kinects,
            s.object,
            s.subject.as_deref().unwrap_or("?"),
            s.gender,
            s.person_fits,
            s.object_fits,
            if s.has_30fps { ", per-sequence fit npz (smpl_fit_all / object_fit_all)" } else { "" }
        );
        if let Some(e) = &s.calibration_error {
            println!("    calibration: {e}");
        }
        list("missing", &s.missing);
        list("malformed", &s.malformed);
        list("empty masks", &s.empty_masks);
        list("empty clouds", &s.empty_clouds);
        list("skipped folders", &s.odd_folders);
    }
    for b in rep.broken.iter().chain(&rep.bad_templates) {
        println!("  error: {b}");
    }
    if !rep.tmp_files.is_empty() {
        println!(
            "  {} left by an interrupted run (removed by the next track / synth):",
            plural(rep.tmp_files.len(), "temporary file")
        );
        for t in rep.tmp_files.iter().take(limit) {
            println!("    {t}");
        }
    }
    let n = rep.problems();
    if n > 0 {
        println!("{} found", plural(n, "problem"));
        if args.deep {
            bail!("{} found by --deep", plural(n, "problem"));
        }
    } else {
        println!(
            "no problems found{}",
            if args.deep { "" } else { " (quick check; --deep decodes masks and fits)" }
        );
    }
    Ok(())
}

/// The frames of `seqs` selected by `--frames`, this shard's share.
fn work<'a>(
    seqs: &'a [Sequence],
    frames: Option<&str>,
    shard: &behave_jobs::Shard,
) -> anyhow::Result<Vec<(&'a Sequence, Vec<behave_data::Frame>)>> {
    let sel = crate::select::FrameSelection::parse(frames)?;
    let w: Vec<_> = seqs
        .iter()
        .map(|s| Ok((s, shard.select(&sel.frames(s)?))))
        .collect::<anyhow::Result<_>>()?;
    if !sel.is_all() && w.iter().all(|(_, f)| f.is_empty()) {
        bail!("--frames `{}` selects no frame", frames.unwrap_or(""));
    }
    Ok(w)
}

/// Runs `behave lift`.
pub fn run_lift(args: LiftArgs) -> anyhow::Result<()> {
    let capture = open_capture(&args.dataset)?;
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let base =
        LiftOptions { voxel: args.voxel, no_filter: args.no_filter, ..LiftOptions::default() };
    let seqs = open_sequences(&capture, &args.seq)?;
    let work = work(&seqs, args.frames.as_deref(), &shard)?;
    let pb = behave_jobs::progress::bar(work.iter().map(|(_, f)| f.len() as u64).sum(), "lift");
    let tick = || pb.inc(1);
    let mut total = BatchSummary::default();
    let out = args.out.as_deref();
    for (seq, frames) in work {
        let opts = batch::lift_options_for(&capture, seq, &base);
        match batch::lift_sequence_to(seq, &frames, &opts, args.force, out, &tick) {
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
    let where_ = match out {
        Some(o) => format!("{}/<seq>/<frame>/ (person/person.ply, <cat>/<cat>.ply)", o.display()),
        None => format!("the frame folders of {}", capture.root.join("sequences").display()),
    };
    print_summary("lift", &total, &where_)
}

/// Runs `behave contacts`.
pub fn run_contacts(args: ContactsArgs) -> anyhow::Result<()> {
    let capture = open_capture(&args.dataset)?;
    if let Some(pred) = &args.pred {
        return contacts_of_predictions(&capture, &args, pred);
    }
    let model = args.model.clone().unwrap_or_else(|| "open".into());
    crate::models::check(&model)?;
    let shard = behave_jobs::Shard::from_args_or_env(args.shard.as_deref())?;
    let opts = ContactOptions {
        samples: args.samples.unwrap_or(behave_data::contacts::CONTACT_SAMPLES),
        threshold: args.threshold,
        seed: args.seed,
    };
    let seqs = open_sequences(&capture, &args.seq)?;
    let work = work(&seqs, args.frames.as_deref(), &shard)?;
    let pb = behave_jobs::progress::bar(work.iter().map(|(_, f)| f.len() as u64).sum(), "contacts");
    let tick = || pb.inc(1);
    let mut bodies: HashMap<String, behave_body::Body> = HashMap::new();
    let mut total = BatchSummary::default();
    let out = args.out.as_deref();
    for (seq, frames) in work {
        // `open` follows each sequence's gender, as BEHAVE's SMPL-H fits do.
        let spec = crate::models::for_gender(&model, seq.gender());
        if !bodies.contains_key(&spec) {
            bodies.insert(spec.clone(), crate::models::load(&spec)?);
        }
        let body = &bodies[&spec];
        match batch::contacts_sequence_to(
            &capture, seq, &frames, body, &opts, args.force, out, &tick,
        ) {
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
    let where_ = match out {
        Some(o) => format!("{}/<seq>/<frame>/<cat>/fit01/<cat>_fit_contact.npz", o.display()),
        None => format!(
            "{}/<seq>/<frame>/<cat>/fit01/<cat>_fit_contact.npz",
            capture.root.join("sequences").display()
        ),
    };
    print_summary("contacts", &total, &where_)
}

/// `behave contacts DATASET --pred PRED`: BEHAVE's rule on the fitted meshes of a prediction root.
fn contacts_of_predictions(
    capture: &Capture,
    args: &ContactsArgs,
    pred: &std::path::Path,
) -> anyhow::Result<()> {
    if !pred.is_dir() {
        bail!("--pred {}: no such folder", pred.display());
    }
    let d = crate::manifest::resolve(pred, args.fit.as_deref(), args.model.as_deref())?;
    crate::models::check(&d.model)?;
    let seqs = crate::select::sequences(capture, &args.seq)?;
    let sel = crate::select::FrameSelection::parse(args.frames.as_deref())?;
    if !sel.is_all() {
        bail!("--frames is not supported with --pred (every fitted frame is annotated)");
    }
    let n: usize =
        seqs.iter().filter_map(|s| capture.sequence(s).ok()).map(|s| s.frames.len()).sum();
    let pb = behave_jobs::progress::bar(n as u64, "contacts");
    let body_for = |s: &Sequence| crate::models::load_for(&d.model, s.gender());
    let s = crate::pred_contacts::write_sequences(
        capture,
        &seqs,
        pred,
        &d.fit,
        &body_for,
        crate::pred_contacts::Rule::Distance,
        args.samples,
        args.threshold,
        args.force,
        &|| pb.inc(1),
    )?;
    pb.finish_and_clear();
    println!(
        "contacts of {} (`{}` fits, BEHAVE's rule): {} written, {} already there, {} frames without fits",
        pred.display(),
        d.fit,
        s.written,
        s.skipped,
        s.no_fit
    );
    println!("wrote to {}/<seq>/<frame>/<cat>/{}/<cat>_fit_contact.npz", pred.display(), d.fit);
    if s.written + s.skipped == 0 {
        bail!(
            "no fitted meshes `person/{}/person_fit.ply` + `<cat>/{}/<cat>_fit.ply` in {}",
            d.fit,
            d.fit,
            pred.display()
        );
    }
    if !s.failed.is_empty() {
        for f in &s.failed {
            eprintln!("  {f}");
        }
        bail!("{} frames failed", s.failed.len());
    }
    Ok(())
}
