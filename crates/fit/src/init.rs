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

/// Depth (metres) of a keypoint behind the visible surface it was lifted onto by
/// [`lift_single_view`]: BODY_25 keypoints are joints, a few centimetres inside the body.
pub const LIFT_DEPTH: f64 = 0.04;

/// Largest distance (metres) of a person point from a keypoint's viewing ray for it to count as
/// the surface that keypoint was seen on ([`lift_single_view`]).
pub const LIFT_RAY_RADIUS: f64 = 0.025;

/// Lifts the keypoints that [`triangulate`] could not place (seen in one view only: a 1-camera
/// rig, or a keypoint the other cameras missed) onto the person cloud: along the keypoint's
/// viewing ray from its most confident view, the front surface (the 10th percentile of the
/// depths along the ray of the person points within [`LIFT_RAY_RADIUS`] of it, at least 3
/// points) plus [`LIFT_DEPTH`]. Each lifted keypoint keeps half its detection confidence, since
/// its depth is only as good as the surface guess (a keypoint hidden behind the body's own near
/// side lands on that side). Keypoints already triangulated are left as they are. Returns how
/// many were lifted.
pub fn lift_single_view(
    views: &[View],
    tri: &mut [Triangulated],
    person: &[[f64; 3]],
    min_conf: f64,
) -> usize {
    let mut lifted = 0;
    for (k, slot) in tri.iter_mut().enumerate() {
        if slot.is_some() {
            continue;
        }
        let best = views
            .iter()
            .filter_map(|v| {
                let d = v.keypoints.get(k)?;
                (d[2] >= min_conf && d.iter().all(|x| x.is_finite())).then_some((v, *d))
            })
            .max_by(|a, b| a.1[2].total_cmp(&b.1[2]));
        let Some((view, det)) = best else { continue };
        let Some(ray) = view.camera.intrinsics.pixel_ray([det[0], det[1]]) else { continue };
        let c = view.camera.centre();
        let dir = (view.camera.cam_to_world.r * Vector3::new(ray[0], ray[1], 1.0)).normalize();
        let mut along: Vec<f64> = person
            .iter()
            .filter_map(|p| {
                let q = Vector3::from(*p) - c;
                let t = q.dot(&dir);
                (t > 0.0 && (q - dir * t).norm() < LIFT_RAY_RADIUS).then_some(t)
            })
            .collect();
        if along.len() < 3 {
            continue;
        }
        along.sort_by(f64::total_cmp);
        let front = along[along.len() / 10];
        let x = c + dir * (front + LIFT_DEPTH);
        if x.iter().all(|v| v.is_finite()) {
            *slot = Some((x.into(), 0.5 * det[2]));
            lifted += 1;
        }
    }
    lifted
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

/// Share of the closest-point pairs an [`icp`] iteration keeps (the nearest ones).
pub const ICP_KEEP: f64 = 0.8;

/// Trimmed point-to-point ICP of a scan (world metres) onto a template (`index` over the
/// centred template mesh), from the pose `(r, t)` (world ← template: `x ↦ r x + t`): each of
/// `iters` iterations maps the scan into the template frame, takes each point's closest
/// template surface point, keeps the nearest [`ICP_KEEP`] of the pairs and replaces the pose by
/// their rigid Procrustes fit. A cold start's hypotheses are placed at the scan's centroid,
/// which for a partly seen object (a chair whose seat is under a sitting person) is far from
/// where the template's centre belongs; the robust energies (Geman–McClure, σ = 5 cm) barely
/// pull across such an offset, plain closest points do. Stops early (returning the last pose)
/// when fewer than 10 pairs remain or a fit is degenerate.
pub fn icp(
    index: &behave_geom::spatial::MeshIndex,
    scan: &[[f64; 3]],
    r: &Matrix3<f64>,
    t: &Vector3<f64>,
    iters: usize,
) -> (Matrix3<f64>, Vector3<f64>) {
    let (mut r, mut t) = (*r, *t);
    for _ in 0..iters {
        let local: Vec<[f32; 3]> = scan
            .iter()
            .map(|p| {
                let q = r.transpose() * (Vector3::from(*p) - t);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect();
        let hits = index.closest_many(&local);
        let mut d: Vec<f32> = hits.iter().map(|h| h.distance).filter(|d| d.is_finite()).collect();
        if d.len() < 10 {
            break;
        }
        d.sort_by(f32::total_cmp);
        let cut = d[((ICP_KEEP * d.len() as f64) as usize).min(d.len() - 1)];
        let (mut src, mut dst) = (Vec::new(), Vec::new());
        for (h, p) in hits.iter().zip(scan) {
            if h.distance.is_finite() && h.distance <= cut {
                src.push(h.point.map(|x| x as f64));
                dst.push(*p);
            }
        }
        if src.len() < 10 {
            break;
        }
        match Rigid::fit(&src, &dst) {
            Ok(f) if f.r.iter().chain(f.t.iter()).all(|x| x.is_finite()) => (r, t) = (f.r, f.t),
            _ => break,
        }
    }
    (r, t)
}

/// Object rotation hypotheses mapping the template's principal axes `a` onto the scan's `b`:
/// `R = B S P Aᵀ` for the 4 sign patterns `S` that make `R` proper and every permutation `P`
/// of the axes: the 24 rotations that map the template's principal frame onto the scan's.
/// Ordered: first the permutations whose moved axes have variances within 30% of each other in
/// either set (near-symmetric objects), then the rest, since the principal axes of a partial
/// view need not be ordered like the template's (a toolbox seen from above with its handle in
/// a hand: the scan's second and third axes swap, and the true rotation is outside the
/// variance-consistent set). Deduplicated.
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
    // Variance-consistent permutations (every moved axis close in variance to where it goes)
    // first, then the others.
    let consistent = |p: &[usize; 3]| {
        (0..3).all(|i| p[i] == i || close(var_a, i, p[i]) || close(var_b, i, p[i]))
    };
    let ordered =
        perms.iter().filter(|p| consistent(p)).chain(perms.iter().filter(|p| !consistent(p)));
    let mut out: Vec<Matrix3<f64>> = Vec::new();
    for p in ordered {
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
        assert_eq!(h.len(), 24, "every signed permutation of the principal axes");
        assert!(h.iter().any(|q| (q - r).norm() < 1e-6), "true rotation not among hypotheses");
        assert!(h.iter().all(|q| (q.determinant() - 1.0).abs() < 1e-9));
    }

    #[test]
    fn single_view_keypoints_are_lifted_onto_the_person_surface() {
        // One camera at the origin looking down +z; the person's visible surface is the plane
        // z = 2.5 (a 1 cm grid); the joint sits LIFT_DEPTH behind it.
        let k = Intrinsics::pinhole(640, 480, 500.0, 500.0, 320.0, 240.0);
        let cam = Camera::new(k, Rigid::identity());
        let surface: Vec<[f64; 3]> = (0..80)
            .flat_map(|i| {
                (0..80).map(move |j| [-0.4 + 0.01 * i as f64, -0.4 + 0.01 * j as f64, 2.5])
            })
            .collect();
        let joint = Vector3::new(0.1, -0.2, 2.5 + LIFT_DEPTH);
        let uv = cam.project_world(&joint).unwrap();
        let far = cam.project_world(&Vector3::new(2.0, 2.0, 2.5)).unwrap();
        let kps = vec![[uv[0], uv[1], 0.8], [far[0], far[1], 0.9], [uv[0], uv[1], 0.1]];
        let views = vec![View { camera: cam, keypoints: kps }];
        let mut tri = triangulate(&views, 3, 0.3);
        assert!(tri.iter().all(|t| t.is_none()), "one view cannot triangulate");
        let done = [([9.0, 9.0, 9.0], 0.7)];
        tri.push(Some(done[0]));
        let n = lift_single_view(&views, &mut tri, &surface, 0.3);
        assert_eq!(n, 1, "only the confident keypoint over the surface is lifted");
        let (p, c) = tri[0].unwrap();
        // The ray through the joint meets the plane a little before it; along the ray the
        // lifted point is within the grid spacing of the joint.
        let err = (Vector3::from(p) - joint).norm();
        assert!(err < 0.01, "lifted {p:?}, joint {joint:?}: {err:.4} m");
        assert!((c - 0.4).abs() < 1e-12, "confidence halved");
        assert!(tri[1].is_none(), "no person points on that ray");
        assert!(tri[2].is_none(), "below the confidence threshold");
        assert_eq!(tri[3], Some(done[0]), "a triangulated keypoint is kept");
    }
}
