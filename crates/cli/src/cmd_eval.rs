//! `behave eval`, `behave render`, `behave plot`: score predictions in BEHAVE's layout against a
//! dataset (BEHAVE / CHORE / window protocols), draw them over the camera images, and plot an
//! evaluation JSON. Every output file is written atomically (`behave_jobs::atomic_write`).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use behave_data::Capture;
use behave_eval::{EvalConfig, Protocol};

/// `behave eval --pred PRED --data DATASET [--split ..] [--protocol ..] [--json F] [--markdown F]`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Prediction folder mirroring the dataset's `sequences/` (`PRED/<seq>/<frame>/person/<fit>/...`).
    #[arg(long)]
    pred: PathBuf,
    /// Dataset root with the ground truth (`sequences/`, `objects/`, `split.json`).
    #[arg(long)]
    data: PathBuf,
    /// Sequences of `split.json` to score: `test`, `train` or `all` (all when there is no split).
    #[arg(long, default_value = "test")]
    split: String,
    /// `behave` (per-frame alignment), `chore` (k1 visibility ≥ 0.3), `window:N` (one alignment per
    /// N frames, the challenge's `i % N == 0`) or `vistracker:N` (VisTracker's own windows, re-aligned
    /// at i = N−1, 2N−1, …).
    #[arg(long, default_value = "behave")]
    protocol: String,
    /// Fit folder of the predicted person (`person/<fit>/person_fit.{ply,pkl}`); default: the
    /// method in `PRED/manifest.json` (written by `behave track`), else `fit02`.
    #[arg(long)]
    fit: Option<String>,
    /// Fit folder of the predicted object (default: `--fit`).
    #[arg(long)]
    obj_fit: Option<String>,
    /// Body model that poses parameter-only fits and the ground truth; default: the one in
    /// `PRED/manifest.json`, else `open`; one that disagrees with the manifest is an error.
    #[arg(long, help = crate::models::MODEL_HELP)]
    model: Option<String>,
    /// Only these sequences (repeatable).
    #[arg(long = "seq")]
    seqs: Vec<String>,
    /// Surface samples per mesh for the Chamfer distance (CHORE: 10000).
    #[arg(long, default_value_t = 10_000,
          value_parser = crate::limits::usize_in(1, crate::limits::MAX_SAMPLES))]
    chamfer_samples: usize,
    /// Seed of the Chamfer sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the full report (every frame) as JSON here (schema: docs/eval_json.md).
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the markdown table here too.
    #[arg(long)]
    markdown: Option<PathBuf>,
}

/// The evaluation configuration of the arguments (defaults from `PRED/manifest.json`).
fn config(a: &EvalArgs) -> anyhow::Result<EvalConfig> {
    if let Some(m) = &a.model {
        crate::models::check(m)?;
    }
    let d = crate::manifest::resolve(&a.pred, a.fit.as_deref(), a.model.as_deref())?;
    crate::models::check(&d.model)?;
    let mut cfg = EvalConfig::new(&a.pred, &a.data, &d.fit);
    cfg.split = a.split.clone();
    cfg.protocol = Protocol::parse(&a.protocol).map_err(anyhow::Error::msg)?;
    cfg.obj_fit = a.obj_fit.clone();
    cfg.model = (d.model != "open").then(|| d.model.clone());
    cfg.model_origin = Some(format!("fit folder `{}`; {}", d.fit, d.origin));
    cfg.sequences = (!a.seqs.is_empty()).then(|| a.seqs.clone());
    cfg.chamfer_samples = a.chamfer_samples;
    cfg.seed = a.seed;
    Ok(cfg)
}

/// Runs `behave eval`: prints the markdown table, writes the JSON / markdown files, and fails
/// when no frame could be evaluated.
pub fn run_eval(args: EvalArgs) -> anyhow::Result<()> {
    if !args.pred.is_dir() {
        bail!("prediction folder {} does not exist", args.pred.display());
    }
    let capture = crate::cmd_data::open_capture(&args.data)?;
    crate::select::sequences(&capture, &args.seqs)?;
    let cfg = config(&args)?;
    let pb = behave_jobs::progress::bar(0, "eval");
    let report = behave_eval::evaluate_with(&cfg, &|n| pb.set_length(n), &|| pb.inc(1))
        .with_context(|| format!("evaluating {}", args.pred.display()))?;
    pb.finish_and_clear();
    let md = report.markdown();
    print!("{md}");
    if let Some(n) = report.scored_from.get(behave_eval::evaluate::SOURCE_NPZ) {
        eprintln!(
            "warning: {n} frames had no per-frame fit files under `{}` and were posed from the \
             sequence npz files with body model {}",
            cfg.fit, report.body_model
        );
    }
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&report).context("serialising the report")?;
        behave_jobs::atomic_write(p, text.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    if let Some(p) = &args.markdown {
        behave_jobs::atomic_write(p, md.as_bytes())
            .with_context(|| format!("writing {}", p.display()))?;
        println!("wrote {}", p.display());
    }
    if report.frames_evaluated == 0 {
        let hint = Some(&capture)
            .and_then(|c| c.sequences.first().cloned())
            .and_then(|s| crate::manifest::fit_hint(&args.pred, &s, &cfg.fit))
            .map(|h| format!("\n  hint: {h}"))
            .unwrap_or_default();
        bail!(
            "nothing could be evaluated: {} frames missing, {} failed, {} filtered{hint}",
            report.frames_missing,
            report.frames_failed,
            report.frames_filtered
        );
    }
    Ok(())
}

/// `behave render DATASET --seq S --pred PRED --out DIR [--frames a,b,...] [--with-gt]`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Dataset root (images, calibration, templates).
    dataset: PathBuf,
    /// Sequence to render.
    #[arg(long)]
    seq: String,
    /// Prediction folder mirroring `sequences/` (the dataset's own `sequences/` shows the ground truth).
    #[arg(long)]
    pred: PathBuf,
    /// Output folder: one `<seq>_<frame>.png` per frame.
    #[arg(long)]
    out: PathBuf,
    /// Frames: names and/or ranges, comma-separated (`t0003.000,t0005.000`, `3..10`, `5..`);
    /// default: every frame of the sequence.
    #[arg(long)]
    frames: Option<String>,
    /// Fit folder of the predicted person; default: the method in `PRED/manifest.json`, else
    /// `fit02`.
    #[arg(long)]
    fit: Option<String>,
    /// Method name shown in every tile's header (default: `--fit`).
    #[arg(long)]
    method: Option<String>,
    /// Views wider than this are downscaled by an integer factor (pixels).
    #[arg(long, default_value_t = 640)]
    tile_width: u32,
    /// Also write `<seq>.gif`: the rendered frames animated (prediction row only).
    #[arg(long)]
    gif: bool,
    /// Width of the GIF in pixels (frames are downscaled to it).
    #[arg(long, default_value_t = 960)]
    gif_width: u32,
    /// Milliseconds per GIF frame.
    #[arg(long, default_value_t = 400)]
    gif_delay_ms: u32,
    /// Fit folder of the predicted object (default: `--fit`).
    #[arg(long)]
    obj_fit: Option<String>,
    /// Add a row with the ground truth.
    #[arg(long)]
    with_gt: bool,
    /// Body model for parameter-only fits; default: the one in `PRED/manifest.json`, else `open`.
    #[arg(long, help = crate::models::MODEL_HELP)]
    model: Option<String>,
}

/// Runs `behave render`: renders every requested frame; fails when any frame could not be drawn
/// (after drawing the others).
pub fn run_render(args: RenderArgs) -> anyhow::Result<()> {
    let capture = Capture::open(&args.dataset)?;
    crate::select::sequences(&capture, std::slice::from_ref(&args.seq))?;
    if let Some(m) = &args.model {
        crate::models::check(m)?;
    }
    let seq = capture.sequence(&args.seq)?;
    let d = crate::manifest::resolve(&args.pred, args.fit.as_deref(), args.model.as_deref())?;
    let body = crate::models::load_for(&d.model, seq.gender())?;
    let template = capture.template(seq.object()).ok();
    let names = crate::select::FrameSelection::parse(args.frames.as_deref())?.names(&seq)?;
    if names.is_empty() {
        bail!(
            "--frames selects no frame of {}; its frames: {}",
            seq.name,
            crate::select::list_names(&seq.frames)
        );
    }
    let fit = d.fit.clone();
    let obj_fit = args.obj_fit.clone().unwrap_or_else(|| fit.clone());
    let hint = crate::manifest::fit_hint(&args.pred, &seq.name, &fit);
    let mut opts = behave_eval::view::RenderOptions::new(&fit, &fit);
    opts.obj_fit = obj_fit;
    opts.method = args.method.clone().unwrap_or_else(|| fit.clone());
    opts.with_gt = args.with_gt;
    opts.max_tile_width = args.tile_width;
    let mut failed = Vec::new();
    for name in &names {
        let frame = seq.frame(name);
        let res = behave_eval::view::render_frame(
            &seq,
            &frame,
            &body,
            template.as_ref(),
            &args.pred,
            &opts,
        );
        match res {
            Ok(img) => {
                let path = args.out.join(format!("{}_{}.png", seq.name, name));
                behave_jobs::atomic_write(
                    &path,
                    &behave_eval::render::encode_png(&img).map_err(anyhow::Error::msg)?,
                )
                .with_context(|| format!("writing {}", path.display()))?;
                println!("{}", path.display());
            }
            Err(e) => failed.push(format!("{name}: {e}")),
        }
    }
    if args.gif {
        let mut gopts = opts.clone();
        gopts.with_gt = false;
        // Three tiles a row (2 rows for 4 cameras + the side view), drawn at their final size
        // so that the headers stay readable.
        gopts.per_row = Some(3);
        gopts.max_tile_width = (args.gif_width / 3).max(64);
        let drawn: Vec<String> = names.iter().filter(|n| seq.frames.contains(n)).cloned().collect();
        let gif = behave_eval::view::sequence_gif(
            &seq,
            &drawn,
            &body,
            template.as_ref(),
            &args.pred,
            &gopts,
            args.gif_width,
            args.gif_delay_ms,
        )
        .map_err(anyhow::Error::msg)?;
        let path = args.out.join(format!("{}.gif", seq.name));
        behave_jobs::atomic_write(&path, &gif)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("{}", path.display());
    }
    if !failed.is_empty() {
        bail!(
            "{} of {} frames not rendered:\n  {}{}",
            failed.len(),
            names.len(),
            failed.join("\n  "),
            hint.map(|h| format!("\n  hint: {h}")).unwrap_or_default()
        );
    }
    println!("wrote {} pictures to {}", names.len(), args.out.display());
    Ok(())
}

/// `behave plot --json [NAME=]EVAL.json [--json ...] --out DIR`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// An evaluation JSON written by `behave eval --json`, optionally `NAME=PATH` to name the
    /// method in legends (default: the file stem), or a file of reports keyed by method such as
    /// the demo's `metrics.json` (every method it holds, or those given with `--method`).
    /// Repeat to draw several methods on one figure.
    #[arg(long, required = true)]
    json: Vec<String>,
    /// From method-keyed files such as the demo's `metrics.json`, only these methods
    /// (repeatable; default: all of them).
    #[arg(long)]
    method: Vec<String>,
    /// Output folder for `frame_curves.png`, `object_bars.png` and `error_cdf.png`.
    #[arg(long)]
    out: PathBuf,
}

/// Reads an evaluation JSON as the figures' input: one report, or reports keyed by method (the
/// demo's `metrics.json`), of which `methods` picks some (all when empty).
fn read_errors(
    spec: &str,
    methods: &[String],
) -> anyhow::Result<Vec<behave_eval::plot::MethodErrors>> {
    let (name, path) = match spec.split_once('=') {
        Some((n, p)) if !n.is_empty() && !Path::new(spec).exists() => {
            (n.to_string(), PathBuf::from(p))
        }
        _ => {
            let p = PathBuf::from(spec);
            (p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(), p)
        }
    };
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_slice(&bytes).with_context(|| format!("{}: not JSON", path.display()))?;
    let err = |e: String| anyhow::anyhow!("{}: {e}", path.display());
    if v.get("per_frame").is_some() {
        return Ok(vec![behave_eval::plot::MethodErrors::from_json(&name, &v).map_err(err)?]);
    }
    let keyed = v
        .as_object()
        .filter(|m| !m.is_empty() && m.values().all(|r| r.get("per_frame").is_some()))
        .with_context(|| format!("{}: not an evaluation report", path.display()))?;
    let names = keyed.keys().cloned().collect::<Vec<_>>().join(", ");
    if let Some(m) = methods.iter().find(|m| !keyed.contains_key(*m)) {
        bail!("{}: no method `{m}` (it has {names})", path.display());
    }
    keyed
        .iter()
        .filter(|(k, _)| methods.is_empty() || methods.contains(k))
        .map(|(k, r)| behave_eval::plot::MethodErrors::from_json(k, r).map_err(err))
        .collect()
}

/// Runs `behave plot`: per-frame error curves, per-object bars and error CDFs of every method.
pub fn run_plot(args: PlotArgs) -> anyhow::Result<()> {
    let mut methods = Vec::new();
    for s in &args.json {
        methods.extend(read_errors(s, &args.method)?);
    }
    write_plots(&methods, &args.out, "")
}

/// Writes the three figures of `methods` into `out` as `<prefix>frame_curves.png`,
/// `<prefix>object_bars.png` and `<prefix>error_cdf.png`, printing each path.
pub fn write_plots(
    methods: &[behave_eval::plot::MethodErrors],
    out: &Path,
    prefix: &str,
) -> anyhow::Result<()> {
    use behave_eval::plot;
    type Draw = fn(&[plot::MethodErrors]) -> Result<Vec<u8>, String>;
    let figs: [(&str, Draw); 3] = [
        ("frame_curves.png", plot::frame_curves_png),
        ("object_bars.png", plot::object_bars_png),
        ("error_cdf.png", plot::error_cdf_png),
    ];
    for (name, draw) in figs {
        let png = draw(methods).map_err(anyhow::Error::msg)?;
        let path = out.join(format!("{prefix}{name}"));
        behave_jobs::atomic_write(&path, &png)
            .with_context(|| format!("writing {}", path.display()))?;
        println!("{}", path.display());
    }
    Ok(())
}
