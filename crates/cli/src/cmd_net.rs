//! `behave train` and `behave predict`: the network's command-line front end.

use std::path::PathBuf;

use anyhow::{Context, bail};
use behave_data::Capture;
use behave_net::dataset::load_samples;
use behave_net::{NetConfig, Predictor, QuerySpec, TrainConfig};

/// Arguments of `behave train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Dataset root in BEHAVE layout with fits (e.g. from `behave synth`).
    #[arg(long)]
    pub data: PathBuf,
    /// Network configuration: `tiny`, `lite` (CPU default) or `paper`.
    #[arg(long, default_value = "lite")]
    pub config: String,
    /// Run folder (weights, logs, loss curve, sample cache).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue a run in `--out`.
    #[arg(long)]
    pub resume: bool,
    /// Epochs.
    #[arg(long, default_value_t = 10)]
    pub epochs: usize,
    /// Query points per sample and step.
    #[arg(long, default_value_t = 20000)]
    pub points: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Body model of the fits: `open`, `open-male`, `open-female` or a model file.
    #[arg(long, default_value = "open")]
    pub model: String,
    /// Compute device: `flex` (CPU) or `wgpu` (GPU; needs a build with `--features wgpu`).
    #[arg(long, default_value = "flex")]
    pub device: String,
}

/// Runs `behave train`.
pub fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    let net = NetConfig::by_name(&a.config)
        .with_context(|| format!("unknown --config `{}` (tiny, lite, paper)", a.config))?;
    let capture = Capture::open(&a.data)?;
    let split = capture.split()?.context("the dataset has no split.json")?;
    let body = behave_body::resolve(&a.model)?;
    let spec = QuerySpec::default();
    let cache = a.out.join("cache");
    let load = |seqs: &[String], what: &str| -> anyhow::Result<Vec<behave_net::TrainingSample>> {
        let n: usize =
            seqs.iter().filter_map(|s| capture.sequence(s).ok()).map(|s| s.frames.len()).sum();
        let pb = behave_jobs::progress::bar(n as u64, what);
        let (samples, failed) =
            load_samples(&capture, &body, seqs, &cache, &spec, a.seed, false, &|| pb.inc(1))?;
        pb.finish();
        for f in &failed {
            eprintln!("warning: {}: {}", f.frame, f.error);
        }
        Ok(samples)
    };
    let train_set = load(&split.train, "train data")?;
    let val_set = load(&split.test, "val data")?;
    if train_set.is_empty() {
        bail!("no usable training frames in {}", a.data.display());
    }
    let mut cfg = TrainConfig::new(net);
    cfg.epochs = a.epochs;
    cfg.points_per_sample = a.points;
    cfg.learning_rate = a.lr;
    cfg.seed = a.seed;
    cfg.device = a.device.clone();
    behave_net::device::by_name(&cfg.device)?;
    let steps = (a.epochs * train_set.len().div_ceil(cfg.batch_size)) as u64;
    let pb = behave_jobs::progress::bar(steps, "train");
    let started = std::time::Instant::now();
    let (net, state) =
        behave_net::train(&train_set, &val_set, &cfg, &a.out, a.resume, |epoch, _, l| {
            pb.inc(1);
            pb.set_message(format!("epoch {epoch} loss {:.3}", l.total));
        })?;
    pb.finish();
    let predictor = Predictor::new(&net, cfg.net.clone());
    let metrics = behave_net::metrics::evaluate(&predictor, &val_set)?;
    let json = serde_json::json!({
        "train_frames": train_set.len(),
        "val_frames": val_set.len(),
        "epochs": state.epochs_done,
        "wall_seconds_this_invocation": started.elapsed().as_secs_f64(),
        "validation": metrics,
    });
    behave_jobs::atomic_write(
        &a.out.join("metrics.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    println!("{}", serde_json::to_string_pretty(&json)?);
    println!("weights: {}", a.out.join("model.bpk").display());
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
    /// Weights file (`model.bpk` of a run).
    #[arg(long)]
    pub weights: PathBuf,
    /// Output PLY: query points near a predicted surface, coloured by predicted part (human) or grey (object).
    #[arg(long)]
    pub out: PathBuf,
    /// Uniform query points in the 2 m grid.
    #[arg(long, default_value_t = 200_000)]
    pub points: usize,
    /// Keep points whose predicted distance is below this, metres.
    #[arg(long, default_value_t = 0.02)]
    pub threshold: f32,
}

/// Runs `behave predict`.
pub fn run_predict(a: PredictArgs) -> anyhow::Result<()> {
    use rand::{Rng, SeedableRng};
    let capture = Capture::open(&a.data)?;
    let seq = capture.sequence(&a.seq)?;
    let frame_name = match &a.frame {
        Some(f) => f.clone(),
        None => seq.frames.first().cloned().context("the sequence has no frames")?,
    };
    let frame = seq.frame(&frame_name);
    let cams: Vec<_> = seq.calibration()?.iter().map(behave_data::lift::LiftCamera::new).collect();
    let opts = behave_data::batch::lift_options_for(&capture, &seq, &Default::default());
    let lifted = behave_data::lift::lift_frame(&frame, &cams, &opts)?;
    let predictor = Predictor::load(&a.weights, None)?;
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
    println!(
        "{} of {} query points near a predicted surface -> {}",
        mesh.vertices.len(),
        a.points,
        a.out.display()
    );
    Ok(())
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
