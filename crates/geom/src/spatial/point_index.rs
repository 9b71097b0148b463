//! Nearest neighbours in a 3-D point set through kiddo's k-d tree.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZeroUsize;

use crate::error::{GeomError, Result};

/// A k-d tree over a fixed set of 3-D points (metres), for nearest-neighbour, k-nearest and radius
/// queries. Indices returned are positions in the slice given to [`PointIndex::new`]; distances are
/// Euclidean, metres. A query with non-finite coordinates finds nothing (see each method).
pub struct PointIndex {
    tree: ImmutableKdTree<f32, 3>,
    len: usize,
}

fn finite(p: &[f32; 3]) -> bool {
    p.iter().all(|c| c.is_finite())
}

impl PointIndex {
    /// Builds the tree. Errors on an empty set, on non-finite coordinates and on more than
    /// `u32::MAX` points.
    pub fn new(points: &[[f32; 3]]) -> Result<PointIndex> {
        if points.is_empty() {
            return Err(GeomError::Invalid("PointIndex: no points".into()));
        }
        if let Some(i) = points.iter().position(|p| !finite(p)) {
            return Err(GeomError::Invalid(format!("PointIndex: point {i} is not finite")));
        }
        let tree = ImmutableKdTree::new_from_slice(points)
            .map_err(|e| GeomError::Invalid(format!("PointIndex: kiddo: {e}")))?;
        Ok(PointIndex { tree, len: points.len() })
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: [`PointIndex::new`] rejects empty sets.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest indexed point to `p`: `(index, distance in metres)`. Ties go to either point.
    /// `(usize::MAX, NaN)` when `p` is not finite.
    pub fn nearest(&self, p: [f32; 3]) -> (usize, f32) {
        if !finite(&p) {
            return (usize::MAX, f32::NAN);
        }
        let r = self.tree.query(&p).nearest_one::<SquaredEuclidean<f32>>().execute();
        (r.item as usize, r.distance.sqrt())
    }

    /// [`PointIndex::nearest`] for many queries, in parallel (rayon), in input order.
    pub fn nearest_many(&self, points: &[[f32; 3]]) -> Vec<(usize, f32)> {
        points.par_iter().with_min_len(512).map(|&p| self.nearest(p)).collect()
    }

    /// The `k` nearest points, closest first (fewer when the set has fewer than `k`; empty for
    /// `k = 0` or a non-finite `p`).
    pub fn knn(&self, p: [f32; 3], k: usize) -> Vec<(usize, f32)> {
        let Some(k) = NonZeroUsize::new(k.min(self.len)) else {
            return Vec::new();
        };
        if !finite(&p) {
            return Vec::new();
        }
        self.tree
            .query(&p)
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute()
            .into_iter()
            .map(|r| (r.item as usize, r.distance.sqrt()))
            .collect()
    }

    /// [`PointIndex::knn`] for many queries, in parallel, in input order.
    pub fn knn_many(&self, points: &[[f32; 3]], k: usize) -> Vec<Vec<(usize, f32)>> {
        points.par_iter().with_min_len(128).map(|&p| self.knn(p, k)).collect()
    }

    /// All points within `radius` metres of `p` (inclusive), closest first. Empty for a negative
    /// or NaN radius or a non-finite `p`.
    pub fn within(&self, p: [f32; 3], radius: f32) -> Vec<(usize, f32)> {
        if !finite(&p) || radius.is_nan() || radius < 0.0 {
            return Vec::new();
        }
        self.tree
            .query(&p)
            .within::<SquaredEuclidean<f32>>(radius * radius)
            .execute()
            .into_iter()
            .map(|r| (r.item as usize, r.distance.sqrt()))
            .collect()
    }
}
