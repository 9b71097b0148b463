//! The host training engine: HoiNet's training step (forward, backward, Adam) on plain `f32`
//! buffers, without autodiff or tensors: the `fast` engine of `behave train`.
//!
//! The architecture is [`HoiNet`]'s, and the parameters convert exactly from and to it
//! ([`Engine::new`], [`Engine::to_net`]), so `model.bpk` stays the one weights format and
//! inference is unchanged. One step:
//! - encoder forward per stage over the batch: both 3×3×3 convolutions with the crate's segment
//!   kernels (bias and ReLU fused), BatchNorm in training mode with batch statistics (mean and
//!   biased variance over batch and voxels) and burn's running-statistics update (momentum 0.1);
//! - per sample: the multi-scale trilinear features at each point and its 6 displaced copies
//!   (corner sums), the decoders as matrix products (the first layers of all heads as one), the
//!   loss of [`crate::loss::loss`] and its gradient, the decoders' backward, and the features'
//!   backward as scatter-adds into per-level gradient volumes;
//! - encoder backward per stage: BatchNorm's batch-statistics backward, the convolutions' weight
//!   gradient (im2col per output slab, one matrix product) and input gradient (matrix product,
//!   then col2im scatter-add);
//! - Adam as burn's `AdamConfig::new()` (β₁ 0.9, β₂ 0.999, ε 1e-5, burn's bias-correction form).
//!
//! Matrix products run on the `gemm` crate (and the crate's own kernels for the convolutions'
//! forward); all buffers live in a workspace reused across steps; parallel loops sum in a fixed
//! order, so a step's result does not depend on the thread count.

mod adam;
mod conv;
mod decoder;
mod mm;
mod objective;
mod params;
#[cfg(test)]
mod tests;

use std::path::Path;

use burn::prelude::*;

pub use adam::Adam;
pub use objective::HostTargets;

use crate::batch::Batch;
use crate::config::NetConfig;
use crate::error::{NetError, Result};
use crate::grid::Volume;
use crate::loss::{LossValues, LossWeights};
use crate::model::{HoiNet, Isa, Packed, displacement_offsets};
use mm::{Mat, matmul};
use objective::{HeadGrads, HeadOutputs};
use params::{Params, Shapes};

/// One training sample on the host: voxels, query points (grid coordinates) and targets.
#[derive(Debug, Clone, PartialEq)]
pub struct HostSample {
    voxels: Volume,
    points: Vec<[f32; 3]>,
    /// The sample's targets.
    pub targets: HostTargets,
}

/// A batch on the host, converted from a [`Batch`] (so both engines see the same voxels, point
/// draws and targets).
#[derive(Debug, Clone, PartialEq)]
pub struct HostBatch {
    /// The samples.
    pub samples: Vec<HostSample>,
}

fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().expect("float tensor")
}

impl HostBatch {
    /// The batch's tensors copied to host buffers (voxels channel-last with a zero border).
    pub fn from_batch(batch: &Batch) -> HostBatch {
        let [b, c, r, _, _] = batch.voxels.dims();
        let [_, n, _] = batch.points.dims();
        let vox = host(batch.voxels.clone());
        let pts = host(batch.points.clone());
        let dh = host(batch.targets.dist_human.clone());
        let dob = host(batch.targets.dist_object.clone());
        let parts: Vec<i64> = batch
            .targets
            .parts
            .clone()
            .into_data()
            .convert::<i64>()
            .try_to_vec::<i64>()
            .expect("int tensor");
        let corr = host(batch.targets.correspondence.clone());
        let orient = host(batch.targets.orientation.clone());
        let alts = host(batch.targets.orientation_alternatives.clone());
        let k = batch.targets.orientation_alternatives.dims()[1];
        let rows = host(batch.targets.orientation_rows.clone());
        let samples = (0..b)
            .map(|bi| {
                let mut voxels = Volume::zeros([r; 3], c);
                for ch in 0..c {
                    for x in 0..r {
                        for y in 0..r {
                            for z in 0..r {
                                let v = voxels.voxel([x, y, z]);
                                voxels.data[v * c + ch] =
                                    vox[(((bi * c + ch) * r + x) * r + y) * r + z];
                            }
                        }
                    }
                }
                let points =
                    (0..n).map(|i| std::array::from_fn(|a| pts[(bi * n + i) * 3 + a])).collect();
                let targets = HostTargets {
                    dist_human: dh[bi * n..(bi + 1) * n].to_vec(),
                    dist_object: dob[bi * n..(bi + 1) * n].to_vec(),
                    parts: parts[bi * n..(bi + 1) * n].iter().map(|&p| p as u32).collect(),
                    correspondence: (0..n)
                        .map(|i| std::array::from_fn(|a| corr[(bi * 3 + a) * n + i]))
                        .collect(),
                    orientation: std::array::from_fn(|j| orient[bi * 9 + j]),
                    orientation_alternatives: (0..k)
                        .map(|a| std::array::from_fn(|j| alts[(bi * k + a) * 9 + j]))
                        .collect(),
                    orientation_rows: std::array::from_fn(|j| rows[bi * 9 + j]),
                };
                HostSample { voxels, points, targets }
            })
            .collect();
        HostBatch { samples }
    }
}

/// One sample's encoder buffers: the pyramid levels (input, then each stage's output), the
/// activations kept for the backward pass and the gradient volumes.
struct SampleWork {
    levels: Vec<Volume>,
    a: Vec<Volume>,
    z: Vec<Volume>,
    dlevels: Vec<Volume>,
    da: Vec<Volume>,
}

/// Buffers reused across steps.
#[derive(Default)]
struct Workspace {
    samples: Vec<SampleWork>,
    feats: Vec<f32>,
    dfeats: Vec<f32>,
    x1: Vec<f32>,
    dx1: Vec<f32>,
    /// Per head: activations of layers 1 and 2 and the output, and their gradients.
    acts: [[Vec<f32>; 3]; 4],
    dacts: [[Vec<f32>; 3]; 4],
    w1: Vec<f32>,
    dw1: Vec<f32>,
    partial: Vec<f32>,
    /// Samples of the current batch.
    active: usize,
}

/// The training engine: parameters, their gradients, Adam's state and the workspace.
pub struct Engine {
    config: NetConfig,
    shapes: Shapes,
    params: Params,
    grads: Vec<f32>,
    adam: Adam,
    isa: Isa,
    ws: Workspace,
}

fn resize(v: &mut Vec<f32>, len: usize) {
    v.resize(len, 0.0);
}

impl Engine {
    /// An engine holding `net`'s parameters and running statistics (copied exactly), with a
    /// fresh Adam state.
    pub fn new(net: &HoiNet, config: &NetConfig) -> Engine {
        let params = params::from_net(net);
        let shapes = params::shapes(net);
        let len = params.data.len();
        Engine {
            config: config.clone(),
            shapes,
            params,
            grads: vec![0.0; len],
            adam: Adam::new(len),
            isa: Isa::detect(),
            ws: Workspace::default(),
        }
    }

    /// The parameters as a [`HoiNet`] on `device` (exact copies, running statistics included).
    pub fn to_net(&self, device: &Device) -> HoiNet {
        params::into_net(HoiNet::new(&self.config, device), &self.params)
    }

    /// The parameters, flat, tensor after tensor in burn's layouts (encoder stages, then the
    /// decoders' layers; see the `params` module).
    pub fn parameters(&self) -> &[f32] {
        &self.params.data
    }

    /// Adam's state (moments and step count).
    pub fn adam(&self) -> &Adam {
        &self.adam
    }

    /// Replaces Adam's state (a resumed run); its size must match the parameters.
    pub fn set_adam(&mut self, adam: Adam, path: &Path) -> Result<()> {
        if adam.len() != self.params.data.len() {
            return Err(NetError::Weights {
                path: path.to_path_buf(),
                msg: format!(
                    "optimizer state holds {} moments, the network has {} parameters",
                    adam.len(),
                    self.params.data.len()
                ),
            });
        }
        self.adam = adam;
        Ok(())
    }

    /// One training step: forward, backward and Adam's update with learning rate `lr`.
    /// Returns the step's loss terms (as [`crate::loss::loss`] on the same batch).
    pub fn step(
        &mut self,
        batch: &HostBatch,
        lr: f64,
        weights: &LossWeights,
        clamp: f32,
    ) -> LossValues {
        let values = self.gradients(batch, weights, clamp);
        self.adam.step(&mut self.params.data, &self.grads, lr as f32);
        values
    }

    /// Forward and backward without the update: fills the gradient buffer (burn's layouts, the
    /// order of [`params`]) and advances the BatchNorm running statistics as a step does.
    pub(crate) fn gradients(
        &mut self,
        batch: &HostBatch,
        weights: &LossWeights,
        clamp: f32,
    ) -> LossValues {
        self.grads.fill(0.0);
        let b = batch.samples.len();
        assert!(b > 0, "empty batch");
        self.prepare(batch);
        let stats = self.encode_forward(batch);
        let count: f32 =
            batch.samples.iter().map(|s| objective::orientation_count(&s.targets, weights)).sum();
        let mut values = [0f64; 4];
        self.pack_first_layers();
        for (bi, s) in batch.samples.iter().enumerate() {
            self.decode(bi, s, weights, clamp, b, count, &mut values);
        }
        self.unpack_first_layer_grads();
        self.encode_backward(&stats);
        objective::loss_values(&values)
    }

    /// The decoders' outputs of the last sample run (dist, parts, corr, orient; tests).
    #[cfg(test)]
    pub(crate) fn outputs(&self) -> [&[f32]; 4] {
        let a = &self.ws.acts;
        [&a[0][2], &a[1][2], &a[2][2], &a[3][2]]
    }

    /// Allocates per-sample buffers on the first step (and when the batch grows).
    fn prepare(&mut self, batch: &HostBatch) {
        let r = batch.samples[0].voxels.dims;
        while self.ws.samples.len() < batch.samples.len() {
            let mut levels = vec![Volume::zeros(r, 2)];
            let (mut a, mut z, mut dlevels, mut da) = (vec![], vec![], vec![], vec![]);
            let mut dims = r;
            for &(_, cout, stride) in &self.shapes.stages {
                a.push(Volume::zeros(dims, cout));
                da.push(Volume::zeros(dims, cout));
                dims = conv::out_dims(dims, stride);
                z.push(Volume::zeros(dims, cout));
                levels.push(Volume::zeros(dims, cout));
                dlevels.push(Volume::zeros(dims, cout));
            }
            self.ws.samples.push(SampleWork { levels, a, z, dlevels, da });
        }
        self.ws.active = batch.samples.len();
        for (w, s) in self.ws.samples.iter_mut().zip(&batch.samples) {
            assert_eq!(w.levels[0].dims, s.voxels.dims, "samples of one resolution");
            w.levels[0].data.copy_from_slice(&s.voxels.data);
            for d in &mut w.dlevels {
                d.data.fill(0.0);
            }
        }
    }

    /// Conv weights `[27·cin][cout]` of tensor `t` (burn layout `[co][ci][27]`).
    fn conv_matrix(&self, t: usize, cin: usize, cout: usize) -> Vec<f32> {
        let w = self.params.get(t);
        let mut m = vec![0f32; 27 * cin * cout];
        for co in 0..cout {
            for ci in 0..cin {
                for tap in 0..27 {
                    m[(tap * cin + ci) * cout + co] = w[(co * cin + ci) * 27 + tap];
                }
            }
        }
        m
    }

    /// Encoder forward over the batch; returns each stage's batch mean and variance.
    fn encode_forward(&mut self, batch: &HostBatch) -> Vec<(Vec<f64>, Vec<f64>)> {
        let b = batch.samples.len();
        let mut stats = Vec::new();
        for (s, &(cin, cout, stride)) in self.shapes.stages.clone().iter().enumerate() {
            let wa = self.conv_matrix(Params::stage(s, 0), cin, cout);
            let wb = self.conv_matrix(Params::stage(s, 2), cout, cout);
            let pa = Packed::new(27 * cin, cout, self.isa, |k, j| wa[k * cout + j]);
            let pb = Packed::new(27 * cout, cout, self.isa, |k, j| wb[k * cout + j]);
            let ba = self.params.get(Params::stage(s, 1)).to_vec();
            let bb = self.params.get(Params::stage(s, 3)).to_vec();
            for w in self.ws.samples.iter_mut().take(b) {
                conv::forward(&w.levels[s], &pa, &ba, 1, &mut w.a[s]);
                conv::forward(&w.a[s], &pb, &bb, stride, &mut w.z[s]);
            }
            let zs: Vec<&Volume> = self.ws.samples[..b].iter().map(|w| &w.z[s]).collect();
            let (mean, var) = conv::bn_stats(&zs);
            let eps = self.shapes.bn_epsilon;
            let gamma = self.params.get(Params::stage(s, 4));
            let beta = self.params.get(Params::stage(s, 5));
            let scale: Vec<f32> =
                (0..cout).map(|c| (gamma[c] as f64 / (var[c] + eps).sqrt()) as f32).collect();
            let shift: Vec<f32> =
                (0..cout).map(|c| (beta[c] as f64 - mean[c] * scale[c] as f64) as f32).collect();
            for w in self.ws.samples.iter_mut().take(b) {
                conv::bn_forward(&w.z[s], &scale, &shift, &mut w.levels[s + 1]);
            }
            let m = self.shapes.bn_momentum as f32;
            let (rm, rv) = &mut self.params.running[s];
            for c in 0..cout {
                rm[c] = rm[c] * (1.0 - m) + mean[c] as f32 * m;
                rv[c] = rv[c] * (1.0 - m) + var[c] as f32 * m;
            }
            stats.push((mean, var));
        }
        stats
    }

    /// Encoder backward over the batch from the levels' gradients.
    fn encode_backward(&mut self, stats: &[(Vec<f64>, Vec<f64>)]) {
        let eps = self.shapes.bn_epsilon;
        let nb = self.ws.active;
        for s in (0..self.shapes.stages.len()).rev() {
            let (cin, cout, stride) = self.shapes.stages[s];
            let (mean, var) = &stats[s];
            let gamma = self.params.get(Params::stage(s, 4)).to_vec();
            let mut dgamma = vec![0f32; cout];
            let mut dbeta = vec![0f32; cout];
            {
                let (zs, mut dys): (Vec<&Volume>, Vec<&mut Volume>) =
                    self.ws.samples[..nb].iter_mut().map(|w| (&w.z[s], &mut w.dlevels[s])).unzip();
                conv::bn_backward(&zs, mean, var, &gamma, eps, &mut dys, &mut dgamma, &mut dbeta);
            }
            let wa = self.conv_matrix(Params::stage(s, 0), cin, cout);
            let wb = self.conv_matrix(Params::stage(s, 2), cout, cout);
            let mut dwa = vec![0f32; wa.len()];
            let mut dwb = vec![0f32; wb.len()];
            let mut dba = vec![0f32; cout];
            let mut dbb = vec![0f32; cout];
            let Workspace { samples, partial, .. } = &mut self.ws;
            for w in samples[..nb].iter_mut() {
                w.da[s].data.fill(0.0);
                let da = Some(&mut w.da[s]);
                conv::backward(
                    &w.a[s],
                    &w.dlevels[s],
                    &wb,
                    stride,
                    &mut dwb,
                    &mut dbb,
                    da,
                    partial,
                );
                conv::relu_mask(&w.a[s], &mut w.da[s]);
                let dx = if s > 0 { Some(&mut w.dlevels[s - 1]) } else { None };
                conv::backward(&w.levels[s], &w.da[s], &wa, 1, &mut dwa, &mut dba, dx, partial);
            }
            let add = |grads: &mut [f32], t: usize, v: &[f32]| {
                let (o, l) = self.params.spans[t];
                for (a, b) in grads[o..o + l].iter_mut().zip(v) {
                    *a += b;
                }
            };
            add(&mut self.grads, Params::stage(s, 4), &dgamma);
            add(&mut self.grads, Params::stage(s, 5), &dbeta);
            add(&mut self.grads, Params::stage(s, 1), &dba);
            add(&mut self.grads, Params::stage(s, 3), &dbb);
            for (t, dm, ci) in [(Params::stage(s, 0), &dwa, cin), (Params::stage(s, 2), &dwb, cout)]
            {
                let (o, _) = self.params.spans[t];
                let g = &mut self.grads[o..];
                for co in 0..cout {
                    for c in 0..ci {
                        for tap in 0..27 {
                            g[(co * ci + c) * 27 + tap] += dm[(tap * ci + c) * cout + co];
                        }
                    }
                }
            }
        }
    }

    /// Decoder forward, loss, decoder backward and the features' backward for sample `bi`.
    #[allow(clippy::too_many_arguments)]
    fn decode(
        &mut self,
        bi: usize,
        sample: &HostSample,
        weights: &LossWeights,
        clamp: f32,
        batch: usize,
        orient_count: f32,
        values: &mut [f64; 4],
    ) {
        let threads = rayon::current_num_threads();
        let Engine { shapes, params, grads, ws, .. } = self;
        let ns = shapes.stages.len();
        let Workspace { samples, feats, dfeats, x1, dx1, acts, dacts, w1, dw1, .. } = ws;
        let SampleWork { levels, dlevels, .. } = &mut samples[bi];
        let levels: Vec<&Volume> = levels.iter().collect();
        let channels: Vec<usize> = levels.iter().map(|l| l.channels).collect();
        let cols = decoder::columns(&channels);
        let f = cols[levels.len()];
        let widths: Vec<usize> = shapes.decoders.iter().map(|d| d[0].cout).collect();
        let width: usize = widths.iter().sum();
        let pts = &sample.points;
        let n = pts.len();
        let offsets = displacement_offsets(shapes.displacement);
        // Forward: features, the first layers of all heads, the other layers.
        resize(feats, n * f);
        decoder::sample(&levels, &cols, &offsets, pts, feats);
        resize(x1, n * width);
        let fm = Mat::rm(feats, 0, n, f, f);
        matmul(x1, 0, width, false, fm, Mat::rm(w1, 0, f, width, width), threads);
        let b1: Vec<f32> =
            (0..4).flat_map(|h| params.get(Params::layer(ns, h, 0) + 1).to_vec()).collect();
        decoder::bias_relu(x1, width, n, &b1, true);
        let hcol: Vec<usize> = (0..4).map(|h| widths[..h].iter().sum()).collect();
        for h in 0..4 {
            for l in 1..4 {
                let shape = shapes.decoders[h][l];
                let t = Params::layer(ns, h, l);
                let (done, rest) = acts[h].split_at_mut(l - 1);
                let (a, off, ld): (&[f32], usize, usize) =
                    if l == 1 { (x1, hcol[h], width) } else { (&done[l - 2], 0, shape.cin) };
                let z = &mut rest[0];
                resize(z, n * shape.cout);
                decoder::layer_forward(shape, params.get(t), a, off, ld, n, z, threads);
                decoder::bias_relu(z, shape.cout, n, params.get(t + 1), l < 3);
            }
        }
        // Loss and its gradient with respect to the outputs.
        for (dh, dec) in dacts.iter_mut().zip(&shapes.decoders) {
            for (d, shape) in dh.iter_mut().zip(&dec[1..]) {
                resize(d, n * shape.cout);
            }
        }
        {
            let out = HeadOutputs {
                dist: &acts[0][2],
                parts: &acts[1][2],
                corr: &acts[2][2],
                orient: &acts[3][2],
            };
            let [d0, d1, d2, d3] = dacts;
            let mut g = HeadGrads {
                dist: &mut d0[2],
                parts: &mut d1[2],
                corr: &mut d2[2],
                orient: &mut d3[2],
            };
            objective::sample_loss(
                &out,
                &sample.targets,
                weights,
                clamp,
                batch,
                orient_count,
                shapes.num_parts,
                values,
                &mut g,
            );
        }
        // Backward through the heads into the first layers' outputs.
        resize(dx1, n * width);
        for h in 0..4 {
            for l in (1..4).rev() {
                let shape = shapes.decoders[h][l];
                let t = Params::layer(ns, h, l);
                let (wo, wl) = params.spans[t];
                let (bo, bl) = params.spans[t + 1];
                let (lo, hi) = grads.split_at_mut(bo);
                let (dw, db) = (&mut lo[wo..wo + wl], &mut hi[..bl]);
                let (dlo, dhi) = dacts[h].split_at_mut(l - 1);
                let dz = &mut dhi[0];
                if l < 3 {
                    decoder::mask_relu(
                        dz,
                        shape.cout,
                        &acts[h][l - 1],
                        0,
                        shape.cout,
                        n,
                        shape.cout,
                    );
                }
                let (a, off, ld): (&[f32], usize, usize) =
                    if l == 1 { (x1, hcol[h], width) } else { (&acts[h][l - 2], 0, shape.cin) };
                let da: (&mut [f32], usize, usize) =
                    if l == 1 { (dx1, hcol[h], width) } else { (&mut dlo[l - 2], 0, shape.cin) };
                decoder::layer_backward(
                    shape,
                    params.get(t),
                    a,
                    off,
                    ld,
                    n,
                    dz,
                    dw,
                    db,
                    Some(da),
                    threads,
                );
            }
        }
        decoder::mask_relu(dx1, width, x1, 0, width, n, width);
        // The first layers: weight and bias gradients, and the features' gradient.
        let dx1m = Mat::rm(dx1, 0, n, width, width);
        matmul(dw1, 0, width, true, fm.t(), dx1m, threads);
        let mut db1 = vec![0f32; width];
        decoder::col_sums(dx1, width, n, &mut db1);
        for h in 0..4 {
            let (bo, bl) = params.spans[Params::layer(ns, h, 0) + 1];
            for (a, v) in grads[bo..bo + bl].iter_mut().zip(&db1[hcol[h]..]) {
                *a += v;
            }
        }
        let c1 = cols[1];
        resize(dfeats, n * (f - c1));
        let w1t = Mat::rm(w1, c1 * width, f - c1, width, width).t();
        matmul(dfeats, 0, f - c1, false, dx1m, w1t, threads);
        let mut dl: Vec<&mut Volume> = dlevels.iter_mut().collect();
        decoder::scatter(&levels, &cols, &offsets, pts, dfeats, &mut dl);
    }

    /// Packs the first layers of all heads into `w1` (`[F][width]`, engine feature order) and
    /// zeroes their gradient `dw1`.
    fn pack_first_layers(&mut self) {
        let ns = self.shapes.stages.len();
        let mut channels = vec![2];
        channels.extend(self.shapes.stages.iter().map(|s| s.1));
        let cols = decoder::columns(&channels);
        let f = cols[channels.len()];
        let widths: Vec<usize> = self.shapes.decoders.iter().map(|d| d[0].cout).collect();
        let width: usize = widths.iter().sum();
        let orig: Vec<usize> =
            (0..f).map(|kk| decoder::network_column(&cols, &channels, kk)).collect();
        resize(&mut self.ws.w1, f * width);
        let mut j = 0;
        for (h, &wh) in widths.iter().enumerate() {
            let w = self.params.get(Params::layer(ns, h, 0));
            for jj in 0..wh {
                for kk in 0..f {
                    self.ws.w1[kk * width + j + jj] = w[jj * f + orig[kk]];
                }
            }
            j += wh;
        }
        resize(&mut self.ws.dw1, f * width);
        self.ws.dw1.fill(0.0);
    }

    /// Adds the first layers' gradient (engine order) to the heads' weight gradients.
    fn unpack_first_layer_grads(&mut self) {
        let ns = self.shapes.stages.len();
        let mut channels = vec![2];
        channels.extend(self.shapes.stages.iter().map(|s| s.1));
        let cols = decoder::columns(&channels);
        let f = cols[channels.len()];
        let widths: Vec<usize> = self.shapes.decoders.iter().map(|d| d[0].cout).collect();
        let width: usize = widths.iter().sum();
        let mut j = 0;
        for (h, &wh) in widths.iter().enumerate() {
            let (o, _) = self.params.spans[Params::layer(ns, h, 0)];
            for kk in 0..f {
                let col = decoder::network_column(&cols, &channels, kk);
                for jj in 0..wh {
                    self.grads[o + jj * f + col] += self.ws.dw1[kk * width + j + jj];
                }
            }
            j += wh;
        }
    }
}
