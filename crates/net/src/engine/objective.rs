//! The training loss on host buffers: the value of [`crate::loss::loss`] and its gradient with
//! respect to the decoders' outputs (the softmax-weighted correspondence included).

use crate::loss::{LossValues, LossWeights};

/// One sample's targets, point-major.
#[derive(Debug, Clone, PartialEq)]
pub struct HostTargets {
    /// Distance to the human surface per point, metres.
    pub dist_human: Vec<f32>,
    /// Distance to the object surface per point, metres.
    pub dist_object: Vec<f32>,
    /// Body part label per point.
    pub parts: Vec<u32>,
    /// Canonical body correspondence per point, metres.
    pub correspondence: Vec<[f32; 3]>,
    /// Object axes (rows, row-major 3×3), shared by all points.
    pub orientation: [f32; 9],
    /// Every symmetry-equivalent axes target (the loss takes the nearest); at least one.
    pub orientation_alternatives: Vec<[f32; 9]>,
    /// 1 for the supervised entries of the axes (rows a continuous symmetry leaves defined), else 0.
    pub orientation_rows: [f32; 9],
}

/// The decoders' outputs of one sample, point-major: `dist [n][2]` (human, object), `parts
/// [n][P]` logits, `corr [n][3P]` per-part correspondences (part-major), `orient [n][9]`.
pub(crate) struct HeadOutputs<'a> {
    pub(crate) dist: &'a [f32],
    pub(crate) parts: &'a [f32],
    pub(crate) corr: &'a [f32],
    pub(crate) orient: &'a [f32],
}

/// Gradients with respect to [`HeadOutputs`] (same layouts).
pub(crate) struct HeadGrads<'a> {
    pub(crate) dist: &'a mut [f32],
    pub(crate) parts: &'a mut [f32],
    pub(crate) corr: &'a mut [f32],
    pub(crate) orient: &'a mut [f32],
}

/// Entries supervised by the orientation term in a sample: points with `dist_object < mask`
/// times the defined entries of the axes (the normaliser of `loss::orientation_loss`).
pub(crate) fn orientation_count(t: &HostTargets, w: &LossWeights) -> f32 {
    let points = t.dist_object.iter().filter(|&&d| d < w.orientation_mask).count() as f32;
    points * t.orientation_rows.iter().sum::<f32>()
}

/// Adds one sample's weighted loss terms to `values` (f64: distance, parts, correspondence,
/// orientation) and writes the gradients. `batch` is the batch size (the terms are means over
/// samples); `orient_count` is [`orientation_count`] summed over the whole batch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample_loss(
    out: &HeadOutputs,
    t: &HostTargets,
    w: &LossWeights,
    clamp: f32,
    batch: usize,
    orient_count: f32,
    num_parts: usize,
    values: &mut [f64; 4],
    g: &mut HeadGrads,
) {
    let n = t.dist_human.len();
    let p = num_parts;
    let bf = batch as f32;
    // Distances (clamped L1).
    let wd = w.distance / bf;
    let mut dsum = 0f64;
    for i in 0..n {
        for (k, target) in [t.dist_human[i], t.dist_object[i]].into_iter().enumerate() {
            let pred = out.dist[i * 2 + k];
            let (v, grad) = if target < clamp {
                let e = pred - target;
                (
                    e.abs(),
                    if e > 0.0 {
                        1.0
                    } else if e < 0.0 {
                        -1.0
                    } else {
                        0.0
                    },
                )
            } else {
                let e = clamp - pred;
                if e > 0.0 { (e, -1.0) } else { (0.0, 0.0) }
            };
            dsum += v as f64;
            g.dist[i * 2 + k] = grad * wd;
        }
    }
    values[0] += dsum * wd as f64;
    // Parts (cross-entropy) and correspondence (squared error of the softmax-weighted mean).
    let wp = w.parts / bf;
    let wc = w.correspondence / bf;
    let (mut ce, mut cs) = (0f64, 0f64);
    let mut prob = vec![0f32; p];
    for i in 0..n {
        let logits = &out.parts[i * p..(i + 1) * p];
        let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0f32;
        for (q, l) in prob.iter_mut().zip(logits) {
            *q = (l - max).exp();
            sum += *q;
        }
        for q in prob.iter_mut() {
            *q /= sum;
        }
        let label = t.parts[i] as usize;
        ce -= ((logits[label] - max) - sum.ln()) as f64;
        let cp = &out.corr[i * 3 * p..(i + 1) * 3 * p];
        let mut c = [0f32; 3];
        for (k, q) in prob.iter().enumerate() {
            for a in 0..3 {
                c[a] += cp[k * 3 + a] * q;
            }
        }
        let mut dc = [0f32; 3];
        for a in 0..3 {
            let e = c[a] - t.correspondence[i][a];
            cs += (e * e) as f64;
            dc[a] = 2.0 * e * wc;
        }
        // d/dprob_k = cp_k · dc; through the softmax: prob_k (d_k − Σ prob_j d_j).
        let gp = &mut g.parts[i * p..(i + 1) * p];
        let gc = &mut g.corr[i * 3 * p..(i + 1) * 3 * p];
        let mut dot = 0f32;
        for (k, q) in prob.iter().enumerate() {
            let dk = cp[k * 3] * dc[0] + cp[k * 3 + 1] * dc[1] + cp[k * 3 + 2] * dc[2];
            gp[k] = dk;
            dot += q * dk;
            for a in 0..3 {
                gc[k * 3 + a] = q * dc[a];
            }
        }
        for (k, q) in prob.iter().enumerate() {
            let onehot = if k == label { 1.0 } else { 0.0 };
            gp[k] = q * (gp[k] - dot) + (q - onehot) * wp;
        }
    }
    values[1] += ce * wp as f64;
    values[2] += cs * wc as f64;
    // Orientation: per sample the nearest symmetry-equivalent target over the supervised
    // entries (masked points, defined rows), normalised by the batch's supervised entries.
    let wo = w.orientation / (orient_count + 1e-6);
    let rows = &t.orientation_rows;
    let masked = |i: usize| t.dist_object[i] < w.orientation_mask;
    let mut best = (f64::INFINITY, 0usize);
    for (k, alt) in t.orientation_alternatives.iter().enumerate() {
        let mut e2 = 0f64;
        for i in (0..n).filter(|&i| masked(i)) {
            let o = &out.orient[i * 9..(i + 1) * 9];
            for a in 0..9 {
                let e = (o[a] - alt[a]) * rows[a];
                e2 += (e * e) as f64;
            }
        }
        if e2 < best.0 {
            best = (e2, k);
        }
    }
    let alt = t.orientation_alternatives.get(best.1).unwrap_or(&t.orientation);
    for i in 0..n {
        let o = &out.orient[i * 9..(i + 1) * 9];
        let go = &mut g.orient[i * 9..(i + 1) * 9];
        if masked(i) {
            for a in 0..9 {
                go[a] = 2.0 * (o[a] - alt[a]) * rows[a] * wo;
            }
        } else {
            go.fill(0.0);
        }
    }
    let os = if best.0.is_finite() { best.0 } else { 0.0 };
    values[3] += os * wo as f64;
}

/// The [`LossValues`] of summed terms.
pub(crate) fn loss_values(v: &[f64; 4]) -> LossValues {
    LossValues {
        total: (v[0] + v[1] + v[2] + v[3]) as f32,
        distance: v[0] as f32,
        parts: v[1] as f32,
        correspondence: v[2] as f32,
        orientation: v[3] as f32,
    }
}
