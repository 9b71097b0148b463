//! The network's parameters as one flat `f32` buffer, converted exactly from and to [`HoiNet`].
//!
//! Tensor order (each in burn's layout, so the conversion is a copy): per encoder stage
//! `conv_a.weight [co, ci, 3, 3, 3]`, `conv_a.bias`, `conv_b.weight`, `conv_b.bias`,
//! `norm.gamma`, `norm.beta`; then per decoder (distance, parts, correspondence, orientation)
//! per layer `weight [co, ci / groups, 1]`, `bias`. BatchNorm running statistics are not
//! parameters: they are kept beside the buffer ([`Params::running`]).

use burn::module::RunningState;
use burn::prelude::*;

use crate::model::{HoiNet, host_vec};

/// Tensors per encoder stage.
pub(crate) const STAGE_TENSORS: usize = 6;

/// One decoder layer's shape: a 1×1 convolution `cin → cout` in `groups` groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct LayerShape {
    pub(crate) cin: usize,
    pub(crate) cout: usize,
    pub(crate) groups: usize,
}

/// The architecture's shapes, read from a network.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Shapes {
    /// Per stage (input channels, output channels, stride of `conv_b`).
    pub(crate) stages: Vec<(usize, usize, usize)>,
    /// Per decoder its layers.
    pub(crate) decoders: [Vec<LayerShape>; 4],
    /// Displacement of the off-centre samples (grid units).
    pub(crate) displacement: f32,
    /// Number of body parts.
    pub(crate) num_parts: usize,
    /// BatchNorm epsilon and momentum (burn's `BatchNorm` fields).
    pub(crate) bn_epsilon: f64,
    pub(crate) bn_momentum: f64,
}

/// Flat parameters plus the offsets of each tensor.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Params {
    /// All parameters, tensor after tensor.
    pub(crate) data: Vec<f32>,
    /// `(offset, len)` of each tensor in [`Params::data`].
    pub(crate) spans: Vec<(usize, usize)>,
    /// Per stage BatchNorm (running mean, running variance).
    pub(crate) running: Vec<(Vec<f32>, Vec<f32>)>,
}

impl Params {
    /// Tensor `t` of the buffer.
    pub(crate) fn get(&self, t: usize) -> &[f32] {
        let (o, l) = self.spans[t];
        &self.data[o..o + l]
    }

    /// Index of stage `s`'s tensor `k` (0 conv_a.w, 1 conv_a.b, 2 conv_b.w, 3 conv_b.b, 4 γ, 5 β).
    pub(crate) fn stage(s: usize, k: usize) -> usize {
        s * STAGE_TENSORS + k
    }

    /// Index of decoder `d`'s layer `l` weight (`+ 1`: its bias), after `stages` stages.
    pub(crate) fn layer(stages: usize, d: usize, l: usize) -> usize {
        stages * STAGE_TENSORS + 8 * d + 2 * l
    }
}

fn decoders(net: &HoiNet) -> [&crate::model::Decoder; 4] {
    [&net.distance, &net.parts, &net.correspondence, &net.orientation]
}

/// Shapes of a network (panics on layers the engine does not implement: the architecture is
/// fixed by [`HoiNet::new`]).
pub(crate) fn shapes(net: &HoiNet) -> Shapes {
    let stages = net
        .stages
        .iter()
        .map(|s| {
            let [co, ci, ..] = s.conv_a.weight.dims();
            (ci, co, s.conv_b.stride[0])
        })
        .collect();
    let decoders = decoders(net).map(|d| {
        d.layers
            .iter()
            .map(|l| {
                let [cout, gin, _] = l.weight.dims();
                LayerShape { cin: gin * l.groups, cout, groups: l.groups }
            })
            .collect()
    });
    let norm = &net.stages[0].norm;
    Shapes {
        stages,
        decoders,
        displacement: net.displacement,
        num_parts: net.num_parts,
        bn_epsilon: norm.epsilon,
        bn_momentum: norm.momentum,
    }
}

/// The parameters of `net` (exact copies).
pub(crate) fn from_net(net: &HoiNet) -> Params {
    let mut tensors: Vec<Vec<f32>> = Vec::new();
    let bias = |b: &Option<burn::module::Param<Tensor<1>>>, n: usize| {
        b.as_ref().map(|b| host_vec(b.val())).unwrap_or_else(|| vec![0.0; n])
    };
    let mut running = Vec::new();
    for s in &net.stages {
        let [co, ..] = s.conv_a.weight.dims();
        tensors.push(host_vec(s.conv_a.weight.val()));
        tensors.push(bias(&s.conv_a.bias, co));
        tensors.push(host_vec(s.conv_b.weight.val()));
        tensors.push(bias(&s.conv_b.bias, co));
        tensors.push(host_vec(s.norm.gamma.val()));
        tensors.push(host_vec(s.norm.beta.val()));
        running.push((host_vec(s.norm.running_mean.value()), host_vec(s.norm.running_var.value())));
    }
    for d in decoders(net) {
        for l in &d.layers {
            let [co, ..] = l.weight.dims();
            tensors.push(host_vec(l.weight.val()));
            tensors.push(bias(&l.bias, co));
        }
    }
    let mut data = Vec::new();
    let mut spans = Vec::new();
    for t in tensors {
        spans.push((data.len(), t.len()));
        data.extend(t);
    }
    Params { data, spans, running }
}

fn set<const D: usize>(
    p: burn::module::Param<Tensor<D>>,
    v: &[f32],
) -> burn::module::Param<Tensor<D>> {
    p.map(|t| {
        let shape = t.shape();
        Tensor::from_data(TensorData::new(v.to_vec(), shape), &t.device())
    })
}

/// Writes `params` into `net` (same architecture), running statistics included.
pub(crate) fn into_net(mut net: HoiNet, params: &Params) -> HoiNet {
    let ns = net.stages.len();
    for (si, s) in net.stages.iter_mut().enumerate() {
        let g = |k: usize| params.get(Params::stage(si, k));
        s.conv_a.weight = set(s.conv_a.weight.clone(), g(0));
        s.conv_a.bias = s.conv_a.bias.take().map(|b| set(b, g(1)));
        s.conv_b.weight = set(s.conv_b.weight.clone(), g(2));
        s.conv_b.bias = s.conv_b.bias.take().map(|b| set(b, g(3)));
        s.norm.gamma = set(s.norm.gamma.clone(), g(4));
        s.norm.beta = set(s.norm.beta.clone(), g(5));
        let device = s.norm.gamma.val().device();
        let (m, v) = &params.running[si];
        let c = m.len();
        s.norm.running_mean =
            RunningState::new(Tensor::from_data(TensorData::new(m.clone(), [c]), &device));
        s.norm.running_var =
            RunningState::new(Tensor::from_data(TensorData::new(v.clone(), [c]), &device));
    }
    for (d, dec) in
        [&mut net.distance, &mut net.parts, &mut net.correspondence, &mut net.orientation]
            .into_iter()
            .enumerate()
    {
        for (l, layer) in dec.layers.iter_mut().enumerate() {
            let t = Params::layer(ns, d, l);
            layer.weight = set(layer.weight.clone(), params.get(t));
            layer.bias = layer.bias.take().map(|b| set(b, params.get(t + 1)));
        }
    }
    net
}
