//! Cold object initialisation of a frame: principal-axis hypotheses (and the network's
//! predicted orientation) fitted briefly, coarse to fine, and one kept.

use nalgebra::Matrix3;

use super::{Fitter, FrameInput};
use crate::error::{FitError, Result};
use crate::geometry::to_f32;
use crate::init;
use crate::params::State;
use crate::solver::Report;

/// [`init::icp`] iterations that place each hypothesis before its solves.
pub const ICP_ITERS: usize = 5;
/// Solver iterations of each hypothesis's first, coarse fit.
pub const COARSE_ITERS: usize = 3;
/// Hypotheses (lowest coarse cost first) refined further; the network's is always refined.
pub const REFINED: usize = 4;
/// Further solver iterations of each refined hypothesis.
pub const REFINE_ITERS: usize = 6;
/// Offsets, metres, of the restarts around the best hypothesis along each world axis: a
/// template held in a local minimum a few centimetres off (a chair's slats matched one slat
/// over) escapes when restarted beyond the robust energies' σ (5 cm) on the other side.
pub const JITTER_M: f64 = 0.05;

impl<'a> Fitter<'a> {
    /// Cold object initialisation: each of the 24 principal-axis hypotheses
    /// ([`init::rotation_hypotheses`]; plus, with guidance and `network.rotation_hypothesis`,
    /// the rotation of the predicted axes, [`crate::guidance::Guidance::object_rotation`]),
    /// placed at the scan's centroid and moved by [`ICP_ITERS`] iterations of [`init::icp`], gets
    /// a coarse solve of [`COARSE_ITERS`] iterations; the [`REFINED`] lowest (and the network's)
    /// get [`REFINE_ITERS`] more. Without `prev` the lowest is also restarted [`JITTER_M`] off
    /// along each world axis (the lowest of it and its restarts stays), then the lowest cost
    /// wins, except that the network's
    /// hypothesis is kept when its cost is within `network.rotation_tolerance` of the lowest
    /// (symmetric objects). With `prev` (a re-initialisation while tracking) each result is
    /// first replaced by its symmetric equivalent nearest the previous rotation, and among the
    /// results within `init.near_tie` of the lowest cost the one nearest the previous rotation
    /// wins. The flag says whether the network's hypothesis won. With `body_occludes` the
    /// state's body (already fitted: the body's cold start, or the warm body of a
    /// re-initialisation) hides the object in the hypothesis solves, as in the final solve: a
    /// chair's seat under a sitting person is not expected in the scan.
    pub(super) fn init_object(
        &self,
        input: &FrameInput,
        object: &[[f64; 3]],
        state: &State,
        body_occludes: bool,
        prev: Option<&State>,
    ) -> Result<Option<(State, Report, bool)>> {
        let Some(model) = &self.object else { return Ok(None) };
        let (Some((cb, b, vb)), Some((_, a, va))) =
            (init::principal_axes(object), init::principal_axes(&model.vertices))
        else {
            return Ok(None);
        };
        let mut hyps: Vec<(Matrix3<f64>, bool)> =
            init::rotation_hypotheses(&a, &va, &b, &vb).into_iter().map(|r| (r, false)).collect();
        let net_on = self.cfg.network.rotation_hypothesis;
        let near = prev.map(|p| &p.obj_rot);
        if let Some(r) =
            input.guidance().filter(|_| net_on).and_then(|g| g.object_rotation(model, near))
        {
            hyps.push((r, true));
        }
        let mesh = behave_geom::TriMesh::new(to_f32(&model.vertices), model.faces.clone());
        let index = behave_geom::spatial::MeshIndex::new(&mesh)
            .map_err(|e| FitError::Invalid(format!("object template {}: {e}", model.name)))?;
        let mut coarse: Vec<(State, Report, bool)> = Vec::new();
        for (r, from_net) in hyps {
            let mut s = state.clone();
            (s.obj_rot, s.obj_trans) = init::icp(&index, object, &r, &cb, ICP_ITERS);
            if let Some((s1, rep)) =
                self.fit_object(input, object, &s, body_occludes, None, COARSE_ITERS)?
            {
                coarse.push((s1, rep, from_net));
            }
        }
        coarse.sort_by(|x, y| x.1.final_cost.total_cmp(&y.1.final_cost));
        let mut results: Vec<(State, Report, bool)> = Vec::new();
        for (i, (s0, rep0, from_net)) in coarse.into_iter().enumerate() {
            if i >= REFINED && !from_net {
                continue;
            }
            let (mut s1, rep) = self
                .fit_object(input, object, &s0, body_occludes, None, REFINE_ITERS)?
                .unwrap_or((s0, rep0));
            if let Some(p) = prev {
                (s1.obj_rot, s1.obj_trans) =
                    model.nearest_equivalent(&s1.obj_rot, &s1.obj_trans, &p.obj_rot);
            }
            results.push((s1, rep, from_net));
        }
        // Restarts of the best result shifted by ±JITTER_M along each axis; the lowest of it and
        // them replaces it. Only on a first cold start: in a re-initialisation (`prev`) a lower
        // best would narrow the near-tie set that keeps the pose nearest the previous one (with
        // one camera that let a half-turned chair win on a held-out sequence).
        if let Some(bi) = (0..results.len())
            .filter(|_| prev.is_none())
            .min_by(|&a, &b| results[a].1.final_cost.total_cmp(&results[b].1.final_cost))
        {
            let base = results[bi].0.clone();
            for axis in 0..3 {
                for sign in [-1.0, 1.0] {
                    let mut s = base.clone();
                    s.obj_trans[axis] += sign * JITTER_M;
                    let Some((s1, rep)) =
                        self.fit_object(input, object, &s, body_occludes, None, REFINE_ITERS)?
                    else {
                        continue;
                    };
                    if rep.final_cost < results[bi].1.final_cost {
                        results[bi].0 = s1;
                        results[bi].1 = rep;
                    }
                }
            }
        }
        let Some(lowest) = results.iter().map(|r| r.1.final_cost).min_by(f64::total_cmp) else {
            return Ok(None);
        };
        if let Some(p) = prev {
            let tie = (1.0 + self.cfg.init.near_tie) * lowest;
            let angle = |s: &State| behave_geom::rotation::angle_between(&s.obj_rot, &p.obj_rot);
            return Ok(results
                .into_iter()
                .filter(|r| r.1.final_cost <= tie)
                .min_by(|x, y| angle(&x.0).total_cmp(&angle(&y.0))));
        }
        // Symmetric objects give near-equal costs to several rotations; the network's answer
        // breaks the tie when it is within the tolerance of the best.
        let tol = 1.0 + self.cfg.network.rotation_tolerance;
        let net = results.iter().position(|r| r.2 && r.1.final_cost <= tol * lowest);
        let best = results.iter().position(|r| r.1.final_cost == lowest);
        Ok(net.or(best).map(|i| results.swap_remove(i)))
    }
}
