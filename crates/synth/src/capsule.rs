//! A small procedural body on SMPL's 24-joint tree ("capsule body"): one capsule per bone,
//! a head sphere, rigid skinning. About 2000 vertices.
//!
//! It exists so the simulator's tests run fast and independently of the open default body, and
//! as a preview body (`behave synth --body capsule`). It is a valid [`Body`] (kind `Open`,
//! SMPL axes: Y up, facing +Z, T-pose), with BEHAVE's 14 part labels and BODY_25 keypoints, and
//! two shape directions: beta 0 scales height by 4 % per unit, beta 1 scales girth by 6 %.
//! Rest joints approximate SMPL's male template (height 1.70 m).

use crate::objects::prims::{Surface, lathe, sphere, y_to};
use behave_body::{Body, BodyKind, Gender, KeypointSource};
use nalgebra::Vector3;

pub use behave_body::smpl_tree::{SMPL_JOINT_NAMES, SMPL_PARENTS};

/// Rest joint positions (metres, SMPL frame), roughly SMPL's male template.
const JOINTS: [[f64; 3]; 24] = [
    [0.0, 0.0, 0.0],
    [0.07, -0.09, 0.0],
    [-0.07, -0.09, 0.0],
    [0.0, 0.11, -0.01],
    [0.10, -0.48, 0.0],
    [-0.10, -0.48, 0.0],
    [0.0, 0.24, 0.0],
    [0.09, -0.88, -0.03],
    [-0.09, -0.88, -0.03],
    [0.0, 0.31, 0.01],
    [0.11, -0.94, 0.10],
    [-0.11, -0.94, 0.10],
    [0.0, 0.52, 0.0],
    [0.07, 0.43, 0.0],
    [-0.07, 0.43, 0.0],
    [0.0, 0.60, 0.03],
    [0.18, 0.45, 0.0],
    [-0.18, 0.45, 0.0],
    [0.44, 0.45, 0.0],
    [-0.44, 0.45, 0.0],
    [0.68, 0.45, 0.0],
    [-0.68, 0.45, 0.0],
    [0.77, 0.45, 0.0],
    [-0.77, 0.45, 0.0],
];

/// Capsule radius of the bone ending at joint `j` (skinned to its parent), metres.
fn radius(j: usize) -> f64 {
    match j {
        3 | 6 => 0.125,
        9 => 0.13,
        12 => 0.06,
        1 | 2 => 0.085,
        4 | 5 => 0.07,
        7 | 8 => 0.05,
        10 | 11 => 0.04,
        13 | 14 => 0.06,
        16 | 17 => 0.055,
        18 | 19 => 0.048,
        20 | 21 => 0.038,
        22 | 23 => 0.034,
        _ => 0.05,
    }
}

/// BEHAVE part label (reference `behave_format.md` §4) of the vertices skinned to joint `j`.
fn part_of(j: usize) -> u8 {
    match j {
        12 | 15 => 0,
        7 | 10 => 1,
        20 | 22 => 2,
        4 => 3,
        18 => 4,
        16 => 5,
        8 | 11 => 6,
        21 | 23 => 7,
        5 => 8,
        19 => 9,
        17 => 10,
        1 => 12,
        2 => 13,
        _ => 11,
    }
}

/// A capsule of radius `r` along local y from 0 to `len`.
fn capsule(r: f64, len: f64, edge: f64) -> Surface {
    let k = 4;
    let mut prof = vec![[0.0, -r]];
    for i in 1..k {
        let a = std::f64::consts::FRAC_PI_2 * i as f64 / k as f64;
        prof.push([r * a.sin(), -r * a.cos()]);
    }
    prof.push([r, 0.0]);
    prof.push([r, len]);
    for i in 1..k {
        let a = std::f64::consts::FRAC_PI_2 * i as f64 / k as f64;
        prof.push([r * a.cos(), len + r * a.sin()]);
    }
    prof.push([0.0, len + r]);
    lathe(&prof, edge, false)
}

/// Builds the capsule body of `gender` (the female variant is 6 % smaller and narrower).
pub fn capsule_body(gender: Gender) -> Body {
    let s = if gender == Gender::Female { 0.94 } else { 1.0 };
    let joints: Vec<Vector3<f64>> = JOINTS.iter().map(|p| Vector3::from(*p) * s).collect();
    let mut v: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut owner: Vec<usize> = Vec::new();
    let mut add = |surf: Surface, r: nalgebra::Matrix3<f64>, t: Vector3<f64>, j: usize| {
        let base = v.len() as u32;
        for p in &surf.vertices {
            let q = r * Vector3::from(*p) + t;
            v.push([q.x, q.y, q.z]);
            owner.push(j);
        }
        faces.extend(surf.faces.iter().map(|f| [f[0] + base, f[1] + base, f[2] + base]));
    };
    for j in 1..24 {
        if j == 15 {
            continue;
        }
        let p = SMPL_PARENTS[j] as usize;
        let d = joints[j] - joints[p];
        let r = radius(j) * if gender == Gender::Female { 0.95 } else { 1.0 };
        add(capsule(r, d.norm(), 0.045), y_to([d.x, d.y, d.z]), joints[p], p);
    }
    let head = joints[15] + Vector3::new(0.0, 0.06, 0.0) * s;
    add(sphere(0.105 * s, 0.04), nalgebra::Matrix3::identity(), head, 15);
    // Marker vertices (unreferenced by faces): joints for the regressor, then keypoint sites.
    let markers: Vec<(Vector3<f64>, usize)> = {
        let mut m: Vec<(Vector3<f64>, usize)> = (0..24).map(|j| (joints[j], j)).collect();
        let h = |x: f64, y: f64, z: f64| (head + Vector3::new(x, y, z) * s, 15usize);
        m.push(h(0.0, -0.01, 0.105)); // 24 nose
        m.push(h(-0.035, 0.025, 0.09)); // 25 right eye
        m.push(h(0.035, 0.025, 0.09)); // 26 left eye
        m.push(h(-0.10, 0.0, 0.0)); // 27 right ear
        m.push(h(0.10, 0.0, 0.0)); // 28 left ear
        for (side, ankle) in [(1.0, 7usize), (-1.0, 8usize)] {
            let a = joints[ankle];
            let f = |x: f64, z: f64| (a + Vector3::new(side * x, -0.08 * s, z * s), ankle);
            m.push(f(0.0, 0.17)); // big toe
            m.push(f(0.05, 0.15)); // small toe
            m.push(f(0.0, -0.06)); // heel
        }
        m
    };
    let first_marker = v.len() as u32;
    for (p, j) in &markers {
        v.push([p.x, p.y, p.z]);
        owner.push(*j);
    }
    let nv = v.len();
    let num_betas = 10;
    let mut shapedirs = vec![0.0; nv * 3 * num_betas];
    for (i, p) in v.iter().enumerate() {
        shapedirs[(i * 3 + 1) * num_betas] = 0.04 * p[1];
        shapedirs[(i * 3) * num_betas + 1] = 0.06 * p[0];
        shapedirs[(i * 3 + 2) * num_betas + 1] = 0.06 * p[2];
    }
    let mk = |i: u32| KeypointSource::Vertices(vec![(first_marker + i, 1.0)]);
    let keypoints = vec![
        mk(24),
        KeypointSource::Joint(12),
        KeypointSource::Joint(17),
        KeypointSource::Joint(19),
        KeypointSource::Joint(21),
        KeypointSource::Joint(16),
        KeypointSource::Joint(18),
        KeypointSource::Joint(20),
        KeypointSource::Joint(0),
        KeypointSource::Joint(2),
        KeypointSource::Joint(5),
        KeypointSource::Joint(8),
        KeypointSource::Joint(1),
        KeypointSource::Joint(4),
        KeypointSource::Joint(7),
        mk(25),
        mk(26),
        mk(27),
        mk(28),
        mk(29),
        mk(30),
        mk(31),
        mk(32),
        mk(33),
        mk(34),
    ];
    Body {
        name: format!("capsule-{}", if gender == Gender::Female { "female" } else { "male" }),
        kind: BodyKind::Open,
        gender,
        v_template: v,
        faces,
        num_betas,
        shapedirs,
        posedirs: Vec::new(),
        j_regressor: (0..24).map(|j| vec![(first_marker + j as u32, 1.0)]).collect(),
        weights: owner.iter().map(|&j| vec![(j as u16, 1.0)]).collect(),
        parents: SMPL_PARENTS.to_vec(),
        joint_names: SMPL_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        part_labels: Some(owner.iter().map(|&j| part_of(j)).collect()),
        keypoints: Some(keypoints),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsule_body_is_valid_and_human_sized() {
        for g in [Gender::Male, Gender::Female] {
            let b = capsule_body(g);
            b.validate().unwrap();
            let h = b.rest_height();
            assert!(h > 1.55 && h < 1.80, "height {h}");
            assert!(b.num_vertices() < 4000);
            assert_eq!(b.keypoints.as_ref().map(|k| k.len()), Some(25));
        }
    }
}
