//! Fitting one frame: the body and the object to the input point clouds and keypoints, from a
//! cold start (triangulation + IK, PCA hypotheses) or warm-started from the previous frame, with
//! re-initialisation when the warm fit degrades.
//!
//! Order: object (occluded by the warm body when there is one), then the body (the object as
//! occluder), then a short object refinement with the fitted body as occluder. Missing inputs
//! are flagged and fitted as far as possible: no person points → keypoints and priors only; no
//! keypoints → points only (global pose from the point cloud); no object points → the object
//! keeps its warm pose (or is not fitted).
//!
//! With network guidance (`behave` method, [`FrameInput::network`] = [`NetworkInput::Ready`])
//! the same solves also carry the network-guided terms ([`crate::terms::network`]): the body
//! correspondence term in the body solve (needs [`Fitter::diffused`]), the predicted object
//! distance in every object solve, optionally contacts in both, and the rotation implied by the
//! mean predicted object axes joins the principal-axis hypotheses of a cold start (the lowest
//! energy wins). When the network could not run ([`NetworkInput::Failed`]) the frame is fitted
//! with the `fit-input` energies and flagged `no_network`.

use std::sync::Arc;

use behave_body::diffused::DiffusedBody;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::config::FitConfig;
use crate::error::Result;
use crate::geometry::{ObjectShape, stride_indices};
use crate::guidance::{Guidance, NetworkInput};
use crate::init;
use crate::model::BodyModel;
use crate::params::{Blocks, State};
use crate::prior::PosePrior;
use crate::solver::{Problem, Report, SolverConfig, solve};
use crate::terms::body_surface::{BodyToScan, ScanToBody};
use crate::terms::keypoints2d::{Keypoints2d, View};
use crate::terms::network::{BodyCorrespondence, Contacts, ObjectDistance, template_samples};
use crate::terms::object::{ObjectToScan, Penetration, ScanToObject};
use crate::terms::points::Keypoints3d;
use crate::terms::priors::{JointLimits, PosePriorTerm, ShapePrior, TemporalBody, TemporalObject};

pub use crate::geometry::MIN_POINTS;

mod object_init;
pub use object_init::{COARSE_ITERS, ICP_ITERS, REFINE_ITERS, REFINED};

/// The inputs of one frame (world metres).
#[derive(Debug, Clone, Default)]
pub struct FrameInput {
    /// Fused person point cloud.
    pub person: Vec<[f64; 3]>,
    /// Fused object point cloud.
    pub object: Vec<[f64; 3]>,
    /// Cameras with their OpenPose BODY_25 detections (empty keypoints when missing).
    pub views: Vec<View>,
    /// The network's guidance for this frame (`behave` method), if any.
    pub network: NetworkInput,
}

impl FrameInput {
    fn guidance(&self) -> Option<&Guidance> {
        match &self.network {
            NetworkInput::Ready(g) => Some(g),
            _ => None,
        }
    }
}

/// What was available and what was done for a frame (written to `fit_info.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameStatus {
    /// Person points used (after subsampling).
    pub person_points: usize,
    /// Object points used.
    pub object_points: usize,
    /// 2-D detections at or above the confidence threshold.
    pub keypoints_2d: usize,
    /// Keypoints triangulated (or, seen by one camera only, lifted onto the person cloud).
    pub keypoints_3d: usize,
    /// Person points with network correspondences used by the body solve (`behave` method).
    #[serde(default)]
    pub network_points: usize,
    /// Flags: `no_person_points`, `no_object_points`, `no_keypoints`, `no_network` (the
    /// network could not run: fitted without its terms), `network` (network terms used),
    /// `network_rotation` (the object's cold start won with the predicted axes),
    /// `body_not_fitted`, `object_not_fitted`, `cold_start`, `reinitialised`.
    pub flags: Vec<String>,
}

impl FrameStatus {
    /// `ok` when no input was missing and both the body and the object were fitted, else
    /// `partial`.
    pub fn summary(&self) -> &'static str {
        let missing = [
            "no_person_points",
            "no_object_points",
            "no_keypoints",
            "no_network",
            "body_not_fitted",
            "object_not_fitted",
        ];
        if self.flags.iter().any(|f| missing.contains(&f.as_str())) { "partial" } else { "ok" }
    }
}

/// The result of fitting one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameFit {
    /// Body parameters `[pose, betas, trans]`.
    pub body: Vec<f64>,
    /// Object rotation, axis-angle (radians).
    pub obj_angle: [f64; 3],
    /// Object translation (metres).
    pub obj_trans: [f64; 3],
    /// Availability and flags.
    pub status: FrameStatus,
    /// Mean cost per residual group of the body solve (re-initialisation test), if fitted.
    pub body_quality: Option<f64>,
    /// Mean cost per residual group of the object solve, if fitted.
    pub object_quality: Option<f64>,
    /// Body solve report.
    pub body_report: Option<Report>,
    /// Object solve report.
    pub object_report: Option<Report>,
}

impl FrameFit {
    /// The fit as a solver state.
    pub fn state(&self) -> State {
        State {
            body: self.body.clone(),
            obj_rot: behave_geom::rotation::exp(&Vector3::from(self.obj_angle)),
            obj_trans: Vector3::from(self.obj_trans),
        }
    }
}

fn quality(r: &Report) -> f64 {
    let groups: usize = r.terms.iter().map(|t| t.groups).sum();
    r.final_cost / groups.max(1) as f64
}

/// Fits frames for one body model and one object.
pub struct Fitter<'a> {
    /// The body model.
    pub model: &'a dyn BodyModel,
    /// The object template (None: the object is not fitted).
    pub object: Option<Arc<ObjectShape>>,
    /// The pose prior.
    pub prior: PosePrior,
    /// Weights and caps.
    pub cfg: FitConfig,
    /// The diffused body of `model` (poses the network's canonical correspondences); without it
    /// the body correspondence and contact terms are skipped.
    pub diffused: Option<Arc<DiffusedBody>>,
}

fn subsample(p: &[[f64; 3]], max: usize) -> Vec<[f64; 3]> {
    stride_indices(p.len(), max).into_iter().map(|i| p[i]).collect()
}

impl<'a> Fitter<'a> {
    /// The body correspondence term (`body` solves) and the contact term (both solves).
    fn add_network_terms(&self, input: &FrameInput, p: &mut Problem<'a>, body: bool) {
        let (Some(g), Some(d)) = (input.guidance(), &self.diffused) else { return };
        let t = &self.cfg.terms;
        if body && !g.human.is_empty() && t.extra("network_corr").weight > 0.0 {
            let v = self.cfg.network.corr_vector_below;
            p.add(BodyCorrespondence::new(d.clone(), g.human.clone(), v, t.extra("network_corr")));
        }
        let contacts_on = t.extra("network_contact").weight > 0.0;
        if let (Some(o), false, true) = (&self.object, g.contacts.is_empty(), contacts_on) {
            let c = g.contacts.clone();
            p.add(Contacts::new(d.clone(), o.clone(), c, t.extra("network_contact")));
        }
    }

    fn add_priors(&self, p: &mut Problem<'a>) -> Result<()> {
        let t = &self.cfg.terms;
        p.add(PosePriorTerm::new(&self.prior, self.model.num_joints(), t.pose_prior)?);
        p.add(JointLimits::new(&self.prior, t.joint_limits));
        p.add(ShapePrior::new(t.shape_prior));
        Ok(())
    }

    fn solver(&self, max_iters: usize) -> SolverConfig {
        SolverConfig {
            max_iters: max_iters.min(self.cfg.solver.max_iters).max(1),
            ..self.cfg.solver
        }
    }

    /// Body solve on the available data; `None` when there is nothing to fit to.
    fn fit_body(
        &self,
        input: &FrameInput,
        person: &[[f64; 3]],
        state: &State,
        prev: Option<&State>,
        iters: usize,
    ) -> Result<Option<(State, Report)>> {
        let t = &self.cfg.terms;
        let kp = Keypoints2d::new(
            self.model.keypoints().to_vec(),
            input.views.clone(),
            self.cfg.init.min_keypoint_conf,
            t.keypoints_2d,
        );
        if person.len() < MIN_POINTS && kp.count() == 0 {
            return Ok(None);
        }
        let mut p = Problem::new(self.model, Blocks::body_only());
        if person.len() >= MIN_POINTS {
            let faces = self.model.faces().to_vec();
            p.add(ScanToBody::new(person.to_vec(), faces.clone(), t.scan_to_body));
            let cams = input.views.iter().map(|v| v.camera.clone()).collect();
            p.add(BodyToScan::new(
                person.to_vec(),
                faces,
                self.model.num_vertices(),
                self.cfg.sampling.max_body_points,
                cams,
                self.object.clone(),
                t.body_to_scan,
            )?);
        }
        if kp.count() > 0 {
            p.add(kp);
        }
        self.add_network_terms(input, &mut p, true);
        self.add_priors(&mut p)?;
        if let Some(prev) = prev {
            p.add(TemporalBody::new(prev.body.clone(), t.temporal_body));
        }
        Ok(Some(solve(&mut p, state.clone(), &self.solver(iters))?))
    }

    /// Object solve (object blocks only) from `state`; `body_occludes` uses the state's body.
    fn fit_object(
        &self,
        input: &FrameInput,
        object: &[[f64; 3]],
        state: &State,
        body_occludes: bool,
        prev: Option<&State>,
        iters: usize,
    ) -> Result<Option<(State, Report)>> {
        let Some(model) = &self.object else { return Ok(None) };
        if object.len() < MIN_POINTS {
            return Ok(None);
        }
        let t = &self.cfg.terms;
        let mut p = Problem::new(self.model, Blocks::object_only());
        p.add(ScanToObject::new(object.to_vec(), model.clone(), t.obj_scan_to_mesh));
        let cams = input.views.iter().map(|v| v.camera.clone()).collect();
        p.add(ObjectToScan::new(
            object.to_vec(),
            model.clone(),
            self.cfg.sampling.max_object_points,
            cams,
            body_occludes,
            t.obj_mesh_to_scan,
        )?);
        if body_occludes {
            p.add(Penetration::new(model.clone(), self.model.faces().to_vec(), 300, t.penetration));
        }
        let dist_on = t.extra("network_object").weight > 0.0;
        if let Some(grid) = input.guidance().and_then(|g| g.object_grid.clone()).filter(|_| dist_on)
        {
            let samples = template_samples(model, self.cfg.network.object_samples);
            p.add(ObjectDistance::new(samples, grid, t.extra("network_object")));
        }
        if body_occludes {
            self.add_network_terms(input, &mut p, false);
        }
        if let (Some(prev), true) = (prev, t.temporal_object.weight > 0.0) {
            p.add(TemporalObject::new(prev.obj_rot, prev.obj_trans, t.temporal_object));
        }
        Ok(Some(solve(&mut p, state.clone(), &self.solver(iters))?))
    }

    /// Cold body initialisation: global pose from triangulated torso keypoints (else upright at
    /// the person cloud's centroid), then IK on the triangulated keypoints. With
    /// `init.body_hypotheses` several global orientations are tried (see
    /// [`crate::config::InitConfig::body_hypotheses`]): each gets the IK and a brief body solve
    /// on the frame's energies, and the lowest cost is kept, so a start facing away (left and
    /// right swapped by the keypoints, or a torso fit gone wrong) does not stay backwards.
    fn init_body(
        &self,
        input: &FrameInput,
        person: &[[f64; 3]],
        status: &mut FrameStatus,
        object_pose: Option<&State>,
    ) -> Result<State> {
        let zero = State::zeros(&self.model.layout());
        let kp_defs = self.model.keypoints();
        let min_conf = self.cfg.init.min_keypoint_conf;
        let mut tri = init::triangulate(&input.views, kp_defs.len(), min_conf);
        // Keypoints seen by one camera only (a 1-camera rig) are lifted onto the person cloud.
        init::lift_single_view(&input.views, &mut tri, person, min_conf);
        status.keypoints_3d = tri.iter().flatten().count();
        let centroid = if person.is_empty() {
            Vector3::new(0.0, 0.0, 2.2)
        } else {
            person.iter().fold(Vector3::zeros(), |a, p| a + Vector3::from(*p)) / person.len() as f64
        };
        let (r0, root) = match init::global_from_torso(self.model, &zero, &tri) {
            Some(g) => (g.r, g.t),
            None => (init::upright_rotation(), centroid),
        };
        let mut starts = vec![(r0, root)];
        if self.cfg.init.body_hypotheses {
            starts.extend(init::facing_hypotheses(&r0, person).into_iter().map(|r| (r, root)));
            // The network's canonical correspondences (the part/correspondence heads) give one
            // more: the rotation of the rest-pose body onto the observed points.
            if self.cfg.network.use_parts
                && let Some(r) = input.guidance().and_then(init::facing_from_correspondences)
            {
                starts.push((r, root));
            }
        }
        let ik = |r: &Matrix3<f64>, root: &Vector3<f64>| -> Result<State> {
            let mut state = zero.clone();
            if let Some(o) = object_pose {
                state.obj_rot = o.obj_rot;
                state.obj_trans = o.obj_trans;
            }
            init::place_body(self.model, &mut state, r, root);
            if status.keypoints_3d >= 4 {
                let mut p =
                    Problem::new(self.model, Blocks { betas: false, ..Blocks::body_only() });
                p.add(Keypoints3d::new(kp_defs.to_vec(), tri.clone(), self.cfg.terms.keypoints_3d));
                self.add_priors(&mut p)?;
                state = solve(&mut p, state, &self.solver(10))?.0;
            }
            Ok(state)
        };
        if starts.len() == 1 {
            return ik(&r0, &root);
        }
        let mut best: Option<(f64, State)> = None;
        for (r, root) in &starts {
            let st = ik(r, root)?;
            let scored = self.fit_body(input, person, &st, None, self.cfg.init.hypothesis_iters)?;
            let Some((s1, rep)) = scored else { return ik(&r0, root) };
            if best.as_ref().is_none_or(|b| rep.final_cost < b.0) {
                best = Some((rep.final_cost, s1));
            }
        }
        Ok(best.map(|b| b.1).unwrap_or(zero))
    }

    /// Where a cold start that could not fit the object (fewer than [`MIN_POINTS`] object
    /// points) leaves it, flagged `object_not_fitted`: upright, its template's centroid at the
    /// centroid of the object points there are, else of the person's, else where it was. The
    /// pose is a placeholder near the data (never the camera's origin), not a measurement.
    fn place_unfitted_object(&self, state: &mut State, object: &[[f64; 3]], person: &[[f64; 3]]) {
        let Some(model) = &self.object else { return };
        let mean = crate::geometry::finite_centroid;
        let Some(target) = mean(object).or_else(|| mean(person)) else { return };
        let Some(centre) = mean(&model.vertices) else { return };
        state.obj_rot = Matrix3::identity();
        state.obj_trans = target - centre;
    }

    fn fit_once(&self, input: &FrameInput, warm: Option<&FrameFit>) -> Result<FrameFit> {
        let mut status = FrameStatus::default();
        let person = subsample(&input.person, self.cfg.sampling.max_body_points);
        let object = subsample(&input.object, self.cfg.sampling.max_object_points);
        status.person_points = person.len();
        status.object_points = object.len();
        let defs = self.model.keypoints();
        status.keypoints_2d = Keypoints2d::new(
            defs.to_vec(),
            input.views.clone(),
            self.cfg.init.min_keypoint_conf,
            self.cfg.terms.keypoints_2d,
        )
        .count();
        let mut flag = |f: &str| status.flags.push(f.to_string());
        if person.len() < MIN_POINTS {
            flag("no_person_points");
        }
        match &input.network {
            NetworkInput::NotUsed => {}
            NetworkInput::Failed(_) => flag("no_network"),
            NetworkInput::Ready(g) => {
                flag("network");
                if self.diffused.is_some() {
                    status.network_points = g.human.len();
                }
            }
        }
        if object.len() < MIN_POINTS {
            flag("no_object_points");
        }
        if status.keypoints_2d == 0 {
            flag("no_keypoints");
        }
        let prev = warm.map(FrameFit::state);
        let mut state = match &prev {
            Some(p) => p.clone(),
            None => {
                status.flags.push("cold_start".into());
                self.init_body(input, &person, &mut status, None)?
            }
        };
        let iters = self.cfg.solver.max_iters;
        let obj = match &prev {
            Some(p) => self.fit_object(input, &object, &state, true, Some(p), iters)?,
            None => {
                match self.init_object(input, &object, &state, person.len() >= MIN_POINTS, None)? {
                    Some((s, r, from_net)) => {
                        if from_net {
                            status.flags.push("network_rotation".into());
                        }
                        Some((s, r))
                    }
                    None => None,
                }
            }
        };
        let mut object_report = None;
        if let Some((s, r)) = obj {
            state.obj_rot = s.obj_rot;
            state.obj_trans = s.obj_trans;
            object_report = Some(r);
        } else if prev.is_none() {
            self.place_unfitted_object(&mut state, &object, &person);
        }
        let mut body_report = None;
        match self.fit_body(input, &person, &state, prev.as_ref(), iters)? {
            Some((s, r)) => {
                state.body = s.body;
                body_report = Some(r);
            }
            None => status.flags.push("body_not_fitted".into()),
        }
        if prev.is_none() && object_report.is_some() {
            let occ = body_report.is_some();
            if let Some((s, r)) = self.fit_object(input, &object, &state, occ, None, iters)? {
                state.obj_rot = s.obj_rot;
                state.obj_trans = s.obj_trans;
                object_report = Some(r);
            }
        }
        if object_report.is_none() && self.object.is_some() {
            status.flags.push("object_not_fitted".into());
        }
        let angle = behave_geom::rotation::log(&state.obj_rot);
        Ok(FrameFit {
            body: state.body,
            obj_angle: [angle.x, angle.y, angle.z],
            obj_trans: [state.obj_trans.x, state.obj_trans.y, state.obj_trans.z],
            status,
            body_quality: body_report.as_ref().map(quality),
            object_quality: object_report.as_ref().map(quality),
            body_report,
            object_report,
        })
    }

    /// Fits one frame. With `warm` (the previous frame's fit) it warm-starts; the body and the
    /// object are then checked separately: when one's mean cost per residual exceeds
    /// `init.reinit_cost_ratio` times the previous frame's or the absolute
    /// `init.reinit_quality`, that one alone is re-fitted from a cold start (the body from the
    /// global hypotheses of [`Fitter`]'s cold start, the object from its principal-axis
    /// hypotheses, the symmetric equivalent nearest the previous rotation, with the temporal
    /// prior) and the better of the two fits is kept (flags `body_reinitialised` /
    /// `object_reinitialised`, and `reinitialised` when either was). Re-initialising the body
    /// never cold-starts the object, nor the other way round.
    pub fn fit(&self, input: &FrameInput, warm: Option<&FrameFit>) -> Result<FrameFit> {
        let Some(w) = warm else { return self.fit_once(input, None) };
        let mut fit = self.fit_once(input, Some(w))?;
        let ratio = self.cfg.init.reinit_cost_ratio;
        let poor = self.cfg.init.reinit_quality;
        let body_bad = needs_reinit(fit.body_quality, w.body_quality, ratio, poor);
        let object_bad = needs_reinit(fit.object_quality, w.object_quality, ratio, poor);
        if !(body_bad || object_bad) {
            return Ok(fit);
        }
        let person = subsample(&input.person, self.cfg.sampling.max_body_points);
        let object = subsample(&input.object, self.cfg.sampling.max_object_points);
        let prev = w.state();
        let mut state = fit.state();
        let iters = self.cfg.solver.max_iters;
        let mut flags = Vec::new();
        if body_bad {
            let mut st = FrameStatus::default();
            let cold = self.init_body(input, &person, &mut st, Some(&state))?;
            if let Some((s, r)) = self.fit_body(input, &person, &cold, Some(&prev), iters)?
                && fit.body_quality.is_none_or(|q| quality(&r) < q)
            {
                state.body = s.body;
                fit.body_quality = Some(quality(&r));
                fit.body_report = Some(r);
                flags.push("body_reinitialised");
            }
        }
        if object_bad {
            let occ = fit.body_report.is_some();
            if let Some((s, _, _)) = self.init_object(input, &object, &state, occ, Some(&prev))?
                && let Some((s, r)) =
                    self.fit_object(input, &object, &s, occ, Some(&prev), iters)?
                && fit.object_quality.is_none_or(|q| quality(&r) < q)
            {
                state.obj_rot = s.obj_rot;
                state.obj_trans = s.obj_trans;
                fit.object_quality = Some(quality(&r));
                fit.object_report = Some(r);
                flags.push("object_reinitialised");
            }
        }
        if !flags.is_empty() {
            flags.push("reinitialised");
            fit.status.flags.extend(flags.into_iter().map(String::from));
            let angle = behave_geom::rotation::log(&state.obj_rot);
            fit.body = state.body;
            fit.obj_angle = [angle.x, angle.y, angle.z];
            fit.obj_trans = [state.obj_trans.x, state.obj_trans.y, state.obj_trans.z];
        }
        Ok(fit)
    }
}

/// Whether a warm fit of quality `q` (mean cost per residual), after a previous frame of quality
/// `p`, should also be tried from a cold start: `q` above `ratio · p` or above `poor`. No
/// quality (nothing fitted) never triggers it.
pub(crate) fn needs_reinit(q: Option<f64>, p: Option<f64>, ratio: f64, poor: f64) -> bool {
    match (q, p) {
        (Some(q), Some(p)) => q > ratio * p.max(1e-12) || q > poor,
        (Some(q), None) => q > poor,
        _ => false,
    }
}

#[cfg(test)]
mod reinit_tests {
    use super::needs_reinit;

    #[test]
    fn reinit_on_a_cost_jump_or_a_poor_absolute_cost() {
        // The ratio test alone: 0.5 → 1.2 is a jump of 2.4×, under 3×.
        assert!(!needs_reinit(Some(1.2), Some(0.5), 3.0, 1.5));
        assert!(needs_reinit(Some(1.6), Some(0.5), 3.0, 1.5));
        // A poor warm fit after a poor frame (4.7 after 1.8): caught by the absolute bound.
        assert!(needs_reinit(Some(4.7), Some(1.8), 3.0, 1.5));
        assert!(!needs_reinit(Some(4.7), Some(1.8), 3.0, f64::INFINITY));
        assert!(needs_reinit(Some(2.0), None, 3.0, 1.5));
        assert!(!needs_reinit(None, Some(1.0), 3.0, 1.5));
    }
}
