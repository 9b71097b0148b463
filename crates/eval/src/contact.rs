//! Contact scoring: predicted contact points against ground-truth contact samples.
//!
//! A contact file (`<cat>_fit_contact.npz`, [`behave_data::contacts::read_contacts`]) holds
//! samples on the object surface with a contact label. The *contact points* of a file are its
//! samples labelled in contact. The two sets need not be the same samples, so they are matched
//! by distance ([`CONTACT_MATCH_M`], 2 cm, BEHAVE's contact threshold):
//!
//! - a ground-truth contact point is **recalled** when a predicted contact point lies within 2 cm;
//! - a predicted contact point is **correct** when a ground-truth contact point lies within 2 cm;
//! - precision = correct / predicted, recall = recalled / ground truth, F1 their harmonic mean.
//!   With no predicted points precision is 1 if the truth has none too, else 0; with no
//!   ground-truth points recall is 1.
//!
//! The predicted points are mapped with the frame's alignment (the transform of the aligned v2v)
//! before matching. Scores over many frames are pooled by summing the counts ([`pooled`]).

use std::path::Path;

use behave_geom::Similarity;
use behave_geom::spatial::PointIndex;
use serde::{Deserialize, Serialize};

/// Matching radius between predicted and ground-truth contact points, metres.
pub const CONTACT_MATCH_M: f32 = 0.02;

/// Contact precision / recall / F1 with the counts they come from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactScore {
    /// Correct predicted points / predicted points.
    pub precision: f64,
    /// Recalled ground-truth points / ground-truth points.
    pub recall: f64,
    /// Harmonic mean of precision and recall (0 when both are 0).
    pub f1: f64,
    /// Predicted contact points.
    pub predicted: usize,
    /// Ground-truth contact points.
    pub truth: usize,
    /// Predicted points with a ground-truth point within the radius.
    pub correct: usize,
    /// Ground-truth points with a predicted point within the radius.
    pub recalled: usize,
}

impl ContactScore {
    /// The score from its counts (the conventions of the module doc for empty sets).
    pub fn from_counts(predicted: usize, truth: usize, correct: usize, recalled: usize) -> Self {
        let precision = if predicted > 0 {
            correct as f64 / predicted as f64
        } else if truth == 0 {
            1.0
        } else {
            0.0
        };
        let recall = if truth > 0 { recalled as f64 / truth as f64 } else { 1.0 };
        let f1 = if precision + recall > 0.0 {
            2.0 * precision * recall / (precision + recall)
        } else {
            0.0
        };
        ContactScore { precision, recall, f1, predicted, truth, correct, recalled }
    }
}

/// Scores predicted contact points against ground-truth ones with matching radius `radius` (m).
pub fn score_points(
    pred: &[[f32; 3]],
    gt: &[[f32; 3]],
    radius: f32,
) -> Result<ContactScore, String> {
    let within = |queries: &[[f32; 3]], targets: &[[f32; 3]]| -> Result<usize, String> {
        if queries.is_empty() || targets.is_empty() {
            return Ok(0);
        }
        let idx = PointIndex::new(targets).map_err(|e| e.to_string())?;
        Ok(idx.nearest_many(queries).iter().filter(|(_, d)| *d <= radius).count())
    };
    if let Some(i) = pred.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(format!("predicted contact point {i} is not finite"));
    }
    let correct = within(pred, gt)?;
    let recalled = within(gt, pred)?;
    Ok(ContactScore::from_counts(pred.len(), gt.len(), correct, recalled))
}

/// Pools frame scores by summing their counts; `None` without scores.
pub fn pooled(scores: &[ContactScore]) -> Option<ContactScore> {
    if scores.is_empty() {
        return None;
    }
    let sum = |f: fn(&ContactScore) -> usize| scores.iter().map(f).sum::<usize>();
    Some(ContactScore::from_counts(
        sum(|s| s.predicted),
        sum(|s| s.truth),
        sum(|s| s.correct),
        sum(|s| s.recalled),
    ))
}

/// The points labelled in contact in a contact file.
pub fn contact_points(path: &Path) -> Result<Vec<[f32; 3]>, String> {
    let c = behave_data::contacts::read_contacts(path).map_err(|e| e.to_string())?;
    Ok(c.object_points.iter().zip(&c.label).filter(|(_, l)| **l).map(|(p, _)| *p).collect())
}

/// Scores a frame when both contact files exist: `Ok(None)` when either is absent. The predicted
/// points are mapped by `alignment` first.
pub fn score_files(
    pred: &Path,
    gt: &Path,
    alignment: &Similarity,
) -> Result<Option<ContactScore>, String> {
    if !pred.is_file() || !gt.is_file() {
        return Ok(None);
    }
    let p: Vec<[f32; 3]> = contact_points(pred)?.iter().map(|v| alignment.apply_f32(v)).collect();
    let g = contact_points(gt)?;
    score_points(&p, &g, CONTACT_MATCH_M).map(Some).map_err(|e| format!("{}: {e}", pred.display()))
}
