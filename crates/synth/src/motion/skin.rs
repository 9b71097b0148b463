//! Linear blend skinning of one subject with its shape applied once: the simulator poses the
//! body several times per instant, and [`Body::forward`] would redo the shape blend (and the
//! joint regression) every time. Same result as [`Body::forward`] (tested to 1e-9 m).

use crate::skeleton::{JointFrames, Skeleton};
use behave_body::Body;
use behave_geom::rotation;
use nalgebra::Vector3;

/// A body with fixed shape, ready to skin.
pub struct Skinner<'a> {
    /// Shaped rest vertices.
    rest: Vec<Vector3<f64>>,
    /// Shaped rest joints.
    joints: Vec<Vector3<f64>>,
    /// Per vertex: its range in `wj`/`ww`.
    spans: Vec<(u32, u32)>,
    wj: Vec<u16>,
    ww: Vec<f64>,
    /// Pose correctives (empty for bodies without them), layout of [`Body::posedirs`].
    posedirs: &'a [f64],
}

impl<'a> Skinner<'a> {
    /// Prepares `body` with shape `betas` (`skel` = [`Skeleton::new`] of the same).
    pub fn new(body: &'a Body, betas: &[f64], skel: &Skeleton) -> Skinner<'a> {
        let k = body.num_betas;
        let mut b = betas.to_vec();
        b.resize(k, 0.0);
        let rest = body
            .v_template
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let s = &body.shapedirs[v * 3 * k..(v + 1) * 3 * k];
                Vector3::from_fn(|c, _| {
                    p[c] + s[c * k..(c + 1) * k].iter().zip(&b).map(|(x, y)| x * y).sum::<f64>()
                })
            })
            .collect();
        let mut spans = Vec::with_capacity(body.weights.len());
        let (mut wj, mut ww) = (Vec::new(), Vec::new());
        for w in &body.weights {
            let s = wj.len() as u32;
            for &(j, x) in w {
                wj.push(j);
                ww.push(x);
            }
            spans.push((s, wj.len() as u32));
        }
        Skinner { rest, joints: skel.rest.clone(), spans, wj, ww, posedirs: &body.posedirs }
    }

    /// Posed vertices for `pose` whose forward kinematics (with the translation) is `fk`.
    pub fn skin(&self, pose: &[f64], fk: &JointFrames) -> Vec<[f64; 3]> {
        let nj = self.joints.len();
        let feature: Vec<f64> = if self.posedirs.is_empty() {
            Vec::new()
        } else {
            (1..nj)
                .flat_map(|j| {
                    let r =
                        rotation::exp(&Vector3::new(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]));
                    (0..9).map(move |i| r[(i / 3, i % 3)] - if i % 4 == 0 { 1.0 } else { 0.0 })
                })
                .collect()
        };
        let np = feature.len();
        // Per joint: x ↦ R x + t with t = p − R J.
        let t: Vec<Vector3<f64>> =
            (0..nj).map(|j| fk.pos[j] - fk.rot[j] * self.joints[j]).collect();
        self.rest
            .iter()
            .enumerate()
            .map(|(v, x)| {
                let mut x = *x;
                if np > 0 {
                    let pd = &self.posedirs[v * 3 * np..(v + 1) * 3 * np];
                    for c in 0..3 {
                        x[c] += pd[c * np..(c + 1) * np]
                            .iter()
                            .zip(&feature)
                            .map(|(a, b)| a * b)
                            .sum::<f64>();
                    }
                }
                let (s, e) = self.spans[v];
                let mut y = Vector3::zeros();
                for i in s as usize..e as usize {
                    let j = self.wj[i] as usize;
                    y += (fk.rot[j] * x + t[j]) * self.ww[i];
                }
                [y.x, y.y, y.z]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capsule::capsule_body;
    use crate::skeleton::Posture;
    use behave_body::{BodyParams, Gender};

    #[test]
    fn skinning_equals_the_body_forward_pass() {
        for body in [capsule_body(Gender::Female), behave_body::open::load(Gender::Male).unwrap()] {
            let betas = vec![0.8, -0.5, 0.3];
            let skel = Skeleton::new(&body, &betas).unwrap();
            let skin = Skinner::new(&body, &betas, &skel);
            let post = Posture {
                pelvis_pitch: 0.4,
                spine_flex: 0.3,
                hip_flex: [0.9, 0.2],
                knee_flex: [1.2, 0.1],
                elbow_flex: [1.0, 0.4],
                ..Posture::standing()
            };
            let pose = post.pose(&Vector3::new(2.0, 0.3, -0.2));
            let trans = Vector3::new(0.2, -0.4, 2.1);
            let mine = skin.skin(&pose, &skel.fk(&pose, &trans));
            let mut p = BodyParams::zeros(&body);
            p.pose = pose.clone();
            p.betas = betas.iter().copied().take(body.num_betas).collect();
            p.trans = trans.into();
            let theirs = body.forward(&p).unwrap().vertices;
            let worst = mine
                .iter()
                .zip(&theirs)
                .map(|(a, b)| (Vector3::from(*a) - Vector3::from(*b)).norm())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "{}: {worst} m", body.name);
        }
    }
}
