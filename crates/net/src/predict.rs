//! Inference: a [`Predictor`] holds trained weights and answers batches of query points.

use std::path::Path;

use burn::prelude::*;
use burn::tensor::activation::softmax;

use crate::config::NetConfig;
use crate::error::Result;
use crate::input::NetInput;
use crate::model::HoiNet;
use crate::weights;

/// Query points per network call (bounds memory: features are `F × chunk` floats).
pub const CHUNK: usize = 10_000;

/// Per-point predictions, in the order of the query points.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Predictions {
    /// Unsigned distance to the human surface, metres.
    pub dist_human: Vec<f32>,
    /// Unsigned distance to the object surface, metres.
    pub dist_object: Vec<f32>,
    /// Part probabilities, `num_parts` per point, row-major.
    pub part_probs: Vec<f32>,
    /// Canonical body correspondence, metres.
    pub correspondence: Vec<[f32; 3]>,
    /// Object axes (rows, row-major 3×3) predicted at each point.
    pub orientation: Vec<[f32; 9]>,
}

impl Predictions {
    /// Most likely part of point `i`.
    pub fn part(&self, i: usize, num_parts: usize) -> usize {
        let p = &self.part_probs[i * num_parts..(i + 1) * num_parts];
        (0..num_parts).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap_or(0)
    }
}

/// Trained network plus its configuration, in inference mode (BatchNorm running statistics).
pub struct Predictor {
    net: HoiNet,
    config: NetConfig,
    device: Device,
}

impl Predictor {
    /// Wraps a network (switched to inference mode).
    pub fn new(net: &HoiNet, config: NetConfig) -> Self {
        Predictor { net: net.valid(), config, device: Device::flex() }
    }

    /// Loads weights written by [`weights::save`]; `expected` must match when given.
    pub fn load(path: &Path, expected: Option<&NetConfig>) -> Result<Self> {
        let device = Device::flex();
        let (net, config) = weights::load(path, expected, &device)?;
        Ok(Predictor { net: net.valid(), config, device })
    }

    /// The configuration.
    pub fn config(&self) -> &NetConfig {
        &self.config
    }

    /// Voxelises the clouds at this network's resolution.
    pub fn input(&self, human: &[[f32; 3]], object: &[[f32; 3]]) -> Result<NetInput> {
        NetInput::new(human, object, self.config.resolution)
    }

    /// Predicts at world points (the encoder runs once; points go through in chunks of [`CHUNK`]).
    pub fn predict(&self, input: &NetInput, world_points: &[[f32; 3]]) -> Predictions {
        let feats = self.net.encode(input.tensor(&self.device));
        let grid = input.to_grid(world_points);
        let p = self.config.num_parts;
        let mut out = Predictions::default();
        for chunk in grid.chunks(CHUNK) {
            let n = chunk.len();
            let flat: Vec<f32> = chunk.iter().flatten().copied().collect();
            let pts = Tensor::<3>::from_data(TensorData::new(flat, [1, n, 3]), &self.device);
            let o = self.net.decode(self.net.point_features(&feats, pts));
            out.dist_human.extend(to_vec(o.dist_human));
            out.dist_object.extend(to_vec(o.dist_object));
            let probs = to_vec(softmax(o.part_logits, 1)); // [1, P, n]
            let corr = to_vec(o.correspondence); // [1, 3, n]
            let orient = to_vec(o.orientation); // [1, 9, n]
            for i in 0..n {
                out.part_probs.extend((0..p).map(|k| probs[k * n + i]));
                out.correspondence.push(std::array::from_fn(|a| corr[a * n + i]));
                out.orientation.push(std::array::from_fn(|a| orient[a * n + i]));
            }
        }
        out
    }

    /// Mean predicted object axes over the points whose predicted object distance is below
    /// `max_dist` metres (BEHAVE: 0.02), or `None` when there is no such point.
    pub fn mean_orientation(pred: &Predictions, max_dist: f32) -> Option<[f32; 9]> {
        let mut sum = [0f64; 9];
        let mut count = 0usize;
        for (o, d) in pred.orientation.iter().zip(&pred.dist_object) {
            if *d < max_dist {
                for k in 0..9 {
                    sum[k] += o[k] as f64;
                }
                count += 1;
            }
        }
        (count > 0).then(|| std::array::from_fn(|k| (sum[k] / count as f64) as f32))
    }
}

fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default()
}
