//! `behave view`: a sequence in 3D. `--out S.glb` writes a binary glTF with the predicted and
//! ground-truth meshes of every frame (see `behave_eval::glb`), which Blender, MeshLab and web
//! viewers open. `--out S.rrd` writes a rerun recording (cameras with their images and
//! keypoints, lifted clouds, meshes and contacts per frame; see `behave_eval::rrd`) in a build
//! with the off-by-default cargo feature `rerun`; without it, asking for one is a clear error.

use std::path::PathBuf;

use anyhow::{Context, bail};
use behave_data::Capture;

/// `behave view DATASET --seq S [--pred PRED] --out S.glb|S.rrd [--y-down]`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// Dataset root (calibration, templates, ground-truth fits).
    dataset: PathBuf,
    /// Sequence to export.
    #[arg(long)]
    seq: String,
    /// Prediction folder mirroring `sequences/` (without it: the ground truth only).
    #[arg(long)]
    pred: Option<PathBuf>,
    /// Output file: `.glb` (binary glTF) or `.rrd` (rerun recording; needs a build with
    /// `--features rerun`).
    #[arg(long)]
    out: PathBuf,
    /// Fit folder of the predicted person.
    #[arg(long, default_value = "fit02")]
    fit: String,
    /// Fit folder of the predicted object (default: `--fit`).
    #[arg(long)]
    obj_fit: Option<String>,
    /// Leave the ground-truth meshes out (with `--pred`).
    #[arg(long)]
    no_gt: bool,
    /// Keep BEHAVE's y-down world (default: turn it y-up, 180° about x, for viewers).
    #[arg(long)]
    y_down: bool,
    /// `.rrd`: voxel size the lifted clouds are downsampled to, metres (0 keeps every point).
    #[arg(long, default_value_t = 0.01)]
    voxel: f32,
    /// `.rrd`: leave the lifted clouds out (lifting reads every depth image and mask).
    #[arg(long)]
    no_clouds: bool,
    /// Seconds between frames in the glTF animation.
    #[arg(long, default_value_t = 0.5)]
    seconds_per_frame: f32,
    /// Body model for parameter-only fits (`open`, `open-male`, `open-female` or a file).
    #[arg(long, default_value = "open")]
    model: String,
}

/// Runs `behave view`.
pub fn run_view(args: ViewArgs) -> anyhow::Result<()> {
    let ext = args.out.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "glb" && ext != "rrd" {
        bail!("{}: the output must end in .glb or .rrd", args.out.display());
    }
    if ext == "rrd" && !cfg!(feature = "rerun") {
        bail!(
            "{}: this build cannot write rerun recordings: rebuild with \
             `cargo build --release --features rerun` (or write a .glb)",
            args.out.display()
        );
    }
    let capture = Capture::open(&args.dataset)?;
    let seq = capture.sequence(&args.seq)?;
    let body = if args.model == "open" {
        behave_body::open::load(seq.gender())?
    } else {
        behave_body::resolve(&args.model)?
    };
    let template = capture.template(seq.object()).ok();
    let obj_fit = args.obj_fit.clone().unwrap_or_else(|| args.fit.clone());
    #[cfg(feature = "rerun")]
    if ext == "rrd" {
        let export = behave_eval::rrd::RrdExport {
            pred: args.pred.as_deref().map(|p| (p, args.fit.as_str(), obj_fit.as_str())),
            with_gt: !args.no_gt,
            y_up: !args.y_down,
            clouds: !args.no_clouds,
            voxel: (args.voxel > 0.0).then_some(args.voxel),
            frames: None,
        };
        let w = behave_eval::rrd::write_sequence_rrd(
            &seq,
            &body,
            template.as_ref(),
            &export,
            &args.out,
        )
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("recording {}", seq.name))?;
        println!(
            "{} ({} frames, {} with a prediction, {} with ground truth, {} bytes)",
            args.out.display(),
            w.frames,
            w.pred_frames,
            w.gt_frames,
            w.bytes
        );
        return Ok(());
    }
    let export = behave_eval::glb::SequenceExport {
        pred: args.pred.as_deref().map(|p| (p, args.fit.as_str(), obj_fit.as_str())),
        with_gt: !args.no_gt,
        y_up: !args.y_down,
        seconds_per_frame: args.seconds_per_frame,
    };
    let (glb, frames) = behave_eval::glb::sequence_glb(&seq, &body, template.as_ref(), &export)
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("exporting {}", seq.name))?;
    behave_jobs::atomic_write(&args.out, &glb)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("{} ({frames} frames, {} bytes)", args.out.display(), glb.len());
    Ok(())
}
