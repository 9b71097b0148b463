//! Converting Anny's A-pose rest shape to SMPL's T-pose: the shoulders, elbows and wrists are
//! rotated (minimal rotations) so that each upper arm, forearm and hand bone points along ±X
//! (left = +X), then the mesh is skinned with SMPL's LBS chain and the merged 24-joint weights.

use super::rig::SMPL_PARENTS;
use nalgebra::{Matrix3, Vector3};

/// `(joint, child, target direction)` for the arm bones straightened into the T-pose.
const ARM_BONES: [(usize, usize, f64); 6] =
    [(16, 18, 1.0), (18, 20, 1.0), (20, 22, 1.0), (17, 19, -1.0), (19, 21, -1.0), (21, 23, -1.0)];

fn v3(p: [f64; 3]) -> Vector3<f64> {
    Vector3::new(p[0], p[1], p[2])
}

/// Local joint rotations that bring the arms of a body with rest joints `joints` into the T-pose.
pub fn tpose_rotations(joints: &[[f64; 3]]) -> Vec<Matrix3<f64>> {
    let mut local = vec![Matrix3::identity(); 24];
    let mut world = vec![Matrix3::identity(); 24];
    for j in 0..24 {
        let parent_world =
            if j == 0 { Matrix3::identity() } else { world[SMPL_PARENTS[j] as usize] };
        if let Some(&(_, child, sx)) = ARM_BONES.iter().find(|b| b.0 == j) {
            let dir = parent_world * (v3(joints[child]) - v3(joints[j]));
            let target = Vector3::new(sx, 0.0, 0.0);
            let rot = nalgebra::Rotation3::rotation_between(&dir, &target)
                .map_or(Matrix3::identity(), |r| *r.matrix());
            local[j] = parent_world.transpose() * rot * parent_world;
        }
        world[j] = parent_world * local[j];
    }
    local
}

/// SMPL's LBS with local rotations `rots` about rest joints `joints`: returns the posed
/// vertices and posed joints (no pose correctives, no translation).
pub fn skin(
    verts: &[[f64; 3]],
    joints: &[[f64; 3]],
    weights: &[Vec<(u16, f64)>],
    rots: &[Matrix3<f64>],
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let nj = joints.len();
    let mut gr = vec![Matrix3::identity(); nj];
    let mut gt = vec![Vector3::zeros(); nj];
    for j in 0..nj {
        let jj = v3(joints[j]);
        if j == 0 {
            gr[0] = rots[0];
            gt[0] = jj;
        } else {
            let p = SMPL_PARENTS[j] as usize;
            gr[j] = gr[p] * rots[j];
            gt[j] = gr[p] * (jj - v3(joints[p])) + gt[p];
        }
    }
    // Skinning transforms A_k = [G_R | G_t − G_R J_k].
    let at: Vec<Vector3<f64>> = (0..nj).map(|j| gt[j] - gr[j] * v3(joints[j])).collect();
    let posed: Vec<[f64; 3]> = verts
        .iter()
        .zip(weights)
        .map(|(v, w)| {
            let x = v3(*v);
            let mut out = Vector3::zeros();
            for &(j, wt) in w {
                let j = j as usize;
                out += wt * (gr[j] * x + at[j]);
            }
            [out.x, out.y, out.z]
        })
        .collect();
    let pj = gt.iter().map(|t| [t.x, t.y, t.z]).collect();
    (posed, pj)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm_joints() -> Vec<[f64; 3]> {
        // A toy A-posed skeleton: arms 50° below horizontal, slightly forward.
        let mut j = vec![[0.0, 0.0, 0.0]; 24];
        let c = (50f64).to_radians();
        for (s, ids) in [(1.0, [16, 18, 20, 22]), (-1.0, [17, 19, 21, 23])] {
            let mut p = [s * 0.2, 0.5, 0.0];
            for (k, &i) in ids.iter().enumerate() {
                j[i] = p;
                let len = [0.28, 0.25, 0.08, 0.0][k];
                p = [p[0] + s * len * c.cos(), p[1] - len * c.sin(), p[2] + 0.02 * len];
            }
        }
        for (i, y) in [(12, 0.6), (13, 0.5), (14, 0.5), (15, 0.7), (9, 0.4), (6, 0.3), (3, 0.1)] {
            j[i] = [0.0, y, 0.0];
        }
        j[13][0] = 0.05;
        j[14][0] = -0.05;
        j
    }

    #[test]
    fn arms_end_up_along_x_and_lengths_are_kept() {
        let j = arm_joints();
        let rots = tpose_rotations(&j);
        let w: Vec<Vec<(u16, f64)>> = (0..24).map(|k| vec![(k as u16, 1.0)]).collect();
        let (pv, pj) = skin(&j, &j, &w, &rots);
        for (a, b, s) in ARM_BONES {
            let d = v3(pj[b]) - v3(pj[a]);
            let len = (v3(j[b]) - v3(j[a])).norm();
            assert!((d.norm() - len).abs() < 1e-12);
            assert!((d.x - s * len).abs() < 1e-9, "bone {a}->{b}: {d:?}");
        }
        // A vertex rigidly bound to joint k sits at that posed joint.
        for k in 0..24 {
            assert!((v3(pv[k]) - v3(pj[k])).norm() < 1e-12);
        }
        for r in rots {
            assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        }
    }
}
