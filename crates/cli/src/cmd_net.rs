//! `behave train` and `behave predict`: the network's command-line front end.

use std::path::PathBuf;

use anyhow::{Context, bail};
use behave_net::dataset::load_samples;
use behave_net::{NetConfig, Predictor, QuerySpec, TrainConfig};

/// Arguments of `behave train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Dataset root in BEHAVE layout with fits (e.g. from `behave synth`); repeat to train on
    /// several (their split.json train lists are joined, and their test lists).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Network configuration: `tiny`, `lite` (CPU default) or `paper`.
    #[arg(long, default_value = "lite")]
    pub config: String,
    /// Run folder (weights, logs, loss curve, sample cache); must be empty or new unless
    /// `--resume`.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in `--out` (up to `--epochs` epochs in total). Its other training
    /// settings (`--points`, `--seed`, `--steps-per-epoch`, rotation, ...) must be the run's:
    /// a resume with others is refused, so that a resumed run equals an uninterrupted one.
    #[arg(long)]
    pub resume: bool,
    /// Epochs.
    #[arg(long, default_value_t = 10, value_parser = crate::limits::usize_in(1, 1_000_000))]
    pub epochs: usize,
    /// Query points per sample and step (the logged losses are per query point, so runs with
    /// different values compare).
    #[arg(long, default_value_t = 20000,
          value_parser = crate::limits::usize_in(1, crate::limits::MAX_SAMPLES))]
    pub points: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3, value_parser = crate::limits::f64_pos(0.0, 10.0))]
    pub lr: f64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value = "open", help = crate::models::MODEL_HELP)]
    pub model: String,
    /// Compute device: `flex` (CPU) or `wgpu` (GPU; needs a build with `--features wgpu`).
    #[arg(long, default_value = "flex")]
    pub device: String,
    /// Training engine: `fast` (the host engine, CPU) or `burn` (burn's autodiff on `--device`).
    #[arg(long, default_value = "fast")]
    pub engine: String,
    /// Steps per epoch (checkpoint, log line and validation after each); default one pass over
    /// the training frames. Runs over thousands of frames use e.g. 500 to checkpoint often.
    #[arg(long)]
    pub steps_per_epoch: Option<usize>,
    /// Validation frames: only evenly spaced test sequences whose frames add up to about this many
    /// are loaded and used, after each epoch and in metrics.json (default: all test frames).
    #[arg(long)]
    pub val_frames: Option<usize>,
    /// Folder that holds the sample caches (`cache/` for the first `--data`, `cache1/`, … for
    /// the others); default `--out`. Another run's folder reuses its caches.
    #[arg(long)]
    pub cache_root: Option<PathBuf>,
    /// Largest augmentation rotation about the vertical, degrees (0 = off). In the
    /// `human-object` input frame a rotation about the vertical changes nothing the network sees.
    #[arg(long, default_value_t = 180.0)]
    pub max_rotation_deg: f32,
    /// Orientation of the network's input grid about the vertical: `human-object` (turned so
    /// that the direction from the object to the person is fixed; learns faster, see
    /// docs/network.md) or `camera` (the k1 camera's axes, as BEHAVE, and runs before session 8).
    /// Stored with the weights; inference follows it.
    #[arg(long, default_value = "human-object")]
    pub input_frame: String,
    /// Start from these weights (`.bpk` of the same `--config`, any input frame) instead of a
    /// seeded initialisation: a warm start. Adam starts afresh.
    #[arg(long)]
    pub init: Option<PathBuf>,
}

/// Refuses to train into a folder that already holds files unless `resume`.
fn check_run_folder(out: &std::path::Path, resume: bool) -> anyhow::Result<()> {
    if resume {
        if !out.join("train_state.json").is_file() {
            bail!(
                "--resume: {} holds no run (no train_state.json); leave --resume out to start one",
                out.display()
            );
        }
        return Ok(());
    }
    let entries: Vec<String> = match std::fs::read_dir(out) {
        Ok(d) => d.flatten().filter_map(|e| e.file_name().to_str().map(str::to_string)).collect(),
        Err(_) => return Ok(()),
    };
    if !entries.is_empty() {
        let mut shown = entries.clone();
        shown.sort();
        shown.truncate(5);
        bail!(
            "--out {} is not empty ({}{}): pass --resume to continue that run, or choose a new \
             folder (nothing was changed)",
            out.display(),
            shown.join(", "),
            if entries.len() > 5 { ", ..." } else { "" }
        );
    }
    Ok(())
}

/// Runs `behave train`.
pub fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    let mut net = NetConfig::by_name(&a.config)
        .with_context(|| format!("unknown --config `{}` (tiny, lite, paper)", a.config))?;
    net.input_frame = behave_net::InputFrame::by_name(&a.input_frame).with_context(|| {
        format!("unknown --input-frame `{}` (camera, human-object)", a.input_frame)
    })?;
    if let Some(init) = &a.init
        && !init.is_file()
    {
        bail!("--init {}: no such weights file", init.display());
    }
    check_run_folder(&a.out, a.resume)?;
    crate::models::check(&a.model)?;
    behave_net::device::by_name(&a.device)?;
    let engine = behave_net::train::TrainEngine::by_name(&a.engine)?;
    if !(a.max_rotation_deg.is_finite() && (0.0..=180.0).contains(&a.max_rotation_deg)) {
        bail!("--max-rotation-deg {} must be within 0..=180", a.max_rotation_deg);
    }
    if a.steps_per_epoch == Some(0) || a.val_frames == Some(0) {
        bail!("--steps-per-epoch and --val-frames must be at least 1");
    }
    let spec = QuerySpec::default();
    let mut bodies: std::collections::HashMap<String, behave_body::Body> = Default::default();
    let mut failures: Vec<String> = Vec::new();
    let (mut train_set, mut val_set) = (Vec::new(), Vec::new());
    let (mut n_train_seqs, mut n_test_seqs) = (0usize, 0usize);
    for (di, data) in a.data.iter().enumerate() {
        let capture = crate::cmd_data::open_capture(data)?;
        let split = capture.split()?.with_context(|| {
            format!(
                "{} has no split.json (train/test sequence lists); `behave synth` writes one",
                data.display()
            )
        })?;
        n_train_seqs += split.train.len();
        n_test_seqs += split.test.len();
        // One cache folder per dataset (sequence names may repeat across datasets).
        let root = a.cache_root.as_ref().unwrap_or(&a.out);
        let cache = if di == 0 { root.join("cache") } else { root.join(format!("cache{di}")) };
        let mut load =
            |seqs: &[String], what: &str| -> anyhow::Result<Vec<behave_net::TrainingSample>> {
                let opened: Vec<_> = seqs.iter().filter_map(|s| capture.sequence(s).ok()).collect();
                let n: usize = opened.iter().map(|s| s.frames.len()).sum();
                let pb = behave_jobs::progress::bar(n as u64, what);
                let mut samples = Vec::new();
                for seq in &opened {
                    // `open` follows each sequence's gender, as in `behave track`.
                    let spec_s = crate::models::for_gender(&a.model, seq.gender());
                    if !bodies.contains_key(&spec_s) {
                        bodies.insert(spec_s.clone(), crate::models::load(&spec_s)?);
                    }
                    let body = &bodies[&spec_s];
                    let names = std::slice::from_ref(&seq.name);
                    let (mut s, failed) =
                        load_samples(&capture, body, names, &cache, &spec, a.seed, false, &|| {
                            pb.inc(1)
                        })?;
                    samples.append(&mut s);
                    for f in &failed {
                        eprintln!("warning: {}: {}", f.frame, f.error);
                        failures.push(format!("{}: {}", f.frame, f.error));
                    }
                }
                pb.finish_and_clear();
                Ok(samples)
            };
        train_set.append(&mut load(&split.train, "train data")?);
        let test = match a.val_frames {
            Some(want) => {
                // Evenly spaced test sequences, as many as give about `want` frames overall.
                let per_data = want.div_ceil(a.data.len());
                let frames = |n: &String| capture.sequence(n).map(|s| s.frames.len()).unwrap_or(0);
                let mean =
                    split.test.iter().map(frames).sum::<usize>().max(1) / split.test.len().max(1);
                let k = per_data.div_ceil(mean.max(1)).min(split.test.len());
                (0..k).map(|i| split.test[i * split.test.len() / k.max(1)].clone()).collect()
            }
            None => split.test.clone(),
        };
        val_set.append(&mut load(&test, "val data")?);
    }
    let data_names = a.data.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ");
    if train_set.is_empty() {
        let why = if n_train_seqs == 0 {
            format!(
                "split.json of {data_names} has 0 training sequences (its `train` list is empty); \
                 add sequences to it (`behave synth --sequences 2` or more puts one in each list)"
            )
        } else if failures.is_empty() {
            format!(
                "the {n_train_seqs} training sequences of split.json have no frames with fits \
                 (person/fit02 and <cat>/fit01)"
            )
        } else {
            format!(
                "every training frame failed to load ({} failures, first: {})",
                failures.len(),
                failures[0]
            )
        };
        bail!("no usable training frames in {data_names}: {why}");
    }
    if val_set.is_empty() {
        eprintln!(
            "warning: no validation frames ({} test sequences in split.json): no validation \
             loss or metrics will be reported",
            n_test_seqs
        );
    }
    let mut cfg = TrainConfig::new(net);
    cfg.epochs = a.epochs;
    cfg.points_per_sample = a.points;
    cfg.learning_rate = a.lr;
    cfg.seed = a.seed;
    cfg.device = a.device.clone();
    cfg.engine = engine;
    cfg.steps_per_epoch = a.steps_per_epoch;
    cfg.max_rotation = a.max_rotation_deg.to_radians();
    cfg.init = a.init.clone();
    let per_epoch = cfg.steps_per_epoch.unwrap_or(train_set.len().div_ceil(cfg.batch_size));
    let steps = (a.epochs * per_epoch) as u64;
    let pb = behave_jobs::progress::bar(steps, "train");
    let started = std::time::Instant::now();
    let (net, state) =
        behave_net::train(&train_set, &val_set, &cfg, &a.out, a.resume, |epoch, _, l| {
            pb.inc(1);
            pb.set_message(format!("epoch {epoch} loss {:.4}/point", l.total));
        })?;
    pb.finish_and_clear();
    let predictor = Predictor::new(&net, cfg.net.clone());
    let validation = if val_set.is_empty() {
        serde_json::json!({ "status": "no validation frames" })
    } else {
        serde_json::to_value(behave_net::metrics::evaluate(&predictor, &val_set)?)?
    };
    let json = serde_json::json!({
        "train_frames": train_set.len(),
        "val_frames": val_set.len(),
        "epochs": state.epochs_done,
        "points_per_sample": a.points,
        "loss": "per query point",
        "final_train_loss": state.log.last().map(|l| l.train_loss),
        "final_val_loss": state.log.last().and_then(|l| l.val_loss),
        "wall_seconds_this_invocation": started.elapsed().as_secs_f64(),
        "validation": validation,
    });
    behave_jobs::atomic_write(
        &a.out.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    println!("{}", serde_json::to_string_pretty(&json)?);
    println!(
        "wrote {} (weights), metrics.json, log.csv and loss.png to {}",
        a.out.join("model.bpk").display(),
        a.out.display()
    );
    Ok(())
}

/// Arguments of `behave predict`.
#[derive(clap::Args, Debug)]
pub struct PredictArgs {
    /// Dataset root.
    pub data: PathBuf,
    /// Sequence name.
    #[arg(long)]
    pub seq: String,
    /// Frame folder name (e.g. `t0003.000`); default: the first frame.
    #[arg(long)]
    pub frame: Option<String>,
    /// Network weights: a run folder of `behave train` or its `model.bpk` (with the
    /// `model.json` sidecar); default: the weights shipped in the binary, as `behave track`.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Output PLY: query points near a predicted surface, coloured by predicted part (human) or grey (object).
    #[arg(long)]
    pub out: PathBuf,
    /// Uniform query points in the 2 m grid.
    #[arg(long, default_value_t = 200_000,
          value_parser = crate::limits::usize_in(1, crate::limits::MAX_SAMPLES))]
    pub points: usize,
    /// Keep points whose predicted distance is below this, metres, in (0, 1].
    #[arg(long, default_value_t = 0.02, value_parser = crate::limits::f32_in(0.0, 1.0, true))]
    pub threshold: f32,
}

/// Runs `behave predict`.
pub fn run_predict(a: PredictArgs) -> anyhow::Result<()> {
    use rand::{Rng, SeedableRng};
    let capture = crate::cmd_data::open_capture(&a.data)?;
    crate::select::sequences(&capture, std::slice::from_ref(&a.seq))?;
    let seq = capture.sequence(&a.seq)?;
    let frame_name = match &a.frame {
        Some(f) if seq.frames.contains(f) => f.clone(),
        Some(f) => bail!(
            "--frame `{f}`: sequence {} has no such frame; its frames: {}",
            seq.name,
            crate::select::list_names(&seq.frames)
        ),
        None => seq.frames.first().cloned().context("the sequence has no frames")?,
    };
    let frame = seq.frame(&frame_name);
    let cams: Vec<_> = seq.calibration()?.iter().map(behave_data::lift::LiftCamera::new).collect();
    let opts = behave_data::batch::lift_options_for(&capture, &seq, &Default::default());
    let lifted = behave_data::lift::lift_frame(&frame, &cams, &opts)?;
    let (predictor, source) = load_predictor(a.weights.as_deref())?;
    let input = predictor.input(&lifted.person.points, &lifted.object.points)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let c = input.centre;
    let query: Vec<[f32; 3]> = (0..a.points)
        .map(|_| std::array::from_fn(|k| c[k] + rng.random_range(-1.0f32..1.0)))
        .collect();
    let pred = predictor.predict(&input, &query);
    let p = predictor.config().num_parts;
    let mut mesh = behave_geom::TriMesh::default();
    let mut colors = Vec::new();
    for (i, q) in query.iter().enumerate() {
        if pred.dist_human[i] < a.threshold {
            mesh.vertices.push(*q);
            colors.push(part_colour(pred.part(i, p)));
        } else if pred.dist_object[i] < a.threshold {
            mesh.vertices.push(*q);
            colors.push([150, 150, 150]);
        }
    }
    mesh.colors = Some(colors);
    behave_geom::ply::write(&a.out, &mesh, behave_geom::ply::PlyFormat::BinaryLittleEndian)?;
    println!("network: {source}");
    println!(
        "{} of {} query points near a predicted surface -> {}",
        mesh.vertices.len(),
        a.points,
        a.out.display()
    );
    if let Some(w) = degenerate(mesh.vertices.len(), a.points, a.threshold) {
        eprintln!("warning: {w}");
    }
    Ok(())
}

/// Near-surface fraction above which a prediction is degenerate: the 2 m query cube holds a
/// person and an object, whose 2 cm shells fill a few per cent of it.
const DEGENERATE_FRACTION: f64 = 0.5;

/// A warning when the output is degenerate: (almost) every query point, or none, near a surface.
fn degenerate(near: usize, total: usize, threshold: f32) -> Option<String> {
    let f = near as f64 / total.max(1) as f64;
    if total > 0 && near == 0 {
        Some(format!(
            "no query point is predicted within {threshold} m of a surface: the weights do not \
             fit this input (wrong --weights, or clouds outside the network's grid)"
        ))
    } else if f > DEGENERATE_FRACTION {
        Some(format!(
            "{:.0} % of the query points are predicted within {threshold} m of a surface (a person \
             and an object fill a few per cent of the 2 m cube): the prediction is degenerate; \
             check --weights (an untrained or diverged run?) or lower --threshold",
            100.0 * f
        ))
    } else {
        None
    }
}

/// The predictor of `--weights`: a run folder (its `model.bpk`), a weights file, or the shipped
/// weights; with a description for the output.
pub fn load_predictor(weights: Option<&std::path::Path>) -> anyhow::Result<(Predictor, String)> {
    match weights {
        None => Ok((
            behave_net::shipped::predictor().context("the shipped network weights")?,
            "shipped weights".into(),
        )),
        Some(w) => {
            let file = if w.is_dir() { w.join("model.bpk") } else { w.to_path_buf() };
            if !file.is_file() {
                bail!(
                    "--weights {}: no such weights file{}",
                    w.display(),
                    if w.is_dir() { " (the run folder has no model.bpk)" } else { "" }
                );
            }
            let p = Predictor::load(&file, None)
                .with_context(|| format!("--weights {}", w.display()))?;
            Ok((p, format!("weights {}", file.display())))
        }
    }
}

fn part_colour(part: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 14] = [
        [230, 25, 75],
        [60, 180, 75],
        [255, 225, 25],
        [0, 130, 200],
        [245, 130, 48],
        [145, 30, 180],
        [70, 240, 240],
        [240, 50, 230],
        [210, 245, 60],
        [250, 190, 212],
        [0, 128, 128],
        [220, 190, 255],
        [170, 110, 40],
        [128, 0, 0],
    ];
    PALETTE[part % 14]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_outputs_are_flagged() {
        assert!(degenerate(3_000, 200_000, 0.02).is_none());
        assert!(degenerate(0, 200_000, 0.02).unwrap().contains("no query point"));
        assert!(degenerate(190_000, 200_000, 0.02).unwrap().contains("95 %"));
    }
}
