//! Initialisation: multi-view keypoint triangulation (DLT), the body's global pose from torso
//! keypoints (rigid Procrustes against the rest-pose keypoints), and object pose hypotheses from
//! the principal axes of its point cloud.

use behave_geom::{Camera, Rigid, rotation};
use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};

use crate::model::{BodyModel, Eval};
use crate::params::State;
use crate::terms::keypoints2d::View;
use crate::terms::points::keypoint_position;

/// BODY_25 torso keypoints used for the global pose: Neck, RShoulder, LShoulder, MidHip, RHip, LHip.
pub const TORSO: [usize; 6] = [1, 2, 5, 8, 9, 12];

/// A triangulated keypoint: world position (metres) and the mean confidence of its detections.
pub type Triangulated = Option<([f64; 3], f64)>;

/// Triangulates each keypoint from every view where its confidence is `≥ min_conf` (at least two
/// views) by the linear DLT on undistorted normalised rays, weighting each view's two equations
/// by its confidence. Points behind a camera or with a mean reprojection error above 25 px are
/// rejected.
pub fn triangulate(views: &[View], count: usize, min_conf: f64) -> Vec<Triangulated> {
    (0..count)
        .map(|k| {
            let obs: Vec<(&Camera, [f64; 2], f64)> = views
                .iter()
                .filter_map(|v| {
                    let d = v.keypoints.get(k)?;
                    if d[2] >= min_conf && d.iter().all(|x| x.is_finite()) {
                        let ray = v.camera.intrinsics.pixel_ray([d[0], d[1]])?;
                        Some((&v.camera, ray, d[2]))
                    } else {
                        None
                    }
                })
                .collect();
            if obs.len() < 2 {
                return None;
            }
            let mut a = DMatrix::zeros(2 * obs.len(), 4);
            for (i, (cam, ray, c)) in obs.iter().enumerate() {
                // world → camera: X_c = Rᵀ (X − t)
                let rt = cam.cam_to_world.r.transpose();
                let tt = -rt * cam.cam_to_world.t;
                let p = |row: usize| [rt[(row, 0)], rt[(row, 1)], rt[(row, 2)], tt[row]];
                let (p1, p2, p3) = (p(0), p(1), p(2));
                for j in 0..4 {
                    a[(2 * i, j)] = c * (ray[0] * p3[j] - p1[j]);
                    a[(2 * i + 1, j)] = c * (ray[1] * p3[j] - p2[j]);
                }
            }
            let svd = a.svd(false, true);
            let vt = svd.v_t?;
            let (imin, _) = svd
                .singular_values
                .iter()
                .enumerate()
                .fold((0, f64::INFINITY), |b, (i, &s)| if s < b.1 { (i, s) } else { b });
            let h = vt.row(imin);
            if h[3].abs() < 1e-12 {
                return None;
            }
            let x = Vector3::new(h[0] / h[3], h[1] / h[3], h[2] / h[3]);
            let mut err = 0.0;
            for v in views {
                let Some(d) = v.keypoints.get(k) else { continue };
                if d[2] < min_conf {
                    continue;
                }
                let pc = v.camera.world_to_cam(&x);
                if pc.z <= 0.0 {
                    return None;
                }
                let uv = v.camera.project_world(&x)?;
                err += ((uv[0] - d[0]).powi(2) + (uv[1] - d[1]).powi(2)).sqrt() * 2048.0
                    / v.camera.intrinsics.width.max(1) as f64;
            }
            if err / obs.len() as f64 > 25.0 {
                return None;
            }
            let conf = obs.iter().map(|o| o.2).sum::<f64>() / obs.len() as f64;
            Some((x.into(), conf))
        })
        .collect()
}

/// The rotation BEHAVE's fitter starts from (`pose[0] = π` about x): the model's +Y (up) maps to
/// the camera's −Y (the Kinect's y points down) and the body faces the k1 camera.
pub fn upright_rotation() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// Sets the body's global orientation to `r` and its translation so that the root joint lands
/// at `root` (SMPL rotates about the root joint: `J₀' = J₀ + trans`).
pub fn place_body(model: &dyn BodyModel, state: &mut State, r: &Matrix3<f64>, root: &Vector3<f64>) {
    let l = model.layout();
    let w = rotation::log(r);
    state.body[..3].copy_from_slice(w.as_slice());
    let mut probe = state.clone();
    probe.body[l.trans_start()..l.body_len()].fill(0.0);
    if let Ok(p) = model.forward(&probe.body)
        && let Some(j0) = p.joints.first()
    {
        for c in 0..3 {
            state.body[l.trans_start() + c] = root[c] - j0[c];
        }
    }
}

/// Further cold-start global orientations besides `r0` (the torso fit or the upright start):
/// `r0` turned half a turn about its own vertical axis (the body's up, model +Y, mapped by
/// `r0`), and, with at least 10 person points, the body upright (model +Y along the world's up,
/// −y, tilted onto the cloud's long axis) facing either way along the cloud's thinnest principal
/// axis. Each is a proper rotation.
pub fn facing_hypotheses(r0: &Matrix3<f64>, person: &[[f64; 3]]) -> Vec<Matrix3<f64>> {
    let up0 = r0 * Vector3::y();
    let mut out = vec![rotation::exp(&(up0.normalize() * std::f64::consts::PI)) * r0];
    if person.len() >= 10
        && let Some((_, axes, _)) = principal_axes(person)
    {
        let mut up: Vector3<f64> = axes.column(0).into();
        if up.y > 0.0 {
            up = -up; // world up is −y
        }
        let depth: Vector3<f64> = axes.column(2).into();
        for sign in [1.0, -1.0] {
            let fwd = (depth * sign - up * up.dot(&(depth * sign))).normalize();
            let x = up.cross(&fwd);
            // Columns: where the model's x, y (up) and z (forward) axes go.
            let r = Matrix3::from_columns(&[x, up, fwd]);
            if r.iter().all(|v| v.is_finite()) && (r.determinant() - 1.0).abs() < 1e-6 {
                out.push(r);
            }
        }
    }
    out
}

/// The global orientation implied by the network's canonical (rest-pose) correspondences:
/// `Rigid::fit` of the canonical points onto the observed ones. None below 50 points.
pub fn facing_from_correspondences(g: &crate::guidance::Guidance) -> Option<Matrix3<f64>> {
    if g.human.len() < 50 {
        return None;
    }
    let src: Vec<[f64; 3]> = g.human.iter().map(|h| h.canonical).collect();
    let dst: Vec<[f64; 3]> = g.human.iter().map(|h| h.position).collect();
    let r = Rigid::fit(&src, &dst).ok()?.r;
    r.iter().all(|x| x.is_finite()).then_some(r)
}

/// Global orientation and root position from triangulated torso keypoints: `Rigid::fit` of the
/// rest-pose torso keypoints (zero pose, current betas) onto the triangulated ones. Needs ≥ 3.
pub fn global_from_torso(
    model: &dyn BodyModel,
    state: &State,
    tri: &[Triangulated],
) -> Option<Rigid> {
    let mut rest_state = state.clone();
    let l = model.layout();
    rest_state.body[..3 * l.joints].fill(0.0);
    rest_state.body[l.trans_start()..l.body_len()].fill(0.0);
    let e = Eval::new(model, &rest_state, true, None).ok()?;
    let defs = model.keypoints();
    let (mut src, mut dst) = (Vec::new(), Vec::new());
    for &k in &TORSO {
        let (Some(def), Some(Some((x, _)))) = (defs.get(k), tri.get(k)) else { continue };
        if let Some(p) = keypoint_position(&e, def) {
            src.push(p);
            dst.push(*x);
        }
    }
    if src.len() < 3 {
        return None;
    }
    let rig = Rigid::fit(&src, &dst).ok()?;
    // Map the rest root joint through the fit to get the root target.
    let j0 = Vector3::from(*e.body.joints.first()?);
    Some(Rigid::new(rig.r, rig.apply(&j0)))
}

/// Principal axes of a point set: `(centroid, axes as columns sorted by decreasing variance,
/// variances)`. `None` for fewer than 3 points.
pub fn principal_axes(points: &[[f64; 3]]) -> Option<(Vector3<f64>, Matrix3<f64>, Vector3<f64>)> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + Vector3::from(*p)) / n;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = Vector3::from(*p) - c;
        cov += d * d.transpose() / n;
    }
    let eig = SymmetricEigen::new(cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let axes = Matrix3::from_columns(&[
        eig.eigenvectors.column(idx[0]).into_owned(),
        eig.eigenvectors.column(idx[1]).into_owned(),
        eig.eigenvectors.column(idx[2]).into_owned(),
    ]);
    let var =
        Vector3::new(eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]], eig.eigenvalues[idx[2]]);
    Some((c, axes, var))
}

/// Object rotation hypotheses mapping the template's principal axes `a` onto the scan's `b`:
/// `R = B S P Aᵀ` for the 4 sign patterns `S` that make `R` proper, and for every permutation
/// `P` of axes whose variances are within 30% of each other in either set (near-symmetric
/// objects, or partial views where the order of the axes is unreliable). Deduplicated.
pub fn rotation_hypotheses(
    a: &Matrix3<f64>,
    var_a: &Vector3<f64>,
    b: &Matrix3<f64>,
    var_b: &Vector3<f64>,
) -> Vec<Matrix3<f64>> {
    let close = |v: &Vector3<f64>, i: usize, j: usize| {
        let (x, y) = (v[i].max(1e-12), v[j].max(1e-12));
        x.max(y) / x.min(y) < 1.3
    };
    let perms: [[usize; 3]; 6] = [[0, 1, 2], [1, 0, 2], [0, 2, 1], [2, 1, 0], [1, 2, 0], [2, 0, 1]];
    let mut out: Vec<Matrix3<f64>> = Vec::new();
    for p in perms {
        // A permutation is allowed when every moved axis is close in variance to where it goes.
        let ok = (0..3).all(|i| p[i] == i || close(var_a, i, p[i]) || close(var_b, i, p[i]));
        if !ok {
            continue;
        }
        let pa = Matrix3::from_columns(&[a.column(p[0]), a.column(p[1]), a.column(p[2])]);
        for s in [[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]] {
            let sm = Matrix3::from_diagonal(&Vector3::new(s[0], s[1], 1.0));
            let mut r = b * sm * pa.transpose();
            if r.determinant() < 0.0 {
                let sm = Matrix3::from_diagonal(&Vector3::new(s[0], s[1], -1.0));
                r = b * sm * pa.transpose();
            }
            let r = rotation::project_to_so3(&r);
            if !out.iter().any(|q| (q - r).norm() < 1e-6) {
                out.push(r);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_geom::Intrinsics;

    #[test]
    fn dlt_recovers_a_point_seen_by_two_cameras() {
        let k = Intrinsics::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0);
        let c0 = Camera::new(k, Rigid::identity());
        let r1 = rotation::exp(&Vector3::new(0.0, -0.6, 0.0));
        let c1 = Camera::new(k, Rigid::new(r1, Vector3::new(1.5, 0.0, 0.5)));
        let x = Vector3::new(0.2, -0.3, 2.5);
        let views: Vec<View> = [c0, c1]
            .into_iter()
            .map(|cam| {
                let uv = cam.project_world(&x).unwrap();
                View { camera: cam, keypoints: vec![[uv[0], uv[1], 0.9], [1.0, 1.0, 0.1]] }
            })
            .collect();
        let t = triangulate(&views, 2, 0.3);
        let (p, c) = t[0].unwrap();
        assert!((Vector3::from(p) - x).norm() < 1e-9 && (c - 0.9).abs() < 1e-12);
        assert!(t[1].is_none(), "low-confidence keypoint must not triangulate");
    }

    #[test]
    fn hypotheses_contain_the_true_rotation() {
        let pts: Vec<[f64; 3]> = (0..200)
            .map(|i| {
                let f = i as f64;
                [(f * 0.37).sin() * 0.5, (f * 0.91).cos() * 0.2, (f * 1.7).sin() * 0.05]
            })
            .collect();
        let r = rotation::exp(&Vector3::new(0.4, -1.2, 2.0));
        let moved: Vec<[f64; 3]> = pts.iter().map(|p| (r * Vector3::from(*p)).into()).collect();
        let (_, a, va) = principal_axes(&pts).unwrap();
        let (_, b, vb) = principal_axes(&moved).unwrap();
        let h = rotation_hypotheses(&a, &va, &b, &vb);
        assert!(h.len() >= 4);
        assert!(h.iter().any(|q| (q - r).norm() < 1e-6), "true rotation not among hypotheses");
        assert!(h.iter().all(|q| (q.determinant() - 1.0).abs() < 1e-9));
    }
}
