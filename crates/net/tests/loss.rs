//! The full training loss (`net::loss::loss`: every term, the clamp, the orientation mask, the
//! symmetry-equivalent orientation targets with their defined rows, and the weights) against
//! values computed here by hand in f64 on a 2-sample, 4-point, 3-part batch.

use behave_net::NetOutput;
use behave_net::loss::{BatchTargets, LossWeights, loss};
use burn::prelude::*;

const B: usize = 2;
const N: usize = 4;
const P: usize = 3;
const CLAMP: f32 = 0.2;

/// Deterministic "random" values in [lo, hi).
fn vals(n: usize, seed: u32, lo: f32, hi: f32) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let x = ((i as f32 + 1.0) * (seed as f32 * 0.7318 + 1.3)).sin() * 43758.547;
            lo + (hi - lo) * (x - x.floor())
        })
        .collect()
}

#[test]
fn loss_terms_masks_and_weights_match_a_hand_computation() {
    let dev = Device::flex();
    // Predictions and targets. Distances: some targets beyond the clamp (0.25, 0.6), one
    // predicted beyond it too; object distances straddle the 5 cm orientation mask.
    let ph = vals(B * N, 1, 0.0, 0.4);
    let gh = vec![0.01, 0.25, 0.1, 0.6, 0.03, 0.15, 0.3, 0.0];
    let po = vals(B * N, 2, 0.0, 0.3);
    let go = vec![0.02, 0.04, 0.07, 0.3, 0.049, 0.051, 0.0, 0.2];
    let logits = vals(B * P * N, 3, -2.0, 2.0);
    let parts: Vec<i64> = vec![0, 2, 1, 1, 2, 0, 0, 1];
    let pc = vals(B * 3 * N, 4, -0.5, 0.5);
    let gc = vals(B * 3 * N, 5, -0.5, 0.5);
    let po9 = vals(B * 9 * N, 6, -1.0, 1.0);
    let go9 = vals(B * 9, 7, -1.0, 1.0);
    // Symmetry-equivalent targets, K = 2 per sample: sample 0 its pose and the pose turned by
    // 180° about the third axis (rows 1 and 2 negated), all rows defined; sample 1 (a continuous
    // symmetry about its first axis: only row 1 defined) its pose twice (padding by repetition).
    const K: usize = 2;
    let mut alts = vec![0.0f32; B * K * 9];
    for e in 0..9 {
        alts[e] = go9[e];
        alts[9 + e] = if e < 6 { -go9[e] } else { go9[e] };
        alts[2 * 9 + e] = go9[9 + e];
        alts[3 * 9 + e] = go9[9 + e];
    }
    let rows: Vec<f32> = (0..B * 9).map(|i| if i < 9 + 3 { 1.0 } else { 0.0 }).collect();
    let t2 = |v: &[f32]| Tensor::<2>::from_data(TensorData::new(v.to_vec(), [B, N]), &dev);
    let t3 = |v: &[f32], c: usize, n: usize| {
        Tensor::<3>::from_data(TensorData::new(v.to_vec(), [B, c, n]), &dev)
    };
    let out = NetOutput {
        dist_human: t2(&ph),
        dist_object: t2(&po),
        part_logits: t3(&logits, P, N),
        correspondence: t3(&pc, 3, N),
        orientation: t3(&po9, 9, N),
    };
    let targets = BatchTargets {
        dist_human: t2(&gh),
        dist_object: t2(&go),
        parts: Tensor::<3, Int>::from_data(TensorData::new(parts.clone(), [B, 1, N]), &dev),
        correspondence: t3(&gc, 3, N),
        orientation: t3(&go9, 9, 1),
        orientation_alternatives: Tensor::<4>::from_data(
            TensorData::new(alts.clone(), [B, K, 9, 1]),
            &dev,
        ),
        orientation_rows: Tensor::<4>::from_data(TensorData::new(rows.clone(), [B, 1, 9, 1]), &dev),
    };
    // Weights unlike the defaults, so that each is seen to act on its own term.
    let w = LossWeights {
        distance: 2.0,
        parts: 0.3,
        correspondence: 7.0,
        orientation: 50.0,
        orientation_mask: 0.05,
    };
    let (total, v) = loss(&out, &targets, &w, CLAMP);

    // By hand. Distances: |p − g| where g < δ, else max(δ − p, 0); summed, / B.
    let cl = |p: f32, g: f32| {
        let (p, g, d) = (p as f64, g as f64, CLAMP as f64);
        if g < d { (p - g).abs() } else { (d - p).max(0.0) }
    };
    let dist: f64 = (0..B * N).map(|i| cl(ph[i], gh[i]) + cl(po[i], go[i])).sum::<f64>() / B as f64;
    // Parts: cross-entropy of the softmax over the P logits of each point, summed, / B.
    let mut ce = 0.0;
    for b in 0..B {
        for n in 0..N {
            let l: Vec<f64> = (0..P).map(|p| logits[(b * P + p) * N + n] as f64).collect();
            let lse = l.iter().map(|x| x.exp()).sum::<f64>().ln();
            ce += lse - l[parts[b * N + n] as usize];
        }
    }
    ce /= B as f64;
    // Correspondences: squared error, summed, / B.
    let corr: f64 =
        pc.iter().zip(&gc).map(|(a, b)| (*a as f64 - *b as f64).powi(2)).sum::<f64>() / B as f64;
    // Orientation: per sample, the smallest over the alternatives of the squared error summed
    // over the points inside the 5 cm mask and the defined entries; summed over the batch and
    // divided by the number of supervised (point, entry) pairs.
    let (mut best_sum, mut count) = (0.0, 0.0);
    for b in 0..B {
        let inside: Vec<usize> = (0..N).filter(|&n| go[b * N + n] < w.orientation_mask).collect();
        let defined: Vec<usize> = (0..9).filter(|&e| rows[b * 9 + e] > 0.0).collect();
        count += (inside.len() * defined.len()) as f64;
        let per_alt: Vec<f64> = (0..K)
            .map(|k| {
                let mut sq = 0.0;
                for &n in &inside {
                    for &e in &defined {
                        let d = po9[(b * 9 + e) * N + n] as f64 - alts[(b * K + k) * 9 + e] as f64;
                        sq += d * d;
                    }
                }
                sq
            })
            .collect();
        let k = if per_alt[1] < per_alt[0] { 1 } else { 0 };
        best_sum += per_alt[k];
    }
    // 0.049 in, 0.051 out: two points of each sample inside; 9 entries of sample 0, 3 of sample 1.
    assert_eq!(count, (2 * 9 + 2 * 3) as f64);
    let orient = best_sum / (count + 1e-6);
    let want = [
        (v.distance, w.distance as f64 * dist, "distance"),
        (v.parts, w.parts as f64 * ce, "parts"),
        (v.correspondence, w.correspondence as f64 * corr, "correspondence"),
        (v.orientation, w.orientation as f64 * orient, "orientation"),
    ];
    let mut sum = 0.0;
    for (got, want, what) in want {
        assert!(want > 1e-3, "{what}: the case must exercise the term");
        assert!(((got as f64) - want).abs() < 1e-5 * (1.0 + want), "{what}: {got} vs {want}");
        sum += want;
    }
    assert!(((v.total as f64) - sum).abs() < 1e-5 * (1.0 + sum), "total {} vs {sum}", v.total);
    let t = total.into_scalar::<f32>() as f64;
    assert!((t - sum).abs() < 1e-5 * (1.0 + sum), "tensor total {t} vs {sum}");
}
