//! BEHAVE's 14 body parts (reference `behave_format.md` §4) and per-vertex part labels derived
//! from skinning weights.
//!
//! Joint → part mapping used by [`labels_from_weights`] (SMPL joint names; SMPL-H / SMPL-X add
//! hand and face joints, mapped as noted):
//!
//! | part (label) | joints |
//! |---|---|
//! | head (0) | neck, head; SMPL-X jaw and eyes |
//! | torso (11) | pelvis, spine1, spine2, spine3, left/right collar |
//! | upper_{left,right}_leg (12, 13) | left/right hip (the thigh) |
//! | {left,right}_leg (3, 8) | left/right knee (the shin) |
//! | {left,right}_foot (1, 6) | left/right ankle, left/right foot |
//! | {left,right}_upperarm (5, 10) | left/right shoulder (the upper arm) |
//! | {left,right}_midarm (4, 9) | left/right elbow: the elbow region, skinned to the elbow joint |
//! | {left,right}_forearm (2, 7) | left/right wrist and hand, and every finger joint: the forearm part includes the hand |
//!
//! A vertex gets the part whose joints carry the largest summed skinning weight (ties: lower label).

use crate::model::Body;

/// BEHAVE's 14 part names, in label order (`smpl_parts_dense.pkl` enumeration order).
pub const PART_NAMES: [&str; 14] = [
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

/// Part label after a horizontal (left ↔ right) flip, CHORE's map: 1↔6, 2↔7, 3↔8, 4↔9, 5↔10, 12↔13.
pub const FLIP: [u8; 14] = [0, 6, 7, 8, 9, 10, 1, 2, 3, 4, 5, 11, 13, 12];

/// Label of part `name`, if it is one of [`PART_NAMES`].
pub fn part_index(name: &str) -> Option<u8> {
    PART_NAMES.iter().position(|&n| n == name).map(|i| i as u8)
}

/// Part label of each of SMPL's first 22 body joints (see the module table).
const BODY22: [u8; 22] = [
    11, // pelvis
    12, // left_hip
    13, // right_hip
    11, // spine1
    3,  // left_knee
    8,  // right_knee
    11, // spine2
    1,  // left_ankle
    6,  // right_ankle
    11, // spine3
    1,  // left_foot
    6,  // right_foot
    0,  // neck
    11, // left_collar
    11, // right_collar
    0,  // head
    5,  // left_shoulder
    10, // right_shoulder
    4,  // left_elbow
    9,  // right_elbow
    2,  // left_wrist
    7,  // right_wrist
];

/// Part label of each joint of `body`, or `None` when its joint count is not SMPL's 24,
/// SMPL-H's 52 or SMPL-X's 55 (the tree the table above describes).
pub fn joint_parts(body: &Body) -> Option<Vec<u8>> {
    let nj = body.num_joints();
    let mut out = BODY22.to_vec();
    match nj {
        // SMPL: left_hand, right_hand.
        24 => out.extend([2, 7]),
        // SMPL-H: 15 left-hand then 15 right-hand finger joints.
        52 => {
            out.extend([2; 15]);
            out.extend([7; 15]);
        }
        // SMPL-X: jaw, left eye, right eye, then the hands.
        55 => {
            out.extend([0, 0, 0]);
            out.extend([2; 15]);
            out.extend([7; 15]);
        }
        _ => return None,
    }
    Some(out)
}

/// Per-vertex part labels from the skinning weights (see the module docs for the mapping), or
/// `None` when the body's tree is not SMPL-family.
pub fn labels_from_weights(body: &Body) -> Option<Vec<u8>> {
    let jp = joint_parts(body)?;
    Some(
        body.weights
            .iter()
            .map(|row| {
                let mut acc = [0.0f64; 14];
                for &(j, w) in row {
                    if let Some(&p) = jp.get(j as usize) {
                        acc[p as usize] += w;
                    }
                }
                let mut best = 0;
                for (i, &a) in acc.iter().enumerate() {
                    if a > acc[best] {
                        best = i;
                    }
                }
                best as u8
            })
            .collect(),
    )
}
