//! The tracker: fits every frame of the selected sequences and writes BEHAVE-layout outputs.
//!
//! Per frame, under `OUT/<seq>/<frame>/`:
//! - `person/<method>/person_fit.pkl` (`pose` 156 in SMPL-H layout, `betas`, `trans`) + `.ply`;
//! - `<cat>/<method>/<cat>_fit.pkl` (`angle`, `trans` of the centred simplified template) + `.ply`
//!   (`<cat>` is BEHAVE's folder name: `chair`, `sports ball` or the object);
//! - `person/<method>/fit_info.json`: status (`ok` / `partial` / `failed`), flags, counts,
//!   per-term energies and the exact f64 state (the warm start of the next frame). It is written
//!   last, so it marks a finished frame.
//!
//! Per sequence: `OUT/<seq>/smpl_fit_all.npz` and `object_fit_all.npz` over the fitted frames.
//!
//! Sequences run in parallel (rayon); frames within a sequence run in order because each warm-
//! starts from the previous one. A rerun skips frames whose `fit_info.json` exists (unless
//! `force`) and warm-starts from the last one written, so a killed run resumes and reproduces
//! its outputs byte for byte (the solver is deterministic). All writes are atomic.
//!
//! Methods ([`Method`]): `fit-input` fits the templates to the input directly; `behave` also
//! runs the network once per frame ([`crate::guidance::predict`]) and adds the network-guided
//! terms (the body correspondences are posed by a diffused copy of the sequence's body, built
//! once per sequence). A frame where the network cannot run is fitted like `fit-input` and
//! marked `partial` with the flag `no_network` and the reason in `input_errors`. The per-sequence
//! npz files carry no method name: give each method its own output root.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use behave_body::Body;
use behave_data::lift::{LiftCamera, LiftOptions};
use behave_data::{Capture, Frame, Sequence};
use behave_geom::ply;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::FitConfig;
use crate::error::{FitError, Result};
use crate::frame::{Fitter, FrameFit, FrameInput};
use crate::geometry::ObjectShape;
use crate::guidance::NetworkInput;
use crate::model::to_params;
use crate::prior::PosePrior;
use crate::terms::keypoints2d::View;

/// How frames are fitted.
#[derive(Clone)]
pub enum Method {
    /// `fit-input`: the body and object templates fitted to the lifted clouds and keypoints.
    FitInput,
    /// `behave`: `fit-input` plus the network-guided terms, with this network.
    Behave(Arc<behave_net::Predictor>),
}

impl Method {
    /// The method's name, also its output folder under `person/` and `<cat>/`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::FitInput => "fit-input",
            Method::Behave(_) => "behave",
        }
    }
    /// The network, for `behave`.
    pub fn predictor(&self) -> Option<&behave_net::Predictor> {
        match self {
            Method::FitInput => None,
            Method::Behave(p) => Some(p),
        }
    }
}

impl std::fmt::Debug for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::FitInput => write!(f, "FitInput"),
            Method::Behave(p) => write!(f, "Behave({})", p.config().name),
        }
    }
}

/// What to track and where to write it.
#[derive(Debug, Clone)]
pub struct TrackOptions {
    /// The method (its name is the output folder under `person/` and `<cat>/`).
    pub method: Method,
    /// Output root.
    pub out: PathBuf,
    /// Refit frames that already have outputs.
    pub force: bool,
    /// Fitting configuration.
    pub cfg: FitConfig,
    /// Sequences to track (None: all of the capture).
    pub sequences: Option<Vec<String>>,
    /// This process's shard of the sequence list.
    pub shard: behave_jobs::Shard,
}

/// Which body model fits a sequence.
#[derive(Debug, Clone)]
// One value per run, passed by reference: boxing the gendered variant would buy nothing.
#[allow(clippy::large_enum_variant)]
pub enum Bodies {
    /// One model for every sequence.
    Fixed(Body),
    /// The open body of the sequence's gender (`info.json`), as BEHAVE uses gendered models.
    ByGender {
        /// For male subjects.
        male: Body,
        /// For female subjects.
        female: Body,
    },
}

impl Bodies {
    /// Resolves a `--model` value: `open` = [`Bodies::ByGender`] with the open bodies, anything
    /// else (`open-male`, `open-female`, `open-neutral`, a model file) = [`Bodies::Fixed`].
    pub fn resolve(spec: &str) -> Result<Bodies> {
        let load = |s: &str| {
            behave_body::resolve(s).map_err(|e| FitError::Invalid(format!("body model `{s}`: {e}")))
        };
        if spec == "open" {
            Ok(Bodies::ByGender { male: load("open-male")?, female: load("open-female")? })
        } else {
            Ok(Bodies::Fixed(load(spec)?))
        }
    }
    /// The model for a sequence of `gender` (neutral sequences use the male body).
    pub fn for_gender(&self, gender: behave_body::Gender) -> &Body {
        match self {
            Bodies::Fixed(b) => b,
            Bodies::ByGender { male, female } => match gender {
                behave_body::Gender::Female => female,
                _ => male,
            },
        }
    }
    /// Joint count (for the pose prior).
    pub fn num_joints(&self) -> usize {
        self.for_gender(behave_body::Gender::Male).num_joints()
    }
}

/// Per-sequence outcome.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SeqSummary {
    /// Sequence name.
    pub name: String,
    /// Frames in the sequence.
    pub frames: usize,
    /// Frames fitted in this run.
    pub fitted: usize,
    /// Frames skipped because their outputs existed.
    pub resumed: usize,
    /// Frames fitted with missing inputs (`partial`).
    pub partial: usize,
    /// The `partial` frames of this run with their reasons (`; `-joined).
    #[serde(default)]
    pub partial_frames: Vec<(String, String)>,
    /// Frames of this run whose result is implausible (`suspect`, see [`crate::sanity`]), with
    /// the reasons.
    #[serde(default)]
    pub suspect: Vec<(String, String)>,
    /// Frames that failed, with the reason.
    pub failed: Vec<(String, String)>,
    /// Wall time spent fitting in this run (seconds).
    pub seconds: f64,
}

/// The per-frame record written to `fit_info.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitInfo {
    /// `ok`, `partial` (inputs missing, corrupt or degenerate: see `input_errors`), `suspect`
    /// (the result is implausible: see `problems`) or `failed`.
    pub status: String,
    /// Method name.
    pub method: String,
    /// Problems reading the inputs (missing files, corrupt images), by file.
    pub input_errors: Vec<String>,
    /// Why the result is implausible ([`crate::sanity::check`]); empty for a plausible fit.
    #[serde(default)]
    pub problems: Vec<String>,
    /// The fit (state, flags, energies).
    pub fit: FrameFit,
}

/// Paths of one frame's outputs (the data crate's prediction layout).
pub use behave_data::predwrite::PredictionPaths as OutputPaths;

/// The 156-D SMPL-H pose of a fit: 24-joint (SMPL-tree) poses are mapped as BEHAVE maps SMPL
/// (`smpl_to_smplh_pose`), 52-joint poses are kept.
pub fn smplh_pose(pose: &[f64]) -> Result<Vec<f64>> {
    match pose.len() {
        72 => Ok(behave_body::smplh::smpl_to_smplh_pose(pose)),
        156 => Ok(pose.to_vec()),
        n => Err(FitError::Invalid(format!("cannot store a {n}-D pose in BEHAVE's 156-D layout"))),
    }
}

/// Writes the person and object fits of one frame (pkl + ply each, through the data crate's
/// prediction layout writer) and then `fit_info.json`.
pub fn write_frame(
    paths: &OutputPaths,
    body: &Body,
    object: Option<&ObjectShape>,
    info: &FitInfo,
) -> Result<()> {
    use behave_data::predwrite::{write_object_prediction, write_person_prediction};
    let fit = &info.fit;
    let mut params = to_params(body, &fit.body)?;
    let posed =
        body.forward(&params).map_err(|e| FitError::Invalid(format!("body forward: {e}")))?;
    params.pose = smplh_pose(&params.pose)?;
    write_person_prediction(paths, &params, &body.mesh(&posed))
        .map_err(|e| FitError::file(&paths.person_pkl, e))?;
    // An object the fitter could not fit (flag `object_not_fitted`, too few points) has a
    // placeholder pose: the frame is `partial` for it, and there is no fit to judge.
    let fitted = !fit.status.flags.iter().any(|f| f == "object_not_fitted");
    if let Some(obj) = object.filter(|_| fitted) {
        let st = fit.state();
        let pose = behave_data::ObjectPose { angle: fit.obj_angle, trans: fit.obj_trans };
        write_object_prediction(paths, &pose, &obj.mesh(&st.obj_rot, &st.obj_trans))
            .map_err(|e| FitError::file(&paths.object_pkl, e))?;
    }
    let json = serde_json::to_string_pretty(info).map_err(|e| FitError::file(&paths.info, e))?;
    behave_jobs::atomic_write(&paths.info, json.as_bytes())
        .map_err(|e| FitError::file(&paths.info, e))
}

/// Reads a frame's `fit_info.json` (None when absent or unreadable: the frame is refitted).
pub fn read_info(path: &Path) -> Option<FitInfo> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn cloud(path: &Path) -> Result<Vec<[f64; 3]>> {
    let m = ply::read(path).map_err(|e| FitError::file(path, e))?;
    Ok(m.vertices
        .iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .map(|p| p.map(|x| x as f64))
        .collect())
}

/// Inputs of one frame: the fused clouds (`person/person.ply`, `<cat>/<cat>.ply`, else lifted
/// from the RGB-D images), and the OpenPose detections of every camera with images (a camera whose images are
/// missing is left out of the views). Problems are collected
/// in the returned list, never fatal.
pub fn load_input(
    frame: &Frame,
    views: &[View],
    lift_cams: &[LiftCamera],
    object_box: [f32; 3],
) -> (FrameInput, Vec<String>) {
    let mut errors = Vec::new();
    let mut input = FrameInput::default();
    // Cameras whose images are missing (a partial rig: fewer Kinects) contribute no view: their
    // visibility would ask the model to match data that was never captured.
    let mut missing: Vec<u32> = Vec::new();
    let folder = frame.object_folder();
    let (pp, op) = (frame.paths.person_cloud(), frame.paths.object_cloud(&folder));
    if pp.is_file() && op.is_file() {
        match cloud(&pp) {
            Ok(c) => input.person = c,
            Err(e) => errors.push(e.to_string()),
        }
        match cloud(&op) {
            Ok(c) => input.object = c,
            Err(e) => errors.push(e.to_string()),
        }
    } else {
        let opts = LiftOptions { object_box, voxel: Some(0.01), ..LiftOptions::default() };
        match behave_data::lift::lift_frame(frame, lift_cams, &opts) {
            Ok(l) => {
                let f = |c: &behave_data::lift::Cloud| {
                    c.points.iter().map(|p| p.map(|x| x as f64)).collect()
                };
                input.person = f(&l.person);
                input.object = f(&l.object);
                errors.extend(l.problems());
                missing.extend(l.skipped_cameras());
            }
            Err(e) => errors.push(e.to_string()),
        }
    }
    for (v, lc) in views.iter().zip(lift_cams).filter(|(_, lc)| !missing.contains(&lc.kinect)) {
        let keypoints = match frame.openpose(lc.kinect) {
            Ok(op) => op.body.iter().map(|k| [k[0] as f64, k[1] as f64, k[2] as f64]).collect(),
            Err(e) => {
                errors.push(e.to_string());
                Vec::new()
            }
        };
        input.views.push(View { camera: v.camera.clone(), keypoints });
    }
    (input, errors)
}

/// The [`crate::sanity::check`] reasons of a fit: the posed body against the person cloud and
/// the placed object against the object cloud, both against the frame's cameras.
fn plausibility(
    body: &Body,
    object: Option<&ObjectShape>,
    fit: &FrameFit,
    input: &FrameInput,
) -> Result<Vec<String>> {
    let params = to_params(body, &fit.body)?;
    let posed =
        body.forward(&params).map_err(|e| FitError::Invalid(format!("body forward: {e}")))?;
    let mut out = crate::sanity::check("body", &posed.vertices, &input.person, &input.views);
    // An object the fitter could not fit (flag `object_not_fitted`, too few points) has a
    // placeholder pose: the frame is `partial` for it, and there is no fit to judge.
    let fitted = !fit.status.flags.iter().any(|f| f == "object_not_fitted");
    if let Some(obj) = object.filter(|_| fitted) {
        let st = fit.state();
        let m = obj.mesh(&st.obj_rot, &st.obj_trans);
        let v: Vec<[f64; 3]> = m.vertices.iter().map(|p| p.map(|x| x as f64)).collect();
        out.extend(crate::sanity::check("object", &v, &input.object, &input.views));
    }
    Ok(out)
}

/// Tracks one sequence (frames in order, resumable) and writes its npz files.
pub fn track_sequence(
    capture: &Capture,
    seq: &Sequence,
    body: &Body,
    prior: &PosePrior,
    opts: &TrackOptions,
    progress: &indicatif::ProgressBar,
) -> Result<SeqSummary> {
    let start = std::time::Instant::now();
    let mut summary =
        SeqSummary { name: seq.name.clone(), frames: seq.frames.len(), ..Default::default() };
    let cat = seq.object().to_string();
    let template = capture.template(&cat);
    let (object, object_box): (Option<Arc<ObjectShape>>, [f32; 3]) = match &template {
        Ok(t) => {
            (Some(ObjectShape::from_template(t)?), behave_data::lift::object_box(&cat, &t.mesh))
        }
        Err(e) => {
            tracing::warn!("{}: no object template ({e}); fitting the body only", seq.name);
            (None, LiftOptions::default().object_box)
        }
    };
    let calib = seq
        .calibration()
        .map_err(|e| FitError::Invalid(format!("{}: calibration: {e}", seq.name)))?;
    let views: Vec<View> =
        calib.iter().map(|c| View { camera: c.camera.clone(), keypoints: Vec::new() }).collect();
    let lift_cams: Vec<LiftCamera> = calib.iter().map(LiftCamera::new).collect();
    let diffused = match opts.method {
        Method::FitInput => None,
        Method::Behave(_) => Some(Arc::new(
            behave_body::diffused::DiffusedBody::new(
                body,
                opts.cfg.network.diffused_res,
                behave_body::diffused::DEFAULT_MARGIN,
            )
            .map_err(|e| FitError::Invalid(format!("{}: diffused body: {e}", seq.name)))?,
        )),
    };
    let fitter = Fitter {
        model: body,
        object: object.clone(),
        prior: prior.clone(),
        cfg: opts.cfg.clone(),
        diffused,
    };
    let method = opts.method.name();
    let mut prev: Option<FrameFit> = None;
    let mut fits: Vec<(String, FrameFit)> = Vec::new();
    for name in &seq.frames {
        let paths = OutputPaths::new(&opts.out, &seq.name, name, &cat, method);
        if !opts.force
            && let Some(info) = read_info(&paths.info)
        {
            summary.resumed += 1;
            fits.push((name.clone(), info.fit.clone()));
            prev = Some(info.fit);
            progress.inc(1);
            continue;
        }
        let frame = seq.frame(name);
        let (mut input, mut input_errors) = load_input(&frame, &views, &lift_cams, object_box);
        if let Some(net) = opts.method.predictor() {
            let cfg = &opts.cfg.network;
            input.network = match crate::guidance::predict(
                net,
                &input.person,
                &input.object,
                object.as_deref(),
                cfg,
            ) {
                Ok(g) => NetworkInput::Ready(Arc::new(g)),
                Err(e) => {
                    input_errors.push(format!("network: {e}"));
                    NetworkInput::Failed(e.to_string())
                }
            };
        }
        let warm = if opts.cfg.init.warm_start { prev.as_ref() } else { None };
        match fitter.fit(&input, warm) {
            Ok(fit) => {
                let problems = plausibility(body, object.as_deref(), &fit, &input)?;
                let status = if !problems.is_empty() {
                    // A suspect result of bad inputs names both: what is wrong with the result
                    // and what was wrong with the inputs.
                    let mut why = problems.join("; ");
                    if !input_errors.is_empty() {
                        why.push_str(&format!("; inputs: {}", input_errors.join("; ")));
                    }
                    summary.suspect.push((name.clone(), why));
                    "suspect".to_string()
                } else if fit.status.summary() == "partial" || !input_errors.is_empty() {
                    let mut why = fit.status.flags.clone();
                    why.extend(input_errors.iter().cloned());
                    summary.partial_frames.push((name.clone(), why.join("; ")));
                    "partial".to_string()
                } else {
                    "ok".to_string()
                };
                summary.partial += usize::from(status == "partial");
                let info =
                    FitInfo { status, method: method.to_string(), input_errors, problems, fit };
                write_frame(&paths, body, object.as_deref(), &info)?;
                summary.fitted += 1;
                fits.push((name.clone(), info.fit.clone()));
                prev = Some(info.fit);
            }
            Err(e) => {
                tracing::warn!("{}/{name}: fit failed: {e}", seq.name);
                summary.failed.push((name.clone(), e.to_string()));
            }
        }
        progress.inc(1);
    }
    write_npz(&opts.out.join(&seq.name), body, seq, &fits, object.is_some())?;
    summary.seconds = start.elapsed().as_secs_f64();
    Ok(summary)
}

fn write_npz(
    dir: &Path,
    body: &Body,
    seq: &Sequence,
    fits: &[(String, FrameFit)],
    with_object: bool,
) -> Result<()> {
    use behave_data::write::{
        ObjectFitAll, ObjectPose, SmplFitAll, write_object_fit_all, write_smpl_fit_all,
    };
    let mut params = Vec::new();
    for (_, f) in fits {
        let mut p = to_params(body, &f.body)?;
        p.pose = smplh_pose(&p.pose)?;
        p.betas.truncate(10);
        params.push(p);
    }
    let frame_times: Vec<String> = fits.iter().map(|(n, _)| n.clone()).collect();
    let smpl = SmplFitAll { frame_times: frame_times.clone(), params, gender: seq.gender() };
    write_smpl_fit_all(dir, &smpl).map_err(|e| FitError::file(dir.join("smpl_fit_all.npz"), e))?;
    if with_object {
        let poses = fits
            .iter()
            .map(|(_, f)| ObjectPose { angle: f.obj_angle, trans: f.obj_trans })
            .collect();
        write_object_fit_all(dir, &ObjectFitAll { frame_times, poses })
            .map_err(|e| FitError::file(dir.join("object_fit_all.npz"), e))?;
    }
    Ok(())
}

/// Tracks the selected sequences of `capture` (this shard's share), sequences in parallel.
/// A sequence that fails (e.g. unreadable calibration) is reported and does not stop the others.
pub fn track(
    capture: &Capture,
    bodies: &Bodies,
    prior: &PosePrior,
    opts: &TrackOptions,
) -> Result<Vec<Result<SeqSummary>>> {
    let names = match &opts.sequences {
        Some(s) => s.clone(),
        None => capture.sequences.clone(),
    };
    let names = opts.shard.select(&names);
    let seqs: Vec<Result<Sequence>> = names
        .iter()
        .map(|n| capture.sequence(n).map_err(|e| FitError::Invalid(format!("sequence {n}: {e}"))))
        .collect();
    let total: usize = seqs.iter().flatten().map(|s| s.frames.len()).sum();
    let pb = behave_jobs::progress::bar(total as u64, "frames");
    let out = seqs
        .into_par_iter()
        .map(|s| {
            s.and_then(|s| {
                track_sequence(capture, &s, bodies.for_gender(s.gender()), prior, opts, &pb)
            })
        })
        .collect();
    pb.finish_and_clear();
    Ok(out)
}
