//! SMPL-family kinematic trees and joint names (reference `body_models.md` §1.4, §1.8).

/// SMPL's 24-joint parents (root −1).
pub const SMPL_PARENTS: [i32; 24] =
    [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21];

/// SMPL's 24 joint names in joint order.
pub const SMPL_JOINT_NAMES: [&str; 24] = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
];

/// Finger joint names of one MANO / SMPL-H hand, in SMPL-H order (15 joints).
const FINGERS: [&str; 5] = ["index", "middle", "pinky", "ring", "thumb"];

/// Joint names of a model with `nj` joints: SMPL (24), SMPL-H (52) or SMPL-X (55); any other
/// count gets SMPL's names for the first 22 joints (when the count allows) and `joint_<i>` after.
pub fn joint_names(nj: usize) -> Vec<String> {
    let body: Vec<String> = SMPL_JOINT_NAMES[..22].iter().map(|s| s.to_string()).collect();
    let hands = |side: &str| -> Vec<String> {
        FINGERS.iter().flat_map(|f| (1..=3).map(move |i| format!("{side}_{f}{i}"))).collect()
    };
    match nj {
        24 => SMPL_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        52 => [body, hands("left"), hands("right")].concat(),
        55 => [
            body,
            vec!["jaw".into(), "left_eye_smplhf".into(), "right_eye_smplhf".into()],
            hands("left"),
            hands("right"),
        ]
        .concat(),
        n => (0..n)
            .map(|i| if i < 22 && n > 22 { body[i].clone() } else { format!("joint_{i}") })
            .collect(),
    }
}
