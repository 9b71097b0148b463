//! Turning training samples into tensors.

use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::index::sample as sample_indices;
use rand_chacha::ChaCha8Rng;

use crate::config::NetConfig;
use crate::error::Result;
use crate::input::{NetInput, turn_axes};
use crate::loss::BatchTargets;
use crate::targets::TrainingSample;

/// A batch ready for the network: voxels, query points in grid coordinates, and targets.
#[derive(Debug, Clone)]
pub struct Batch {
    /// `[B, 2, R, R, R]`.
    pub voxels: Tensor<5>,
    /// `[B, N, 3]` grid coordinates ([`NetInput::to_grid`] of each sample's input).
    pub points: Tensor<3>,
    /// Targets (the orientation's axes in grid coordinates, like the points).
    pub targets: BatchTargets,
}

/// Builds a batch from samples for network `net` (its resolution and input frame), drawing
/// `points_per_sample` query points from each (without replacement when possible; deterministic
/// for the seed).
pub fn make_batch(
    samples: &[&TrainingSample],
    net: &NetConfig,
    points_per_sample: usize,
    seed: u64,
    device: &Device,
) -> Result<Batch> {
    let b = samples.len();
    let n = points_per_sample;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut vox, mut pts, mut dh, mut dob, mut parts, mut corr, mut orient) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut corr_planar = vec![0f32; b * 3 * n];
    // Symmetry-equivalent orientation targets, padded to the batch's largest count by
    // repeating each sample's first (a repeated alternative does not change the minimum).
    let k_max = samples.iter().map(|s| s.orientation_alternatives.len()).max().unwrap_or(1).max(1);
    let mut alts = Vec::with_capacity(b * k_max * 9);
    let mut rows = Vec::with_capacity(b * 9);
    for (bi, s) in samples.iter().enumerate() {
        let input =
            NetInput::in_frame(&s.human_cloud, &s.object_cloud, net.resolution, net.input_frame)?;
        vox.push(input.tensor(device));
        let total = s.points.len();
        let idx: Vec<usize> = if total >= n {
            sample_indices(&mut rng, total, n).into_vec()
        } else {
            (0..n).map(|k| k % total.max(1)).collect()
        };
        for (k, &i) in idx.iter().enumerate() {
            let p = s.points[i];
            pts.extend(input.point_to_grid(&p));
            dh.push(s.dist_human[i]);
            dob.push(s.dist_object[i]);
            parts.push(s.parts[i] as i64);
            for a in 0..3 {
                corr_planar[(bi * 3 + a) * n + k] = s.correspondence[i][a];
            }
        }
        // Targets are world axes; the network predicts them in grid coordinates.
        let to_grid = |a: &[f32; 9]| turn_axes(a, -input.yaw);
        orient.extend_from_slice(&to_grid(&s.orientation));
        for k in 0..k_max {
            let a = s.orientation_alternatives.get(k).unwrap_or(&s.orientation);
            alts.extend_from_slice(&to_grid(a));
        }
        rows.extend((0..9).map(|j| if s.orientation_rows[j / 3] { 1.0f32 } else { 0.0 }));
    }
    corr.extend(corr_planar);
    Ok(Batch {
        voxels: Tensor::cat(vox, 0),
        points: Tensor::from_data(TensorData::new(pts, [b, n, 3]), device),
        targets: BatchTargets {
            dist_human: Tensor::from_data(TensorData::new(dh, [b, n]), device),
            dist_object: Tensor::from_data(TensorData::new(dob, [b, n]), device),
            parts: Tensor::from_data(TensorData::new(parts, [b, 1, n]), device),
            correspondence: Tensor::from_data(TensorData::new(corr, [b, 3, n]), device),
            orientation: Tensor::from_data(TensorData::new(orient, [b, 9, 1]), device),
            orientation_alternatives: Tensor::from_data(
                TensorData::new(alts, [b, k_max, 9, 1]),
                device,
            ),
            orientation_rows: Tensor::from_data(TensorData::new(rows, [b, 1, 9, 1]), device),
        },
    })
}
