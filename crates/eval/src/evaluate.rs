//! Scoring predictions in BEHAVE's layout against a dataset's ground truth.
//!
//! Predictions mirror the dataset's `sequences/` folder:
//! `PRED/<seq>/<frame>/person/<fit>/person_fit.{ply,pkl}` and
//! `PRED/<seq>/<frame>/<cat>/<obj_fit>/<cat>_fit.{ply,pkl}` (`<cat>` is BEHAVE's object folder,
//! `chair` / `sports ball` mapping included). A `.ply` is used when present; otherwise the `.pkl`
//! parameters are posed through the body model (`pose` of 72 or 156 values is adapted to the
//! model's layout) or through the object template. Ground truth comes from the dataset frame's
//! `person/fit02` and `<cat>/fit01` in the same way. A dataset's own ground truth can be scored as
//! a prediction (`--pred DATASET/sequences --fit fit02 --obj-fit fit01`).
//!
//! Frames without a prediction are counted as missing; unreadable or inconsistent predictions
//! (wrong vertex counts, NaNs) are recorded per frame as failures. Neither is silently skipped.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use behave_body::Body;
use behave_data::capture::{Capture, Frame, Sequence};
use behave_data::contacts::params_for_body;
use behave_data::fits::{read_object_fit, read_person_fit};
use behave_data::layout::object_folder_candidates;
use behave_data::ObjectTemplate;
use behave_geom::TriMesh;
use rayon::prelude::*;
use serde::Serialize;

use crate::metrics::{FrameErrors, FrameMeshes, Stats, align, frame_errors};

/// Which frames share one alignment, and which frames count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Protocol {
    /// BEHAVE: every frame, one similarity per frame on human+object vertices.
    Behave,
    /// CHORE: as BEHAVE, only frames whose k1 object visibility (`obj_rend_mask / obj_rend_full`) ≥ 0.3.
    Chore,
    /// VisTracker: one similarity per window of N consecutive frames of a sequence.
    Window(usize),
}

impl Protocol {
    /// Parses `behave`, `chore` or `window:N`.
    pub fn parse(s: &str) -> Result<Protocol, String> {
        match s {
            "behave" => Ok(Protocol::Behave),
            "chore" => Ok(Protocol::Chore),
            _ => match s.strip_prefix("window:").map(str::parse::<usize>) {
                Some(Ok(n)) if n >= 1 => Ok(Protocol::Window(n)),
                _ => Err(format!("unknown protocol `{s}` (behave, chore, window:N with N >= 1)")),
            },
        }
    }
}

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    /// Folder mirroring `sequences/` with the predictions.
    pub pred: PathBuf,
    /// Dataset root with the ground truth.
    pub data: PathBuf,
    /// `test`, `train` or `all` (sequences of `split.json`; `all` when there is no split).
    pub split: String,
    /// Only these sequences (after the split), when given.
    pub sequences: Option<Vec<String>>,
    /// Protocol.
    pub protocol: Protocol,
    /// Fit folder of the predicted person (`person/<fit>/`).
    pub fit: String,
    /// Fit folder of the predicted object (defaults to `fit`).
    pub obj_fit: Option<String>,
    /// Body model for parameter-only files: `open`, `open-male`, `open-female` or a model file;
    /// `None` = the open body of the sequence's gender.
    pub model: Option<String>,
    /// Surface samples per mesh for the Chamfer distance (CHORE: 10000).
    pub chamfer_samples: usize,
    /// Seed of the Chamfer sampling.
    pub seed: u64,
}

impl EvalConfig {
    /// Defaults: test split, BEHAVE protocol, 10k Chamfer samples, seed 0.
    pub fn new(pred: impl Into<PathBuf>, data: impl Into<PathBuf>, fit: &str) -> Self {
        EvalConfig {
            pred: pred.into(),
            data: data.into(),
            split: "test".into(),
            sequences: None,
            protocol: Protocol::Behave,
            fit: fit.into(),
            obj_fit: None,
            model: None,
            chamfer_samples: 10_000,
            seed: 0,
        }
    }
}

/// The outcome of one frame.
#[derive(Debug, Clone, Serialize)]
pub struct FrameRecord {
    /// Sequence name.
    pub sequence: String,
    /// Frame folder name.
    pub frame: String,
    /// Object name.
    pub object: String,
    /// `ok`, `missing` (no prediction), `failed` (unreadable/inconsistent), `filtered` (protocol).
    pub status: String,
    /// Why the frame is not `ok`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The errors, for `ok` frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub errors: Option<FrameErrors>,
}

/// Aligned / unaligned statistics of one metric.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Pair {
    /// After the protocol's alignment.
    pub aligned: Stats,
    /// In the world frame.
    pub unaligned: Stats,
}

/// Statistics over a set of frames.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Frames with errors.
    pub frames: usize,
    /// Body v2v, cm.
    pub smpl_v2v_cm: Pair,
    /// Object v2v, cm.
    pub obj_v2v_cm: Pair,
    /// Body Chamfer, cm.
    pub smpl_chamfer_cm: Pair,
    /// Object Chamfer, cm.
    pub obj_chamfer_cm: Pair,
}

impl Summary {
    /// Statistics of a set of per-frame errors.
    pub fn of(errors: &[FrameErrors]) -> Summary {
        let pair = |a: fn(&FrameErrors) -> f64, u: fn(&FrameErrors) -> f64| Pair {
            aligned: Stats::of(&errors.iter().map(a).collect::<Vec<_>>()),
            unaligned: Stats::of(&errors.iter().map(u).collect::<Vec<_>>()),
        };
        Summary {
            frames: errors.len(),
            smpl_v2v_cm: pair(|e| e.smpl_v2v_aligned, |e| e.smpl_v2v_unaligned),
            obj_v2v_cm: pair(|e| e.obj_v2v_aligned, |e| e.obj_v2v_unaligned),
            smpl_chamfer_cm: pair(|e| e.smpl_chamfer_aligned, |e| e.smpl_chamfer_unaligned),
            obj_chamfer_cm: pair(|e| e.obj_chamfer_aligned, |e| e.obj_chamfer_unaligned),
        }
    }
}

/// The evaluation report (serialised as the `behave eval --json` file; schema in `docs/eval_json.md`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Protocol used.
    pub protocol: String,
    /// Over all evaluated frames.
    pub overall: Summary,
    /// Frames with errors.
    pub frames_evaluated: usize,
    /// Frames without a prediction.
    pub frames_missing: usize,
    /// Frames whose prediction could not be scored.
    pub frames_failed: usize,
    /// Frames excluded by the protocol (CHORE visibility).
    pub frames_filtered: usize,
    /// Per sequence.
    pub per_sequence: BTreeMap<String, Summary>,
    /// Per object.
    pub per_object: BTreeMap<String, Summary>,
    /// Every frame.
    pub per_frame: Vec<FrameRecord>,
}

/// Errors that stop an evaluation before any frame is scored.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The dataset or its split could not be read.
    #[error(transparent)]
    Data(#[from] behave_data::DataError),
    /// The body model could not be loaded.
    #[error(transparent)]
    Body(#[from] behave_body::BodyError),
    /// Bad configuration.
    #[error("{0}")]
    Config(String),
}

/// Runs an evaluation.
pub fn evaluate(cfg: &EvalConfig) -> Result<Report, EvalError> {
    let capture = Capture::open(&cfg.data)?;
    let mut seqs: Vec<String> = match (cfg.split.as_str(), capture.split()?) {
        ("all", _) | (_, None) => capture.sequences.clone(),
        ("test", Some(s)) => s.test,
        ("train", Some(s)) => s.train,
        (other, _) => return Err(EvalError::Config(format!("unknown split `{other}` (test, train, all)"))),
    };
    if let Some(only) = &cfg.sequences {
        seqs.retain(|s| only.contains(s));
    }
    let mut per_frame = Vec::new();
    for name in &seqs {
        let seq = capture.sequence(name)?;
        let body = match &cfg.model {
            Some(spec) => behave_body::resolve(spec)?,
            None => behave_body::open::load(seq.gender())?,
        };
        let template = capture.template(seq.object()).ok();
        per_frame.extend(evaluate_sequence(cfg, &seq, &body, template.as_ref()));
    }
    Ok(report(cfg, per_frame))
}

fn evaluate_sequence(cfg: &EvalConfig, seq: &Sequence, body: &Body, template: Option<&ObjectTemplate>) -> Vec<FrameRecord> {
    let frames = seq.frame_list();
    let obj_fit = cfg.obj_fit.clone().unwrap_or_else(|| cfg.fit.clone());
    // Load every frame's meshes (parallel); keep the records in frame order.
    let loaded: Vec<(FrameRecord, Option<(FrameMeshes, FrameMeshes)>)> = frames
        .par_iter()
        .map(|f| {
            let mut rec = FrameRecord {
                sequence: seq.name.clone(),
                frame: f.name.clone(),
                object: seq.object().to_string(),
                status: "ok".into(),
                reason: None,
                errors: None,
            };
            if cfg.protocol == Protocol::Chore {
                match visibility_k1(f) {
                    Some(v) if v >= 0.3 => {}
                    v => {
                        rec.status = "filtered".into();
                        rec.reason = Some(match v {
                            Some(v) => format!("k1 object visibility {v:.3} < 0.3"),
                            None => "no k1 object masks".into(),
                        });
                        return (rec, None);
                    }
                }
            }
            let gt = match gt_meshes(f, body, template) {
                Ok(m) => m,
                Err(e) => {
                    rec.status = "failed".into();
                    rec.reason = Some(format!("ground truth: {e}"));
                    return (rec, None);
                }
            };
            let dir = cfg.pred.join(&seq.name).join(&f.name);
            match pred_meshes(&dir, seq.object(), &cfg.fit, &obj_fit, body, template) {
                Ok(Some(p)) => (rec, Some((p, gt))),
                Ok(None) => {
                    rec.status = "missing".into();
                    rec.reason = Some(format!("no prediction in {}", dir.display()));
                    (rec, None)
                }
                Err(e) => {
                    rec.status = "failed".into();
                    rec.reason = Some(e);
                    (rec, None)
                }
            }
        })
        .collect();
    let window = match cfg.protocol {
        Protocol::Window(n) => n,
        _ => 1,
    };
    let mut out: Vec<FrameRecord> = Vec::with_capacity(loaded.len());
    for chunk in loaded.chunks(window) {
        let pairs: Vec<(&FrameMeshes, &FrameMeshes)> =
            chunk.iter().filter_map(|(_, m)| m.as_ref().map(|(p, g)| (p, g))).collect();
        let alignment = if pairs.is_empty() { None } else { Some(align(&pairs)) };
        for (rec, m) in chunk {
            let mut rec = rec.clone();
            if let (Some((p, g)), Some(al)) = (m, &alignment) {
                let res = al.as_ref().map_err(|e| e.clone()).and_then(|(s, smpl_only)| {
                    frame_errors(p, g, s, *smpl_only, cfg.chamfer_samples, cfg.seed)
                });
                match res {
                    Ok(e) => rec.errors = Some(e),
                    Err(e) => {
                        rec.status = "failed".into();
                        rec.reason = Some(e);
                    }
                }
            }
            out.push(rec);
        }
    }
    out
}

fn report(cfg: &EvalConfig, per_frame: Vec<FrameRecord>) -> Report {
    let ok: Vec<&FrameRecord> = per_frame.iter().filter(|r| r.errors.is_some()).collect();
    let errs = |f: &dyn Fn(&FrameRecord) -> bool| -> Vec<FrameErrors> {
        ok.iter().filter(|r| f(r)).filter_map(|r| r.errors).collect()
    };
    let mut per_sequence = BTreeMap::new();
    let mut per_object = BTreeMap::new();
    for r in &ok {
        per_sequence.entry(r.sequence.clone()).or_insert_with(|| Summary::of(&errs(&|x| x.sequence == r.sequence)));
        per_object.entry(r.object.clone()).or_insert_with(|| Summary::of(&errs(&|x| x.object == r.object)));
    }
    let count = |s: &str| per_frame.iter().filter(|r| r.status == s).count();
    Report {
        protocol: match cfg.protocol {
            Protocol::Behave => "behave".into(),
            Protocol::Chore => "chore".into(),
            Protocol::Window(n) => format!("window:{n}"),
        },
        overall: Summary::of(&errs(&|_| true)),
        frames_evaluated: ok.len(),
        frames_missing: count("missing"),
        frames_failed: count("failed"),
        frames_filtered: count("filtered"),
        per_sequence,
        per_object,
        per_frame,
    }
}

/// CHORE's k1 visibility ratio `#(obj_rend_mask) / #(obj_rend_full)`, `None` without masks.
pub fn visibility_k1(frame: &Frame) -> Option<f64> {
    let vis = frame.object_mask(1).ok()?;
    let full = frame.object_full_mask(1).ok()?;
    let n_full = full.count();
    (n_full > 0).then(|| vis.count() as f64 / n_full as f64)
}

fn gt_meshes(f: &Frame, body: &Body, template: Option<&ObjectTemplate>) -> Result<FrameMeshes, String> {
    let dir = &f.paths.dir;
    let folder = f.object_folder();
    let person = mesh_or_params(
        &f.paths.person_fit_ply(),
        &f.paths.person_fit_pkl(),
        |p| person_from_pkl(p, body),
    )?
    .ok_or_else(|| format!("{}: no person_fit", dir.display()))?;
    let object = mesh_or_params(&f.paths.object_fit_ply(&folder), &f.paths.object_fit_pkl(&folder), |p| {
        object_from_pkl(p, template)
    })?
    .ok_or_else(|| format!("{}: no object fit", dir.display()))?;
    Ok(FrameMeshes { body: person, object })
}

fn pred_meshes(
    dir: &Path,
    object: &str,
    fit: &str,
    obj_fit: &str,
    body: &Body,
    template: Option<&ObjectTemplate>,
) -> Result<Option<FrameMeshes>, String> {
    let pdir = dir.join("person").join(fit);
    let person = mesh_or_params(&pdir.join("person_fit.ply"), &pdir.join("person_fit.pkl"), |p| person_from_pkl(p, body))?;
    let mut obj = None;
    for folder in object_folder_candidates(object) {
        let odir = dir.join(&folder).join(obj_fit);
        let m = mesh_or_params(&odir.join(format!("{folder}_fit.ply")), &odir.join(format!("{folder}_fit.pkl")), |p| {
            object_from_pkl(p, template)
        })?;
        if m.is_some() {
            obj = m;
            break;
        }
    }
    match (person, obj) {
        (None, None) => Ok(None),
        (Some(b), Some(o)) => Ok(Some(FrameMeshes { body: b, object: o })),
        (None, Some(_)) => Err(format!("{}: object predicted but no person_fit", dir.display())),
        (Some(_), None) => Err(format!("{}: person predicted but no object fit", dir.display())),
    }
}

/// Reads a mesh file when it exists, else builds the mesh from the parameter file, else `None`.
fn mesh_or_params(
    ply: &Path,
    pkl: &Path,
    from_params: impl Fn(&Path) -> Result<TriMesh, String>,
) -> Result<Option<TriMesh>, String> {
    let m = if ply.is_file() {
        behave_geom::ply::read(ply).map_err(|e| e.to_string())?
    } else if pkl.is_file() {
        from_params(pkl)?
    } else {
        return Ok(None);
    };
    if let Some(i) = m.vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(format!("{}: vertex {i} is not finite", if ply.is_file() { ply } else { pkl }.display()));
    }
    Ok(Some(m))
}

fn person_from_pkl(path: &Path, body: &Body) -> Result<TriMesh, String> {
    let params = params_for_body(body, &read_person_fit(path).map_err(|e| e.to_string())?);
    let posed = body.forward(&params).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(body.mesh(&posed))
}

fn object_from_pkl(path: &Path, template: Option<&ObjectTemplate>) -> Result<TriMesh, String> {
    let t = template.ok_or_else(|| format!("{}: no object template to pose", path.display()))?;
    Ok(t.posed(&read_object_fit(path).map_err(|e| e.to_string())?))
}
