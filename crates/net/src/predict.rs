//! Inference: a [`Predictor`] holds trained weights and answers batches of query points.
//!
//! Predictions are computed on the host with SIMD kernels (`model::gemm`): the encoder once per
//! frame, the feature pyramid kept channel-last, then the query points in parallel tasks of
//! [`TASK`] points (sample, the first layers of all heads as one matrix product, the rest). The
//! coarsest pyramid levels are folded into the first decoder layer at encode time (the layer is
//! linear in the sampled features, so `W · trilinear(f) = trilinear(W · f)`): their per-point
//! cost drops from `7·C·width` multiply-adds to `7·8·width`. This is the function of
//! [`HoiNet::forward`] up to float rounding (tests compare them); [`Predictor::predict_reference`]
//! runs the tensor path itself.

use std::path::Path;

use burn::prelude::*;
use burn::tensor::activation::softmax;
use rayon::prelude::*;

use crate::config::NetConfig;
use crate::error::Result;
use crate::grid::Volume;
use crate::input::{NetInput, turn_axes, world_to_grid};
use crate::model::{HoiNet, HostEncoder, Isa};
use crate::weights;

mod host;
use host::{Decoders, Heads};

/// Query points per network call of [`Predictor::predict_reference`] (bounds its memory:
/// features are `F × chunk` floats).
pub const CHUNK: usize = 10_000;

/// Query points per parallel task of the host path (a multiple of the kernels' row blocks; the
/// task's features, `TASK × F` floats, stay in the core's cache).
pub const TASK: usize = 240;

/// Pyramid levels with at most this many grid points are folded into the first decoder layer.
const FOLD_MAX_POINTS: usize = 512;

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
    /// Object axes (rows, row-major 3×3, world directions) predicted at each point.
    pub orientation: Vec<[f32; 9]>,
}

impl Predictions {
    /// Most likely part of point `i`.
    pub fn part(&self, i: usize, num_parts: usize) -> usize {
        let p = &self.part_probs[i * num_parts..(i + 1) * num_parts];
        (0..num_parts).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap_or(0)
    }
}

/// One frame encoded for any number of queries ([`Predictor::encode`]): the feature pyramid on
/// the host, channel-last, and the coarse levels folded into the decoders' first layers.
pub struct Encoding {
    /// [`NetInput::centre`] of the encoded input.
    centre: [f32; 3],
    /// [`NetInput::yaw`] of the encoded input.
    yaw: f32,
    /// The pyramid levels sampled per point (the finer ones).
    levels: Vec<Volume>,
    /// The coarser levels, folded: `7 · width` channels (displacement-major).
    folded: Vec<Volume>,
}

impl Encoding {
    /// Centre of the frame's grid in world coordinates, metres (see [`NetInput::centre`]).
    pub fn centre(&self) -> [f32; 3] {
        self.centre
    }

    /// Yaw of the frame's grid about world y, radians (see [`NetInput::yaw`]).
    pub fn yaw(&self) -> f32 {
        self.yaw
    }
}

/// Trained network plus its configuration, in inference mode (BatchNorm running statistics).
pub struct Predictor {
    net: HoiNet,
    config: NetConfig,
    device: Device,
    encoder: HostEncoder,
    decoders: Decoders,
    num_parts: usize,
}

impl Predictor {
    /// Wraps a network (switched to inference mode).
    pub fn new(net: &HoiNet, config: NetConfig) -> Self {
        Self::with_isa(net.valid(), config, Device::flex(), Isa::detect())
    }

    /// Loads weights written by [`weights::save`]; `expected` must match when given.
    pub fn load(path: &Path, expected: Option<&NetConfig>) -> Result<Self> {
        let device = Device::flex();
        let (net, config) = weights::load(path, expected, &device)?;
        Ok(Self::with_isa(net.valid(), config, device, Isa::detect()))
    }

    /// Loads weights onto `device` (e.g. `wgpu`, see [`crate::device::by_name`]): the tensor path
    /// [`Predictor::predict_reference`] then runs there; [`Predictor::predict`] stays on the host.
    pub fn load_on(path: &Path, expected: Option<&NetConfig>, device: Device) -> Result<Self> {
        let (net, config) = weights::load(path, expected, &device)?;
        Ok(Self::with_isa(net.valid(), config, device, Isa::detect()))
    }

    fn with_isa(net: HoiNet, config: NetConfig, device: Device, isa: Isa) -> Self {
        let encoder = net.host_encoder(isa);
        let mut channels = vec![2];
        channels.extend(encoder.channels());
        let decoders = Decoders::new(net.host_decoders(), &channels, net.displacement(), isa);
        let num_parts = net.num_parts();
        Predictor { net, config, device, encoder, decoders, num_parts }
    }

    /// The configuration.
    pub fn config(&self) -> &NetConfig {
        &self.config
    }

    /// Voxelises the clouds at this network's resolution, in its input frame.
    pub fn input(&self, human: &[[f32; 3]], object: &[[f32; 3]]) -> Result<NetInput> {
        NetInput::in_frame(human, object, self.config.resolution, self.config.input_frame)
    }

    /// Runs the encoder on a frame (the expensive, per-frame part of a prediction); query it
    /// with [`Predictor::predict_encoded`] or [`Predictor::predict_distances_encoded`].
    pub fn encode(&self, input: &NetInput) -> Encoding {
        self.encode_folding(input, FOLD_MAX_POINTS)
    }

    /// [`Predictor::encode`], folding the levels of at most `fold_max` grid points.
    fn encode_folding(&self, input: &NetInput, fold_max: usize) -> Encoding {
        let r = input.voxels.res;
        let mut vol = Volume::zeros([r; 3], 2);
        for ch in 0..2 {
            if let Some(c) = input.voxels.channel(ch) {
                for (i, _) in c.iter().enumerate().filter(|(_, b)| **b) {
                    let v = vol.voxel([i / (r * r), i / r % r, i % r]);
                    vol.data[v * 2 + ch] = 1.0;
                }
            }
        }
        let mut levels = self.encoder.encode(vol);
        let direct = levels
            .iter()
            .position(|l| l.dims.iter().product::<usize>() <= fold_max)
            .unwrap_or(levels.len());
        let folded = levels.split_off(direct);
        let folded =
            folded.iter().enumerate().map(|(i, l)| self.decoders.fold(direct + i, l)).collect();
        Encoding { centre: input.centre, yaw: input.yaw, levels, folded }
    }

    /// Predicts at world points (the encoder runs once; points go through in parallel tasks).
    pub fn predict(&self, input: &NetInput, world_points: &[[f32; 3]]) -> Predictions {
        self.predict_encoded(&self.encode(input), world_points)
    }

    /// Predicts at world points of an encoded frame (from this predictor's [`Predictor::encode`];
    /// panics on an encoding of another network).
    pub fn predict_encoded(&self, enc: &Encoding, world_points: &[[f32; 3]]) -> Predictions {
        let p = self.num_parts;
        let parts = self.run(enc, world_points, Heads::All);
        let mut out = Predictions::default();
        for [dist, logits, corr, orient] in parts.iter().map(|o| [&o[0], &o[1], &o[2], &o[3]]) {
            out.dist_human.extend(dist.iter().step_by(2));
            out.dist_object.extend(dist.iter().skip(1).step_by(2));
            for (l, c) in logits.chunks_exact(p).zip(corr.chunks_exact(3 * p)) {
                // As burn's softmax: exp(x − max) / Σ.
                let max = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                let e: Vec<f32> = l.iter().map(|v| (v - max).exp()).collect();
                let sum: f32 = e.iter().sum();
                let probs = e.iter().map(|v| v / sum);
                let start = out.part_probs.len();
                out.part_probs.extend(probs);
                let pr = &out.part_probs[start..];
                out.correspondence
                    .push(std::array::from_fn(|a| (0..p).map(|k| c[k * 3 + a] * pr[k]).sum()));
            }
            let yaw = enc.yaw;
            out.orientation.extend(
                orient.chunks_exact(9).map(|o| turn_axes(&std::array::from_fn(|a| o[a]), yaw)),
            );
        }
        out
    }

    /// Predicted distances `(to the human, to the object)` at world points, metres; runs only
    /// the distance decoder (for dense grids and fitting).
    pub fn predict_distances(
        &self,
        input: &NetInput,
        world_points: &[[f32; 3]],
    ) -> (Vec<f32>, Vec<f32>) {
        self.predict_distances_encoded(&self.encode(input), world_points)
    }

    /// [`Predictor::predict_distances`] on an encoded frame (from this predictor's
    /// [`Predictor::encode`]).
    pub fn predict_distances_encoded(
        &self,
        enc: &Encoding,
        world_points: &[[f32; 3]],
    ) -> (Vec<f32>, Vec<f32>) {
        let parts = self.run(enc, world_points, Heads::Distance);
        let dist = parts.iter().flat_map(|o| o[0].chunks_exact(2));
        dist.map(|d| (d[0], d[1])).unzip()
    }

    /// Runs `heads` on the points in parallel tasks; per task and head the outputs `[n][out]`
    /// (empty for heads not run).
    fn run(&self, enc: &Encoding, world_points: &[[f32; 3]], heads: Heads) -> Vec<[Vec<f32>; 4]> {
        world_points
            .par_chunks(TASK)
            .map(|chunk| {
                let grid: Vec<[f32; 3]> =
                    chunk.iter().map(|p| world_to_grid(p, enc.centre, enc.yaw)).collect();
                self.decoders.run(&enc.levels, &enc.folded, &grid, heads)
            })
            .collect()
    }

    /// The reference: the tensor path ([`HoiNet::encode`], [`HoiNet::point_features`],
    /// [`HoiNet::decode`] on the predictor's device: `flex`, or the one of
    /// [`Predictor::load_on`]) in chunks of [`CHUNK`] points. Slower than
    /// [`Predictor::predict`], which computes the same values.
    pub fn predict_reference(&self, input: &NetInput, world_points: &[[f32; 3]]) -> Predictions {
        let feats = self.net.encode(input.tensor(&self.device));
        let grid = input.to_grid(world_points);
        let p = self.num_parts;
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
                out.orientation
                    .push(turn_axes(&std::array::from_fn(|a| orient[a * n + i]), input.yaw));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_kernels_give_the_simd_values() {
        let config = NetConfig::tiny();
        let device = Device::flex();
        let net = HoiNet::new(&config, &device);
        let plain = Predictor::with_isa(net.valid(), config.clone(), device, Isa::Plain);
        let simd = Predictor::new(&net, config);
        let cloud: Vec<[f32; 3]> = (0..500)
            .map(|i| [(i as f32 * 0.37).sin() * 0.6, (i as f32 * 0.11).cos() * 0.7, 2.0])
            .collect();
        let input = simd.input(&cloud[..400], &cloud[400..]).unwrap();
        let query: Vec<[f32; 3]> =
            cloud.iter().map(|p| [p[0] * 1.3, p[1] + 0.05, p[2] - 0.1]).collect();
        let (a, b) = (plain.predict(&input, &query), simd.predict(&input, &query));
        // Without folding (every level sampled; also the path of grids too large to fold).
        let unfolded = simd.predict_encoded(&simd.encode_folding(&input, 0), &query);
        for (x, y) in unfolded
            .dist_object
            .iter()
            .zip(&b.dist_object)
            .chain(unfolded.part_probs.iter().zip(&b.part_probs))
        {
            assert!((x - y).abs() < 1e-5 * (1.0 + y.abs()), "unfolded {x} vs {y}");
        }
        let pairs =
            a.dist_human.iter().zip(&b.dist_human).chain(a.part_probs.iter().zip(&b.part_probs));
        for (x, y) in
            pairs.chain(a.orientation.iter().flatten().zip(b.orientation.iter().flatten()))
        {
            assert!((x - y).abs() < 1e-5 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}
