//! `behave synth`: simulate a BEHAVE-format capture with exact ground truth.

use std::path::PathBuf;

use anyhow::{Context, bail};
use behave_synth::generate::{BodyChoice, SplitChoice, SynthConfig};
use behave_synth::sensor::SensorOptions;

/// Arguments of `behave synth`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Output dataset root (BEHAVE layout: calibs/, objects/, sequences/, split.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of sequences.
    #[arg(long, default_value_t = 2,
          value_parser = crate::limits::usize_in(1, crate::limits::MAX_SEQUENCES))]
    pub sequences: usize,
    /// Frames written per sequence.
    #[arg(long, default_value_t = 5,
          value_parser = crate::limits::usize_in(1, crate::limits::MAX_FRAMES))]
    pub frames: usize,
    /// Written frame rate (1 = BEHAVE's main release; at most 30).
    #[arg(long, default_value_t = 1.0, value_parser = crate::limits::f64_pos(0.0, 30.0))]
    pub fps: f64,
    /// Image size WxH (BEHAVE is 2048x1536).
    #[arg(long, default_value = "640x480")]
    pub resolution: String,
    /// Master seed: the same seed gives identical files.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Comma-separated objects (default: all 20).
    #[arg(long, value_delimiter = ',')]
    pub objects: Vec<String>,
    /// Comma-separated subjects, `Sub03` or `3` (default: all 8).
    #[arg(long, value_delimiter = ',')]
    pub subjects: Vec<String>,
    /// Comma-separated actions (default: each object's own); each sequence takes the next one its
    /// object has in BEHAVE, and an object with none of them is an error.
    #[arg(long, value_delimiter = ',')]
    pub actions: Vec<String>,
    /// Turn off every sensor effect and the clothing (`--sensor clean`); implies --png-masks.
    #[arg(long)]
    pub clean: bool,
    /// Strength preset of the sensor effects and clothing: `clean`, `default` or `real` (the
    /// level of a real BEHAVE capture; see docs/simulator.md).
    #[arg(long, default_value = "default")]
    pub sensor: String,
    /// Comma-separated per-effect values over the preset, `effect=value`, e.g.
    /// `depth-noise=1.5,keypoint-noise=4` (effects: see `--sensor-off`).
    #[arg(long, value_delimiter = ',')]
    pub sensor_set: Vec<String>,
    /// Train/test split written to split.json: `date` (hold out Date03, BEHAVE's protocol),
    /// `date:Date05`, or `subjects:3,4,5`.
    #[arg(long, default_value = "date")]
    pub split: String,
    /// Comma-separated Kinects to render (1 to 4 of 0..3), e.g. `0,1` or `1`.
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3")]
    pub kinects: Vec<u32>,
    /// Write the person and object masks losslessly as `k{k}.person_mask.png` /
    /// `k{k}.obj_rend_mask.png` instead of the release's JPEG `.jpg` (whose compression blurs
    /// mask edges). A behave-rs extension: behave-rs and the official `get_mask_file` read them,
    /// but the official `get_person_mask` and CHORE's `get_mask` open only `.jpg`.
    #[arg(long)]
    pub png_masks: bool,
    /// Comma-separated sensor effects to turn off, the others staying on: depth-noise,
    /// dropouts, flying-pixels, dark-missing, mask-errors, mask-confusion, mask-thin,
    /// jpeg-masks, keypoint-noise, keypoint-miss, keypoint-swaps, keypoint-object, clothing.
    #[arg(long, value_delimiter = ',')]
    pub sensor_off: Vec<String>,
    /// Add lens distortion to the cameras.
    #[arg(long)]
    pub distortion: bool,
    /// Rewrite frames that already exist.
    #[arg(long)]
    pub force: bool,
    /// Body model: `open` (default) or `capsule` (fast preview body).
    #[arg(long, default_value = "open")]
    pub body: String,
    /// Simulate with this SMPL / SMPL-H model file instead (e.g. a licensed `SMPLH_MALE.pkl`;
    /// for every subject unless --model-female is given): the ground-truth meshes then have its
    /// topology (6,890 vertices), so the official SMPL-based tools apply. Overrides --body.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Model file for the female subjects (with --model; e.g. `SMPLH_FEMALE.pkl`).
    #[arg(long, requires = "model")]
    pub model_female: Option<PathBuf>,
}

fn parse_resolution(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--resolution `{s}`: expected WxH, e.g. 640x480"))?;
    let w: u32 = w.trim().parse().with_context(|| format!("--resolution `{s}`: bad width"))?;
    let h: u32 = h.trim().parse().with_context(|| format!("--resolution `{s}`: bad height"))?;
    let max = crate::limits::MAX_IMAGE_SIDE;
    if !(8..=max).contains(&w) || !(8..=max).contains(&h) {
        bail!("--resolution `{s}`: each side must be 8 to {max} pixels");
    }
    Ok((w, h))
}

fn parse_subject(s: &str) -> anyhow::Result<u32> {
    let t = s.trim();
    let digits = t.strip_prefix("Sub").or_else(|| t.strip_prefix("sub")).unwrap_or(t);
    digits.parse().with_context(|| format!("--subjects: `{s}` is not Sub01..Sub08"))
}

/// Everything that determines what `behave synth` writes (all arguments but `--out`, `--force`
/// and `--threads`; model files by checksum), plus the program version: `<out>/synth.json`.
fn record(args: &SynthArgs) -> anyhow::Result<serde_json::Value> {
    let model = |p: &Option<PathBuf>| -> anyhow::Result<serde_json::Value> {
        Ok(match p {
            Some(p) => serde_json::json!({
                "path": p.display().to_string(),
                "checksum": crate::manifest::file_checksum(p)?,
            }),
            None => serde_json::Value::Null,
        })
    };
    Ok(serde_json::json!({
        "sequences": args.sequences,
        "frames": args.frames,
        "fps": args.fps,
        "resolution": args.resolution,
        "seed": args.seed,
        "objects": args.objects,
        "subjects": args.subjects,
        "actions": args.actions,
        "clean": args.clean,
        "sensor": args.sensor,
        "sensor_set": args.sensor_set,
        "split": args.split,
        "kinects": args.kinects,
        "png_masks": args.png_masks,
        "sensor_off": args.sensor_off,
        "distortion": args.distortion,
        "body": args.body,
        "model": model(&args.model)?,
        "model_female": model(&args.model_female)?,
        "version": env!("CARGO_PKG_VERSION"),
    }))
}

/// Runs `behave synth`.
pub fn run_synth(args: SynthArgs) -> anyhow::Result<()> {
    let (width, height) = parse_resolution(&args.resolution)?;
    let existing = std::fs::read_dir(&args.out).is_ok_and(|mut d| d.next().is_some());
    crate::manifest::check_and_write_record(
        &args.out,
        crate::manifest::SYNTH_RECORD,
        &record(&args)?,
        existing,
        args.force,
    )?;
    crate::manifest::clean_stale_tmp(&args.out);
    let body = match (&args.model, args.body.as_str()) {
        (Some(m), _) => BodyChoice::Model { male: m.clone(), female: args.model_female.clone() },
        (None, "open") => BodyChoice::Open,
        (None, "capsule") => BodyChoice::Capsule,
        (None, other) => bail!("--body `{other}`: expected `open` or `capsule`"),
    };
    let preset = if args.clean { "clean" } else { args.sensor.as_str() };
    let mut sensor = SensorOptions::preset(preset).map_err(|m| anyhow::anyhow!("--sensor: {m}"))?;
    for e in args.sensor_set.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        sensor.set_str(e).map_err(|m| anyhow::anyhow!("--sensor-set: {m}"))?;
    }
    if args.png_masks {
        sensor.jpeg_masks = false;
    }
    for e in args.sensor_off.iter().map(|s| s.trim()).filter(|s| !s.is_empty()) {
        sensor.disable(e).map_err(|m| anyhow::anyhow!("--sensor-off: {m}"))?;
    }
    let split = SplitChoice::parse(&args.split)?;
    let cfg = SynthConfig {
        sequences: args.sequences,
        frames: args.frames,
        fps: args.fps,
        width,
        height,
        seed: args.seed,
        objects: args
            .objects
            .iter()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
        subjects: args.subjects.iter().map(|s| parse_subject(s)).collect::<anyhow::Result<_>>()?,
        actions: args
            .actions
            .iter()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect(),
        sensor,
        distortion: args.distortion,
        force: args.force,
        body,
        contacts: true,
        split,
        kinects: args.kinects.clone(),
    };
    let t0 = std::time::Instant::now();
    let s = behave_synth::generate(&cfg, &args.out)
        .with_context(|| format!("synth into {}", args.out.display()))?;
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "wrote {} sequences to {}: {} frames written, {} skipped (already there), {:.1} MB, {:.1} s",
        s.sequences.len(),
        args.out.display(),
        s.frames_written,
        s.frames_skipped,
        s.bytes as f64 / 1e6,
        secs
    );
    for name in &s.sequences {
        println!("  {name}");
    }
    Ok(())
}
