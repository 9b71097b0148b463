//! Per-vertex BEHAVE part labels and the OpenPose BODY_25 keypoint map of the open body, both
//! derived from the T-posed template and its merged 24-joint skinning weights.
//!
//! Parts (BEHAVE's 14, label order of [`crate::parts::PART_NAMES`]): exactly the body crate's
//! rule, [`crate::parts::labels_from_weights`] — the part whose joints carry the largest summed
//! skinning weight (neck, head → head; pelvis, spines, collars → torso; hip → upper leg;
//! knee → leg; ankle, foot → foot; shoulder → upper arm; elbow → mid arm; wrist, hand → forearm).
//!
//! Keypoints: joints where OpenPose and SMPL agree (neck = SMPL neck, mid-hip = pelvis,
//! shoulders, elbows, wrists, hips, knees, ankles); surface vertices found geometrically for the
//! nose (front-most midline head vertex), eyes (front-most vertex of each eyeball), ears
//! (laterally outermost head vertex per side within 5 cm below to 1 cm above the eyes), big toes (front-most vertex of the medial half of
//! the toe region), small toes (front-most vertex of the lateral fifth) and heels (rear-most foot
//! vertex within 4 cm of the sole).

use super::error::{OpenError, Result};
use crate::KeypointSource;

/// Per-vertex part labels (indices into [`crate::parts::PART_NAMES`]) from merged 24-joint
/// skinning weights, by the body crate's [`crate::parts::labels_from_weights`].
pub fn part_labels(weights: &[Vec<(u16, f64)>]) -> Result<Vec<u8>> {
    let probe = crate::Body {
        name: "open-parts".into(),
        kind: crate::BodyKind::Open,
        gender: crate::Gender::Neutral,
        v_template: Vec::new(),
        faces: Vec::new(),
        num_betas: 0,
        shapedirs: Vec::new(),
        posedirs: Vec::new(),
        j_regressor: Vec::new(),
        weights: weights.to_vec(),
        parents: super::rig::SMPL_PARENTS.to_vec(),
        joint_names: Vec::new(),
        part_labels: None,
        keypoints: None,
    };
    crate::parts::labels_from_weights(&probe)
        .ok_or_else(|| OpenError::Build("part labels: not an SMPL 24-joint tree".into()))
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
    fn parts_follow_the_dominant_joint_group() {
        let w = vec![
            vec![(16, 0.6), (18, 0.4)],
            vec![(18, 0.7), (16, 0.3)],
            vec![(20, 0.3), (22, 0.3), (18, 0.4)],
            vec![(15, 1.0)],
            vec![(4, 1.0)],
        ];
        let l = part_labels(&w).unwrap();
        let names: Vec<&str> = l.iter().map(|&i| crate::parts::PART_NAMES[i as usize]).collect();
        assert_eq!(names, ["left_upperarm", "left_midarm", "left_forearm", "head", "left_leg"]);
    }
}
