//! The point side of the network: multi-scale trilinear features (forward: weighted corner sums;
//! backward: scatter-adds into the levels' gradients, no gathers), and the four 1×1-convolution
//! decoders as matrix products, forward and backward.
//!
//! Point features are ordered (level, displacement, channel) here, not the network's
//! (level, channel · 7 + displacement): the first layers' rows are permuted to match (as the
//! host inference path does), so every corner adds one contiguous channel vector.

use rayon::prelude::*;

use super::mm::{Mat, matmul};
use super::params::LayerShape;
use crate::grid::Volume;

/// Points per parallel sampling task.
const TASK: usize = 64;

/// Feature columns: level `l` occupies `cols[l]..cols[l + 1]` (7 displacements × channels).
pub(crate) fn columns(channels: &[usize]) -> Vec<usize> {
    let mut cols = vec![0];
    for c in channels {
        cols.push(cols[cols.len() - 1] + 7 * c);
    }
    cols
}

/// Network feature index of engine feature row `kk` (see the module docs).
pub(crate) fn network_column(cols: &[usize], channels: &[usize], kk: usize) -> usize {
    let l = cols.iter().rposition(|&c| c <= kk).expect("column 0");
    let r = kk - cols[l];
    cols[l] + (r % channels[l]) * 7 + r / channels[l]
}

/// Samples every level at every point and displacement: `feats[i][cols[l] + d·C + c]`.
pub(crate) fn sample(
    levels: &[&Volume],
    cols: &[usize],
    offsets: &[[f32; 3]; 7],
    pts: &[[f32; 3]],
    feats: &mut [f32],
) {
    let f = cols[levels.len()];
    let corner_offsets: Vec<[usize; 8]> = levels.iter().map(|l| l.corner_offsets()).collect();
    feats[..pts.len() * f].par_chunks_mut(TASK * f).zip(pts.par_chunks(TASK)).for_each(
        |(rows, ps)| {
            rows.fill(0.0);
            for (p, row) in ps.iter().zip(rows.chunks_exact_mut(f)) {
                for (d, o) in offsets.iter().enumerate() {
                    let q = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
                    for (l, level) in levels.iter().enumerate() {
                        let cs = level.corners(q);
                        let c = level.channels;
                        let start = cols[l] + d * c;
                        level.accumulate::<false>(
                            &cs,
                            &corner_offsets[l],
                            &mut row[start..start + c],
                        );
                    }
                }
            }
        },
    );
}

/// The transpose of [`sample`] for levels `1..`: adds `w · dfeats[i][cols[l] − cols[1] + d·C + c]`
/// to every corner of every sample in `grads[l − 1]` (one task per level: no two tasks write the
/// same volume, and each volume is summed in point order).
pub(crate) fn scatter(
    levels: &[&Volume],
    cols: &[usize],
    offsets: &[[f32; 3]; 7],
    pts: &[[f32; 3]],
    dfeats: &[f32],
    grads: &mut [&mut Volume],
) {
    let ld = cols[levels.len()] - cols[1];
    grads.par_iter_mut().enumerate().for_each(|(g, grad)| {
        let l = g + 1;
        let level = levels[l];
        let c = level.channels;
        let co = level.corner_offsets();
        for (i, p) in pts.iter().enumerate() {
            for (d, o) in offsets.iter().enumerate() {
                let q = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
                let cs = level.corners(q);
                let start = i * ld + cols[l] - cols[1] + d * c;
                let src = &dfeats[start..start + c];
                for (off, w) in co.iter().zip(cs.w) {
                    if w == 0.0 {
                        continue;
                    }
                    let v = (cs.base + off) * c;
                    for (a, s) in grad.data[v..v + c].iter_mut().zip(src) {
                        *a += w * s;
                    }
                }
            }
        }
    });
}

/// Adds `bias` to every row of `x` (`[n][ld]`, columns `0..bias.len()`) and applies ReLU when
/// asked.
pub(crate) fn bias_relu(x: &mut [f32], ld: usize, n: usize, bias: &[f32], relu: bool) {
    x[..n * ld].par_chunks_mut(TASK * ld).for_each(|rows| {
        for row in rows.chunks_exact_mut(ld) {
            for (v, b) in row.iter_mut().zip(bias) {
                *v += b;
                if relu {
                    *v = v.max(0.0);
                }
            }
        }
    });
}

/// One 1×1 layer after the first: `z[n][cout] = a[n][cin] · Wᵀ` per group (no bias here).
/// `a` starts at `a_off` with row stride `a_ld`; `w` in burn's layout `[cout][cin / groups]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_forward(
    shape: LayerShape,
    w: &[f32],
    a: &[f32],
    a_off: usize,
    a_ld: usize,
    n: usize,
    z: &mut [f32],
    threads: usize,
) {
    let LayerShape { cin, cout, groups } = shape;
    let (gin, gout) = (cin / groups, cout / groups);
    for g in 0..groups {
        let am = Mat::rm(a, a_off + g * gin, n, gin, a_ld);
        let wt = Mat { data: w, off: g * gout * gin, rows: gin, cols: gout, rs: 1, cs: gin };
        matmul(z, g * gout, cout, false, am, wt, threads);
    }
}

/// Backward of [`layer_forward`] given `dz` (`[n][cout]`): adds `∂/∂W` to `dw` and the column
/// sums to `db`; writes `∂/∂a` to `da = (buffer, offset, row stride)` when given.
#[allow(clippy::too_many_arguments)]
pub(crate) fn layer_backward(
    shape: LayerShape,
    w: &[f32],
    a: &[f32],
    a_off: usize,
    a_ld: usize,
    n: usize,
    dz: &[f32],
    dw: &mut [f32],
    db: &mut [f32],
    da: Option<(&mut [f32], usize, usize)>,
    threads: usize,
) {
    let LayerShape { cin, cout, groups } = shape;
    let (gin, gout) = (cin / groups, cout / groups);
    for g in 0..groups {
        let dzt = Mat::rm(dz, g * gout, n, gout, cout).t();
        let am = Mat::rm(a, a_off + g * gin, n, gin, a_ld);
        matmul(dw, g * gout * gin, gin, true, dzt, am, threads);
    }
    col_sums(dz, cout, n, db);
    if let Some((da, off, ld)) = da {
        for g in 0..groups {
            let dzm = Mat::rm(dz, g * gout, n, gout, cout);
            let wm = Mat::rm(w, g * gout * gin, gout, gin, gin);
            matmul(da, off + g * gin, ld, false, dzm, wm, threads);
        }
    }
}

/// Adds the column sums of `x` (`[n][ld]`, the first `out.len()` columns) to `out`, summed in a
/// fixed order (blocks of rows, then the blocks in order).
pub(crate) fn col_sums(x: &[f32], ld: usize, n: usize, out: &mut [f32]) {
    let w = out.len();
    let parts: Vec<Vec<f32>> = x[..n * ld]
        .par_chunks(1024 * ld)
        .map(|rows| {
            let mut s = vec![0f32; w];
            for r in rows.chunks_exact(ld) {
                for (a, v) in s.iter_mut().zip(r) {
                    *a += v;
                }
            }
            s
        })
        .collect();
    for p in parts {
        for (o, v) in out.iter_mut().zip(p) {
            *o += v;
        }
    }
}

/// `g[i] = 0` wherever the activation `a[i] <= 0` (ReLU), on `[n][w]` blocks of both (row
/// strides `g_ld`, `a_ld`; `a` from `a_off`).
pub(crate) fn mask_relu(
    g: &mut [f32],
    g_ld: usize,
    a: &[f32],
    a_off: usize,
    a_ld: usize,
    n: usize,
    w: usize,
) {
    for i in 0..n {
        let ar = &a[a_off + i * a_ld..a_off + i * a_ld + w];
        for (gv, av) in g[i * g_ld..i * g_ld + w].iter_mut().zip(ar) {
            if *av <= 0.0 {
                *gv = 0.0;
            }
        }
    }
}
