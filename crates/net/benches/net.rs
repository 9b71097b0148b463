//! Network benchmarks: `lite` inference for one frame with 30k queries (the host path, its
//! encoder alone, distances only, and the tensor path it replaces), and one training step
//! (forward + backward + Adam) for `lite` and `paper`, and `lite` steps at 5k and 20k points on
//! both training engines (`fast`, the host engine, and `burn`). `cargo bench -p behave-net
//! --bench net` (set `BEHAVE_BENCH_PAPER=0` to skip the slow `paper` step, `BEHAVE_BENCH_ONLY=
//! engines` to run only the engine comparison; `RAYON_NUM_THREADS` sets the threads).

use behave_geom::timing::cpu_secs;
use behave_net::batch::make_batch;
use behave_net::engine::{Engine, HostBatch};
use behave_net::loss::{LossWeights, loss};
use behave_net::{HoiNet, NetConfig, NetInput, Predictor, TrainingSample};
use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;

fn synthetic_sample(n: usize) -> TrainingSample {
    // A person-sized column of points and a box beside it; targets are arbitrary but well formed.
    let human: Vec<[f32; 3]> = (0..6000)
        .map(|i| {
            let t = i as f32 / 6000.0;
            [0.2 * (t * 90.0).sin(), -0.9 + 1.8 * t, 2.2 + 0.2 * (t * 90.0).cos()]
        })
        .collect();
    let object: Vec<[f32; 3]> = (0..2000)
        .map(|i| {
            let t = i as f32 / 2000.0;
            [0.5 + 0.3 * t, 0.2 * (t * 40.0).sin(), 2.0]
        })
        .collect();
    let points: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let t = i as f32 / n as f32;
            [(t * 17.0).sin() * 0.8, (t * 13.0).cos() * 0.9, 2.2 + (t * 7.0).sin() * 0.5]
        })
        .collect();
    TrainingSample {
        human_cloud: human,
        object_cloud: object,
        dist_human: vec![0.05; n],
        dist_object: vec![0.2; n],
        parts: (0..n).map(|i| (i % 14) as u8).collect(),
        correspondence: vec![[0.0, 0.1, 0.0]; n],
        orientation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        orientation_alternatives: vec![[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]],
        orientation_rows: [true; 3],
        object: "box".into(),
        points,
    }
}

/// After one warm-up run, the medians over `iters` runs of the wall time and of the process CPU
/// time (all threads), seconds. On a shared machine the CPU time shows the work done, the wall
/// time also the share of the cores this process got.
fn median_wall_cpu(iters: usize, mut f: impl FnMut()) -> (f64, f64) {
    f();
    let (mut wall, mut cpu): (Vec<f64>, Vec<f64>) = (0..iters.max(1))
        .map(|_| {
            let (t, c) = (std::time::Instant::now(), cpu_secs());
            f();
            (t.elapsed().as_secs_f64(), cpu_secs() - c)
        })
        .unzip();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
    };
    (median(&mut wall), median(&mut cpu))
}

fn report(what: &str, (wall, cpu): (f64, f64)) {
    println!("{what:<56} median {wall:7.3} s wall, {cpu:7.3} s CPU");
}

/// One `lite` step at 5k and 20k points on each engine.
fn engine_steps(s: &TrainingSample) {
    let cfg = NetConfig::lite();
    let w = LossWeights::default();
    for n in [5_000usize, 20_000] {
        let ad = Device::flex().autodiff();
        let mut net = HoiNet::new(&cfg, &ad);
        let mut engine = Engine::new(&net, &cfg);
        let host = Device::flex();
        let t = median_wall_cpu(5, || {
            let b = make_batch(&[s], &cfg, n, 0, &host).unwrap();
            engine.step(&HostBatch::from_batch(&b), 1e-3, &w, cfg.distance_clamp);
        });
        report(&format!("lite step, fast engine ({}k points)", n / 1000), t);
        let mut optim = AdamConfig::new().init();
        let t = median_wall_cpu(3, || {
            let b = make_batch(&[s], &cfg, n, 0, &ad).unwrap();
            let out = net.forward(b.voxels, b.points);
            let (total, _) = loss(&out, &b.targets, &w, cfg.distance_clamp);
            let grads = GradientsParams::from_grads(total.backward(), &net);
            net = optim.step(1e-3, net.clone(), grads);
        });
        report(&format!("lite step, burn engine ({}k points)", n / 1000), t);
    }
}

fn main() {
    let s = synthetic_sample(30_000);
    println!("threads: {}", rayon::current_num_threads());
    if std::env::var("BEHAVE_BENCH_ONLY").is_ok_and(|v| v == "engines") {
        engine_steps(&s);
        return;
    }
    engine_steps(&s);
    let lite = NetConfig::lite();
    let device = Device::flex();
    let net = HoiNet::new(&lite, &device);
    let predictor = Predictor::new(&net, lite.clone());
    let input = NetInput::new(&s.human_cloud, &s.object_cloud, lite.resolution).unwrap();
    let t = median_wall_cpu(5, || {
        std::hint::black_box(predictor.predict(&input, &s.points));
    });
    report("lite inference, 1 frame, 30k queries", t);
    let t = median_wall_cpu(5, || {
        std::hint::black_box(predictor.encode(&input));
    });
    report("  of which the encoder (once per frame)", t);
    let enc = predictor.encode(&input);
    let t = median_wall_cpu(5, || {
        std::hint::black_box(predictor.predict_distances_encoded(&enc, &s.points));
    });
    report("lite distances only, 30k queries on an encoded frame", t);
    let t = median_wall_cpu(1, || {
        std::hint::black_box(predictor.predict_reference(&input, &s.points));
    });
    report("lite tensor path (reference), 1 frame, 30k queries", t);
    let mut configs = vec![lite];
    if std::env::var("BEHAVE_BENCH_PAPER").map(|v| v != "0").unwrap_or(true) {
        configs.push(NetConfig::paper());
    }
    for cfg in configs {
        let ad = Device::flex().autodiff();
        let mut net = HoiNet::new(&cfg, &ad);
        let mut optim = AdamConfig::new().init();
        let w = LossWeights::default();
        let mut step = || {
            let b = make_batch(&[&s], &cfg, 20_000, 0, &ad).unwrap();
            let out = net.forward(b.voxels, b.points);
            let (total, _) = loss(&out, &b.targets, &w, cfg.distance_clamp);
            let grads = GradientsParams::from_grads(total.backward(), &net);
            net = optim.step(1e-3, net.clone(), grads);
        };
        let iters = if cfg.name == "paper" { 1 } else { 3 };
        let t = median_wall_cpu(iters, &mut step);
        report(&format!("{} training step (batch 1, 20k points)", cfg.name), t);
    }
}
