//! The network: IF-Net / IPNet-style encoder, multi-scale feature sampling and four decoders.

use burn::nn::conv::{Conv1d, Conv1dConfig, Conv3d, Conv3dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig3d};
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};

use crate::config::NetConfig;
use crate::grid::{Volume, trilinear};

/// One encoder stage: two 3×3×3 convolutions (the second strided except in stage 0), ReLU after
/// each, BatchNorm after the second ReLU (as IPNet/BEHAVE).
#[derive(Module, Debug)]
pub struct Stage {
    pub(crate) conv_a: Conv3d,
    pub(crate) conv_b: Conv3d,
    pub(crate) norm: BatchNorm,
}

impl Stage {
    fn new(cin: usize, cout: usize, stride: usize, device: &Device) -> Self {
        let pad = PaddingConfig3d::Explicit(1, 1, 1);
        Stage {
            conv_a: Conv3dConfig::new([cin, cout], [3, 3, 3])
                .with_padding(pad.clone())
                .init(device),
            conv_b: Conv3dConfig::new([cout, cout], [3, 3, 3])
                .with_padding(pad)
                .with_stride([stride; 3])
                .init(device),
            norm: BatchNormConfig::new(cout).init(device),
        }
    }

    fn forward(&self, x: Tensor<5>) -> Tensor<5> {
        let x = relu(self.conv_a.forward(x));
        self.norm.forward(relu(self.conv_b.forward(x)))
    }
}

/// A 4-layer 1×1 Conv1d MLP decoder, optionally grouped (BEHAVE's `make_decoder`).
#[derive(Module, Debug)]
pub struct Decoder {
    pub(crate) layers: Vec<Conv1d>,
}

impl Decoder {
    fn new(cin: usize, hidden: usize, out: usize, groups: usize, device: &Device) -> Self {
        let h = hidden * groups;
        let layers = vec![
            Conv1dConfig::new(cin, h, 1).init(device),
            Conv1dConfig::new(h, h, 1).with_groups(groups).init(device),
            Conv1dConfig::new(h, h, 1).with_groups(groups).init(device),
            Conv1dConfig::new(h, out, 1).with_groups(groups).init(device),
        ];
        Decoder { layers }
    }

    fn forward(&self, mut x: Tensor<3>) -> Tensor<3> {
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            x = conv1x1(l, x);
            if i < last {
                x = relu(x);
            }
        }
        x
    }

    /// [`Decoder::forward`] through burn's `Conv1d::forward` (the reference of the tests).
    #[cfg(test)]
    fn forward_conv(&self, mut x: Tensor<3>) -> Tensor<3> {
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            x = l.forward(x);
            if i < last {
                x = relu(x);
            }
        }
        x
    }
}

/// `Conv1d::forward` of a kernel-size-1 layer (stride 1, no padding) as a (grouped) matrix
/// product: the same function with the same parameters, but with matmul's backward (`flex`
/// differentiates a `Conv1d` by convolving over all points, several times slower).
fn conv1x1(l: &Conv1d, x: Tensor<3>) -> Tensor<3> {
    let [b, _, n] = x.dims();
    let [cout, gin, k] = l.weight.dims();
    debug_assert_eq!(k, 1, "1x1 convolutions only");
    let g = l.groups;
    let w = l.weight.val().reshape([1, g, cout / g, gin]);
    let y = w.matmul(x.reshape([b, g, gin, n])).reshape([b, cout, n]);
    match &l.bias {
        Some(bias) => y.add(bias.val().reshape([1, cout, 1])),
        None => y,
    }
}

/// The network's outputs for `N` query points of each of `B` samples.
#[derive(Debug, Clone)]
pub struct NetOutput {
    /// Unsigned distance to the human surface, `[B, N]`, metres.
    pub dist_human: Tensor<2>,
    /// Unsigned distance to the object surface, `[B, N]`, metres.
    pub dist_object: Tensor<2>,
    /// Body-part logits, `[B, P, N]` (P = 14).
    pub part_logits: Tensor<3>,
    /// Correspondence on the canonical body (T-pose, mean shape), `[B, 3, N]`, metres,
    /// the part-probability-weighted mean of the per-part predictions.
    pub correspondence: Tensor<3>,
    /// Object principal axes (rows) per point, `[B, 9, N]` (row-major 3×3).
    pub orientation: Tensor<3>,
}

/// BEHAVE's human–object network (HOTNet), sized by a [`NetConfig`].
#[derive(Module, Debug)]
pub struct HoiNet {
    pub(crate) stages: Vec<Stage>,
    pub(crate) distance: Decoder,
    pub(crate) parts: Decoder,
    pub(crate) correspondence: Decoder,
    pub(crate) orientation: Decoder,
    pub(crate) displacement: f32,
    pub(crate) num_parts: usize,
}

/// Forces burn's lazily initialised parameters to take their values now.
struct Materialise;

impl burn::module::ModuleMapper for Materialise {
    fn map_float<const D: usize>(
        &mut self,
        param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        let (id, value, mapper) = param.consume();
        burn::module::Param::from_mapped_value(id, value, mapper)
    }
}

/// Serialises draws from burn's process-global RNG during network construction.
static INIT_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl HoiNet {
    /// A freshly initialised network, its weights drawn from the backend's RNG (process-global
    /// in burn). Construction holds [`INIT_LOCK`], so networks built on other threads never
    /// interleave their draws with this one's; use [`HoiNet::seeded`] for reproducible weights.
    pub fn new(config: &NetConfig, device: &Device) -> Self {
        let _guard = INIT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        Self::build(config, device)
    }

    /// A freshly initialised network whose weights depend on `seed` only: the backend RNG is
    /// seeded and the network built under one hold of [`INIT_LOCK`], so concurrent trainings in
    /// one process (for example parallel tests) still get the same weights for the same seed.
    pub fn seeded(config: &NetConfig, device: &Device, seed: u64) -> Self {
        let _guard = INIT_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        device.seed(seed);
        Self::build(config, device)
    }

    /// Builds the network and materialises every parameter: burn initialises parameters
    /// lazily, on first use, which would draw from the RNG outside [`INIT_LOCK`].
    fn build(config: &NetConfig, device: &Device) -> Self {
        Self::layers(config, device).map(&mut Materialise)
    }

    fn layers(config: &NetConfig, device: &Device) -> Self {
        let c = config.channels;
        let stages = vec![
            Stage::new(2, c[0], 1, device),
            Stage::new(c[0], c[1], 2, device),
            Stage::new(c[1], c[2], 2, device),
            Stage::new(c[2], c[3], 2, device),
            Stage::new(c[3], c[4], 2, device),
        ];
        let f = config.feature_dim();
        let p = config.num_parts;
        HoiNet {
            stages,
            distance: Decoder::new(f, config.hidden, 2, 1, device),
            parts: Decoder::new(f, config.hidden, p, 1, device),
            correspondence: Decoder::new(f, config.corr_hidden, 3 * p, p, device),
            orientation: Decoder::new(f, config.hidden, 9, 1, device),
            displacement: config.displacement,
            num_parts: p,
        }
    }

    /// Encodes the voxel grid `[B, 2, R, R, R]` (channel 0 human, 1 object) into its feature pyramid.
    pub fn encode(&self, voxels: Tensor<5>) -> Vec<Tensor<5>> {
        let mut feats = vec![voxels.clone()];
        let mut x = voxels;
        for s in &self.stages {
            x = s.forward(x);
            feats.push(x.clone());
        }
        feats
    }

    /// Point features `[B, F, N]` at `points` `[B, N, 3]` (grid coordinates in `[-1, 1]`):
    /// every pyramid level sampled at the point and its 6 displaced copies, channel index `c * 7 + d`.
    pub fn point_features(&self, feats: &[Tensor<5>], points: Tensor<3>) -> Tensor<3> {
        let [b, n, _] = points.dims();
        let device = points.device();
        let offsets = displacement_offsets(self.displacement);
        let shifted: Vec<Tensor<3>> = offsets
            .iter()
            .map(|o| {
                let o = Tensor::<1>::from_data(TensorData::new(o.to_vec(), [3]), &device)
                    .reshape([1, 1, 3]);
                points.clone().add(o)
            })
            .collect();
        // [B, 7N, 3] with point-major order (displacement fastest) after the reshape below.
        let all = Tensor::stack::<4>(shifted, 2).reshape([b, n * 7, 3]);
        let mut per_level = Vec::with_capacity(feats.len());
        for f in feats {
            let [_, c, _, _, _] = f.dims();
            let s = trilinear(f.clone(), all.clone()); // [B, C, 7N]
            per_level.push(s.reshape([b, c, n, 7]).swap_dims(2, 3).reshape([b, c * 7, n]));
        }
        Tensor::cat(per_level, 1)
    }

    /// Runs the decoders on point features.
    pub fn decode(&self, features: Tensor<3>) -> NetOutput {
        let [b, _, n] = features.dims();
        let df = self.distance.forward(features.clone());
        let part_logits = self.parts.forward(features.clone());
        let p = self.num_parts;
        let corr_parts = self.correspondence.forward(features.clone()).reshape([b, p, 3, n]);
        let probs = softmax(part_logits.clone(), 1).reshape([b, p, 1, n]);
        let correspondence = corr_parts.mul(probs).sum_dim(1).reshape([b, 3, n]);
        let orientation = self.orientation.forward(features);
        NetOutput {
            dist_human: df.clone().narrow(1, 0, 1).reshape([b, n]),
            dist_object: df.narrow(1, 1, 1).reshape([b, n]),
            part_logits,
            correspondence,
            orientation,
        }
    }

    /// Full forward pass: voxels `[B, 2, R, R, R]`, query points `[B, N, 3]` in grid coordinates.
    pub fn forward(&self, voxels: Tensor<5>, points: Tensor<3>) -> NetOutput {
        let feats = self.encode(voxels);
        self.decode(self.point_features(&feats, points))
    }
}

// ---------------------------------------------------------------------------------------------
// Host inference: the same function on plain buffers with SIMD kernels (no autodiff, no tensors).
// `Predictor` uses this; `HoiNet::forward` stays the reference (tests compare the two).
// ---------------------------------------------------------------------------------------------

mod kernels;
pub(crate) use kernels::{Epilogue, Isa, Packed, gemm};

/// A 3×3×3 convolution (padding 1) on the host, weights packed as `[tap][c_in] × c_out`.
struct HostConv {
    cout: usize,
    stride: usize,
    w: Packed,
    bias: Vec<f32>,
}

impl HostConv {
    fn new(conv: &Conv3d, isa: Isa) -> HostConv {
        let [cout, cin, kx, ky, kz] = conv.weight.dims();
        let stride = conv.stride[0];
        assert!(
            [kx, ky, kz] == [3, 3, 3]
                && conv.stride == [stride; 3]
                && conv.groups == 1
                && conv.dilation == [1; 3]
                && conv.padding == PaddingConfig3d::Explicit(1, 1, 1),
            "host convolution: unsupported layer"
        );
        let w = host_vec(conv.weight.val());
        let packed =
            Packed::new(27 * cin, cout, isa, |kk, co| w[(co * cin + kk % cin) * 27 + kk / cin]);
        let bias = conv.bias.as_ref().map(|b| host_vec(b.val())).unwrap_or_else(|| vec![0.0; cout]);
        HostConv { cout, stride, w: packed, bias }
    }

    /// Convolves `x`, applying ReLU and then `affine` (per-channel scale, shift) when given.
    fn forward(&self, x: &Volume, affine: Option<(&[f32], &[f32])>) -> Volume {
        use rayon::prelude::*;
        let (s, cin, cout) = (self.stride, x.channels, self.cout);
        let out = x.dims.map(|d| (d - 1) / s + 1);
        let mut y = Volume::zeros(out, cout);
        let [_, xp1, xp2] = x.padded_dims();
        let [_, yp1, yp2] = y.padded_dims();
        let ep = Epilogue { bias: Some(&self.bias), relu: true, affine, ..Epilogue::default() };
        let rows = y.padded_len();
        y.data[..rows].par_chunks_mut(yp2 * cout).enumerate().for_each(|(r, row)| {
            let (pd, ph) = (r / yp1, r % yp1);
            if pd == 0 || pd > out[0] || ph == 0 || ph > out[1] {
                return;
            }
            // Output (od, oh, ow) reads padded input voxels (od·s + kd, oh·s + kh, ow·s + kw).
            let (od, oh) = (pd - 1, ph - 1);
            let mut segs = [(0usize, cin); 27];
            for (t, seg) in segs.iter_mut().enumerate() {
                let (kd, kh, kw) = (t / 9, t / 3 % 3, t % 3);
                seg.0 = (((od * s + kd) * xp1 + oh * s + kh) * xp2 + kw) * cin;
            }
            gemm(&x.data, s * cin, &segs, out[2], &self.w, &mut row[cout..], cout, ep);
        });
        y
    }
}

/// The encoder on the host: per stage the two convolutions and the folded inference BatchNorm.
pub(crate) struct HostEncoder {
    stages: Vec<(HostConv, HostConv, Vec<f32>, Vec<f32>)>,
}

impl HostEncoder {
    /// Output channels of each stage.
    pub(crate) fn channels(&self) -> Vec<usize> {
        self.stages.iter().map(|s| s.1.cout).collect()
    }

    /// The feature pyramid of the input volume: the input itself, then each stage's output.
    pub(crate) fn encode(&self, input: Volume) -> Vec<Volume> {
        let mut feats = vec![input];
        for (a, b, scale, shift) in &self.stages {
            let x = a.forward(feats.last().expect("input level"), None);
            feats.push(b.forward(&x, Some((scale, shift))));
        }
        feats
    }
}

/// A 1×1 Conv1d layer's weights on the host: `weight[o][i]` over the `cin / groups` inputs of
/// output `o`'s group.
pub(crate) struct HostLinear {
    pub(crate) cin: usize,
    pub(crate) cout: usize,
    pub(crate) groups: usize,
    pub(crate) weight: Vec<f32>,
    pub(crate) bias: Vec<f32>,
}

impl HoiNet {
    /// The encoder's weights for the host kernels (BatchNorm folded to its inference affine map).
    pub(crate) fn host_encoder(&self, isa: Isa) -> HostEncoder {
        let stages = self
            .stages
            .iter()
            .map(|s| {
                let gamma = host_vec(s.norm.gamma.val());
                let beta = host_vec(s.norm.beta.val());
                let mean = host_vec(s.norm.running_mean.value());
                let var = host_vec(s.norm.running_var.value());
                let eps = s.norm.epsilon as f32;
                let scale: Vec<f32> =
                    gamma.iter().zip(&var).map(|(g, v)| g / (v + eps).sqrt()).collect();
                let shift =
                    beta.iter().zip(&mean).zip(&scale).map(|((b, m), k)| b - m * k).collect();
                (HostConv::new(&s.conv_a, isa), HostConv::new(&s.conv_b, isa), scale, shift)
            })
            .collect();
        HostEncoder { stages }
    }

    /// The decoders' layers (distance, parts, correspondence, orientation) on the host.
    pub(crate) fn host_decoders(&self) -> [Vec<HostLinear>; 4] {
        [&self.distance, &self.parts, &self.correspondence, &self.orientation].map(|d| {
            d.layers
                .iter()
                .map(|l| {
                    let [cout, per_group, _] = l.weight.dims();
                    let bias = l
                        .bias
                        .as_ref()
                        .map(|b| host_vec(b.val()))
                        .unwrap_or_else(|| vec![0.0; cout]);
                    let weight = host_vec(l.weight.val());
                    HostLinear { cin: per_group * l.groups, cout, groups: l.groups, weight, bias }
                })
                .collect()
        })
    }

    /// Displacement of the off-centre samples (grid units = metres).
    pub(crate) fn displacement(&self) -> f32 {
        self.displacement
    }

    /// Number of body parts.
    pub(crate) fn num_parts(&self) -> usize {
        self.num_parts
    }
}

pub(crate) fn host_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().expect("float tensor")
}

/// IF-Net's point displacements, in the feature channel order `c * 7 + d` of
/// [`HoiNet::point_features`]: the point itself, then ∓`d` along x, y and z (`d` in the units of
/// the query points). The host inference path uses the same list, so both agree by construction.
pub(crate) fn displacement_offsets(d: f32) -> [[f32; 3]; 7] {
    [
        [0.0, 0.0, 0.0],
        [-d, 0.0, 0.0],
        [d, 0.0, 0.0],
        [0.0, -d, 0.0],
        [0.0, d, 0.0],
        [0.0, 0.0, -d],
        [0.0, 0.0, d],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The matmul decoders compute Conv1d's function and gradients (parameters and input).
    #[test]
    fn decoder_matmul_equals_conv1d_values_and_gradients() {
        let device = Device::flex().autodiff();
        let config = NetConfig::tiny();
        let net = HoiNet::new(&config, &device);
        let (b, f, n) = (2, config.feature_dim(), 37);
        let vals = |len: usize, k: usize| -> Vec<f32> {
            (0..len).map(|i| ((i * k % 101) as f32 / 50.0 - 1.0) * 0.7).collect()
        };
        for dec in [&net.distance, &net.parts, &net.correspondence, &net.orientation] {
            let run = |conv: bool| {
                let x =
                    Tensor::<3>::from_data(TensorData::new(vals(b * f * n, 7), [b, f, n]), &device)
                        .require_grad();
                let y = if conv { dec.forward_conv(x.clone()) } else { dec.forward(x.clone()) };
                let [_, c, _] = y.dims();
                let r = Tensor::<3>::from_data(
                    TensorData::new(vals(b * c * n, 13), [b, c, n]),
                    &device,
                );
                let grads = y.clone().mul(r).sum().backward();
                let mut out = vec![host_vec(y), host_vec(x.grad(&grads).unwrap())];
                for l in &dec.layers {
                    out.push(host_vec(l.weight.grad(&grads).unwrap()));
                    out.push(host_vec(l.bias.as_ref().unwrap().grad(&grads).unwrap()));
                }
                out
            };
            let (conv, matmul) = (run(true), run(false));
            for (k, (a, e)) in matmul.iter().zip(&conv).enumerate() {
                assert_eq!(a.len(), e.len());
                for (x, y) in a.iter().zip(e) {
                    assert!((x - y).abs() <= 1e-5 * (1.0 + y.abs()), "tensor {k}: {x} vs {y}");
                }
            }
        }
    }
}
