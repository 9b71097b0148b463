//! OpenPose BODY_25 keypoints on a posed body, from [`Body::keypoints`].

use crate::model::{Body, KeypointSource, Posed};

/// OpenPose BODY_25 keypoint names, in OpenPose order.
pub const BODY25_NAMES: [&str; 25] = [
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "MidHip",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
];

/// The 25 BODY_25 keypoints of a posed body (metres, same frame as `posed`): a joint, a convex
/// combination of vertices, or `None` where the body has no source for it (or no map at all,
/// or `posed` lacks the vertex: it must be the full output of [`Body::forward`]).
pub fn keypoints(body: &Body, posed: &Posed) -> Vec<Option<[f64; 3]>> {
    let Some(map) = &body.keypoints else { return vec![None; 25] };
    map.iter()
        .map(|src| match src {
            KeypointSource::Joint(j) => posed.joints.get(*j).copied(),
            KeypointSource::Vertices(ws) => {
                let mut p = [0.0; 3];
                for &(v, w) in ws {
                    let q = posed.vertices.get(v as usize)?;
                    for c in 0..3 {
                        p[c] += w * q[c];
                    }
                }
                Some(p)
            }
            KeypointSource::Missing => None,
        })
        .collect()
}

/// SMPL vertex ids of BODY_25 surface keypoints on the 6890-vertex SMPL / SMPL-H topology
/// (the public `smplx` `vertex_ids` table): nose, eyes, ears, toes and heels.
const SMPL_VERTEX_KEYPOINTS: [(usize, u32); 11] = [
    (0, 332),   // Nose
    (15, 6260), // REye
    (16, 2800), // LEye
    (17, 4071), // REar
    (18, 583),  // LEar
    (19, 3216), // LBigToe
    (20, 3226), // LSmallToe
    (21, 3387), // LHeel
    (22, 6617), // RBigToe
    (23, 6624), // RSmallToe
    (24, 6787), // RHeel
];

/// BODY_25 map for a 6890-vertex SMPL or SMPL-H body: SMPL joints for neck, shoulders, elbows,
/// wrists, hips, knees and ankles (pelvis for MidHip), the `smplx` vertex ids for the face and feet.
pub fn smpl_body25() -> Vec<KeypointSource> {
    // BODY_25 index -> SMPL joint.
    let joints: [(usize, usize); 14] = [
        (1, 12),
        (2, 17),
        (3, 19),
        (4, 21),
        (5, 16),
        (6, 18),
        (7, 20),
        (8, 0),
        (9, 2),
        (10, 5),
        (11, 8),
        (12, 1),
        (13, 4),
        (14, 7),
    ];
    let mut out = vec![KeypointSource::Missing; 25];
    for (k, j) in joints {
        out[k] = KeypointSource::Joint(j);
    }
    for (k, v) in SMPL_VERTEX_KEYPOINTS {
        out[k] = KeypointSource::Vertices(vec![(v, 1.0)]);
    }
    out
}
