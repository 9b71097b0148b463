//! Plausibility of a finished fit: a result that no camera pair sees, or that lies far from its
//! own input cloud, is never reported `ok` (a damaged calibration or input can make the solver
//! converge to a number that looks fine). The tracker marks such a frame `suspect` and lists
//! the reasons in `fit_info.json` and on the console.

use behave_geom::nalgebra::Vector3;

use crate::terms::keypoints2d::View;

/// Largest accepted distance, metres, between the centre of a fitted mesh and the centre of
/// the cloud it was fitted to. A person's or object's cloud (the visible side) is offset from
/// the mesh centre by at most its half-size, ~ 0.3 m.
pub const MAX_CENTRE_OFFSET_M: f64 = 0.5;

/// Share of the image a point may lie outside the frame and still count as seen (10%).
const MARGIN: f64 = 0.1;

fn centre(points: &[[f64; 3]]) -> Option<Vector3<f64>> {
    let finite: Vec<&[f64; 3]> =
        points.iter().filter(|p| p.iter().all(|x| x.is_finite())).collect();
    if finite.is_empty() {
        return None;
    }
    let s = finite.iter().fold(Vector3::zeros(), |a, p| a + Vector3::new(p[0], p[1], p[2]));
    Some(s / finite.len() as f64)
}

/// Number of `views` whose camera sees `p` (in front of it, inside the image up to a margin).
fn seen_by(p: &Vector3<f64>, views: &[View]) -> usize {
    views
        .iter()
        .filter(|v| {
            let k = &v.camera.intrinsics;
            let (w, h) = (k.width as f64, k.height as f64);
            v.camera.project_world(p).is_some_and(|[u, vv]| {
                (-MARGIN * w..=(1.0 + MARGIN) * w).contains(&u)
                    && (-MARGIN * h..=(1.0 + MARGIN) * h).contains(&vv)
            })
        })
        .count()
}

/// The reasons a fit of `what` (`body` / `object`) with mesh vertices `mesh` is implausible
/// given its input `cloud` and the cameras of the frame (`views`): its centre is not finite,
/// is seen by fewer cameras than the cloud's centre (at most 2 needed; 1 without a cloud), or
/// lies more than [`MAX_CENTRE_OFFSET_M`]
/// from the cloud's centre. Empty when plausible (or when there is nothing to compare with).
pub fn check(what: &str, mesh: &[[f64; 3]], cloud: &[[f64; 3]], views: &[View]) -> Vec<String> {
    let mut out = Vec::new();
    let Some(c) = centre(mesh) else {
        if !mesh.is_empty() {
            out.push(format!("{what}: fitted mesh is not finite"));
        }
        return out;
    };
    // Seen by at least as many cameras (up to 2) as see the centre of its own input cloud (one
    // when there is no cloud): a fit where its data is, in view, is never flagged for it.
    let need = match centre(cloud) {
        Some(cc) => seen_by(&cc, views).min(2),
        None => views.len().min(1),
    };
    let seen = seen_by(&c, views);
    if seen < need {
        out.push(format!(
            "{what}: fitted at ({:.3e}, {:.3e}, {:.3e}) m, seen by {seen} of {} cameras \
             (outside the cameras' shared view)",
            c.x,
            c.y,
            c.z,
            views.len()
        ));
    }
    if let Some(cc) = centre(cloud) {
        let d = (c - cc).norm();
        if d > MAX_CENTRE_OFFSET_M {
            out.push(format!(
                "{what}: fitted {d:.2} m from the centre of its input cloud \
                 (more than {MAX_CENTRE_OFFSET_M} m)"
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_geom::{Camera, Intrinsics, Rigid};

    fn views() -> Vec<View> {
        let k = Intrinsics::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0);
        let left = Rigid::identity();
        let mut right = Rigid::identity();
        right.t = Vector3::new(1.0, 0.0, 0.0);
        [left, right]
            .into_iter()
            .map(|t| View { camera: Camera::new(k, t), keypoints: Vec::new() })
            .collect()
    }

    #[test]
    fn plausible_fits_pass_and_far_or_unseen_ones_are_named() {
        let cloud: Vec<[f64; 3]> = (0..10).map(|i| [0.5 + 0.01 * i as f64, 0.0, 2.5]).collect();
        let near: Vec<[f64; 3]> = cloud.iter().map(|p| [p[0], p[1] + 0.1, p[2] + 0.1]).collect();
        assert!(check("body", &near, &cloud, &views()).is_empty());
        // 1 m beside its cloud but still in view: far from the input.
        let beside: Vec<[f64; 3]> = cloud.iter().map(|p| [p[0], p[1] - 1.0, p[2]]).collect();
        let r = check("body", &beside, &cloud, &views());
        assert_eq!(r.len(), 1, "{r:?}");
        assert!(r[0].contains("from the centre of its input cloud"), "{r:?}");
        // Behind the cameras: unseen and far.
        let behind: Vec<[f64; 3]> = cloud.iter().map(|p| [p[0], p[1], -p[2]]).collect();
        let r = check("object", &behind, &cloud, &views());
        assert_eq!(r.len(), 2, "{r:?}");
        assert!(r[0].contains("seen by 0 of 2 cameras"), "{r:?}");
        // 1e12 m away (a calibration in the wrong units), no cloud to compare with.
        let far = vec![[1e12, 0.0, 1e12]];
        assert!(check("body", &far, &[], &views())[0].contains("shared view"));
        assert!(check("body", &[[f64::NAN; 3]], &cloud, &views())[0].contains("not finite"));
    }
}
