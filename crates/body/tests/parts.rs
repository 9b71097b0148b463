//! Body parts, BODY_25 keypoints and the SMPL ↔ SMPL-H conversions.

use behave_body::parts::{FLIP, PART_NAMES, labels_from_weights, part_index};
use behave_body::synthetic::{self, SyntheticSpec};
use behave_body::{BodyParams, Gender, KeypointSource, keypoints, smplh};

#[test]
fn part_names_and_flip_follow_behave() {
    assert_eq!(PART_NAMES.len(), 14);
    assert_eq!(PART_NAMES[0], "head");
    assert_eq!(PART_NAMES[4], "left_midarm");
    assert_eq!(PART_NAMES[11], "torso");
    assert_eq!(PART_NAMES[13], "upper_right_leg");
    for (i, &f) in FLIP.iter().enumerate() {
        assert_eq!(FLIP[f as usize] as usize, i, "flip is an involution");
        // The flipped part is the same part with left and right swapped in its name.
        let swapped =
            PART_NAMES[i].replace("left", "#").replace("right", "left").replace('#', "right");
        assert_eq!(PART_NAMES[f as usize], swapped);
    }
}

#[test]
fn labels_follow_the_dominant_joint() {
    let body = synthetic::body(&SyntheticSpec::small());
    let labels = labels_from_weights(&body).unwrap();
    // Expected part of the vertices dominated by each joint, by anatomy.
    let expect = [
        ("left_shoulder", "left_upperarm"),
        ("right_shoulder", "right_upperarm"),
        ("left_elbow", "left_midarm"),
        ("right_elbow", "right_midarm"),
        ("left_wrist", "left_forearm"),
        ("right_wrist", "right_forearm"),
        ("left_hip", "upper_left_leg"),
        ("right_hip", "upper_right_leg"),
        ("left_knee", "left_leg"),
        ("right_ankle", "right_foot"),
        ("neck", "head"),
        ("spine2", "torso"),
        ("pelvis", "torso"),
    ];
    for (joint, part) in expect {
        let j = body.joint_names.iter().position(|n| n == joint).unwrap() as u16;
        let want = part_index(part).unwrap();
        let mut n = 0;
        for (v, w) in body.weights.iter().enumerate() {
            let top = w.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            if top.0 == j && top.1 > 0.6 {
                assert_eq!(labels[v], want, "vertex {v} dominated by {joint}");
                n += 1;
            }
        }
        assert!(n > 0, "no vertex dominated by {joint}");
    }
    // The synthetic skeleton's weights are left/right symmetric: so are the label counts.
    let mut count = [0usize; 14];
    labels.iter().for_each(|&l| count[l as usize] += 1);
    for i in 0..14 {
        assert_eq!(count[i], count[FLIP[i] as usize], "{}", PART_NAMES[i]);
    }
}

#[test]
fn open_body_labels_cover_every_part_symmetrically() {
    let body = behave_body::open::load(Gender::Neutral).unwrap();
    let labels = labels_from_weights(&body).unwrap();
    let mut count = [0usize; 14];
    labels.iter().for_each(|&l| count[l as usize] += 1);
    for i in 0..14 {
        let (a, b) = (count[i] as f64, count[FLIP[i] as usize] as f64);
        assert!(a > 0.0, "{} empty", PART_NAMES[i]);
        assert!((a - b).abs() <= 0.05 * a.max(b), "{}: {a} vs {b}", PART_NAMES[i]);
    }
}

#[test]
fn keypoints_from_joints_and_vertices() {
    let mut body = synthetic::body(&SyntheticSpec::small());
    let posed = body.forward(&BodyParams::zeros(&body)).unwrap();
    assert_eq!(keypoints(&body, &posed), vec![None; 25]);
    let mut map = vec![KeypointSource::Missing; 25];
    map[1] = KeypointSource::Joint(12);
    map[0] = KeypointSource::Vertices(vec![(3, 0.25), (10, 0.75)]);
    body.keypoints = Some(map);
    body.validate().unwrap();
    let k = keypoints(&body, &posed);
    assert_eq!(k.len(), 25);
    assert_eq!(k[1], Some(posed.joints[12]));
    let want: [f64; 3] =
        std::array::from_fn(|c| 0.25 * posed.vertices[3][c] + 0.75 * posed.vertices[10][c]);
    let got = k[0].unwrap();
    assert!((0..3).all(|c| (got[c] - want[c]).abs() < 1e-15));
    assert!(k[2].is_none());
    let smpl = behave_body::keypoints::smpl_body25();
    assert_eq!(smpl.len(), 25);
    assert_eq!(smpl[8], KeypointSource::Joint(0));
    assert!(smpl.iter().all(|s| *s != KeypointSource::Missing));
}

#[test]
fn smpl_smplh_pose_conversion_matches_behave() {
    let smpl: Vec<f64> = (0..72).map(|i| i as f64 + 1.0).collect();
    let h = smplh::smpl_to_smplh_pose(&smpl);
    assert_eq!(h.len(), 156);
    assert_eq!(&h[..69], &smpl[..69]);
    assert_eq!(&h[111..114], &smpl[69..72]);
    assert!(h[69..111].iter().chain(&h[114..]).all(|&x| x == 0.0));
    assert_eq!(smplh::smplh_to_smpl_pose(&h), smpl);
    let joints: Vec<[f64; 3]> = (0..52).map(|j| [j as f64, 0.0, 0.0]).collect();
    let j24 = smplh::smplh_joints24(&joints).unwrap();
    assert_eq!(j24.len(), 24);
    assert_eq!(j24[22][0], 22.0);
    assert_eq!(j24[23][0], 37.0);
    assert!(smplh::smplh_joints24(&joints[..30]).is_none());
}
