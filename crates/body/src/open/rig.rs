//! The CC0 `cmu_mb` rig mapped onto SMPL's 24-joint tree (reference `body_models.md` §3): the
//! 7 helper bones (LHipJoint, RHipJoint → Hips; Neck1 → Neck; L/RThumb → L/RHand;
//! L/RHandFinger1 → L/RFingerBase) are merged, which makes the tree exactly SMPL's.

use super::error::{OpenError, Result};
use super::wheel::{BaseMesh, HeadStrategy, RigBone};
use std::collections::BTreeMap;

pub use crate::smpl_tree::{SMPL_JOINT_NAMES, SMPL_PARENTS};

/// The `cmu_mb` bone whose head is each SMPL joint.
pub const SMPL_FROM_CMU: [&str; 24] = [
    "Hips",
    "LeftUpLeg",
    "RightUpLeg",
    "LowerBack",
    "LeftLeg",
    "RightLeg",
    "Spine",
    "LeftFoot",
    "RightFoot",
    "Spine1",
    "LeftToeBase",
    "RightToeBase",
    "Neck",
    "LeftShoulder",
    "RightShoulder",
    "Head",
    "LeftArm",
    "RightArm",
    "LeftForeArm",
    "RightForeArm",
    "LeftHand",
    "RightHand",
    "LeftFingerBase",
    "RightFingerBase",
];

/// Helper bones merged into the bone their weights go to.
pub const MERGED: [(&str, &str); 7] = [
    ("LHipJoint", "Hips"),
    ("RHipJoint", "Hips"),
    ("Neck1", "Neck"),
    ("LThumb", "LeftHand"),
    ("RThumb", "RightHand"),
    ("LeftHandFinger1", "LeftFingerBase"),
    ("RightHandFinger1", "RightFingerBase"),
];

/// SMPL joint index of a `cmu_mb` bone (after merging helpers), if any.
pub fn smpl_index(bone: &str) -> Option<usize> {
    let target = MERGED.iter().find(|(h, _)| *h == bone).map_or(bone, |(_, t)| *t);
    SMPL_FROM_CMU.iter().position(|&b| b == target)
}

/// Checks that the rig's tree, with helpers merged, is SMPL's tree.
pub fn check_tree(rig: &BTreeMap<String, RigBone>) -> Result<()> {
    for (j, &bone) in SMPL_FROM_CMU.iter().enumerate() {
        let b = rig.get(bone).ok_or_else(|| OpenError::Parse {
            entry: "rigs/standard/rig.cmu_mb.json".into(),
            msg: format!("missing bone {bone}"),
        })?;
        // Walk up past merged helpers to the first mapped ancestor.
        let mut p = b.parent.clone();
        while MERGED.iter().any(|(h, _)| *h == p) {
            p = rig.get(&p).map(|x| x.parent.clone()).unwrap_or_default();
        }
        let parent = if p.is_empty() { -1 } else { smpl_index(&p).map_or(-2, |i| i as i32) };
        if parent != SMPL_PARENTS[j] {
            return Err(OpenError::Build(format!(
                "cmu_mb bone {bone}: parent {p} maps to {parent}, SMPL wants {}",
                SMPL_PARENTS[j]
            )));
        }
    }
    Ok(())
}

/// Sparse regressors (base-mesh vertex, weight) of the 24 SMPL joints: the mapped bones' heads.
pub fn head_regressors(
    rig: &BTreeMap<String, RigBone>,
    mesh: &BaseMesh,
) -> Result<Vec<Vec<(u32, f64)>>> {
    let mut out = Vec::with_capacity(24);
    for bone in SMPL_FROM_CMU {
        let b = rig.get(bone).ok_or_else(|| OpenError::Build(format!("missing bone {bone}")))?;
        let ids: Vec<u32> = match &b.head {
            HeadStrategy::Cube(name) => mesh
                .group_vertices(name)
                .ok_or_else(|| OpenError::Build(format!("bone {bone}: no cube group {name}")))?,
            HeadStrategy::Vertex(v) => vec![*v],
            HeadStrategy::Mean(v) => v.clone(),
        };
        if ids.is_empty() || ids.iter().any(|&i| i as usize >= mesh.vertices.len()) {
            return Err(OpenError::Build(format!("bone {bone}: bad head vertices")));
        }
        let w = 1.0 / ids.len() as f64;
        out.push(ids.into_iter().map(|i| (i, w)).collect());
    }
    Ok(out)
}

/// Applies sparse regressors to positions.
pub fn regress(reg: &[Vec<(u32, f64)>], pos: &[[f64; 3]]) -> Vec<[f64; 3]> {
    reg.iter()
        .map(|row| {
            let mut p = [0.0; 3];
            for &(i, w) in row {
                for c in 0..3 {
                    p[c] += w * pos[i as usize][c];
                }
            }
            p
        })
        .collect()
}

/// Skinning weights merged to the 24 SMPL joints for the kept vertices (`base_index`),
/// dropping weights below `min_weight` and renormalising each row to sum to 1.
pub fn merged_weights(
    weights: &BTreeMap<String, Vec<(u32, f64)>>,
    base_index: &[u32],
    num_base: usize,
    min_weight: f64,
) -> Result<Vec<Vec<(u16, f64)>>> {
    let mut dense = vec![[0.0f64; 24]; num_base];
    for (bone, list) in weights {
        let j = smpl_index(bone)
            .ok_or_else(|| OpenError::Build(format!("weights for unknown bone {bone}")))?;
        for &(v, w) in list {
            let row = dense.get_mut(v as usize).ok_or_else(|| {
                OpenError::Build(format!("weights.{bone}: vertex {v} out of range"))
            })?;
            row[j] += w;
        }
    }
    let mut out = Vec::with_capacity(base_index.len());
    for &b in base_index {
        let row = &dense[b as usize];
        let mut sparse: Vec<(u16, f64)> =
            (0..24).filter(|&j| row[j] >= min_weight).map(|j| (j as u16, row[j])).collect();
        let s: f64 = sparse.iter().map(|x| x.1).sum();
        if sparse.is_empty() || s <= 0.0 {
            return Err(OpenError::Build(format!("base vertex {b} has no skinning weight")));
        }
        for x in &mut sparse {
            x.1 /= s;
        }
        out.push(sparse);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_covers_every_joint_once() {
        for (j, b) in SMPL_FROM_CMU.iter().enumerate() {
            assert_eq!(smpl_index(b), Some(j));
        }
        assert_eq!(smpl_index("Neck1"), Some(12));
        assert_eq!(smpl_index("RThumb"), Some(21));
        assert_eq!(smpl_index("Nope"), None);
        for (j, &p) in SMPL_PARENTS.iter().enumerate().skip(1) {
            assert!(p < j as i32);
        }
    }

    #[test]
    fn weights_merge_and_renormalise() {
        let mut w = BTreeMap::new();
        w.insert("Hips".to_string(), vec![(0, 0.3), (1, 1e-6)]);
        w.insert("LHipJoint".to_string(), vec![(0, 0.3)]);
        w.insert("Head".to_string(), vec![(0, 0.2), (1, 0.5)]);
        let m = merged_weights(&w, &[0, 1], 2, 1e-4).unwrap();
        assert_eq!(m[0].len(), 2);
        assert!((m[0][0].1 - 0.75).abs() < 1e-12 && m[0][0].0 == 0);
        assert_eq!(m[1], vec![(15, 1.0)]);
        assert!(merged_weights(&w, &[0, 1, 2], 3, 1e-4).is_err());
    }
}
