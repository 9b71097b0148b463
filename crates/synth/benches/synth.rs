//! Simulator throughput: written frames per second for 4 views at 640×480 with all outputs
//! (colour, depth, three masks, keypoints, fits, meshes, contacts), bytes written per frame,
//! and where the time goes.
//!
//! - one sequence at 1 fps (BEHAVE's main release) and at 30 fps, and four sequences at 1 fps (a
//!   dataset-like run), on all threads, with the process CPU time
//!   per frame (what the rate would be on idle cores; the wall rate depends on the machine's load);
//! - a per-stage breakdown (ms per written frame) on one thread, where the stages add up to
//!   CPU time (see `behave_synth::stages`).
//!
//! Run: `cargo bench -p behave-synth --bench synth` (set `RAYON_NUM_THREADS` to pin the
//! thread count of the throughput runs).

use behave_geom::timing::{MachineTimes, cpu_secs, median_secs};
use behave_synth::generate::{BodyChoice, Summary, SynthConfig};

fn config(fps: f64, frames: usize) -> SynthConfig {
    SynthConfig {
        sequences: 1,
        frames,
        fps,
        objects: vec!["boxmedium".into()],
        // Lifted and turned over in the hands: the object motion that moves the most.
        actions: vec!["lift".into()],
        body: BodyChoice::Open,
        force: true,
        ..SynthConfig::default()
    }
}

fn run(cfg: &SynthConfig, tag: &str) -> Summary {
    let dir = std::env::temp_dir().join(format!("behave-synth-bench-{}-{tag}", std::process::id()));
    let s = behave_synth::generate(cfg, &dir).expect("synth");
    let _ = std::fs::remove_dir_all(&dir);
    s
}

fn breakdown(s: &Summary) -> String {
    let n = s.frames_written.max(1) as f64;
    s.stages
        .named()
        .iter()
        .map(|(name, secs)| format!("{name} {:.1}", secs / n * 1e3))
        .collect::<Vec<_>>()
        .join(", ")
}

fn main() {
    println!(
        "synth 640x480, 4 views, all outputs, open body, boxmedium lifted and turned over (`lift`), default sensor preset with clothing; {} threads",
        rayon::current_num_threads()
    );
    // A dataset-like run: several sequences (their set-up overlaps other sequences' frames),
    // each with the action its seed draws.
    let many = SynthConfig {
        sequences: 4,
        actions: Vec::new(),
        objects: ["boxmedium", "chairwood", "yogaball", "toolbox"].map(String::from).to_vec(),
        ..config(1.0, 6)
    };
    let runs = [
        ("1 sequence, fps 1", config(1.0, 6), 1),
        ("1 sequence, fps 30", config(30.0, 30), 2),
        ("4 sequences, fps 1", many, 1),
    ];
    for (what, cfg, iters) in runs {
        let frames = cfg.sequences * cfg.frames;
        let mut last = Summary::default();
        let (c0, m0) = (cpu_secs(), MachineTimes::now());
        let secs = median_secs(iters, || last = run(&cfg, "t"));
        let steal = MachineTimes::now().steal_since(&m0);
        // Process CPU (all threads) per frame over the 1 + iters runs: on a shared machine the
        // wall rate drops with the load, this does not.
        let cpu = (cpu_secs() - c0) / ((iters + 1) * frames) as f64;
        println!(
            "  {what}: {:.2} frames/s ({:.2} s for {frames} frames incl. motion), {:.0} kB per frame; \
             CPU {:.0} ms per frame (= {:.1} frames/s on 2 idle cores if CPU-bound); \
             {:.0} % of the machine's CPU time stolen by the hypervisor",
            frames as f64 / secs,
            secs,
            last.bytes as f64 / frames as f64 / 1e3,
            cpu * 1e3,
            2.0 / cpu,
            steal * 100.0
        );
        println!("    stage ms per frame (all threads, approximate): {}", breakdown(&last));
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let cfg = config(30.0, 10);
    let (s, cpu) = one.install(|| {
        run(&cfg, "warm");
        let c0 = cpu_secs();
        let s = run(&cfg, "1");
        (s, cpu_secs() - c0)
    });
    let n = s.frames_written.max(1) as f64;
    // Stage times are wall times of the one compute thread: they add up to its CPU time only
    // on an otherwise idle machine (compare with the process CPU, which adds the I/O threads).
    println!(
        "  one thread, fps 30, {} frames: stages sum to {:.0} ms per frame (process CPU {:.0} ms): {}",
        s.frames_written,
        s.stages.total() / n * 1e3,
        cpu / n * 1e3,
        breakdown(&s)
    );
}
