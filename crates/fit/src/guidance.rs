//! Network guidance for the `behave` method (BEHAVE's network-guided fitting, reference
//! `behave_format.md` §6.1): the per-frame data the network-guided terms read, computed once per
//! frame from one run of the network (never inside the solver).
//!
//! One network call per frame answers three query sets together (at most ~30k points):
//! - observed person points (stride-subsampled to [`NetworkConfig::body_points`]): predicted
//!   distance to the body, part probabilities and canonical correspondence, for the body
//!   correspondence term ([`crate::terms::network::BodyCorrespondence`]);
//! - observed object points (subsampled to [`NetworkConfig::object_points`]): only their
//!   predicted object distance and axes, for the orientation initialisation;
//! - the nodes of a regular grid over the object ([`object_box`]): predicted object distance,
//!   stored as a [`DistanceGrid`] that the object term
//!   ([`crate::terms::network::ObjectDistance`]) interpolates trilinearly with its gradient.
//!
//! The mean predicted object axes over every query point with predicted object distance below
//! [`NetworkConfig::axes_max_dist`] give the object rotation hypothesis (BEHAVE's rotation
//! initialisation); query points predicted within [`NetworkConfig::contact_dist`] of both
//! surfaces are kept as contact candidates.
//!
//! The terms take this plain data, not the network, so [`oracle`] can build the same structure
//! from exact ground-truth fields (tests, upper-bound benchmarks).

use std::sync::Arc;

use behave_geom::TriMesh;
use behave_geom::spatial::MeshIndex;
use nalgebra::{Matrix3, Vector3};

use crate::error::{FitError, Result};
use crate::geometry::{ObjectShape, stride_indices, to_f32};

pub use crate::config::NetworkConfig;

/// A regular grid of scalar values (the predicted unsigned distance to the object, metres) with
/// trilinear interpolation and its exact spatial gradient. Node `(i, j, k)` sits at
/// `min + (i, j, k) ∘ step` and is stored at `(i · res[1] + j) · res[2] + k`.
///
/// Outside the grid the value continues as `g(clamp(p)) + ‖p − clamp(p)‖`, so points that
/// left the box are pulled back towards it with unit slope.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceGrid {
    min: [f64; 3],
    step: [f64; 3],
    res: [usize; 3],
    values: Vec<f64>,
}

impl DistanceGrid {
    /// A grid from its first node, spacing, nodes per axis and values. Errors on fewer than 2
    /// nodes per axis, a non-positive or non-finite spacing, a wrong value count, or a
    /// non-finite value (the index of the first one is named).
    pub fn new(min: [f64; 3], step: [f64; 3], res: [usize; 3], values: Vec<f64>) -> Result<Self> {
        if res.iter().any(|&r| r < 2) {
            return Err(FitError::Invalid(format!("distance grid: {res:?} nodes, need >= 2")));
        }
        if step.iter().chain(&min).any(|x| !x.is_finite()) || step.iter().any(|&s| s <= 0.0) {
            return Err(FitError::Invalid(format!("distance grid: bad box {min:?} step {step:?}")));
        }
        let n = res[0] * res[1] * res[2];
        if values.len() != n {
            return Err(FitError::Invalid(format!(
                "distance grid: {} values for {n} nodes",
                values.len()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(FitError::Invalid(format!("distance grid: value {i} is not finite")));
        }
        Ok(DistanceGrid { min, step, res, values })
    }

    /// The node positions of a `res`³ grid spanning `[lo, hi]` (metres), in storage order.
    pub fn nodes_of(lo: [f64; 3], hi: [f64; 3], res: usize) -> ([f64; 3], Vec<[f64; 3]>) {
        let r = res.max(2);
        let step: [f64; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / (r - 1) as f64).max(1e-6));
        let mut nodes = Vec::with_capacity(r * r * r);
        for i in 0..r {
            for j in 0..r {
                for k in 0..r {
                    nodes.push([
                        lo[0] + i as f64 * step[0],
                        lo[1] + j as f64 * step[1],
                        lo[2] + k as f64 * step[2],
                    ]);
                }
            }
        }
        (step, nodes)
    }

    /// The value at `p` and its gradient `∂g/∂p` (see the type docs).
    pub fn sample(&self, p: &[f64; 3]) -> (f64, [f64; 3]) {
        let mut base = [0usize; 3];
        let mut frac = [0.0f64; 3];
        let mut out = [0.0f64; 3];
        let mut inside = [true; 3];
        for a in 0..3 {
            let top = (self.res[a] - 1) as f64;
            let u = (p[a] - self.min[a]) / self.step[a];
            let uc = if u.is_finite() { u.clamp(0.0, top) } else { 0.0 };
            inside[a] = u.is_finite() && u >= 0.0 && u <= top;
            out[a] = if u.is_finite() { (u - uc) * self.step[a] } else { 0.0 };
            let b = (uc.floor() as usize).min(self.res[a] - 2);
            base[a] = b;
            frac[a] = uc - b as f64;
        }
        let (ry, rz) = (self.res[1], self.res[2]);
        let mut v = 0.0;
        let mut g = [0.0; 3];
        for c in behave_geom::spatial::trilinear_corners(frac, inside, self.step) {
            let o = c.offset;
            let x = self.values[((base[0] + o[0]) * ry + base[1] + o[1]) * rz + base[2] + o[2]];
            v += c.weight * x;
            (0..3).for_each(|a| g[a] += c.gradient[a] * x);
        }
        let ol = (out[0] * out[0] + out[1] * out[1] + out[2] * out[2]).sqrt();
        if ol > 0.0 {
            v += ol;
            (0..3).for_each(|a| g[a] += out[a] / ol);
        }
        (v, g)
    }
}

/// An observed person point with the network's answers there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanPoint {
    /// The observed point, world metres.
    pub position: [f64; 3],
    /// Predicted canonical (T-pose, mean-shape) correspondence, metres.
    pub canonical: [f64; 3],
    /// Predicted unsigned distance to the body surface, metres.
    pub dist: f64,
    /// Confidence in `[0, 1]`: the largest predicted part probability.
    pub confidence: f64,
}

/// A query point predicted to be in contact (near both surfaces).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactPoint {
    /// The query point, world metres.
    pub position: [f64; 3],
    /// Its predicted canonical body correspondence, metres.
    pub canonical: [f64; 3],
}

/// Everything the network-guided terms need for one frame (see the module docs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Guidance {
    /// Observed person points with predictions (after dropping non-finite answers and points
    /// predicted farther than [`NetworkConfig::max_body_dist`] from the body).
    pub human: Vec<HumanPoint>,
    /// Predicted object distance on a grid around the object (None without object points).
    pub object_grid: Option<Arc<DistanceGrid>>,
    /// Mean predicted object axes (rows, row-major; each row over the points where it is
    /// finite, NaN where it never is), None when no query point was predicted near the object.
    pub object_axes: Option<[f64; 9]>,
    /// Contact candidates.
    pub contacts: Vec<ContactPoint>,
    /// Query points sent to the network.
    pub queries: usize,
}

impl Guidance {
    /// The object rotation the predicted axes imply for `template`, using only what the
    /// template's symmetry group ([`ObjectShape::symmetry`]) leaves defined. `near` is the
    /// rotation to stay close to (the previous frame's, while tracking; None on a first frame).
    ///
    /// - No continuous symmetry: BEHAVE's `(AᵀA)⁻¹AᵀB` + SO(3) projection
    ///   (`behave_net::targets::rotation_from_axes`) of all three rows (a discrete group's
    ///   ambiguity is resolved by the caller, towards `near`). None when a row is not finite.
    /// - A continuous axis `u` (template frame): only the predicted row of the canonical axis
    ///   along `u` is defined, the world direction `w` of the axis. The hypothesis is the
    ///   rotation nearest `near` (else nearest the full projection, else the identity) that maps
    ///   `u` onto `w`: the reference composed with the smallest turn taking its image of `u` to
    ///   `w`. With a flip in the group (`axis + flip`) `w` and `−w` are equivalent and the one
    ///   nearer the reference's image of `u` is taken. None when that row is not finite.
    /// - Full rotational symmetry (a ball): the axes say nothing; None.
    pub fn object_rotation(
        &self,
        template: &ObjectShape,
        near: Option<&Matrix3<f64>>,
    ) -> Option<Matrix3<f64>> {
        use behave_geom::symmetry::Continuous;
        let axes = self.object_axes?;
        let canonical = behave_net::targets::canonical_axes(&to_f32(&template.vertices));
        let full = || {
            let b: [f32; 9] = std::array::from_fn(|k| axes[k] as f32);
            let r = behave_net::targets::rotation_from_axes(&canonical, &b);
            (axes.iter().all(|x| x.is_finite()) && r.iter().all(|x| x.is_finite())).then_some(r)
        };
        match template.symmetry.continuous {
            Continuous::None => full(),
            Continuous::Full => None,
            Continuous::Axis { axis } => {
                let u = Vector3::from(axis).normalize();
                // The canonical row along the symmetry axis, and its sign relative to u.
                let row = (0..3).max_by(|&i, &j| {
                    let d = |k: usize| canonical.row(k).transpose().dot(&u).abs();
                    d(i).total_cmp(&d(j))
                })?;
                let sign = canonical.row(row).transpose().dot(&u).signum();
                let pred = Vector3::new(axes[3 * row], axes[3 * row + 1], axes[3 * row + 2]);
                if !pred.iter().all(|x| x.is_finite()) || pred.norm() < 1e-9 {
                    return None;
                }
                let reference = near.copied().or_else(full).unwrap_or_else(Matrix3::identity);
                let from = reference * u;
                let mut to = pred.normalize() * sign;
                if template.symmetry.rotations.len() > 1 && to.dot(&from) < 0.0 {
                    to = -to;
                }
                let turn = nalgebra::Rotation3::rotation_between(&from, &to)
                    .map(|r| r.into_inner())
                    .unwrap_or_else(|| {
                        // Antiparallel: half a turn about any axis perpendicular to `from`.
                        let p = from.cross(&Vector3::x());
                        let p = if p.norm() > 1e-6 { p } else { from.cross(&Vector3::y()) };
                        behave_geom::rotation::exp(&(p.normalize() * std::f64::consts::PI))
                    });
                let r = turn * reference;
                r.iter().all(|x| x.is_finite()).then_some(r)
            }
        }
    }
}

/// What the tracker hands a frame about the network.
#[derive(Debug, Clone, Default)]
pub enum NetworkInput {
    /// The method does not use the network (`fit-input`).
    #[default]
    NotUsed,
    /// The network was meant to run but could not (empty person cloud, bad input); the frame is
    /// fitted with the `fit-input` energies and flagged `no_network` (status `partial`).
    Failed(String),
    /// The frame's guidance.
    Ready(Arc<Guidance>),
}

/// The object grid box `(lo, hi)`: centred on the observed object cloud's bounding box, each
/// half-extent the larger of the cloud's and the template's radius (the largest distance of a
/// centred template vertex from its centre: a partly seen object still fits), plus `margin`.
/// None for an empty cloud.
pub fn object_box(
    object_points: &[[f64; 3]],
    template: &ObjectShape,
    margin: f64,
) -> Option<([f64; 3], [f64; 3])> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in object_points.iter().filter(|p| p.iter().all(|x| x.is_finite())) {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    if !lo[0].is_finite() {
        return None;
    }
    let radius = template
        .vertices
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())
        .fold(0.0, f64::max);
    let mut a = [0.0; 3];
    let mut b = [0.0; 3];
    for k in 0..3 {
        let c = 0.5 * (lo[k] + hi[k]);
        let h = (0.5 * (hi[k] - lo[k])).max(radius) + margin;
        a[k] = c - h;
        b[k] = c + h;
    }
    Some((a, b))
}

/// The three query sets of a frame (see the module docs): person points, object points and the
/// object grid nodes (with the grid's first node and spacing when there is a grid).
struct Queries {
    human: Vec<[f64; 3]>,
    object: Vec<[f64; 3]>,
    grid: Option<GridQueries>,
}

/// A grid's first node, its spacing and its nodes (metres).
type GridQueries = ([f64; 3], [f64; 3], Vec<[f64; 3]>);

impl Queries {
    fn new(
        person: &[[f64; 3]],
        object: &[[f64; 3]],
        template: Option<&ObjectShape>,
        cfg: &NetworkConfig,
    ) -> Queries {
        let pick = |p: &[[f64; 3]], n: usize| -> Vec<[f64; 3]> {
            stride_indices(p.len(), n).into_iter().map(|i| p[i]).collect()
        };
        let human = pick(person, cfg.body_points);
        let obj = pick(object, cfg.object_points);
        let grid = template.filter(|_| object.len() >= crate::geometry::MIN_POINTS).and_then(|t| {
            let (lo, hi) = object_box(object, t, cfg.grid_margin)?;
            let (step, nodes) = DistanceGrid::nodes_of(lo, hi, cfg.grid_res);
            Some((lo, step, nodes))
        });
        Queries { human, object: obj, grid }
    }
    fn all(&self) -> Vec<[f64; 3]> {
        let mut v = self.human.clone();
        v.extend_from_slice(&self.object);
        if let Some((_, _, n)) = &self.grid {
            v.extend_from_slice(n);
        }
        v
    }
}

/// Per-query answers, in query order (the fields of `behave_net::Predictions`, in f64).
pub struct Answers {
    /// Predicted body distance, metres.
    pub dist_human: Vec<f64>,
    /// Predicted object distance, metres.
    pub dist_object: Vec<f64>,
    /// Largest part probability.
    pub confidence: Vec<f64>,
    /// Canonical correspondence, metres.
    pub canonical: Vec<[f64; 3]>,
    /// Object axes (rows, row-major).
    pub axes: Vec<[f64; 9]>,
}

fn assemble(
    q: &Queries,
    points: &[[f64; 3]],
    a: &Answers,
    cfg: &NetworkConfig,
) -> Result<Guidance> {
    let n = points.len();
    if [
        a.dist_human.len(),
        a.dist_object.len(),
        a.confidence.len(),
        a.canonical.len(),
        a.axes.len(),
    ]
    .iter()
    .any(|&l| l != n)
    {
        return Err(FitError::Invalid(format!("network: answers do not match the {n} queries")));
    }
    let finite = |i: usize| {
        a.dist_human[i].is_finite()
            && a.dist_object[i].is_finite()
            && a.confidence[i].is_finite()
            && a.canonical[i].iter().all(|x| x.is_finite())
    };
    let human = (0..q.human.len())
        .filter(|&i| finite(i) && a.dist_human[i] <= cfg.max_body_dist)
        .map(|i| HumanPoint {
            position: points[i],
            canonical: a.canonical[i],
            dist: a.dist_human[i].max(0.0),
            confidence: if cfg.use_parts { a.confidence[i].clamp(0.0, 1.0) } else { 1.0 },
        })
        .collect();
    let off = q.human.len() + q.object.len();
    let object_grid = match &q.grid {
        Some((lo, step, nodes)) => {
            let r = cfg.grid_res.max(2);
            let vals: Vec<f64> = (off..off + nodes.len()).map(|i| a.dist_object[i]).collect();
            // A grid with non-finite answers is unusable: the frame goes without the term.
            DistanceGrid::new(*lo, *step, [r; 3], vals).ok().map(Arc::new)
        }
        None => None,
    };
    // Rows are averaged separately over the points where they are finite: for an object with
    // a continuous symmetry only the axis row is defined, and a network may leave the others
    // undefined (NaN).
    let mut sum = [0.0f64; 9];
    let mut count = [0usize; 3];
    let on = cfg.rotation_hypothesis && cfg.axes_max_dist > 0.0;
    for i in (0..n).filter(|&i| on && a.dist_object[i] < cfg.axes_max_dist) {
        for row in 0..3 {
            let r = &a.axes[i][3 * row..3 * row + 3];
            if r.iter().all(|x| x.is_finite()) {
                (0..3).for_each(|k| sum[3 * row + k] += r[k]);
                count[row] += 1;
            }
        }
    }
    let object_axes = (count.iter().any(|&c| c > 0)).then(|| {
        std::array::from_fn(|k| match count[k / 3] {
            0 => f64::NAN,
            c => sum[k] / c as f64,
        })
    });
    let contacts = (0..n)
        .filter(|&i| {
            finite(i) && a.dist_human[i] < cfg.contact_dist && a.dist_object[i] < cfg.contact_dist
        })
        .map(|i| ContactPoint { position: points[i], canonical: a.canonical[i] })
        .collect();
    Ok(Guidance { human, object_grid, object_axes, contacts, queries: n })
}

/// Runs the network once on a frame's clouds (world metres) and derives its guidance.
/// `template` is the object (None: no object grid). Errors when the person cloud has fewer than
/// [`crate::geometry::MIN_POINTS`] points, when a point is not finite, or when the network refuses
/// the input (clouds too far apart for its 2 m grid).
pub fn predict(
    predictor: &behave_net::Predictor,
    person: &[[f64; 3]],
    object: &[[f64; 3]],
    template: Option<&ObjectShape>,
    cfg: &NetworkConfig,
) -> Result<Guidance> {
    if person.len() < crate::geometry::MIN_POINTS {
        return Err(FitError::Invalid(format!(
            "network: {} person points (need {})",
            person.len(),
            crate::geometry::MIN_POINTS
        )));
    }
    let input = predictor
        .input(&to_f32(person), &to_f32(object))
        .map_err(|e| FitError::Invalid(format!("network input: {e}")))?;
    let q = Queries::new(person, object, template, cfg);
    let points = q.all();
    let pred = predictor.predict(&input, &to_f32(&points));
    let np = predictor.config().num_parts.max(1);
    if pred.part_probs.len() != np * points.len() {
        return Err(FitError::Invalid(format!(
            "network: {} part probabilities for {} points x {np} parts",
            pred.part_probs.len(),
            points.len()
        )));
    }
    let answers = Answers {
        dist_human: pred.dist_human.iter().map(|&x| x as f64).collect(),
        dist_object: pred.dist_object.iter().map(|&x| x as f64).collect(),
        confidence: pred
            .part_probs
            .chunks_exact(np)
            .map(|c| c.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64)
            .collect(),
        canonical: pred.correspondence.iter().map(|c| c.map(|x| x as f64)).collect(),
        axes: pred.orientation.iter().map(|o| o.map(|x| x as f64)).collect(),
    };
    assemble(&q, &points, &answers, cfg)
}

/// Ground truth for [`oracle`]: the posed body mesh with each vertex's canonical position, and
/// the posed object.
pub struct Truth<'a> {
    /// Posed body mesh (world metres).
    pub body: &'a TriMesh,
    /// Canonical (T-pose, mean-shape) position per body vertex, metres.
    pub body_canonical: &'a [[f64; 3]],
    /// Posed object mesh (world metres).
    pub object: &'a TriMesh,
    /// The object's rotation (world ← centred template).
    pub object_rotation: Matrix3<f64>,
}

/// The guidance a perfect network would give: exact distances (BVH closest points), the exact
/// canonical position of the closest body point, confidence 1, and the template's canonical axes
/// rotated by the true rotation, on the same query sets as [`predict`].
pub fn oracle(
    truth: &Truth<'_>,
    person: &[[f64; 3]],
    object: &[[f64; 3]],
    template: Option<&ObjectShape>,
    cfg: &NetworkConfig,
) -> Result<Guidance> {
    let q = Queries::new(person, object, template, cfg);
    let points = q.all();
    let pf = to_f32(&points);
    let bi = MeshIndex::new(truth.body).map_err(|e| FitError::Invalid(format!("oracle: {e}")))?;
    let oi = MeshIndex::new(truth.object).map_err(|e| FitError::Invalid(format!("oracle: {e}")))?;
    let bh = bi.closest_many(&pf);
    let oh = oi.closest_many(&pf);
    let canonical = bh
        .iter()
        .map(|h| {
            let f = truth.body.faces.get(h.face as usize).copied().unwrap_or([0; 3]);
            let mut c = [0.0; 3];
            for (v, w) in f.iter().zip(h.bary) {
                let x = truth.body_canonical.get(*v as usize).copied().unwrap_or([f64::NAN; 3]);
                (0..3).for_each(|a| c[a] += w as f64 * x[a]);
            }
            c
        })
        .collect();
    let axes = match template {
        Some(t) => {
            let a = behave_net::targets::canonical_axes(&to_f32(&t.vertices));
            behave_net::targets::posed_axes(&a, &truth.object_rotation).map(|x| x as f64)
        }
        None => [f64::NAN; 9],
    };
    let answers = Answers {
        dist_human: bh.iter().map(|h| h.distance as f64).collect(),
        dist_object: oh.iter().map(|h| h.distance as f64).collect(),
        confidence: vec![1.0; points.len()],
        canonical,
        axes: vec![axes; points.len()],
    };
    assemble(&q, &points, &answers, cfg)
}
