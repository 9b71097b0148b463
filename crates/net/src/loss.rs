//! Training losses (BEHAVE's `Trainer.compute_loss`, with clamped L1 distances).
//!
//! Per sample, summed over the N query points and averaged over the batch (as BEHAVE):
//! - distances: L1 against targets clamped at `δ = NetConfig::distance_clamp` (0.2 m), see
//!   [`clamped_l1`], for human and object, weight 1. BEHAVE uses an unclamped MSE; we clamp like
//!   CHORE does (0.1 m), because fitting only reads distances near the surfaces and far-field values
//!   would otherwise dominate the loss, and L1 keeps the near-surface error in metres. Clamping the
//!   prediction too (CHORE's `|clamp(p) − clamp(g)|`) would leave a near-surface point predicted
//!   beyond `δ` without gradient, which froze our object-distance head in a first training run;
//! - parts: cross-entropy × 0.1;
//! - correspondences: squared error × 10;
//! - orientation: squared error of the axis entries, averaged over points with `gt_object < 0.05`
//!   m (mask), × 1000. Symmetry-aware (see [`crate::targets::OrientationTarget`]): per sample the
//!   minimum over the equivalent targets, over the defined axis rows only. BEHAVE supervises one
//!   target, which for a symmetric object (a box, a ball, a table) gives identical observations
//!   different targets and teaches their average. The normaliser counts the supervised entries
//!   (masked points × defined entries), so for an asymmetric object this is BEHAVE's mean.

use burn::prelude::*;
use burn::tensor::activation::log_softmax;

use crate::model::NetOutput;

/// Loss weights (BEHAVE's defaults).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossWeights {
    /// Weight of the two distance terms.
    pub distance: f32,
    /// Weight of the part cross-entropy.
    pub parts: f32,
    /// Weight of the correspondence term.
    pub correspondence: f32,
    /// Weight of the masked orientation term.
    pub orientation: f32,
    /// Orientation is supervised only where the true object distance is below this, metres.
    pub orientation_mask: f32,
}

impl Default for LossWeights {
    fn default() -> Self {
        LossWeights {
            distance: 1.0,
            parts: 0.1,
            correspondence: 10.0,
            orientation: 1000.0,
            orientation_mask: 0.05,
        }
    }
}

/// The targets of a batch as tensors.
#[derive(Debug, Clone)]
pub struct BatchTargets {
    /// `[B, N]` metres.
    pub dist_human: Tensor<2>,
    /// `[B, N]` metres.
    pub dist_object: Tensor<2>,
    /// `[B, 1, N]` part labels.
    pub parts: Tensor<3, Int>,
    /// `[B, 3, N]` canonical positions, metres.
    pub correspondence: Tensor<3>,
    /// `[B, 9, 1]` object axes (broadcast over points): each sample's own pose.
    pub orientation: Tensor<3>,
    /// `[B, K, 9, 1]` every symmetry-equivalent axes target (padded by repetition).
    pub orientation_alternatives: Tensor<4>,
    /// `[B, 1, 9, 1]` 1 for the supervised (defined) entries, 0 for the free ones.
    pub orientation_rows: Tensor<4>,
}

/// Per-term loss values of one step (already weighted).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossValues {
    /// Sum of all terms.
    pub total: f32,
    /// Human + object distance terms.
    pub distance: f32,
    /// Part cross-entropy.
    pub parts: f32,
    /// Correspondences.
    pub correspondence: f32,
    /// Orientation.
    pub orientation: f32,
}

/// Per-point distance loss against targets clamped at `clamp` metres: `|p − g|` where `g < clamp`,
/// and `max(clamp − p, 0)` where `g ≥ clamp` (any prediction at or beyond the clamp is right
/// there). Unlike `|clamp(p) − clamp(g)|` it never loses its gradient: a near-surface point
/// predicted far away is still pulled in.
pub fn clamped_l1(p: Tensor<2>, g: Tensor<2>, clamp: f32) -> Tensor<2> {
    let near = g.clone().lower_elem(clamp).float();
    let far = near.clone().neg().add_scalar(1.0);
    let near_term = p.clone().sub(g).abs().mul(near);
    let far_term = burn::tensor::activation::relu(p.neg().add_scalar(clamp)).mul(far);
    near_term.add(far_term)
}

/// The weighted total loss (a scalar tensor) and its per-term values.
pub fn loss(
    out: &NetOutput,
    t: &BatchTargets,
    w: &LossWeights,
    clamp: f32,
) -> (Tensor<1>, LossValues) {
    let [b, _n] = out.dist_human.dims();
    let bf = b as f32;
    let dist = |p: Tensor<2>, g: Tensor<2>| clamped_l1(p, g, clamp).sum();
    let d = dist(out.dist_human.clone(), t.dist_human.clone())
        .add(dist(out.dist_object.clone(), t.dist_object.clone()))
        .div_scalar(bf)
        .mul_scalar(w.distance);
    let logp = log_softmax(out.part_logits.clone(), 1);
    let ce = logp.gather(1, t.parts.clone()).sum().neg().div_scalar(bf).mul_scalar(w.parts);
    let corr = out
        .correspondence
        .clone()
        .sub(t.correspondence.clone())
        .powi_scalar(2)
        .sum()
        .div_scalar(bf)
        .mul_scalar(w.correspondence);
    let orient = orientation_loss(out, t, w);
    let total = d.clone().add(ce.clone()).add(corr.clone()).add(orient.clone());
    let scalar = |x: &Tensor<1>| x.clone().into_scalar::<f32>();
    let values = LossValues {
        total: scalar(&total),
        distance: scalar(&d),
        parts: scalar(&ce),
        correspondence: scalar(&corr),
        orientation: scalar(&orient),
    };
    (total, values)
}

/// The weighted symmetry-aware orientation term (a scalar): per sample, the minimum over the
/// alternatives of the squared error summed over masked points and defined entries; summed over
/// the batch and divided by the number of supervised entries.
pub fn orientation_loss(out: &NetOutput, t: &BatchTargets, w: &LossWeights) -> Tensor<1> {
    let [b, _, n] = out.orientation.dims();
    let k = t.orientation_alternatives.dims()[1];
    let mask = t.dist_object.clone().lower_elem(w.orientation_mask).float(); // [B, N]
    let point_mask = mask.clone().reshape([b, 1, 1, n]);
    let o = out.orientation.clone().unsqueeze_dim::<4>(1); // [B, 1, 9, N]
    let sq = o
        .sub(t.orientation_alternatives.clone())
        .powi_scalar(2)
        .mul(t.orientation_rows.clone())
        .mul(point_mask); // [B, K, 9, N]
    let per_alt = sq.sum_dim(3).sum_dim(2).reshape([b, k]);
    let best = per_alt.min_dim(1); // [B, 1]
    let entries = t.orientation_rows.clone().sum_dim(2).reshape([b, 1]); // defined entries
    let count = mask.sum_dim(1).mul(entries).sum().add_scalar(1e-6);
    best.sum().div(count).mul_scalar(w.orientation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_l1_values_and_gradients() {
        let dev = Device::flex().autodiff();
        // (prediction, target): near target predicted far away, both beyond the clamp, a far
        // target predicted too close, an exact near prediction.
        let p =
            Tensor::<2>::from_data(TensorData::new(vec![0.6f32, 0.5, 0.05, 0.03], [1, 4]), &dev)
                .require_grad();
        let g =
            Tensor::<2>::from_data(TensorData::new(vec![0.01f32, 0.9, 0.7, 0.03], [1, 4]), &dev);
        let l = clamped_l1(p.clone(), g, 0.2);
        let v: Vec<f32> = l.clone().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        let want = [0.59f32, 0.0, 0.15, 0.0];
        for (a, b) in v.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{v:?}");
        }
        let grads = l.sum().backward();
        let dp: Vec<f32> =
            p.grad(&grads).unwrap().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        // d|p-g|/dp = +1 for the far-off near point (the old clamped loss gave 0 here), 0 beyond
        // the clamp, -1 for the far target predicted too close.
        assert_eq!(dp[0], 1.0, "{dp:?}");
        assert_eq!(dp[1], 0.0, "{dp:?}");
        assert_eq!(dp[2], -1.0, "{dp:?}");
    }
}

#[cfg(test)]
mod orientation_tests {
    use super::*;

    fn out_with(orient: [f32; 9], n: usize, dev: &Device) -> NetOutput {
        let o: Vec<f32> = (0..9).flat_map(|j| std::iter::repeat_n(orient[j], n)).collect();
        NetOutput {
            dist_human: Tensor::zeros([1, n], dev),
            dist_object: Tensor::zeros([1, n], dev),
            part_logits: Tensor::zeros([1, 14, n], dev),
            correspondence: Tensor::zeros([1, 3, n], dev),
            orientation: Tensor::from_data(TensorData::new(o, [1, 9, n]), dev),
        }
    }

    fn targets(alts: &[[f32; 9]], rows: [bool; 3], dobj: Vec<f32>, dev: &Device) -> BatchTargets {
        let n = dobj.len();
        let k = alts.len();
        let flat: Vec<f32> = alts.iter().flatten().copied().collect();
        let r: Vec<f32> = (0..9).map(|j| if rows[j / 3] { 1.0 } else { 0.0 }).collect();
        BatchTargets {
            dist_human: Tensor::zeros([1, n], dev),
            dist_object: Tensor::from_data(TensorData::new(dobj, [1, n]), dev),
            parts: Tensor::zeros([1, 1, n], dev),
            correspondence: Tensor::zeros([1, 3, n], dev),
            orientation: Tensor::from_data(TensorData::new(alts[0].to_vec(), [1, 9, 1]), dev),
            orientation_alternatives: Tensor::from_data(TensorData::new(flat, [1, k, 9, 1]), dev),
            orientation_rows: Tensor::from_data(TensorData::new(r, [1, 1, 9, 1]), dev),
        }
    }

    #[test]
    fn symmetric_orientation_loss_by_hand() {
        let dev = Device::flex();
        let w = LossWeights::default();
        let id = [1.0f32, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let flip = [1.0f32, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0];
        // Predicting the flipped box exactly: zero with both alternatives, 8/9 per entry
        // (two entries off by 2 → 8 over 9 entries) × 1000 with only the identity.
        let dobj = vec![0.01, 0.02, 0.5]; // the third point is beyond the 5 cm mask
        let out = out_with(flip, 3, &dev);
        let both = orientation_loss(&out, &targets(&[id, flip], [true; 3], dobj.clone(), &dev), &w);
        assert!(both.into_scalar::<f32>().abs() < 1e-6);
        let one = orientation_loss(&out, &targets(&[id], [true; 3], dobj.clone(), &dev), &w)
            .into_scalar::<f32>();
        assert!((one - 1000.0 * 8.0 / 9.0).abs() < 1e-2, "{one}");
        // Only row 0 defined: rows 1, 2 are free, so the flip costs nothing even alone.
        let row0 =
            orientation_loss(&out, &targets(&[id], [true, false, false], dobj.clone(), &dev), &w)
                .into_scalar::<f32>();
        assert!(row0.abs() < 1e-6, "{row0}");
        // No row defined (a ball): zero, not NaN.
        let ball = orientation_loss(&out, &targets(&[id], [false; 3], dobj, &dev), &w)
            .into_scalar::<f32>();
        assert!(ball.is_finite() && ball.abs() < 1e-6, "{ball}");
    }
}
