//! The encoder's layers on channel-last padded volumes ([`Volume`]): the 3×3×3 convolution
//! (padding 1) forward with the crate's segment kernels, its weight and input gradients as
//! matrix products over per-slab im2col buffers, and training-mode BatchNorm.
//!
//! Weights are used as a `[27·cin] × cout` matrix, row `tap·cin + ci` (tap `kd·9 + kh·3 + kw`).
//! Gradient volumes carry junk in their border voxels (contributions of padding taps and of
//! trilinear corners on the border); only the interior is ever read.

use std::cell::RefCell;

use rayon::prelude::*;

use super::mm::{Mat, matmul};
use crate::grid::Volume;
use crate::model::{Epilogue, Packed, gemm};

/// Output grid size of a 3×3×3 convolution with padding 1 and `stride`.
pub(crate) fn out_dims(dims: [usize; 3], stride: usize) -> [usize; 3] {
    dims.map(|d| (d - 1) / stride + 1)
}

/// `y = relu(conv(x) + bias)` on the interior of `y` (its border is left as it is: zero).
pub(crate) fn forward(x: &Volume, w: &Packed, bias: &[f32], stride: usize, y: &mut Volume) {
    let (s, cin, cout) = (stride, x.channels, y.channels);
    let out = out_dims(x.dims, s);
    assert_eq!(out, y.dims, "conv output volume has the wrong size");
    let [_, xp1, xp2] = x.padded_dims();
    let [_, yp1, yp2] = y.padded_dims();
    let ep = Epilogue { bias: Some(bias), relu: true, ..Epilogue::default() };
    let rows = y.padded_len();
    y.data[..rows].par_chunks_mut(yp2 * cout).enumerate().for_each(|(r, row)| {
        let (pd, ph) = (r / yp1, r % yp1);
        if pd == 0 || pd > out[0] || ph == 0 || ph > out[1] {
            return;
        }
        let (od, oh) = (pd - 1, ph - 1);
        let mut segs = [(0usize, cin); 27];
        for (t, seg) in segs.iter_mut().enumerate() {
            let (kd, kh, kw) = (t / 9, t / 3 % 3, t % 3);
            seg.0 = (((od * s + kd) * xp1 + oh * s + kh) * xp2 + kw) * cin;
        }
        gemm(&x.data, s * cin, &segs, out[2], w, &mut row[cout..], cout, ep);
    });
}

thread_local! {
    /// Per-thread im2col / output-gradient buffers of [`backward`] (grown once, then reused).
    static SCRATCH: RefCell<(Vec<f32>, Vec<f32>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Copies output slab `od`'s gradient rows (interior of `dy`) into `dz` (`[H·W][cout]`).
fn slab_grad(dy: &Volume, od: usize, dz: &mut Vec<f32>) {
    let [_, h, w] = dy.dims;
    let c = dy.channels;
    dz.clear();
    for oh in 0..h {
        let v = dy.voxel([od, oh, 0]);
        dz.extend_from_slice(&dy.data[v * c..(v + w) * c]);
    }
}

/// The im2col rows of output slab `od`: `cols[(oh·W + ow)][tap·cin + ci]`.
fn im2col(x: &Volume, od: usize, stride: usize, out: [usize; 3], cols: &mut Vec<f32>) {
    let cin = x.channels;
    let [_, xp1, xp2] = x.padded_dims();
    let s = stride;
    cols.clear();
    for oh in 0..out[1] {
        for ow in 0..out[2] {
            for t in 0..27 {
                let (kd, kh, kw) = (t / 9, t / 3 % 3, t % 3);
                let v = ((od * s + kd) * xp1 + oh * s + kh) * xp2 + ow * s + kw;
                cols.extend_from_slice(&x.data[v * cin..(v + 1) * cin]);
            }
        }
    }
}

/// Gradients of `conv(x)` given `dy`, the gradient of its pre-activation output (interior):
/// adds `∂/∂W` (`[27·cin][cout]`) to `dw` and `∂/∂bias` to `db`, and when `dx` is given adds
/// the input gradient to it. `wm` is the weight matrix `[27·cin][cout]`; `partial` is reused
/// scratch. Sums run in a fixed order: the result does not depend on the thread count.
#[allow(clippy::too_many_arguments)]
pub(crate) fn backward(
    x: &Volume,
    dy: &Volume,
    wm: &[f32],
    stride: usize,
    dw: &mut [f32],
    db: &mut [f32],
    dx: Option<&mut Volume>,
    partial: &mut Vec<f32>,
) {
    let (cin, cout) = (x.channels, dy.channels);
    let k = 27 * cin;
    let out = dy.dims;
    assert_eq!(out, out_dims(x.dims, stride), "conv gradient volume has the wrong size");
    let rows = out[1] * out[2];
    // Weight and bias gradients: one partial per output slab, summed in slab order.
    let per = (k + 1) * cout;
    partial.resize(out[0] * per, 0.0);
    partial.par_chunks_mut(per).enumerate().for_each(|(od, part)| {
        SCRATCH.with(|s| {
            let (cols, dz) = &mut *s.borrow_mut();
            im2col(x, od, stride, out, cols);
            slab_grad(dy, od, dz);
            let a = Mat::rm(cols, 0, rows, k, k).t();
            matmul(part, 0, cout, false, a, Mat::rm(dz, 0, rows, cout, cout), 1);
            let bias = &mut part[k * cout..];
            bias.fill(0.0);
            for r in dz.chunks_exact(cout) {
                for (b, v) in bias.iter_mut().zip(r) {
                    *b += v;
                }
            }
        })
    });
    for part in partial.chunks_exact(per) {
        for (a, b) in dw.iter_mut().zip(&part[..k * cout]) {
            *a += b;
        }
        for (a, b) in db.iter_mut().zip(&part[k * cout..]) {
            *a += b;
        }
    }
    let Some(dx) = dx else { return };
    assert_eq!((dx.dims, dx.channels), (x.dims, cin), "input gradient volume has the wrong size");
    // Input gradient: per slab dcols = dz · Wᵀ, scattered back (col2im). Slab `od` writes padded
    // input slices `od·s .. od·s + 3`; slabs `step` apart touch disjoint slices, so each phase
    // runs its slabs in parallel on disjoint chunks.
    let s = stride;
    let [_, xp1, xp2] = x.padded_dims();
    let slice = xp1 * xp2 * cin;
    let (step, phases) = if s == 1 { (3, 3) } else { (2, 2) };
    let len = dx.padded_len();
    for p in 0..phases.min(out[0]) {
        let data = &mut dx.data[p * s * slice..len];
        data.par_chunks_mut(step * s * slice).enumerate().for_each(|(c, chunk)| {
            let od = p + c * step;
            if od >= out[0] {
                return;
            }
            SCRATCH.with(|sc| {
                let (dcols, dz) = &mut *sc.borrow_mut();
                slab_grad(dy, od, dz);
                dcols.resize(rows * k, 0.0);
                let wt = Mat::rm(wm, 0, k, cout, cout).t();
                matmul(dcols, 0, k, false, Mat::rm(dz, 0, rows, cout, cout), wt, 1);
                for oh in 0..out[1] {
                    for ow in 0..out[2] {
                        let src = &dcols[(oh * out[2] + ow) * k..(oh * out[2] + ow + 1) * k];
                        for t in 0..27 {
                            let (kd, kh, kw) = (t / 9, t / 3 % 3, t % 3);
                            let v = (kd * xp1 + oh * s + kh) * xp2 + ow * s + kw;
                            let dst = &mut chunk[v * cin..(v + 1) * cin];
                            for (d, g) in dst.iter_mut().zip(&src[t * cin..(t + 1) * cin]) {
                                *d += g;
                            }
                        }
                    }
                }
            })
        });
    }
}

/// Visits the interior voxels of `v` slab by slab in parallel: `f(slab, voxel index)` returns a
/// per-slab value; the values come back in slab order.
fn per_slab<T: Send>(v: &Volume, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    (0..v.dims[0]).into_par_iter().map(f).collect()
}

/// Interior voxel indices of slab `x` of `v`.
fn slab_voxels(v: &Volume, x: usize) -> impl Iterator<Item = usize> + '_ {
    let [_, h, w] = v.dims;
    (0..h).flat_map(move |y| {
        let base = v.voxel([x, y, 0]);
        base..base + w
    })
}

/// Batch statistics of BatchNorm over the interiors of `zs` (all samples): per channel the mean
/// and the biased variance (as burn's `batch_norm_train`), accumulated in f64.
pub(crate) fn bn_stats(zs: &[&Volume]) -> (Vec<f64>, Vec<f64>) {
    let c = zs[0].channels;
    let count: usize = zs.iter().map(|z| z.dims.iter().product::<usize>()).sum();
    let sums = |centre: Option<&[f64]>| -> Vec<f64> {
        let mut total = vec![0f64; c];
        for z in zs {
            for part in per_slab(z, |x| {
                let mut acc = vec![0f64; c];
                for v in slab_voxels(z, x) {
                    for (ch, a) in acc.iter_mut().enumerate() {
                        let val = z.data[v * c + ch] as f64;
                        *a += match centre {
                            None => val,
                            Some(m) => (val - m[ch]) * (val - m[ch]),
                        };
                    }
                }
                acc
            }) {
                for (t, a) in total.iter_mut().zip(part) {
                    *t += a;
                }
            }
        }
        total.iter().map(|t| t / count as f64).collect()
    };
    let mean = sums(None);
    let var = sums(Some(&mean));
    (mean, var)
}

/// `y = γ (z − mean) / sqrt(var + ε) + β` on the interior (border of `y` left zero).
pub(crate) fn bn_forward(z: &Volume, scale: &[f32], shift: &[f32], y: &mut Volume) {
    let c = z.channels;
    let [_, h, w] = z.dims;
    let [_, p1, p2] = z.padded_dims();
    let slab = p1 * p2 * c;
    y.data[slab..(z.dims[0] + 1) * slab].par_chunks_mut(slab).enumerate().for_each(|(x, dst)| {
        for yy in 0..h {
            let base = z.voxel([x, yy, 0]);
            let local = base - (x + 1) * p1 * p2;
            for v in 0..w {
                for ch in 0..c {
                    dst[(local + v) * c + ch] = z.data[(base + v) * c + ch] * scale[ch] + shift[ch];
                }
            }
        }
    });
}

/// BatchNorm's backward over a batch: given `z` (inputs), the statistics and `dy` (gradient of
/// the output, interior), adds `∂/∂γ`, `∂/∂β` to `dgamma`, `dbeta` and overwrites the interior
/// of each `dy` with the gradient of the BatchNorm input times the ReLU mask `z > 0` (the
/// gradient of the pre-activation convolution output).
#[allow(clippy::too_many_arguments)]
pub(crate) fn bn_backward(
    zs: &[&Volume],
    mean: &[f64],
    var: &[f64],
    gamma: &[f32],
    eps: f64,
    dys: &mut [&mut Volume],
    dgamma: &mut [f32],
    dbeta: &mut [f32],
) {
    let c = zs[0].channels;
    let count: usize = zs.iter().map(|z| z.dims.iter().product::<usize>()).sum();
    let inv: Vec<f64> = var.iter().map(|v| 1.0 / (v + eps).sqrt()).collect();
    let (mut sum_dy, mut sum_dyx) = (vec![0f64; c], vec![0f64; c]);
    for (z, dy) in zs.iter().zip(dys.iter()) {
        for (a, b) in per_slab(z, |x| {
            let (mut a, mut b) = (vec![0f64; c], vec![0f64; c]);
            for v in slab_voxels(z, x) {
                for ch in 0..c {
                    let g = dy.data[v * c + ch] as f64;
                    let xhat = (z.data[v * c + ch] as f64 - mean[ch]) * inv[ch];
                    a[ch] += g;
                    b[ch] += g * xhat;
                }
            }
            (a, b)
        }) {
            for ch in 0..c {
                sum_dy[ch] += a[ch];
                sum_dyx[ch] += b[ch];
            }
        }
    }
    for ch in 0..c {
        dbeta[ch] += sum_dy[ch] as f32;
        dgamma[ch] += sum_dyx[ch] as f32;
    }
    let m = count as f64;
    let (mdy, mdyx): (Vec<f64>, Vec<f64>) =
        (sum_dy.iter().map(|s| s / m).collect(), sum_dyx.iter().map(|s| s / m).collect());
    for (z, dy) in zs.iter().zip(dys.iter_mut()) {
        let [_, p1, p2] = z.padded_dims();
        let slab = p1 * p2 * c;
        let [_, h, w] = z.dims;
        let d0 = z.dims[0];
        dy.data[slab..(d0 + 1) * slab].par_chunks_mut(slab).enumerate().for_each(|(x, dst)| {
            for yy in 0..h {
                let base = z.voxel([x, yy, 0]);
                let local = base - (x + 1) * p1 * p2;
                for v in 0..w {
                    for ch in 0..c {
                        let zv = z.data[(base + v) * c + ch];
                        let i = (local + v) * c + ch;
                        if zv > 0.0 {
                            let xhat = (zv as f64 - mean[ch]) * inv[ch];
                            let g = dst[i] as f64;
                            dst[i] = (gamma[ch] as f64 * inv[ch] * (g - mdy[ch] - xhat * mdyx[ch]))
                                as f32;
                        } else {
                            dst[i] = 0.0;
                        }
                    }
                }
            }
        });
    }
}

/// Zeroes the interior gradient where the forward activation `a` is not positive (ReLU).
pub(crate) fn relu_mask(a: &Volume, g: &mut Volume) {
    let n = a.padded_len();
    g.data[..n].par_chunks_mut(4096).zip(a.data[..n].par_chunks(4096)).for_each(|(g, a)| {
        for (g, a) in g.iter_mut().zip(a) {
            if *a <= 0.0 {
                *g = 0.0;
            }
        }
    });
}
