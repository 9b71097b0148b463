//! Training: Adam over shuffled samples with augmentation, per-epoch validation, checkpoints,
//! a CSV log and a loss-curve PNG in the run folder; resumable and deterministic for a seed.
//!
//! Two engines compute the steps ([`TrainEngine`]): `fast`, the host engine of
//! [`crate::engine`] (default), and `burn`, burn's autodiff on the configured device.
//!
//! Run folder layout: `model.bpk` + `model.json` (latest weights and configuration),
//! `train_state.json` (finished epochs and the log), `log.csv`, `loss.png`, and with the `fast`
//! engine `optimizer.bin` (Adam's moments). Resuming restores the weights and the epoch counter;
//! with `fast` also Adam's state, so a resumed run gives bit-identical weights to an
//! uninterrupted one; with `burn` Adam's moment estimates restart.

use std::path::Path;

use burn::optim::{AdamConfig, GradientsParams};
use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::batch::make_batch;
use crate::config::NetConfig;
use crate::engine::{Adam, Engine, HostBatch};
use crate::error::{NetError, Result};
use crate::input::NetInput;
use crate::loss::{LossValues, LossWeights, loss};
use crate::model::HoiNet;
use crate::targets::{TrainingSample, augment};
use crate::weights;

/// Adam's state of the `fast` engine in a run folder.
pub const OPTIMIZER_FILE: &str = "optimizer.bin";

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// The network configuration.
    pub net: NetConfig,
    /// Passes over the training samples.
    pub epochs: usize,
    /// Adam learning rate (BEHAVE: 1e-3, no schedule).
    pub learning_rate: f64,
    /// Samples per step.
    pub batch_size: usize,
    /// Query points drawn per sample and step (BEHAVE: 20000).
    pub points_per_sample: usize,
    /// Seed of initialisation, shuffling, augmentation and point draws.
    pub seed: u64,
    /// Loss weights.
    pub weights: LossWeights,
    /// Maximum augmentation rotation about the vertical, radians (0 = off).
    pub max_rotation: f32,
    /// Fraction of observed points dropped by augmentation.
    pub dropout: f32,
    /// Gaussian jitter of observed points, metres.
    pub noise: f32,
    /// Steps per epoch (a checkpoint, a log line and a validation after each): `None` = one pass
    /// over the training samples. With a value the samples are drawn as one stream of
    /// seeded shuffled passes, epoch `e` taking the next `steps_per_epoch` batches, so that long
    /// runs on many frames checkpoint often and resume exactly where they stopped.
    #[serde(default)]
    pub steps_per_epoch: Option<usize>,
    /// Validation samples used per epoch (an evenly spaced subset of the validation set; `None`
    /// = all). The final metrics of `behave train` use all of them.
    #[serde(default)]
    pub val_samples: Option<usize>,
    /// Compute device by name ([`crate::device::by_name`]: `flex` or, with the `wgpu` feature, `wgpu`).
    #[serde(default = "default_device")]
    pub device: String,
    /// Which engine computes the steps (absent in states written before it existed: `fast`).
    #[serde(default)]
    pub engine: TrainEngine,
    /// Weights (`.bpk`, with its `.json` sidecar) a new run starts from instead of a seeded
    /// initialisation: a warm start from another run of the same sizes (its input frame may
    /// differ). Adam starts afresh. `None` = seeded initialisation.
    #[serde(default)]
    pub init: Option<std::path::PathBuf>,
}

/// The engine that computes training steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrainEngine {
    /// The host engine ([`crate::engine::Engine`]): CPU only, several times faster than burn's
    /// autodiff on `flex` (BENCHMARKS.md).
    #[default]
    Fast,
    /// burn's autodiff on [`TrainConfig::device`] (`flex` or `wgpu`).
    Burn,
}

impl TrainEngine {
    /// Parses `fast` or `burn`.
    pub fn by_name(name: &str) -> Result<TrainEngine> {
        match name {
            "fast" => Ok(TrainEngine::Fast),
            "burn" => Ok(TrainEngine::Burn),
            other => Err(NetError::Data(format!("unknown engine `{other}` (fast, burn)"))),
        }
    }
}

fn default_device() -> String {
    "flex".into()
}

impl TrainConfig {
    /// BEHAVE's optimiser settings for a network configuration, with mild augmentation.
    pub fn new(net: NetConfig) -> Self {
        TrainConfig {
            net,
            epochs: 10,
            learning_rate: 1e-3,
            batch_size: 1,
            points_per_sample: 20000,
            seed: 0,
            weights: LossWeights::default(),
            max_rotation: std::f32::consts::PI,
            dropout: 0.1,
            noise: 0.003,
            steps_per_epoch: None,
            val_samples: None,
            device: default_device(),
            engine: TrainEngine::default(),
            init: None,
        }
    }
}

/// One line of the training log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochLog {
    /// Epoch number, from 1.
    pub epoch: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f32,
    /// Validation loss (`None` without validation samples).
    pub val_loss: Option<f32>,
    /// Wall time of the epoch, seconds.
    pub seconds: f64,
    /// Mean of each weighted loss term over the epoch's steps (absent in logs written before
    /// the terms were recorded).
    #[serde(default)]
    pub train_terms: Option<crate::loss::LossValues>,
}

/// What is stored in `train_state.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainState {
    /// The settings of the run.
    pub config: TrainConfig,
    /// Finished epochs.
    pub epochs_done: usize,
    /// One entry per finished epoch.
    pub log: Vec<EpochLog>,
    /// Training samples skipped because their clouds did not fit the network's grid.
    #[serde(default)]
    pub skipped: usize,
    /// Adam steps stored in `optimizer.bin` with this state (`fast` engine): a resumed run
    /// uses that file only when its step count matches.
    #[serde(default)]
    pub optimizer_steps: Option<u64>,
}

/// Trains (or resumes) a run in `run_dir`. `on_step` is called after every step with the epoch,
/// the step within the epoch and the step's losses (for progress bars).
pub fn train(
    train_set: &[TrainingSample],
    val_set: &[TrainingSample],
    cfg: &TrainConfig,
    run_dir: &Path,
    resume: bool,
    mut on_step: impl FnMut(usize, usize, &LossValues),
) -> Result<(HoiNet, TrainState)> {
    if train_set.is_empty() {
        return Err(NetError::Data("no training samples".into()));
    }
    let device = crate::device::by_name(&cfg.device)?.autodiff();
    let state_path = run_dir.join("train_state.json");
    let model_path = run_dir.join("model.bpk");
    let (mut net, mut state) = if resume && state_path.exists() {
        let bytes = std::fs::read(&state_path)
            .map_err(|e| NetError::Io { path: state_path.clone(), msg: e.to_string() })?;
        let state: TrainState = serde_json::from_slice(&bytes).map_err(|e| NetError::Io {
            path: state_path.clone(),
            msg: format!("bad train state: {e}"),
        })?;
        if state.config.net != cfg.net {
            let (was, now) = (&state.config.net, &cfg.net);
            let msg = if was.name != now.name {
                format!("run was trained with configuration `{}`, not `{}`", was.name, now.name)
            } else {
                format!(
                    "run was trained with other network settings (`{}`, input frame {:?}), not \
                     {:?}",
                    was.name, was.input_frame, now.input_frame
                )
            };
            return Err(NetError::Weights { path: state_path, msg });
        }
        let conflicts = resume_conflicts(&state.config, cfg);
        if !conflicts.is_empty() {
            return Err(NetError::Data(format!(
                "{}: cannot resume with other settings ({}); a resume may only raise `epochs` \
                 or change the device, engine or validation subset. Use the run's settings, \
                 or start a new run in another folder",
                state_path.display(),
                conflicts.join(", ")
            )));
        }
        let (net, _) = weights::load(&model_path, Some(&cfg.net), &device)?;
        // The stored settings become this run's (a raised `epochs`, another device).
        let state = TrainState { config: cfg.clone(), ..state };
        (net, state)
    } else {
        let net = match &cfg.init {
            None => HoiNet::seeded(&cfg.net, &device, cfg.seed),
            Some(path) => warm_start(path, &cfg.net, &device)?,
        };
        (
            net,
            TrainState {
                config: cfg.clone(),
                epochs_done: 0,
                log: vec![],
                skipped: 0,
                optimizer_steps: None,
            },
        )
    };
    let mut optim = AdamConfig::new().init();
    let optimizer_path = run_dir.join(OPTIMIZER_FILE);
    let host = crate::device::by_name("flex")?;
    let mut fast = match cfg.engine {
        TrainEngine::Burn => None,
        TrainEngine::Fast => {
            if cfg.device != "flex" && cfg.device != "cpu" {
                return Err(NetError::Data(format!(
                    "the fast engine runs on the host; device `{}` needs `--engine burn`",
                    cfg.device
                )));
            }
            let mut e = Engine::new(&net, &cfg.net);
            if resume && state.optimizer_steps.is_some() && optimizer_path.exists() {
                let adam = Adam::load(&optimizer_path)?;
                if Some(adam.time()) == state.optimizer_steps {
                    e.set_adam(adam, &optimizer_path)?;
                } else {
                    tracing::warn!(
                        "{}: optimizer state does not belong to the last checkpoint; Adam restarts",
                        optimizer_path.display()
                    );
                }
            }
            Some(e)
        }
    };
    for epoch in state.epochs_done + 1..=cfg.epochs {
        let started = std::time::Instant::now();
        let order = epoch_order(train_set.len(), cfg, epoch);
        let mut sum = 0.0f64;
        let mut steps = 0usize;
        let mut terms = [0.0f64; 4];
        for (step, chunk) in order.chunks(cfg.batch_size.max(1)).enumerate() {
            let seed = cfg.seed.wrapping_add((epoch * 1_000_003 + step) as u64);
            let augmented: Vec<TrainingSample> = chunk
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let mut s = train_set[i].clone();
                    augment(
                        &mut s,
                        cfg.max_rotation,
                        cfg.dropout,
                        cfg.noise,
                        seed.wrapping_add(k as u64),
                    );
                    s
                })
                .collect();
            // A sample whose clouds do not fit the grid (e.g. a person far from the object)
            // is skipped with a warning rather than ending a run of hours.
            let refs: Vec<&TrainingSample> = augmented
                .iter()
                .filter(|s| {
                    match NetInput::in_frame(
                        &s.human_cloud,
                        &s.object_cloud,
                        2,
                        cfg.net.input_frame,
                    ) {
                        Ok(_) => true,
                        Err(e) => {
                            tracing::warn!("epoch {epoch} step {step}: sample skipped: {e}");
                            state.skipped += 1;
                            false
                        }
                    }
                })
                .collect();
            if refs.is_empty() {
                continue;
            }
            let clamp = cfg.net.distance_clamp;
            let values = if let Some(engine) = fast.as_mut() {
                let batch = make_batch(&refs, &cfg.net, cfg.points_per_sample, seed, &host)?;
                let batch = HostBatch::from_batch(&batch);
                engine.step(&batch, cfg.learning_rate, &cfg.weights, clamp)
            } else {
                let batch = make_batch(&refs, &cfg.net, cfg.points_per_sample, seed, &device)?;
                let out = net.forward(batch.voxels, batch.points);
                let (total, values) = loss(&out, &batch.targets, &cfg.weights, clamp);
                let grads = GradientsParams::from_grads(total.backward(), &net);
                net = optim.step(cfg.learning_rate, net, grads);
                values
            };
            let values = values.per_point(cfg.points_per_sample);
            sum += values.total as f64;
            for (acc, v) in terms.iter_mut().zip([
                values.distance,
                values.parts,
                values.correspondence,
                values.orientation,
            ]) {
                *acc += v as f64;
            }
            steps += 1;
            on_step(epoch, step, &values);
        }
        if let Some(engine) = &fast {
            net = engine.to_net(&device);
        }
        let val_loss = validate(&net, &val_subset(val_set, cfg.val_samples), cfg)?;
        state.log.push(EpochLog {
            epoch,
            train_loss: (sum / steps.max(1) as f64) as f32,
            val_loss,
            seconds: started.elapsed().as_secs_f64(),
            train_terms: (steps > 0).then(|| {
                let m = |k: usize| (terms[k] / steps as f64) as f32;
                crate::loss::LossValues {
                    total: (sum / steps as f64) as f32,
                    distance: m(0),
                    parts: m(1),
                    correspondence: m(2),
                    orientation: m(3),
                }
            }),
        });
        state.epochs_done = epoch;
        state.optimizer_steps = None;
        if let Some(engine) = &fast {
            engine.adam().save(&optimizer_path)?;
            state.optimizer_steps = Some(engine.adam().time());
        }
        checkpoint(&net, &state, run_dir)?;
    }
    Ok((net, state))
}

/// Loads the weights a warm start begins from: any input frame, otherwise `net`'s sizes.
fn warm_start(path: &Path, net: &NetConfig, device: &Device) -> Result<HoiNet> {
    let (loaded, stored) = weights::load(path, None, device)?;
    if (NetConfig { input_frame: net.input_frame, ..stored.clone() }) != *net {
        return Err(NetError::Weights {
            path: path.to_path_buf(),
            msg: format!(
                "a warm start needs weights of configuration `{}` (same sizes), not `{}`",
                net.name, stored.name
            ),
        });
    }
    Ok(loaded)
}

/// The settings of `now` that differ from the run's `stored` ones and would make a resumed run
/// other than the uninterrupted one, as `field: was X, now Y`. `epochs` (how far to go), the
/// device, the engine and `val_samples` (validation only) may change.
pub fn resume_conflicts(stored: &TrainConfig, now: &TrainConfig) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |field: &str, was: String, is: String| {
        if was != is {
            out.push(format!("{field}: was {was}, now {is}"));
        }
    };
    check("learning_rate", stored.learning_rate.to_string(), now.learning_rate.to_string());
    check("batch_size", stored.batch_size.to_string(), now.batch_size.to_string());
    check(
        "points_per_sample",
        stored.points_per_sample.to_string(),
        now.points_per_sample.to_string(),
    );
    check("seed", stored.seed.to_string(), now.seed.to_string());
    check("weights", format!("{:?}", stored.weights), format!("{:?}", now.weights));
    check("max_rotation", stored.max_rotation.to_string(), now.max_rotation.to_string());
    check("dropout", stored.dropout.to_string(), now.dropout.to_string());
    check("noise", stored.noise.to_string(), now.noise.to_string());
    check("init", format!("{:?}", stored.init), format!("{:?}", now.init));
    check(
        "steps_per_epoch",
        format!("{:?}", stored.steps_per_epoch),
        format!("{:?}", now.steps_per_epoch),
    );
    out
}

/// The sample indices of epoch `epoch` (from 1), in order. Without `steps_per_epoch` a seeded
/// shuffle of all samples; with it the next `steps_per_epoch × batch_size` entries of the stream
/// of seeded shuffled passes (pass `p` shuffled with seed `seed ^ (p + 1)·φ`), so that a run
/// resumed at any epoch continues the same stream.
pub fn epoch_order(len: usize, cfg: &TrainConfig, epoch: usize) -> Vec<usize> {
    let pass = |p: usize| {
        let mut order: Vec<usize> = (0..len).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(
            cfg.seed ^ (p as u64 + 1).wrapping_mul(0x9E37_79B9),
        ));
        order
    };
    let Some(steps) = cfg.steps_per_epoch else {
        return pass(epoch - 1);
    };
    if len == 0 {
        return vec![];
    }
    let per = steps * cfg.batch_size.max(1);
    let start = (epoch - 1) * per;
    let mut out = Vec::with_capacity(per);
    let mut p = start / len;
    let mut cached = (p, pass(p));
    for k in start..start + per {
        if k / len != p {
            p = k / len;
            cached = (p, pass(p));
        }
        out.push(cached.1[k % len]);
    }
    out
}

/// An evenly spaced subset of at most `max` validation samples (all when `None`).
pub fn val_subset(val_set: &[TrainingSample], max: Option<usize>) -> Vec<TrainingSample> {
    match max {
        Some(m) if m < val_set.len() => {
            (0..m).map(|i| val_set[i * val_set.len() / m.max(1)].clone()).collect()
        }
        _ => val_set.to_vec(),
    }
}

/// Mean loss over `val_set` in inference mode (BatchNorm running statistics), `None` when empty.
pub fn validate(
    net: &HoiNet,
    val_set: &[TrainingSample],
    cfg: &TrainConfig,
) -> Result<Option<f32>> {
    if val_set.is_empty() {
        return Ok(None);
    }
    let device = crate::device::by_name(&cfg.device)?;
    let eval_net = net.valid();
    let mut sum = 0.0f64;
    let mut used = 0usize;
    for (i, s) in val_set.iter().enumerate() {
        let seed = cfg.seed ^ i as u64;
        let batch = match make_batch(&[s], &cfg.net, cfg.points_per_sample, seed, &device) {
            Ok(b) => b,
            // Clouds that do not fit the grid are left out, as in training.
            Err(NetError::Input(_)) => continue,
            Err(e) => return Err(e),
        };
        let out = eval_net.forward(batch.voxels, batch.points);
        let values = loss(&out, &batch.targets, &cfg.weights, cfg.net.distance_clamp).1;
        sum += values.per_point(cfg.points_per_sample).total as f64;
        used += 1;
    }
    Ok((used > 0).then(|| (sum / used as f64) as f32))
}

fn checkpoint(net: &HoiNet, state: &TrainState, run_dir: &Path) -> Result<()> {
    let io = |path: &Path, e: String| NetError::Io { path: path.to_path_buf(), msg: e };
    weights::save(net, &state.config.net, &run_dir.join("model.bpk"))?;
    let mut csv = String::from("epoch,train_loss,val_loss,seconds\n");
    for l in &state.log {
        let val = l.val_loss.map(|v| v.to_string()).unwrap_or_default();
        csv.push_str(&format!("{},{},{},{:.3}\n", l.epoch, l.train_loss, val, l.seconds));
    }
    let p = run_dir.join("log.csv");
    behave_jobs::atomic_write(&p, csv.as_bytes()).map_err(|e| io(&p, e.to_string()))?;
    let curve = crate::plot::loss_curve_png(&state.log);
    let p = run_dir.join("loss.png");
    behave_jobs::atomic_write(&p, &curve).map_err(|e| io(&p, e.to_string()))?;
    let json = serde_json::to_vec_pretty(state).map_err(|e| io(run_dir, e.to_string()))?;
    let p = run_dir.join("train_state.json");
    behave_jobs::atomic_write(&p, &json).map_err(|e| io(&p, e.to_string()))
}

#[cfg(test)]
mod warm_start_tests {
    use super::*;
    use crate::config::InputFrame;

    #[test]
    fn a_warm_start_takes_the_weights_of_another_frame_and_refuses_other_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.bpk");
        let device = Device::flex();
        let camera = NetConfig::tiny();
        let saved = HoiNet::seeded(&camera, &device, 11);
        weights::save(&saved, &camera, &path).unwrap();
        let human_object = NetConfig { input_frame: InputFrame::HumanObject, ..camera.clone() };
        let warm = warm_start(&path, &human_object, &device).unwrap();
        let weights_of = |n: &HoiNet| -> Vec<Vec<f32>> {
            n.host_decoders().iter().flatten().map(|l| l.weight.clone()).collect()
        };
        assert_eq!(weights_of(&warm), weights_of(&saved));
        // A seeded start of another seed differs (the comparison can fail).
        assert_ne!(weights_of(&HoiNet::seeded(&camera, &device, 12)), weights_of(&saved));
        let e = warm_start(&path, &NetConfig::lite(), &device).err().unwrap().to_string();
        assert!(e.contains("same sizes") && e.contains("model.bpk"), "{e}");
    }

    #[test]
    fn a_resume_names_a_changed_init() {
        let a = TrainConfig::new(NetConfig::tiny());
        let b = TrainConfig { init: Some("runs/x/model.bpk".into()), ..a.clone() };
        let c = resume_conflicts(&a, &b);
        assert_eq!(c.len(), 1);
        assert!(c[0].starts_with("init: was None"), "{c:?}");
    }
}
