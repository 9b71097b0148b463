//! Network benchmarks: `lite` inference for one frame with 30k queries (the host path, its
//! encoder alone, distances only, and the tensor path it replaces), and one training step
//! (forward + backward + Adam) for `lite` and `paper`. `cargo bench -p behave-net --bench net`
//! (set `BEHAVE_BENCH_PAPER=0` to skip the slow `paper` step).

use behave_geom::timing::median_secs;
use behave_net::batch::make_batch;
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
        points,
    }
}

fn main() {
    let s = synthetic_sample(30_000);
    let lite = NetConfig::lite();
    let device = Device::flex();
    let net = HoiNet::new(&lite, &device);
    let predictor = Predictor::new(&net, lite.clone());
    let input = NetInput::new(&s.human_cloud, &s.object_cloud, lite.resolution).unwrap();
    let t = median_secs(5, || {
        std::hint::black_box(predictor.predict(&input, &s.points));
    });
    println!("lite inference, 1 frame, 30k queries: median {:.3} s", t);
    let t = median_secs(5, || {
        std::hint::black_box(predictor.encode(&input));
    });
    println!("  of which the encoder (once per frame): median {:.3} s", t);
    let enc = predictor.encode(&input);
    let t = median_secs(5, || {
        std::hint::black_box(predictor.predict_distances_encoded(&enc, &s.points));
    });
    println!("lite distances only, 30k queries on an encoded frame: median {:.3} s", t);
    let t = median_secs(1, || {
        std::hint::black_box(predictor.predict_reference(&input, &s.points));
    });
    println!("lite tensor path (reference), 1 frame, 30k queries: median {:.3} s", t);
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
            let b = make_batch(&[&s], cfg.resolution, 20_000, 0, &ad).unwrap();
            let out = net.forward(b.voxels, b.points);
            let (total, _) = loss(&out, &b.targets, &w, cfg.distance_clamp);
            let grads = GradientsParams::from_grads(total.backward(), &net);
            net = optim.step(1e-3, net.clone(), grads);
        };
        let iters = if cfg.name == "paper" { 1 } else { 3 };
        let t = median_secs(iters, &mut step);
        println!("{} training step (batch 1, 20k points): median {:.2} s", cfg.name, t);
    }
}
