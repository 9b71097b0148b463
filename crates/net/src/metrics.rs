//! Validation metrics of a trained network against exact targets.

use behave_geom::nalgebra::Matrix3;
use serde::Serialize;

use crate::predict::{Predictions, Predictor};
use crate::targets::TrainingSample;

/// Points closer than this to a surface count as "near the surface", metres.
pub const NEAR_SURFACE: f32 = 0.05;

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
    /// Mean angle between the predicted (averaged, SO(3)-projected) and true object axes, degrees.
    pub orientation_deg: f64,
}

/// Runs the predictor on each sample's query points and compares with the targets.
pub fn evaluate(predictor: &Predictor, samples: &[TrainingSample]) -> crate::Result<ValMetrics> {
    let p = predictor.config().num_parts;
    let (mut dh, mut nh, mut dob, mut no, mut acc, mut corr, mut orient) =
        (0.0, 0usize, 0.0, 0usize, 0usize, 0.0, 0.0);
    let mut used = 0usize;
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
        let mean = Predictor::mean_orientation(&pred, 0.02).unwrap_or([0.0; 9]);
        let proj = |a: &[f32; 9]| {
            behave_geom::rotation::project_to_so3(&Matrix3::from_fn(|r, c| a[r * 3 + c] as f64))
        };
        orient +=
            behave_geom::rotation::angle_between(&proj(&mean), &proj(&s.orientation)).to_degrees();
    }
    let n = used.max(1) as f64;
    Ok(ValMetrics {
        samples: used,
        dist_human_mae_cm: 100.0 * dh / nh.max(1) as f64,
        dist_object_mae_cm: 100.0 * dob / no.max(1) as f64,
        part_accuracy: acc as f64 / nh.max(1) as f64,
        correspondence_cm: 100.0 * corr / nh.max(1) as f64,
        orientation_deg: orient / n,
    })
}
