//! Inference: a [`Predictor`] holds trained weights and answers batches of query points.
//!
//! Predictions are computed on the host with SIMD kernels (`model::gemm`): the encoder once per
//! frame, the feature pyramid kept channel-last, then the query points in parallel tasks of
//! [`TASK`] points (sample, first decoder layer as one matrix product per head, the rest). The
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
use crate::input::NetInput;
use crate::model::{Epilogue, HoiNet, HostEncoder, HostLinear, Isa, Packed, gemm};
use crate::weights;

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

/// One frame encoded for any number of queries ([`Predictor::encode`]): the feature pyramid on
/// the host, channel-last, and the folded coarse levels of each decoder.
pub struct Encoding {
    centre: [f32; 3],
    levels: Vec<Volume>,
    /// Levels `[0, direct)` are sampled per point, the others were folded.
    direct: usize,
    /// Per head, per folded level: `7 · width` channels (displacement-major).
    folded: Vec<Vec<Volume>>,
}

impl Encoding {
    /// Centre of the frame's grid in world coordinates, metres (see [`NetInput::centre`]).
    pub fn centre(&self) -> [f32; 3] {
        self.centre
    }
}

/// A decoder layer after the first.
enum Layer {
    Dense { w: Packed, b: Vec<f32> },
    Grouped(HostLinear),
}

/// One decoder head: the first layer (all levels' columns, and per level its fold), the rest.
struct Head {
    width: usize,
    w1: Packed,
    b1: Vec<f32>,
    fold: Vec<Packed>,
    rest: Vec<Layer>,
    out: usize,
}

const DIST: usize = 0;
const PARTS: usize = 1;
const CORR: usize = 2;
const ORIENT: usize = 3;

/// Trained network plus its configuration, in inference mode (BatchNorm running statistics).
pub struct Predictor {
    net: HoiNet,
    config: NetConfig,
    device: Device,
    isa: Isa,
    encoder: HostEncoder,
    heads: Vec<Head>,
    /// Each pyramid level's first column in the point feature (and the feature size, last).
    columns: Vec<usize>,
    offsets: [[f32; 3]; 7],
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

    fn with_isa(net: HoiNet, config: NetConfig, device: Device, isa: Isa) -> Self {
        let encoder = net.host_encoder(isa);
        let decoders = net.host_decoders();
        let f = decoders[DIST][0].cin;
        let mut channels = vec![2];
        channels.extend(encoder.channels());
        let mut columns = vec![0];
        for c in &channels {
            columns.push(columns.last().copied().unwrap_or(0) + c * 7);
        }
        assert_eq!(columns[channels.len()], f, "decoder inputs do not match the encoder");
        let heads = decoders
            .into_iter()
            .map(|layers| Head::new(layers, &channels, &columns, isa))
            .collect();
        let d = net.displacement();
        let offsets = [
            [0.0, 0.0, 0.0],
            [-d, 0.0, 0.0],
            [d, 0.0, 0.0],
            [0.0, -d, 0.0],
            [0.0, d, 0.0],
            [0.0, 0.0, -d],
            [0.0, 0.0, d],
        ];
        let num_parts = net.num_parts();
        Predictor { net, config, device, isa, encoder, heads, columns, offsets, num_parts }
    }

    /// The configuration.
    pub fn config(&self) -> &NetConfig {
        &self.config
    }

    /// Voxelises the clouds at this network's resolution.
    pub fn input(&self, human: &[[f32; 3]], object: &[[f32; 3]]) -> Result<NetInput> {
        NetInput::new(human, object, self.config.resolution)
    }

    /// Runs the encoder on a frame (the expensive, per-frame part of a prediction); query it
    /// with [`Predictor::predict_encoded`] or [`Predictor::predict_distances_encoded`].
    pub fn encode(&self, input: &NetInput) -> Encoding {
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
        let levels = self.encoder.encode(vol);
        let direct = levels
            .iter()
            .position(|l| l.dims.iter().product::<usize>() <= FOLD_MAX_POINTS)
            .unwrap_or(levels.len());
        let folded = self
            .heads
            .iter()
            .map(|h| {
                levels[direct..]
                    .iter()
                    .enumerate()
                    .map(|(i, l)| fold(l, &h.fold[direct + i]))
                    .collect()
            })
            .collect();
        Encoding { centre: input.centre, levels, direct, folded }
    }

    /// Predicts at world points (the encoder runs once; points go through in parallel tasks).
    pub fn predict(&self, input: &NetInput, world_points: &[[f32; 3]]) -> Predictions {
        self.predict_encoded(&self.encode(input), world_points)
    }

    /// Predicts at world points of an encoded frame.
    pub fn predict_encoded(&self, enc: &Encoding, world_points: &[[f32; 3]]) -> Predictions {
        let p = self.num_parts;
        let parts = self.run(enc, world_points, &[DIST, PARTS, CORR, ORIENT]);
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
            out.orientation.extend(orient.chunks_exact(9).map(|o| std::array::from_fn(|a| o[a])));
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

    /// [`Predictor::predict_distances`] on an encoded frame.
    pub fn predict_distances_encoded(
        &self,
        enc: &Encoding,
        world_points: &[[f32; 3]],
    ) -> (Vec<f32>, Vec<f32>) {
        let parts = self.run(enc, world_points, &[DIST]);
        let dist = parts.iter().flat_map(|o| o[0].chunks_exact(2));
        dist.map(|d| (d[0], d[1])).unzip()
    }

    /// Runs `heads` on the points in parallel tasks; per task and head the outputs `[n][out]`
    /// (empty for heads not asked for).
    fn run(
        &self,
        enc: &Encoding,
        world_points: &[[f32; 3]],
        heads: &[usize],
    ) -> Vec<[Vec<f32>; 4]> {
        let c = enc.centre;
        world_points
            .par_chunks(TASK)
            .map(|chunk| {
                let grid: Vec<[f32; 3]> =
                    chunk.iter().map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]]).collect();
                self.run_task(enc, &grid, heads)
            })
            .collect()
    }

    fn run_task(&self, enc: &Encoding, pts: &[[f32; 3]], heads: &[usize]) -> [Vec<f32>; 4] {
        let n = pts.len();
        let k = self.columns[enc.direct];
        let nfold = enc.levels.len() - enc.direct;
        // Point features of the directly sampled levels, [n][k] (rows padded to whole blocks),
        // and the trilinear corners of the folded levels, [n][7][nfold].
        let mut feats = vec![0f32; n.div_ceil(12) * 12 * k];
        let mut corners = Vec::with_capacity(n * 7 * nfold);
        for (i, p) in pts.iter().enumerate() {
            let row = &mut feats[i * k..(i + 1) * k];
            for (d, o) in self.offsets.iter().enumerate() {
                let q = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
                for (l, level) in enc.levels.iter().enumerate() {
                    let cs = level.corners(q);
                    if l < enc.direct {
                        level.sample_into(&cs, &mut row[self.columns[l] + d..], 7);
                    } else {
                        corners.push(cs);
                    }
                }
            }
        }
        let mut out: [Vec<f32>; 4] = Default::default();
        for &h in heads {
            let head = &self.heads[h];
            let w = head.width;
            let mut x = vec![0f32; n * w];
            for (i, row) in x.chunks_exact_mut(w).enumerate() {
                row.copy_from_slice(&head.b1);
                let cs = &corners[i * 7 * nfold..(i + 1) * 7 * nfold];
                add_folded(self.isa, row, cs, &enc.folded[h], nfold);
            }
            let ep = Epilogue { accumulate: true, relu: true, ..Epilogue::default() };
            gemm(&feats, k, &[(0, k)], n, &head.w1, &mut x, w, ep);
            let last = head.rest.len() - 1;
            for (li, layer) in head.rest.iter().enumerate() {
                x = layer.forward(&x, n, li < last);
            }
            debug_assert_eq!(x.len(), n * head.out);
            out[h] = x;
        }
        out
    }

    /// The reference: the tensor path ([`HoiNet::encode`], [`HoiNet::point_features`],
    /// [`HoiNet::decode`] on the `flex` backend) in chunks of [`CHUNK`] points. Slower than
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

impl Head {
    fn new(layers: Vec<HostLinear>, channels: &[usize], columns: &[usize], isa: Isa) -> Head {
        let mut layers = layers.into_iter();
        let first = layers.next().expect("decoder layers");
        assert_eq!(first.groups, 1, "the first decoder layer is not grouped");
        let (f, width) = (first.cin, first.cout);
        let w1 = Packed::new(f, width, isa, |kk, j| first.weight[j * f + kk]);
        // Level l's fold: rows c, columns d·width + j, of the first layer's column c·7 + d.
        let fold = channels
            .iter()
            .zip(columns)
            .map(|(&c, &col)| {
                Packed::new(c, 7 * width, isa, |ci, dj| {
                    first.weight[(dj % width) * f + col + ci * 7 + dj / width]
                })
            })
            .collect();
        let rest: Vec<Layer> = layers
            .map(|l| {
                if l.groups == 1 {
                    let cin = l.cin;
                    let w = Packed::new(cin, l.cout, isa, |kk, j| l.weight[j * cin + kk]);
                    Layer::Dense { w, b: l.bias }
                } else {
                    Layer::Grouped(l)
                }
            })
            .collect();
        let out = match rest.last() {
            Some(Layer::Dense { w, .. }) => w.n,
            Some(Layer::Grouped(l)) => l.cout,
            None => width,
        };
        assert!(!rest.is_empty(), "decoders have more than one layer");
        Head { width, w1, b1: first.bias, fold, rest, out }
    }
}

impl Layer {
    /// `[n][cin]` → `[n][cout]`, ReLU when `relu`.
    fn forward(&self, x: &[f32], n: usize, relu: bool) -> Vec<f32> {
        match self {
            Layer::Dense { w, b } => {
                let mut y = vec![0f32; n * w.n];
                let ep = Epilogue { bias: Some(b), relu, ..Epilogue::default() };
                gemm(x, w.k, &[(0, w.k)], n, w, &mut y, w.n, ep);
                y
            }
            Layer::Grouped(l) => {
                let (gin, gout) = (l.cin / l.groups, l.cout / l.groups);
                let mut y = vec![0f32; n * l.cout];
                for (xr, yr) in x.chunks_exact(l.cin).zip(y.chunks_exact_mut(l.cout)) {
                    for (o, v) in yr.iter_mut().enumerate() {
                        let xs = &xr[o / gout * gin..(o / gout + 1) * gin];
                        let ws = &l.weight[o * gin..(o + 1) * gin];
                        let s = l.bias[o] + xs.iter().zip(ws).map(|(a, b)| a * b).sum::<f32>();
                        *v = if relu { s.max(0.0) } else { s };
                    }
                }
                y
            }
        }
    }
}

/// Folds a level into a head's first layer: per grid point (border included, where features
/// are zero) and displacement `d`, `Σ_c W[j][col + c·7 + d] · f[c]`.
fn fold(level: &Volume, w: &Packed) -> Volume {
    let mut out = Volume::zeros(level.dims, w.n);
    let voxels = out.padded_len() / w.n;
    let c = level.channels;
    const ROWS: usize = 48;
    out.data[..voxels * w.n].par_chunks_mut(ROWS * w.n).enumerate().for_each(|(i, dst)| {
        let rows = dst.len() / w.n;
        gemm(&level.data[i * ROWS * c..], c, &[(0, c)], rows, w, dst, w.n, Epilogue::default());
    });
    out
}

/// Adds the folded levels' trilinear samples to a first-layer row.
fn add_folded(
    isa: Isa,
    row: &mut [f32],
    corners: &[[(usize, f32); 8]],
    folded: &[Volume],
    nfold: usize,
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { add_folded_avx512(row, corners, folded, nfold) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { add_folded_avx2(row, corners, folded, nfold) },
        _ => add_folded_generic::<false>(row, corners, folded, nfold),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn add_folded_avx512(
    row: &mut [f32],
    corners: &[[(usize, f32); 8]],
    folded: &[Volume],
    nfold: usize,
) {
    add_folded_generic::<true>(row, corners, folded, nfold)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_folded_avx2(
    row: &mut [f32],
    corners: &[[(usize, f32); 8]],
    folded: &[Volume],
    nfold: usize,
) {
    add_folded_generic::<true>(row, corners, folded, nfold)
}

#[inline(always)]
fn add_folded_generic<const FMA: bool>(
    row: &mut [f32],
    corners: &[[(usize, f32); 8]],
    folded: &[Volume],
    nfold: usize,
) {
    let w = row.len();
    for (t, cs) in corners.iter().enumerate() {
        let (d, l) = (t / nfold, t % nfold);
        let vol = &folded[l];
        for &(idx, wt) in cs {
            if wt != 0.0 {
                let src = &vol.data[idx * vol.channels + d * w..idx * vol.channels + (d + 1) * w];
                for (r, s) in row.iter_mut().zip(src) {
                    *r = if FMA { wt.mul_add(*s, *r) } else { *r + wt * s };
                }
            }
        }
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
        let pairs =
            a.dist_human.iter().zip(&b.dist_human).chain(a.part_probs.iter().zip(&b.part_probs));
        for (x, y) in
            pairs.chain(a.orientation.iter().flatten().zip(b.orientation.iter().flatten()))
        {
            assert!((x - y).abs() < 1e-5 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}
