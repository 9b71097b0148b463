//! `fit-input` against the network-guided `behave` method on the demo's capture (one simulated
//! Date03 sequence, boxmedium, subject 3, 10 frames, 640×480, default sensor noise, seed 0),
//! tracked frame by frame with warm starts like `behave track`.
//!
//! Variants:
//! - `fit-input`;
//! - `behave (oracle)`: the network replaced by exact ground-truth fields
//!   (`behave_fit::guidance::oracle` on the same query sets): an upper bound of what the guided
//!   terms can add with a perfect network;
//! - `behave (network)`: the shipped weights (`behave_net::shipped::predictor`), or the
//!   weights given by `BEHAVE_WEIGHTS=PATH`.
//!
//! Reports per-frame means of SMPL / object v2v (BEHAVE-aligned and world frame) and the mean
//! wall time per frame (network included).
//!
//! Run: `cargo bench -p behave-fit --bench behave` (RAYON_NUM_THREADS=2 for the 2-core figure).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use behave_body::diffused::DiffusedBody;
use behave_eval::metrics::{FrameMeshes, align, frame_errors};
use behave_fit::FitConfig;
use behave_fit::frame::{Fitter, FrameFit};
use behave_fit::guidance::{self, NetworkInput, Truth};
use behave_fit::prior::PosePrior;

#[path = "../tests/common/sim.rs"]
mod sim;

#[derive(Clone, Copy, PartialEq)]
enum Variant {
    FitInput,
    Oracle,
    Network,
}

fn main() {
    let synth = behave_synth::SynthConfig {
        sequences: 1,
        frames: 10,
        subjects: vec![3],
        objects: vec!["boxmedium".into()],
        seed: 0,
        ..Default::default()
    };
    let sim = sim::simulate(&synth);
    let name = sim.name.clone();
    let sim::SimSequence { body, shape, inputs, gts, .. } = sim;
    let weights = std::env::var_os("BEHAVE_WEIGHTS");
    let predictor = match &weights {
        Some(w) => behave_net::Predictor::load(Path::new(w), None).expect("weights"),
        None => behave_net::shipped::predictor().expect("shipped weights"),
    };
    let cfg = FitConfig::default();
    let prior = PosePrior::for_joints(body.num_joints());
    let t = Instant::now();
    let diffused = Arc::new(
        DiffusedBody::new(&body, cfg.network.diffused_res, behave_body::diffused::DEFAULT_MARGIN)
            .expect("diffused"),
    );
    println!(
        "{} frames of {}; diffused body ({}^3) built in {:.2} s; network `{}`{}",
        inputs.len(),
        name,
        cfg.network.diffused_res,
        t.elapsed().as_secs_f64(),
        predictor.config().name,
        if weights.is_some() { " (BEHAVE_WEIGHTS)" } else { " (shipped)" }
    );
    let canonical = &body.v_template;
    for variant in [Variant::FitInput, Variant::Oracle, Variant::Network] {
        let fitter = Fitter {
            model: &body,
            object: Some(shape.clone()),
            prior: prior.clone(),
            cfg: cfg.clone(),
            diffused: (variant != Variant::FitInput).then(|| diffused.clone()),
        };
        let mut prev: Option<FrameFit> = None;
        let (mut errs, mut secs, mut net_secs) = (Vec::new(), 0.0, 0.0);
        for (input, gt) in inputs.iter().zip(&gts) {
            let t = Instant::now();
            let mut input = input.clone();
            let g = match variant {
                Variant::FitInput => None,
                Variant::Oracle => {
                    let truth = Truth {
                        body: &gt.meshes.body,
                        body_canonical: canonical,
                        object: &gt.meshes.object,
                        object_rotation: gt.rotation,
                    };
                    Some(guidance::oracle(
                        &truth,
                        &input.person,
                        &input.object,
                        Some(&shape),
                        &cfg.network,
                    ))
                }
                Variant::Network => Some(guidance::predict(
                    &predictor,
                    &input.person,
                    &input.object,
                    Some(&shape),
                    &cfg.network,
                )),
            };
            if let Some(g) = g {
                input.network = match g {
                    Ok(g) => NetworkInput::Ready(Arc::new(g)),
                    Err(e) => NetworkInput::Failed(e.to_string()),
                };
            }
            net_secs += t.elapsed().as_secs_f64();
            let fit = fitter.fit(&input, prev.as_ref()).expect("fit");
            secs += t.elapsed().as_secs_f64();
            let params = behave_fit::model::to_params(&body, &fit.body).expect("params");
            let posed = body.forward(&params).expect("forward");
            let st = fit.state();
            let pred = FrameMeshes {
                body: body.mesh(&posed),
                object: shape.mesh(&st.obj_rot, &st.obj_trans),
            };
            let (sim, only) = align(&[(&pred, &gt.meshes)]).expect("align");
            errs.push(frame_errors(&pred, &gt.meshes, &sim, only, 10_000, 1).expect("errors"));
            prev = Some(fit);
        }
        let n = errs.len() as f64;
        let mean = |f: &dyn Fn(&behave_eval::metrics::FrameErrors) -> f64| {
            errs.iter().map(f).sum::<f64>() / n
        };
        let name = match variant {
            Variant::FitInput => "fit-input",
            Variant::Oracle => "behave (oracle)",
            Variant::Network => "behave (network)",
        };
        println!(
            "{name:17} SMPL v2v {:6.2} cm aligned {:6.2} cm world | obj v2v {:6.2} cm aligned \
             {:6.2} cm world | {:.2} s/frame ({:.2} s guidance)",
            mean(&|e| e.smpl_v2v_aligned),
            mean(&|e| e.smpl_v2v_unaligned),
            mean(&|e| e.obj_v2v_aligned),
            mean(&|e| e.obj_v2v_unaligned),
            secs / n,
            net_secs / n,
        );
    }
}
