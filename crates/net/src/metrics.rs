//! Validation metrics of a trained network against exact targets.
//!
//! The orientation error is symmetry-aware: the smallest angle to any of the sample's equivalent
//! targets ([`crate::targets::OrientationTarget`]), over the defined axes only. It is undefined
//! (not a number) for a sample where no query point is predicted near the object, and for an
//! object whose full rotational symmetry leaves no axis defined (a ball); both are counted.

use std::collections::BTreeMap;

use behave_geom::nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::predict::{Predictions, Predictor};
use crate::targets::TrainingSample;

/// Points closer than this to a surface count as "near the surface", metres.
pub const NEAR_SURFACE: f32 = 0.05;

/// Query points predicted closer than this to the object vote for its orientation, metres
/// (as the fitting reads it).
pub const ORIENTATION_VOTE: f32 = 0.02;

/// Orientation error of the samples of one group (an object, or all symmetric samples).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct OrientationStats {
    /// Samples in the group.
    pub samples: usize,
    /// Mean symmetry-aware orientation error over the samples where it is defined, degrees
    /// (`None` when it is defined for none).
    pub mean_deg: Option<f64>,
    /// Median of the same, degrees.
    pub median_deg: Option<f64>,
    /// Samples where no query point was predicted within [`ORIENTATION_VOTE`] of the object.
    pub no_prediction: usize,
    /// Samples whose object has no defined axis (full rotational symmetry).
    pub unsupervised: usize,
}

impl OrientationStats {
    fn from_errors(errors: &[Option<f64>], no_prediction: usize, unsupervised: usize) -> Self {
        let mut v: Vec<f64> = errors.iter().flatten().copied().collect();
        v.sort_by(f64::total_cmp);
        let mean = (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        let median = (!v.is_empty()).then(|| {
            let m = v.len() / 2;
            if v.len() % 2 == 1 { v[m] } else { 0.5 * (v[m - 1] + v[m]) }
        });
        OrientationStats {
            samples: errors.len() + no_prediction + unsupervised,
            mean_deg: mean,
            median_deg: median,
            no_prediction,
            unsupervised,
        }
    }
}

/// Validation metrics over a set of samples.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ValMetrics {
    /// Samples evaluated (those whose clouds fit the network's grid).
    pub samples: usize,
    /// Mean absolute error of the human distance at points within 5 cm of the body, cm.
    pub dist_human_mae_cm: f64,
    /// Mean absolute error of the object distance at points within 5 cm of the object, cm.
    pub dist_object_mae_cm: f64,
    /// Part accuracy at points within 5 cm of the body, in [0, 1].
    pub part_accuracy: f64,
    /// Mean correspondence error at points within 5 cm of the body, cm.
    pub correspondence_cm: f64,
    /// Symmetry-aware orientation error over all samples, see the module docs.
    pub orientation: OrientationStats,
    /// The same over the samples of asymmetric objects only (one right answer).
    pub orientation_asymmetric: OrientationStats,
    /// The same over the samples of symmetric objects only.
    pub orientation_symmetric: OrientationStats,
    /// The same per object name.
    pub orientation_by_object: BTreeMap<String, OrientationStats>,
}

/// The symmetry-aware angle (degrees) between predicted axes `pred` (rows, row-major; averaged
/// over points, not necessarily orthonormal) and the sample's targets: with all rows defined the
/// geodesic angle between the SO(3) projections, minimised over the alternatives; with some rows
/// defined the largest angle between a defined predicted row and its target row, minimised over
/// the alternatives; `None` when no row is defined.
pub fn orientation_error_deg(pred: &[f32; 9], sample: &TrainingSample) -> Option<f64> {
    let rows = sample.orientation_rows;
    if !rows.iter().any(|&r| r) {
        return None;
    }
    let m = |a: &[f32; 9]| Matrix3::from_fn(|r, c| a[r * 3 + c] as f64);
    let p = m(pred);
    let all = rows.iter().all(|&r| r);
    let proj_p = all.then(|| behave_geom::rotation::project_to_so3(&p));
    sample
        .orientation_alternatives
        .iter()
        .map(|t| {
            let t = m(t);
            match &proj_p {
                Some(pp) => behave_geom::rotation::angle_between(
                    pp,
                    &behave_geom::rotation::project_to_so3(&t),
                ),
                None => (0..3)
                    .filter(|&i| rows[i])
                    .map(|i| {
                        let a: Vector3<f64> = p.row(i).transpose();
                        let b: Vector3<f64> = t.row(i).transpose();
                        let c = a.dot(&b) / (a.norm() * b.norm()).max(1e-12);
                        c.clamp(-1.0, 1.0).acos()
                    })
                    .fold(0.0, f64::max),
            }
        })
        .fold(f64::INFINITY, f64::min)
        .to_degrees()
        .into()
}

/// Per-sample orientation outcome.
enum Orientation {
    Error(f64),
    NoPrediction,
    Unsupervised,
}

#[derive(Default)]
struct Group {
    errors: Vec<Option<f64>>,
    no_prediction: usize,
    unsupervised: usize,
}

impl Group {
    fn push(&mut self, o: &Orientation) {
        match o {
            Orientation::Error(e) => self.errors.push(Some(*e)),
            Orientation::NoPrediction => self.no_prediction += 1,
            Orientation::Unsupervised => self.unsupervised += 1,
        }
    }

    fn stats(&self) -> OrientationStats {
        OrientationStats::from_errors(&self.errors, self.no_prediction, self.unsupervised)
    }
}

/// Runs the predictor on each sample's query points and compares with the targets.
pub fn evaluate(predictor: &Predictor, samples: &[TrainingSample]) -> crate::Result<ValMetrics> {
    let p = predictor.config().num_parts;
    let (mut dh, mut nh, mut dob, mut no, mut acc, mut corr) =
        (0.0, 0usize, 0.0, 0usize, 0usize, 0.0);
    let mut used = 0usize;
    let (mut all, mut asym, mut sym) = (Group::default(), Group::default(), Group::default());
    let mut by_object: BTreeMap<String, Group> = BTreeMap::new();
    for s in samples {
        // Samples whose clouds do not fit the grid are left out (as in training).
        let input = match predictor.input(&s.human_cloud, &s.object_cloud) {
            Ok(i) => i,
            Err(crate::NetError::Input(_)) => continue,
            Err(e) => return Err(e),
        };
        used += 1;
        let pred: Predictions = predictor.predict(&input, &s.points);
        for i in 0..s.points.len() {
            if s.dist_human[i] < NEAR_SURFACE {
                dh += (pred.dist_human[i] - s.dist_human[i]).abs() as f64;
                nh += 1;
                acc += usize::from(pred.part(i, p) == s.parts[i] as usize);
                let c = pred.correspondence[i];
                let t = s.correspondence[i];
                corr += ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2))
                    .sqrt() as f64;
            }
            if s.dist_object[i] < NEAR_SURFACE {
                dob += (pred.dist_object[i] - s.dist_object[i]).abs() as f64;
                no += 1;
            }
        }
        let outcome = match Predictor::mean_orientation(&pred, ORIENTATION_VOTE) {
            None => Orientation::NoPrediction,
            Some(mean) => match orientation_error_deg(&mean, s) {
                Some(e) => Orientation::Error(e),
                None => Orientation::Unsupervised,
            },
        };
        all.push(&outcome);
        let symmetric = s.orientation_alternatives.len() > 1 || s.orientation_rows != [true; 3];
        if symmetric { &mut sym } else { &mut asym }.push(&outcome);
        let name = if s.object.is_empty() { "(unknown)" } else { s.object.as_str() };
        by_object.entry(name.to_string()).or_default().push(&outcome);
    }
    Ok(ValMetrics {
        samples: used,
        dist_human_mae_cm: 100.0 * dh / nh.max(1) as f64,
        dist_object_mae_cm: 100.0 * dob / no.max(1) as f64,
        part_accuracy: acc as f64 / nh.max(1) as f64,
        correspondence_cm: 100.0 * corr / nh.max(1) as f64,
        orientation: all.stats(),
        orientation_asymmetric: asym.stats(),
        orientation_symmetric: sym.stats(),
        orientation_by_object: by_object.into_iter().map(|(k, g)| (k, g.stats())).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_geom::rotation;

    fn sample_with(alts: Vec<[f32; 9]>, rows: [bool; 3]) -> TrainingSample {
        TrainingSample {
            human_cloud: vec![],
            object_cloud: vec![],
            points: vec![],
            dist_human: vec![],
            dist_object: vec![],
            parts: vec![],
            correspondence: vec![],
            orientation: alts[0],
            orientation_alternatives: alts,
            orientation_rows: rows,
            object: "x".into(),
        }
    }

    fn flat(m: &Matrix3<f64>) -> [f32; 9] {
        std::array::from_fn(|k| m[(k / 3, k % 3)] as f32)
    }

    #[test]
    fn orientation_error_takes_the_nearest_alternative() {
        // Truth: identity, and its half-turn about x (a box's symmetry). A prediction 5° from
        // the half-turn is 5° off, not 175°.
        let half = rotation::exp(&Vector3::new(std::f64::consts::PI, 0.0, 0.0));
        let s = sample_with(vec![flat(&Matrix3::identity()), flat(&half)], [true; 3]);
        let pred = half * rotation::exp(&Vector3::new(0.0, 5f64.to_radians(), 0.0));
        let e = orientation_error_deg(&flat(&pred), &s).unwrap();
        assert!((e - 5.0).abs() < 1e-3, "{e}");
        // With only the identity it is the full angle to it.
        let s1 = sample_with(vec![flat(&Matrix3::identity())], [true; 3]);
        let e1 = orientation_error_deg(&flat(&pred), &s1).unwrap();
        let want = rotation::angle_between(&pred, &Matrix3::identity()).to_degrees();
        assert!((e1 - want).abs() < 1e-3 && e1 > 170.0, "{e1} vs {want}");
    }

    #[test]
    fn only_defined_rows_are_scored() {
        // A cylinder about axis row 0: any rotation about it is right. The prediction turned
        // 40° about the axis (rows 1, 2 move) but with the axis tilted by 3° scores 3°.
        let truth = Matrix3::identity();
        let pred = rotation::exp(&Vector3::new(0.0, 0.0, 3f64.to_radians()))
            * rotation::exp(&Vector3::new(40f64.to_radians(), 0.0, 0.0));
        let s = sample_with(vec![flat(&truth)], [true, false, false]);
        let e = orientation_error_deg(&flat(&pred), &s).unwrap();
        assert!((e - 3.0).abs() < 1e-3, "{e}");
        // A ball: nothing defined.
        let ball = sample_with(vec![flat(&truth)], [false; 3]);
        assert_eq!(orientation_error_deg(&flat(&pred), &ball), None);
    }

    #[test]
    fn stats_are_undefined_without_errors() {
        let s = OrientationStats::from_errors(&[], 3, 1);
        assert_eq!(s.mean_deg, None);
        assert_eq!(s.samples, 4);
        let s = OrientationStats::from_errors(&[Some(1.0), Some(5.0), Some(3.0), Some(10.0)], 0, 0);
        assert_eq!(s.mean_deg, Some(4.75));
        assert_eq!(s.median_deg, Some(4.0));
    }
}
