//! `behave demo`: the README's main job. Simulates a small capture (one test sequence on Date03,
//! 10 frames, 4 views, 640×480, the simulator's default sensor noise), tracks it with the best
//! method available (`fit-input`), evaluates it with the eval crate (BEHAVE protocol), prints the
//! metrics table, and draws overlays of the first, middle and last frames plus a per-frame error
//! plot into `<out>/pictures/`.

use std::time::Instant;

use anyhow::Context;

use crate::cmd_track::{TrackArgs, prepare};

/// Arguments of `behave demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder for the capture, fits, metrics and pictures.
    #[arg(long, default_value = "demo_out")]
    pub out: std::path::PathBuf,
    /// Random seed (same seed, same output).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs the demo.
pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    let data = args.out.join("capture");
    let recon = args.out.join("recon");
    println!("behave demo (seed {}, output {})", args.seed, args.out.display());

    println!("[1/4] simulating one Date03 test sequence: 10 frames, 4 Kinects, 640x480 ...");
    let cfg = behave_synth::SynthConfig {
        sequences: 1,
        frames: 10,
        subjects: vec![3],
        objects: vec!["boxmedium".into()],
        seed: args.seed,
        ..Default::default()
    };
    let sim = behave_synth::generate(&cfg, &data).context("simulating the capture")?;
    println!(
        "      {} ({} frames) in {}",
        sim.sequences.join(", "),
        sim.frames_written + sim.frames_skipped,
        data.display()
    );

    println!("[2/4] tracking with fit-input (fit the body and object templates to the input) ...");
    let t = Instant::now();
    let targs = TrackArgs {
        dataset: data.clone(),
        seq: Vec::new(),
        method: "fit-input".into(),
        out: Some(recon.clone()),
        model: "open".into(),
        shard: Some("0/1".into()),
        force: false,
        config: None,
    };
    let capture = behave_data::Capture::open(&data)?;
    let (bodies, prior, opts) = prepare(&targs)?;
    let mut frames = 0;
    for r in behave_fit::track::track(&capture, &bodies, &prior, &opts)? {
        let s = r?;
        frames += s.fitted + s.resumed;
        for (f, e) in &s.failed {
            println!("      {}/{f}: failed: {e}", s.name);
        }
        if s.partial > 0 {
            println!(
                "      {}: {} frames with missing inputs (see fit_info.json)",
                s.name, s.partial
            );
        }
    }
    println!("      {frames} frames in {:.1} s -> {}", t.elapsed().as_secs_f64(), recon.display());

    println!("[3/4] evaluating against the simulator's ground truth (BEHAVE protocol) ...");
    let mut ec = behave_eval::EvalConfig::new(&recon, &data, "fit-input");
    ec.split = "all".into();
    let report = behave_eval::evaluate(&ec).context("evaluating")?;
    let json = serde_json::to_string_pretty(&report)?;
    let metrics = args.out.join("metrics.json");
    behave_jobs::atomic_write(&metrics, json.as_bytes())?;
    println!("{}", report.markdown());
    println!("      metrics: {}", metrics.display());

    println!("[4/4] drawing overlays (4 views + side view, prediction above ground truth) ...");
    let pictures = args.out.join("pictures");
    let mut drawn = Vec::new();
    for name in &capture.sequences {
        let seq = capture.sequence(name)?;
        let body = behave_body::open::load(seq.gender())?;
        let template = capture.template(seq.object()).ok();
        // The first, middle and last frames.
        let n = seq.frames.len();
        let mut picks = vec![0, n / 2, n.saturating_sub(1)];
        picks.dedup();
        for k in picks.into_iter().filter(|&k| k < n) {
            let frame = seq.frame(&seq.frames[k]);
            let img = behave_eval::render::render_frame(
                &seq,
                &frame,
                &body,
                template.as_ref(),
                &recon,
                "fit-input",
                "fit-input",
                true,
            )
            .map_err(|e| anyhow::anyhow!("rendering {}/{}: {e}", seq.name, frame.name))?;
            let path = pictures.join(format!("{}_{}.png", seq.name, frame.name));
            let mut bytes = std::io::Cursor::new(Vec::new());
            img.write_to(&mut bytes, image::ImageFormat::Png)?;
            behave_jobs::atomic_write(&path, bytes.get_ref())?;
            drawn.push(path);
        }
    }
    let curves = pictures.join("frame_errors.png");
    behave_jobs::atomic_write(&curves, &behave_eval::plot::frame_curves_png(&report))?;
    for p in &drawn {
        println!("      {}", p.display());
    }
    println!(
        "      {} (per-frame v2v: body blue, object orange; light = world frame)",
        curves.display()
    );
    println!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}
