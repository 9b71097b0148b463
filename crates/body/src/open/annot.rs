//! Per-vertex BEHAVE part labels and the OpenPose BODY_25 keypoint map of the open body, both
//! derived from the T-posed template and its merged 24-joint skinning weights.
//!
//! Parts (BEHAVE's 14, `smpl_parts_dense.pkl` label order, reference `behave_format.md` §4):
//! each vertex takes the part of its dominant joint — neck and head → head; pelvis, spines and
//! collars → torso; hip → upper leg; knee → (lower) leg; ankle and foot → foot; wrist and hand
//! → forearm; shoulder/elbow → upper arm / forearm, except vertices within a quarter of the
//! upper-arm length of the elbow along the arm (X in the T-pose), which form the mid arm.
//!
//! Keypoints: joints where OpenPose and SMPL agree (neck = SMPL neck, mid-hip = pelvis,
//! shoulders, elbows, wrists, hips, knees, ankles); surface vertices found geometrically for the
//! nose (front-most midline head vertex), eyes (front-most vertex of each eyeball), ears
//! (laterally outermost head vertex per side within 5 cm below to 1 cm above the eyes), big toes (front-most vertex of the medial half of
//! the toe region), small toes (front-most vertex of the lateral fifth) and heels (rear-most foot
//! vertex within 4 cm of the sole).

use super::error::{OpenError, Result};
use crate::KeypointSource;

/// BEHAVE's part names in label order.
pub const PARTS: [&str; 14] = [
    "head",
    "left_foot",
    "left_forearm",
    "left_leg",
    "left_midarm",
    "left_upperarm",
    "right_foot",
    "right_forearm",
    "right_leg",
    "right_midarm",
    "right_upperarm",
    "torso",
    "upper_left_leg",
    "upper_right_leg",
];

/// Part label of each SMPL joint's dominant region (arms refined by [`part_labels`]).
const JOINT_PART: [u8; 24] =
    [11, 12, 13, 11, 3, 8, 11, 1, 6, 11, 1, 6, 0, 11, 11, 0, 5, 10, 2, 7, 2, 7, 2, 7];

fn dominant(w: &[(u16, f64)]) -> usize {
    w.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or(0, |x| x.0 as usize)
}

/// Per-vertex part labels (indices into [`PARTS`]).
pub fn part_labels(
    verts: &[[f64; 3]],
    weights: &[Vec<(u16, f64)>],
    joints: &[[f64; 3]],
) -> Vec<u8> {
    verts
        .iter()
        .zip(weights)
        .map(|(v, w)| {
            let j = dominant(w);
            // Arm joints: (shoulder, elbow, mid-arm label) per side.
            for (sh, el, mid) in [(16, 18, 4u8), (17, 19, 9u8)] {
                if j == sh || j == el {
                    let band = 0.25 * (joints[el][0] - joints[sh][0]).abs();
                    if (v[0] - joints[el][0]).abs() < band {
                        return mid;
                    }
                }
            }
            JOINT_PART[j]
        })
        .collect()
}

fn argmax(ids: impl Iterator<Item = usize>, key: impl Fn(usize) -> f64) -> Option<usize> {
    ids.max_by(|&a, &b| key(a).total_cmp(&key(b)))
}

fn vertex(i: usize) -> KeypointSource {
    KeypointSource::Vertices(vec![(i as u32, 1.0)])
}

/// The 25 OpenPose BODY_25 keypoint sources. `eyes` are the mesh vertex indices of the two
/// eyeball groups (either order; sides are told apart by X).
pub fn body25(verts: &[[f64; 3]], labels: &[u8], eyes: [&[u32]; 2]) -> Result<Vec<KeypointSource>> {
    let err = |what: &str| OpenError::Build(format!("keypoints: no vertex found for {what}"));
    let head: Vec<usize> = (0..verts.len()).filter(|&i| labels[i] == 0).collect();
    let nose = argmax(head.iter().copied().filter(|&i| verts[i][0].abs() < 0.005), |i| verts[i][2])
        .ok_or_else(|| err("nose"))?;
    let mut eye = [0usize; 2]; // [left (+X), right]
    for group in eyes {
        let i =
            argmax(group.iter().map(|&i| i as usize), |i| verts[i][2]).ok_or_else(|| err("eye"))?;
        eye[usize::from(verts[i][0] < 0.0)] = i;
    }
    // Ears: laterally outermost head vertex between 5 cm below and 1 cm above the eyes
    // (excludes the wider neck base, which also carries the head label).
    let eye_y = 0.5 * (verts[eye[0]][1] + verts[eye[1]][1]);
    let ear = |s: f64| {
        let band = head.iter().copied().filter(|&i| (verts[i][1] - eye_y + 0.02).abs() < 0.03);
        argmax(band, |i| s * verts[i][0]).ok_or_else(|| err("ear"))
    };
    let foot = |label: u8, s: f64| -> Result<[usize; 3]> {
        let ids: Vec<usize> = (0..verts.len()).filter(|&i| labels[i] == label).collect();
        let zmax = ids.iter().map(|&i| verts[i][2]).fold(f64::MIN, f64::max);
        let ymin = ids.iter().map(|&i| verts[i][1]).fold(f64::MAX, f64::min);
        let front: Vec<usize> =
            ids.iter().copied().filter(|&i| verts[i][2] > zmax - 0.04).collect();
        let mut lat: Vec<f64> = front.iter().map(|&i| s * verts[i][0]).collect();
        lat.sort_by(f64::total_cmp);
        let q = |f: f64| lat.get(((lat.len() as f64 - 1.0) * f) as usize).copied();
        let (med, q80) = (q(0.5).ok_or_else(|| err("toes"))?, q(0.8).ok_or_else(|| err("toes"))?);
        let big =
            argmax(front.iter().copied().filter(|&i| s * verts[i][0] <= med), |i| verts[i][2]);
        let small =
            argmax(front.iter().copied().filter(|&i| s * verts[i][0] >= q80), |i| verts[i][2]);
        let heel =
            argmax(ids.iter().copied().filter(|&i| verts[i][1] < ymin + 0.04), |i| -verts[i][2]);
        Ok([
            big.ok_or_else(|| err("big toe"))?,
            small.ok_or_else(|| err("small toe"))?,
            heel.ok_or_else(|| err("heel"))?,
        ])
    };
    let [lbig, lsmall, lheel] = foot(1, 1.0)?;
    let [rbig, rsmall, rheel] = foot(6, -1.0)?;
    use KeypointSource::Joint;
    Ok(vec![
        vertex(nose),
        Joint(12),
        Joint(17),
        Joint(19),
        Joint(21),
        Joint(16),
        Joint(18),
        Joint(20),
        Joint(0),
        Joint(2),
        Joint(5),
        Joint(8),
        Joint(1),
        Joint(4),
        Joint(7),
        vertex(eye[1]),
        vertex(eye[0]),
        vertex(ear(-1.0)?),
        vertex(ear(1.0)?),
        vertex(lbig),
        vertex(lsmall),
        vertex(lheel),
        vertex(rbig),
        vertex(rsmall),
        vertex(rheel),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_parts_split_at_the_elbow_band() {
        let mut joints = vec![[0.0; 3]; 24];
        joints[16] = [0.2, 1.4, 0.0];
        joints[18] = [0.48, 1.4, 0.0];
        let verts = [[0.25, 1.4, 0.0], [0.47, 1.4, 0.0], [0.6, 1.4, 0.0], [0.0, 1.7, 0.0]];
        let w = vec![vec![(16, 1.0)], vec![(16, 0.6), (18, 0.4)], vec![(18, 1.0)], vec![(15, 1.0)]];
        assert_eq!(part_labels(&verts, &w, &joints), vec![5, 4, 2, 0]);
        // Every label maps to a distinct named part on each side.
        assert_eq!(PARTS[JOINT_PART[4] as usize], "left_leg");
        assert_eq!(PARTS[JOINT_PART[2] as usize], "upper_right_leg");
        assert_eq!(PARTS[JOINT_PART[21] as usize], "right_forearm");
    }
}
