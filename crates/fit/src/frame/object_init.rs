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
        // The lowest upright coarse result is refined too on a first cold start, so that
        // `init.prefer_upright` has an upright candidate to weigh when the best are all flipped.
        let upright = coarse
            .iter()
            .position(|c| is_upright(&c.0.obj_rot))
            .filter(|_| prev.is_none() && self.cfg.init.prefer_upright);
        let mut results: Vec<(State, Report, bool)> = Vec::new();
        for (i, (s0, rep0, from_net)) in coarse.into_iter().enumerate() {
            if i >= REFINED && !from_net && Some(i) != upright {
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
        // With `init.prefer_upright` and a best that is not upright, the best upright result is
        // restarted too (it competes with the best in `FirstStartRule`).
        let by_cost =
            |a: &usize, b: &usize| results[*a].1.final_cost.total_cmp(&results[*b].1.final_cost);
        let best = (0..results.len()).filter(|_| prev.is_none()).min_by(by_cost);
        let best_upright = (0..results.len())
            .filter(|&i| is_upright(&results[i].0.obj_rot))
            .min_by(by_cost)
            .filter(|_| {
                upright.is_some() && best.is_some_and(|b| !is_upright(&results[b].0.obj_rot))
            });
        for bi in best.into_iter().chain(best_upright) {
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
        let candidates: Vec<Candidate> = results
            .iter()
            .map(|r| Candidate { cost: r.1.final_cost, rotation: r.0.obj_rot, from_net: r.2 })
            .collect();
        let rule = FirstStartRule {
            net_tolerance: self.cfg.network.rotation_tolerance,
            near_tie: self.cfg.init.near_tie,
            prefer_upright: self.cfg.init.prefer_upright,
        };
        Ok(rule.pick(&candidates).map(|i| results.swap_remove(i)))
    }
}

/// A fitted cold-start hypothesis as [`FirstStartRule`] sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    /// Final cost of its fit.
    pub cost: f64,
    /// Object rotation (world ← template).
    pub rotation: Matrix3<f64>,
    /// Whether it started from the network's predicted axes.
    pub from_net: bool,
}

/// How a first cold start (no previous frame) chooses among its fitted hypotheses.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FirstStartRule {
    /// `network.rotation_tolerance`.
    pub net_tolerance: f64,
    /// `init.near_tie`.
    pub near_tie: f64,
    /// `init.prefer_upright`.
    pub prefer_upright: bool,
}

impl FirstStartRule {
    /// The index of the winner: the network's hypothesis when its cost is within
    /// `net_tolerance` of the lowest (symmetric objects give several rotations near-equal costs;
    /// the network breaks the tie); else the lowest cost, unless that one is not upright
    /// ([`is_upright`]) and, with `prefer_upright`, an upright one lies within `near_tie` of it:
    /// then the lowest such upright one. `None` when there are no candidates.
    pub fn pick(&self, c: &[Candidate]) -> Option<usize> {
        let lowest = c.iter().map(|x| x.cost).min_by(f64::total_cmp)?;
        let net =
            c.iter().position(|x| x.from_net && x.cost <= (1.0 + self.net_tolerance) * lowest);
        let best = c.iter().position(|x| x.cost == lowest)?;
        if let Some(i) = net {
            return Some(i);
        }
        if !self.prefer_upright || is_upright(&c[best].rotation) {
            return Some(best);
        }
        let tie = (1.0 + self.near_tie) * lowest;
        (0..c.len())
            .filter(|&i| c[i].cost <= tie && is_upright(&c[i].rotation))
            .min_by(|&a, &b| c[a].cost.total_cmp(&c[b].cost))
            .or(Some(best))
    }
}

/// Whether a rotation (world ← template) keeps the template's vertical axis (y) within 90° of
/// the world's: `(R e_y) · e_y = R[1][1] > 0`.
pub(crate) fn is_upright(r: &Matrix3<f64>) -> bool {
    r[(1, 1)] > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn rot(axis: [f64; 3], deg: f64) -> Matrix3<f64> {
        behave_geom::rotation::exp(&(Vector3::from(axis).normalize() * deg.to_radians()))
    }

    fn c(cost: f64, rotation: Matrix3<f64>, from_net: bool) -> Candidate {
        Candidate { cost, rotation, from_net }
    }

    const RULE: FirstStartRule =
        FirstStartRule { net_tolerance: 0.05, near_tie: 0.1, prefer_upright: true };

    #[test]
    fn an_upside_down_best_gives_way_to_an_upright_near_tie() {
        let flipped = rot([1.0, 0.0, 0.0], 180.0);
        let tilted = rot([0.0, 0.3, 1.0], 40.0); // lifted, 37° from the vertical: upright
        assert!(!is_upright(&flipped) && is_upright(&tilted));
        let cands = [c(1.00, flipped, false), c(1.08, tilted, false), c(1.05, flipped, false)];
        assert_eq!(RULE.pick(&cands), Some(1));
        // Beyond the near tie, or with the rule off, the lowest cost stays.
        let far = [c(1.00, flipped, false), c(1.2, tilted, false)];
        assert_eq!(RULE.pick(&far), Some(0));
        let off = FirstStartRule { prefer_upright: false, ..RULE };
        assert_eq!(off.pick(&cands), Some(0));
        // The lowest of several upright near ties.
        let two =
            [c(1.0, flipped, false), c(1.09, tilted, false), c(1.03, Matrix3::identity(), false)];
        assert_eq!(RULE.pick(&two), Some(2));
    }

    #[test]
    fn an_upright_best_and_the_network_come_first() {
        let lying = rot([0.0, 0.0, 1.0], 100.0); // on its side
        let cands = [c(1.0, Matrix3::identity(), false), c(1.01, lying, false)];
        assert_eq!(RULE.pick(&cands), Some(0));
        // The network's hypothesis within its tolerance wins even when it is not upright.
        let net = [c(1.0, Matrix3::identity(), false), c(1.04, lying, true)];
        assert_eq!(RULE.pick(&net), Some(1));
        assert!(!is_upright(&lying));
        assert_eq!(RULE.pick(&[]), None);
    }
}
