//! `behave demo`: the README's main job. Simulates a small capture (one test sequence on Date03,
//! 10 frames, 4 views, 640×480, the simulator's default sensor noise; `--quick`: 3 frames at
//! 320×240), tracks it with `fit-input`
//! (into `<out>/recon`) and with the network-guided `behave` method and the shipped weights (into
//! `<out>/recon-behave`), evaluates both with the eval crate (BEHAVE protocol), prints the
//! `fit-input` metrics table and both methods side by side, and draws into `<out>/pictures/`
//! labelled overlays of the first, middle and last frames for both methods (prediction above the
//! ground truth), an animated GIF per method, and the per-frame curves, per-object bars and error
//! CDFs of both methods; `<out>/<seq>.glb` holds the `behave` and ground-truth meshes of every
//! frame (y-up).
//!
//! `<out>/metrics.json` holds both methods the same way, keyed by method name:
//! `{"fit-input": REPORT, "behave": REPORT}`, each REPORT in the eval JSON schema
//! (docs/eval_json.md). Both prediction roots carry a `manifest.json` and predicted contacts
//! (`track`'s post-pass), so the reports include contact precision / recall / F1.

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
    /// A small smoke run (3 frames at 320×240 instead of 10 at 640×480; same steps and outputs):
    /// checks that the demo works end to end in seconds; its numbers are not the README's.
    #[arg(long)]
    pub quick: bool,
}

/// The capture of the demo: 10 frames at 640×480, or [`Args::quick`]'s 3 frames at 320×240.
fn capture_size(quick: bool) -> (usize, u32, u32) {
    if quick { (3, 320, 240) } else { (10, 640, 480) }
}

/// Runs the demo.
pub fn run(args: Args) -> anyhow::Result<()> {
    let start = Instant::now();
    let data = args.out.join("capture");
    let recon = args.out.join("recon");
    let recon_behave = args.out.join("recon-behave");
    println!("behave demo (seed {}, output {})", args.seed, args.out.display());

    let (frames, width, height) = capture_size(args.quick);
    println!(
        "[1/5] simulating one Date03 test sequence: {frames} frames, 4 Kinects, {width}x{height}{} ...",
        if args.quick { " (--quick)" } else { "" }
    );
    let cfg = behave_synth::SynthConfig {
        sequences: 1,
        frames,
        width,
        height,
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

    let capture = behave_data::Capture::open(&data)?;
    println!("[2/5] tracking with fit-input (fit the body and object templates to the input) ...");
    track_method(&capture, &data, "fit-input", &recon)?;
    println!(
        "[3/5] tracking with behave (fit-input + the network's correspondences, object distance \
         and axes; shipped weights) ..."
    );
    track_method(&capture, &data, "behave", &recon_behave)?;

    println!("[4/5] evaluating against the simulator's ground truth (BEHAVE protocol) ...");
    let evaluate = |pred: &std::path::Path, method: &str| {
        let mut ec = behave_eval::EvalConfig::new(pred, &data, method);
        ec.split = "all".into();
        behave_eval::evaluate(&ec).with_context(|| format!("evaluating {method}"))
    };
    let report = evaluate(&recon, "fit-input")?;
    let report_b = evaluate(&recon_behave, "behave")?;
    let json = serde_json::json!({ "fit-input": &report, "behave": &report_b });
    let metrics = args.out.join("metrics.json");
    behave_jobs::atomic_write(&metrics, serde_json::to_string_pretty(&json)?.as_bytes())?;
    println!("fit-input:\n{}", report.markdown());
    println!("{}", side_by_side(&report, &report_b));
    println!("      metrics: {} (keyed by method: `fit-input`, `behave`)", metrics.display());

    println!(
        "[5/5] drawing overlays (4 views + side view; fit-input and behave, each above the ground \
         truth), animated previews, figures and a glTF of the sequence ..."
    );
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
        for (method, root) in [("fit-input", &recon), ("behave", &recon_behave)] {
            let mut opts = behave_eval::view::RenderOptions::new(method, method);
            opts.with_gt = true;
            for &k in picks.iter().filter(|&&k| k < n) {
                let frame = seq.frame(&seq.frames[k]);
                let img = behave_eval::view::render_frame(
                    &seq,
                    &frame,
                    &body,
                    template.as_ref(),
                    root,
                    &opts,
                )
                .map_err(|e| anyhow::anyhow!("rendering {}/{}: {e}", seq.name, frame.name))?;
                let path = pictures.join(format!("{}_{}_{method}.png", seq.name, frame.name));
                let png = behave_eval::render::encode_png(&img).map_err(anyhow::Error::msg)?;
                behave_jobs::atomic_write(&path, &png)?;
                drawn.push(path);
            }
            opts.with_gt = false;
            opts.per_row = Some(3);
            opts.max_tile_width = 320;
            let gif = behave_eval::view::sequence_gif(
                &seq,
                &seq.frames,
                &body,
                template.as_ref(),
                root,
                &opts,
                960,
                400,
            )
            .map_err(|e| anyhow::anyhow!("animating {}: {e}", seq.name))?;
            let path = pictures.join(format!("{}_{method}.gif", seq.name));
            behave_jobs::atomic_write(&path, &gif)?;
            drawn.push(path);
        }
        let export = behave_eval::glb::SequenceExport {
            pred: Some((&recon_behave, "behave", "behave")),
            with_gt: true,
            y_up: true,
            seconds_per_frame: 0.5,
        };
        let (glb, _) = behave_eval::glb::sequence_glb(&seq, &body, template.as_ref(), &export)
            .map_err(|e| anyhow::anyhow!("exporting {}: {e}", seq.name))?;
        let path = args.out.join(format!("{}.glb", seq.name));
        behave_jobs::atomic_write(&path, &glb)?;
        drawn.push(path);
    }
    for p in &drawn {
        println!("      {}", p.display());
    }
    let methods = [
        behave_eval::plot::MethodErrors::from_report("fit-input", &report),
        behave_eval::plot::MethodErrors::from_report("behave", &report_b),
    ];
    crate::cmd_eval::write_plots(&methods, &pictures, "")
        .map(|_| ())
        .context("drawing the figures")?;
    println!("done in {:.1} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// Tracks the whole capture with `method` into `out` and prints what happened.
fn track_method(
    capture: &behave_data::Capture,
    data: &std::path::Path,
    method: &str,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let t = Instant::now();
    let targs = TrackArgs {
        dataset: Some(data.to_path_buf()),
        seq: Vec::new(),
        method: method.into(),
        weights: None,
        out: Some(out.to_path_buf()),
        model: "open".into(),
        shard: Some("0/1".into()),
        force: false,
        config: None,
        print_config: false,
    };
    let (bodies, prior, opts) = prepare(&targs)?;
    crate::cmd_track::check_existing(&opts, &crate::cmd_track::manifest_for(&targs, &opts)?)?;
    let mut frames = 0;
    for r in behave_fit::track::track(capture, &bodies, &prior, &opts)? {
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
    let c = crate::cmd_track::finish(capture, &targs, &opts, &bodies)?;
    println!("      {c}");
    println!("      {frames} frames in {:.1} s -> {}", t.elapsed().as_secs_f64(), out.display());
    Ok(())
}

/// The overall means of both methods as one markdown table (cm).
fn side_by_side(a: &behave_eval::Report, b: &behave_eval::Report) -> String {
    let (x, y) = (&a.overall, &b.overall);
    let rows = [
        ("SMPL v2v, aligned", x.smpl_v2v_cm.aligned.mean, y.smpl_v2v_cm.aligned.mean),
        ("object v2v, aligned", x.obj_v2v_cm.aligned.mean, y.obj_v2v_cm.aligned.mean),
        ("object v2v sym, aligned", x.obj_v2v_sym_cm.aligned.mean, y.obj_v2v_sym_cm.aligned.mean),
        ("SMPL v2v, world", x.smpl_v2v_cm.unaligned.mean, y.smpl_v2v_cm.unaligned.mean),
        ("object v2v, world", x.obj_v2v_cm.unaligned.mean, y.obj_v2v_cm.unaligned.mean),
        ("SMPL Chamfer", x.smpl_chamfer_cm.aligned.mean, y.smpl_chamfer_cm.aligned.mean),
        ("object Chamfer", x.obj_chamfer_cm.aligned.mean, y.obj_chamfer_cm.aligned.mean),
    ];
    let mut s = format!(
        "Both methods, overall means in cm ({} / {} frames):\n\n| metric | fit-input | behave |\n|---|---|---|\n",
        x.frames, y.frames
    );
    for (name, u, v) in rows {
        s.push_str(&format!("| {name} | {u:.2} | {v:.2} |\n"));
    }
    let c = |r: &Option<behave_eval::contact::ContactScore>,
             f: fn(&behave_eval::contact::ContactScore) -> f64| {
        r.map(|c| format!("{:.3}", f(&c))).unwrap_or_else(|| "n/a".into())
    };
    for (name, f) in [
        (
            "contact precision",
            (|c: &behave_eval::contact::ContactScore| c.precision) as fn(&_) -> f64,
        ),
        ("contact recall", |c| c.recall),
        ("contact F1", |c| c.f1),
    ] {
        s.push_str(&format!("| {name} | {} | {} |\n", c(&x.contact, f), c(&y.contact, f)));
    }
    s
}
