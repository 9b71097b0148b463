//! Training samples: query points around the ground-truth surfaces and their exact targets.
//!
//! Following BEHAVE (`utils/compute_df_ho.py`, reference §6.1): points are drawn area-weighted on
//! the union of the posed body and object meshes and displaced by isotropic Gaussian noise with
//! one of several sigmas (BEHAVE: 0.15 m and 0.015 m, half each). For every point the targets are
//! the unsigned distances to both meshes (exact closest point through a BVH), the body part and the
//! canonical body position of the closest body surface point, and the object's principal axes.

use behave_geom::TriMesh;
use behave_geom::nalgebra::{Matrix3, Vector3};
use behave_geom::spatial::MeshIndex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{NetError, Result};

/// How query points are drawn.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QuerySpec {
    /// Points per sample (BEHAVE: 20000).
    pub num_points: usize,
    /// Gaussian displacement sigmas, metres (BEHAVE: 0.15, 0.015; CHORE: 0.08, 0.02, 0.003).
    pub sigmas: Vec<f32>,
    /// Fraction of the points per sigma (sums to 1).
    pub ratios: Vec<f32>,
}

impl Default for QuerySpec {
    fn default() -> Self {
        QuerySpec { num_points: 20000, sigmas: vec![0.15, 0.015], ratios: vec![0.5, 0.5] }
    }
}

/// The ground truth a sample's targets are computed from (world coordinates, metres).
pub struct GroundTruth<'a> {
    /// Posed body mesh.
    pub body: &'a TriMesh,
    /// Body-part label (0..14) per body vertex.
    pub body_parts: &'a [u8],
    /// Canonical (T-pose, mean-shape) position per body vertex.
    pub body_canonical: &'a [[f32; 3]],
    /// Posed object mesh.
    pub object: &'a TriMesh,
    /// The object's orientation targets (see [`orientation_targets`]).
    pub object_orientation: OrientationTarget,
    /// Object name (e.g. `boxlarge`), kept with the sample for per-object metrics.
    pub object_name: &'a str,
}

/// The object-orientation target of a sample, symmetry-aware.
///
/// The network predicts the object's principal axes as rows ([`posed_axes`]). For an object with
/// rotational symmetry several poses give the same observation, so several targets are equally
/// right: the loss and the metric take the minimum over `alternatives`. A continuous symmetry
/// (a cylinder's axis, a ball) leaves the axes perpendicular to it undefined: only the `rows`
/// marked `true` are supervised and scored.
#[derive(Debug, Clone, PartialEq)]
pub struct OrientationTarget {
    /// Every equivalent axes matrix (rows, row-major 3×3), the object's own pose first;
    /// duplicates (over the defined rows) removed.
    pub alternatives: Vec<[f32; 9]>,
    /// Which of the 3 axis rows are defined.
    pub rows: [bool; 3],
}

impl OrientationTarget {
    /// The target of an asymmetric object: one matrix, all rows defined.
    pub fn single(axes: [f32; 9]) -> Self {
        OrientationTarget { alternatives: vec![axes], rows: [true; 3] }
    }

    /// Whether the object's symmetry makes more than one target right (or leaves rows undefined).
    pub fn is_symmetric(&self) -> bool {
        self.alternatives.len() > 1 || self.rows != [true; 3]
    }
}

/// The symmetry-aware orientation target of a template with canonical axes `canonical` (rows,
/// [`canonical_axes`]) posed by `rotation` (world ← template), for the template's symmetry
/// `group` (detected in the template's frame): the axes of every pose `R·D` for the group's
/// discrete elements `D`; with a continuous axis only the row along that axis (within 10°)
/// is defined, with full rotational symmetry none is.
pub fn orientation_targets(
    canonical: &Matrix3<f64>,
    rotation: &Matrix3<f64>,
    group: &behave_geom::symmetry::SymmetryGroup,
) -> OrientationTarget {
    use behave_geom::symmetry::Continuous;
    let rows: [bool; 3] = match group.continuous {
        Continuous::None => [true; 3],
        Continuous::Full => [false; 3],
        Continuous::Axis { axis } => {
            let a = Vector3::from(axis).normalize();
            std::array::from_fn(|i| {
                canonical.row(i).transpose().dot(&a).abs() > 10f64.to_radians().cos()
            })
        }
    };
    let mut alternatives: Vec<[f32; 9]> = Vec::new();
    for d in std::iter::once(Matrix3::identity()).chain(group.discrete()) {
        let t = posed_axes(canonical, &(rotation * d));
        let same = |u: &[f32; 9]| (0..9).all(|k| !rows[k / 3] || (u[k] - t[k]).abs() < 1e-4);
        if !alternatives.iter().any(same) {
            alternatives.push(t);
        }
    }
    OrientationTarget { alternatives, rows }
}

/// One training sample: the input clouds and the query points with their targets.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingSample {
    /// Observed human points (world).
    pub human_cloud: Vec<[f32; 3]>,
    /// Observed object points (world).
    pub object_cloud: Vec<[f32; 3]>,
    /// Query points (world).
    pub points: Vec<[f32; 3]>,
    /// Unsigned distance of each query point to the body, metres.
    pub dist_human: Vec<f32>,
    /// Unsigned distance of each query point to the object, metres.
    pub dist_object: Vec<f32>,
    /// Body part of the closest body point.
    pub parts: Vec<u8>,
    /// Canonical body position of the closest body point, metres.
    pub correspondence: Vec<[f32; 3]>,
    /// Object principal axes (rows), shared by all points: the object's own pose, the first of
    /// [`TrainingSample::orientation_alternatives`].
    pub orientation: [f32; 9],
    /// Every orientation target equally right under the object's symmetry (the first is
    /// `orientation`); see [`OrientationTarget`].
    pub orientation_alternatives: Vec<[f32; 9]>,
    /// Which axis rows of the orientation are defined (a continuous symmetry leaves some free).
    pub orientation_rows: [bool; 3],
    /// Object name (empty when unknown).
    pub object: String,
}

/// Draws query points and computes their targets. Deterministic for a seed.
pub fn make_sample(
    human_cloud: Vec<[f32; 3]>,
    object_cloud: Vec<[f32; 3]>,
    gt: &GroundTruth<'_>,
    spec: &QuerySpec,
    seed: u64,
) -> Result<TrainingSample> {
    if gt.body_parts.len() != gt.body.vertices.len()
        || gt.body_canonical.len() != gt.body.vertices.len()
    {
        return Err(NetError::Data(format!(
            "body has {} vertices but {} part labels and {} canonical positions",
            gt.body.vertices.len(),
            gt.body_parts.len(),
            gt.body_canonical.len()
        )));
    }
    if gt.object_orientation.alternatives.is_empty() {
        return Err(NetError::Data("orientation target without any alternative".into()));
    }
    if spec.sigmas.len() != spec.ratios.len() || spec.sigmas.is_empty() {
        return Err(NetError::Data(
            "query spec: sigmas and ratios must have the same length".into(),
        ));
    }
    let union = union_mesh(gt.body, gt.object);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let surface = union.sample_surface(spec.num_points, rng.random());
    let mut points = Vec::with_capacity(spec.num_points);
    let mut k = 0;
    for (s, (sigma, ratio)) in spec.sigmas.iter().zip(&spec.ratios).enumerate() {
        let count = if s + 1 == spec.sigmas.len() {
            spec.num_points - k
        } else {
            ((*ratio as f64) * spec.num_points as f64).round() as usize
        };
        for _ in 0..count.min(spec.num_points - k) {
            let p = surface.points[k];
            let n: [f32; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
            points.push([p[0] + sigma * n[0], p[1] + sigma * n[1], p[2] + sigma * n[2]]);
            k += 1;
        }
    }
    let body_index = MeshIndex::new(gt.body)?;
    let object_index = MeshIndex::new(gt.object)?;
    let body_hits = body_index.closest_many(&points);
    let object_hits = object_index.closest_many(&points);
    let mut parts = Vec::with_capacity(points.len());
    let mut correspondence = Vec::with_capacity(points.len());
    for h in &body_hits {
        let f = gt.body.faces[h.face as usize];
        let best = (0..3).max_by(|&a, &b| h.bary[a].total_cmp(&h.bary[b])).unwrap_or(0);
        parts.push(gt.body_parts[f[best] as usize]);
        let mut c = [0f32; 3];
        for (corner, w) in f.iter().zip(h.bary) {
            let v = gt.body_canonical[*corner as usize];
            for a in 0..3 {
                c[a] += w * v[a];
            }
        }
        correspondence.push(c);
    }
    Ok(TrainingSample {
        human_cloud,
        object_cloud,
        dist_human: body_hits.iter().map(|h| h.distance).collect(),
        dist_object: object_hits.iter().map(|h| h.distance).collect(),
        points,
        parts,
        correspondence,
        orientation: gt.object_orientation.alternatives[0],
        orientation_alternatives: gt.object_orientation.alternatives.clone(),
        orientation_rows: gt.object_orientation.rows,
        object: gt.object_name.to_string(),
    })
}

fn union_mesh(a: &TriMesh, b: &TriMesh) -> TriMesh {
    let off = a.vertices.len() as u32;
    let mut m = a.clone();
    m.colors = None;
    m.vertices.extend_from_slice(&b.vertices);
    m.faces.extend(b.faces.iter().map(|f| [f[0] + off, f[1] + off, f[2] + off]));
    m
}

/// Principal axes of a template (rows, by decreasing variance), with a deterministic sign that
/// moves with the object: axes 0 and 1 point to the side with positive third moment of the
/// vertex projections (largest absolute component positive when the shape is symmetric), and
/// axis 2 = axis 0 × axis 1 (right-handed).
pub fn canonical_axes(vertices: &[[f32; 3]]) -> Matrix3<f64> {
    let n = vertices.len().max(1) as f64;
    let mean = vertices.iter().fold(Vector3::zeros(), |s, v| s + to_v(v)) / n;
    let mut cov = Matrix3::zeros();
    for v in vertices {
        let d = to_v(v) - mean;
        cov += d * d.transpose();
    }
    let eig = (cov / n).symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut axes: Vec<Vector3<f64>> =
        order.iter().map(|&i| eig.eigenvectors.column(i).into()).collect();
    for axis in axes.iter_mut().take(2) {
        let skew: f64 =
            vertices.iter().map(|v| (to_v(v) - mean).dot(axis).powi(3)).sum::<f64>() / n;
        let scale =
            vertices.iter().map(|v| (to_v(v) - mean).dot(axis).abs().powi(3)).sum::<f64>() / n;
        let flip = if skew.abs() > 1e-6 * scale.max(1e-30) {
            skew < 0.0
        } else {
            let big = (0..3).max_by(|&a, &b| axis[a].abs().total_cmp(&axis[b].abs())).unwrap_or(0);
            axis[big] < 0.0
        };
        if flip {
            *axis = -*axis;
        }
    }
    axes[2] = axes[0].cross(&axes[1]);
    Matrix3::from_rows(&[axes[0].transpose(), axes[1].transpose(), axes[2].transpose()])
}

/// Axes (rows) of a template rotated by `rotation` (world ← template): row `i` is `R a_i`,
/// i.e. the matrix `A Rᵀ`, flattened row-major. This is the network's orientation target.
pub fn posed_axes(canonical: &Matrix3<f64>, rotation: &Matrix3<f64>) -> [f32; 9] {
    let m = canonical * rotation.transpose();
    std::array::from_fn(|k| m[(k / 3, k % 3)] as f32)
}

/// The rotation that best explains predicted axes: `R = proj_SO3((A⁻¹ B)ᵀ)` for canonical axes `A`
/// and predicted axes `B ≈ A Rᵀ` (BEHAVE's `(AᵀA)⁻¹AᵀB` followed by an SVD projection).
pub fn rotation_from_axes(canonical: &Matrix3<f64>, predicted: &[f32; 9]) -> Matrix3<f64> {
    let b = Matrix3::from_fn(|r, c| predicted[r * 3 + c] as f64);
    let x = canonical.try_inverse().unwrap_or_else(Matrix3::identity) * b;
    behave_geom::rotation::project_to_so3(&x.transpose())
}

fn to_v(v: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
}

/// Random rotation about the vertical (world y, BEHAVE's gravity axis) by `angle` radians around
/// `pivot`, applied to the clouds, the query points and the orientation target; distances, parts
/// and canonical correspondences are invariant.
pub fn rotate_about_vertical(sample: &mut TrainingSample, angle: f32, pivot: [f32; 3]) {
    let (s, c) = angle.sin_cos();
    let rot = |p: &mut [f32; 3]| {
        let x = p[0] - pivot[0];
        let z = p[2] - pivot[2];
        p[0] = pivot[0] + c * x + s * z;
        p[2] = pivot[2] - s * x + c * z;
    };
    sample.human_cloud.iter_mut().for_each(rot);
    sample.object_cloud.iter_mut().for_each(rot);
    sample.points.iter_mut().for_each(rot);
    let turn = |o: &mut [f32; 9]| *o = crate::input::turn_axes(o, angle);
    turn(&mut sample.orientation);
    sample.orientation_alternatives.iter_mut().for_each(turn);
}

/// Augments a sample in place: rotation about the vertical, dropout of observed points, Gaussian
/// jitter of observed points (`noise` metres). Deterministic for a seed.
pub fn augment(sample: &mut TrainingSample, max_angle: f32, dropout: f32, noise: f32, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = sample.human_cloud.len().max(1) as f32;
    let pivot = sample.human_cloud.iter().fold([0f32; 3], |mut s, p| {
        for a in 0..3 {
            s[a] += p[a] / n;
        }
        s
    });
    let angle = rng.random_range(-max_angle..=max_angle.max(0.0) + f32::EPSILON);
    rotate_about_vertical(sample, angle, pivot);
    for cloud in [&mut sample.human_cloud, &mut sample.object_cloud] {
        cloud.retain(|_| rng.random::<f32>() >= dropout);
        for p in cloud.iter_mut() {
            for c in p.iter_mut() {
                let g: f32 = StandardNormal.sample(&mut rng);
                *c += noise * g;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_geom::spatial::shapes::{cuboid, uv_sphere};
    use behave_geom::symmetry::{DetectOptions, detect};

    fn turned() -> Matrix3<f64> {
        behave_geom::rotation::exp(&Vector3::new(0.3, -1.1, 0.4))
    }

    #[test]
    fn a_box_has_four_equivalent_targets_that_all_describe_its_pose() {
        // A 0.6 × 0.4 × 0.2 m box: D2 (three half-turns), so 4 targets, all rows defined.
        let b = cuboid([-0.3, -0.2, -0.1], [0.3, 0.2, 0.1]);
        let group = detect(&b, &DetectOptions::default());
        let a = canonical_axes(&b.vertices);
        let t = orientation_targets(&a, &turned(), &group);
        assert_eq!(t.alternatives.len(), 4, "{}", group.describe());
        assert_eq!(t.rows, [true; 3]);
        assert!(t.is_symmetric());
        assert_eq!(t.alternatives[0], posed_axes(&a, &turned()));
        // Each alternative is the axes of a pose that places the box identically: its rows are
        // ± the primary's rows.
        for alt in &t.alternatives {
            for r in 0..3 {
                let dot: f32 = (0..3).map(|c| alt[r * 3 + c] * t.alternatives[0][r * 3 + c]).sum();
                assert!((dot.abs() - 1.0).abs() < 1e-4, "{alt:?}");
            }
        }
    }

    #[test]
    fn a_ball_has_no_defined_axis_and_an_asymmetric_shape_one_target() {
        let ball = uv_sphere([0.0; 3], 0.3, 24, 48);
        let g = detect(&ball, &DetectOptions::default());
        let t = orientation_targets(&canonical_axes(&ball.vertices), &turned(), &g);
        assert_eq!(t.rows, [false; 3], "{}", g.describe());
        // An L of two boxes has no symmetry.
        let mut l = cuboid([0.0, 0.0, 0.0], [0.6, 0.1, 0.1]);
        let leg = cuboid([0.0, 0.1, 0.0], [0.1, 0.4, 0.25]);
        let off = l.vertices.len() as u32;
        l.vertices.extend_from_slice(&leg.vertices);
        l.faces.extend(leg.faces.iter().map(|f| [f[0] + off, f[1] + off, f[2] + off]));
        let g = detect(&l, &DetectOptions::default());
        let t = orientation_targets(&canonical_axes(&l.vertices), &turned(), &g);
        assert_eq!(t.alternatives.len(), 1, "{}", g.describe());
        assert!(!t.is_symmetric());
    }

    #[test]
    fn rotation_about_the_vertical_turns_every_alternative() {
        let b = cuboid([-0.3, -0.2, -0.1], [0.3, 0.2, 0.1]);
        let group = detect(&b, &DetectOptions::default());
        let a = canonical_axes(&b.vertices);
        let t = orientation_targets(&a, &turned(), &group);
        let mut s = TrainingSample {
            human_cloud: vec![],
            object_cloud: vec![],
            points: vec![],
            dist_human: vec![],
            dist_object: vec![],
            parts: vec![],
            correspondence: vec![],
            orientation: t.alternatives[0],
            orientation_alternatives: t.alternatives.clone(),
            orientation_rows: t.rows,
            object: "box".into(),
        };
        let angle = 0.7f32;
        rotate_about_vertical(&mut s, angle, [0.0; 3]);
        // The same as computing the targets of the turned pose (rotation about y by -angle in
        // the row convention used by `rotate_about_vertical`: x' = c x + s z, z' = -s x + c z).
        let yaw = behave_geom::rotation::exp(&Vector3::new(0.0, angle as f64, 0.0));
        let want = orientation_targets(&a, &(yaw * turned()), &group);
        for (got, w) in s.orientation_alternatives.iter().zip(&want.alternatives) {
            for k in 0..9 {
                assert!((got[k] - w[k]).abs() < 1e-5, "{got:?} vs {w:?}");
            }
        }
        assert_eq!(s.orientation, s.orientation_alternatives[0]);
    }
}
