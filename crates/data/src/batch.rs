//! Sequence-level batch jobs behind `behave lift` and `behave contacts`: parallel over frames
//! (rayon), resumable (a frame whose outputs exist is skipped unless `force`), atomic outputs,
//! and a failure list instead of an abort, so one corrupt image does not stop the batch.

use rayon::prelude::*;

use crate::capture::{Capture, Frame, Sequence};
use crate::contacts::{self, ContactOptions};
use crate::error::Result;
use crate::layout::FramePaths;
use crate::lift::{self, LiftCamera, LiftOptions};

/// A frame that failed, with the error (which names the file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFailure {
    /// `<seq>/<frame>`.
    pub frame: String,
    /// The error message.
    pub error: String,
}

/// Outcome of a batch over frames.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BatchSummary {
    /// Frames processed and written.
    pub done: usize,
    /// Frames skipped because their outputs already existed.
    pub skipped: usize,
    /// Frames that failed.
    pub failed: Vec<FrameFailure>,
    /// Warnings (missing cameras, empty masks, empty clouds), one line each.
    pub warnings: Vec<String>,
}

impl BatchSummary {
    /// Adds another summary (e.g. of the next sequence).
    pub fn merge(&mut self, other: BatchSummary) {
        self.done += other.done;
        self.skipped += other.skipped;
        self.failed.extend(other.failed);
        self.warnings.extend(other.warnings);
    }
}

enum Outcome {
    Done(Vec<String>),
    Skipped,
    Failed(String),
}

fn collect(seq: &Sequence, frames: &[Frame], outcomes: Vec<Outcome>) -> BatchSummary {
    let mut s = BatchSummary::default();
    for (f, o) in frames.iter().zip(outcomes) {
        match o {
            Outcome::Done(w) => {
                s.done += 1;
                s.warnings.extend(w.into_iter().map(|w| format!("{}/{}: {w}", seq.name, f.name)));
            }
            Outcome::Skipped => s.skipped += 1,
            Outcome::Failed(e) => {
                s.failed.push(FrameFailure { frame: format!("{}/{}", seq.name, f.name), error: e })
            }
        }
    }
    s
}

/// The frames of `seq` whose time lies in `range` (seconds, inclusive; `None` = all).
pub fn select_frames(seq: &Sequence, range: Option<(f64, f64)>) -> Vec<Frame> {
    seq.frame_list()
        .into_iter()
        .filter(|f| match (range, f.time()) {
            (Some((a, b)), Some(t)) => t >= a - 1e-6 && t <= b + 1e-6,
            (Some(_), None) => false,
            (None, _) => true,
        })
        .collect()
}

/// The lift options of a sequence: defaults with the object box from its template
/// ([`lift::object_box`]) when the capture has one.
pub fn lift_options_for(capture: &Capture, seq: &Sequence, base: &LiftOptions) -> LiftOptions {
    let mut o = base.clone();
    if let Ok(t) = capture.template(seq.object()) {
        o.object_box = lift::object_box(seq.object(), &t.mesh);
    }
    o
}

/// Lifts `frames` of `seq`, writing `person/person.ply` and `<cat>/<cat>.ply` per frame.
/// `tick` is called once per frame (progress). Errors only when the sequence's calibration
/// cannot be read; per-frame failures go into the summary.
pub fn lift_sequence(
    seq: &Sequence,
    frames: &[Frame],
    opts: &LiftOptions,
    force: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<BatchSummary> {
    lift_sequence_to(seq, frames, opts, force, None, tick)
}

/// The folder a frame's outputs go to: its own folder, or `out/<seq>/<frame>` (a mirror of
/// `sequences/` elsewhere, e.g. when the dataset is on read-only storage).
pub fn output_paths(seq: &Sequence, f: &Frame, out: Option<&std::path::Path>) -> FramePaths {
    match out {
        Some(root) => FramePaths::new(root.join(&seq.name).join(&f.name)),
        None => f.paths.clone(),
    }
}

/// [`lift_sequence`] writing into `out/<seq>/<frame>/` instead of the dataset when `out` is given.
pub fn lift_sequence_to(
    seq: &Sequence,
    frames: &[Frame],
    opts: &LiftOptions,
    force: bool,
    out: Option<&std::path::Path>,
    tick: &(dyn Fn() + Sync),
) -> Result<BatchSummary> {
    let cams: Vec<LiftCamera> = seq.calibration()?.iter().map(LiftCamera::new).collect();
    let outcomes: Vec<Outcome> = frames
        .par_iter()
        .map(|f| {
            let folder = f.object_folder();
            let dst = output_paths(seq, f, out);
            let o = if !force && dst.person_cloud().is_file() && dst.object_cloud(&folder).is_file()
            {
                Outcome::Skipped
            } else {
                match lift::lift_frame(f, &cams, opts).and_then(|l| {
                    crate::write::write_mesh(&dst.person_cloud(), &l.person.to_mesh())?;
                    crate::write::write_mesh(&dst.object_cloud(&folder), &l.object.to_mesh())?;
                    Ok(l)
                }) {
                    Ok(l) => {
                        let mut w = l.problems();
                        if l.person.is_empty() {
                            w.push("empty person cloud".into());
                        }
                        if l.object.is_empty() {
                            w.push("empty object cloud".into());
                        }
                        Outcome::Done(w)
                    }
                    Err(e) => Outcome::Failed(e.to_string()),
                }
            };
            tick();
            o
        })
        .collect();
    Ok(collect(seq, frames, outcomes))
}

/// Annotates contacts for `frames` of `seq` with `body`, writing
/// `<cat>/fit01/<cat>_fit_contact.npz` per frame. Frames without both fits are failures.
pub fn contacts_sequence(
    capture: &Capture,
    seq: &Sequence,
    frames: &[Frame],
    body: &behave_body::Body,
    opts: &ContactOptions,
    force: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<BatchSummary> {
    contacts_sequence_to(capture, seq, frames, body, opts, force, None, tick)
}

/// [`contacts_sequence`] writing into `out/<seq>/<frame>/<cat>/fit01/` instead of the dataset
/// when `out` is given.
#[allow(clippy::too_many_arguments)]
pub fn contacts_sequence_to(
    capture: &Capture,
    seq: &Sequence,
    frames: &[Frame],
    body: &behave_body::Body,
    opts: &ContactOptions,
    force: bool,
    out: Option<&std::path::Path>,
    tick: &(dyn Fn() + Sync),
) -> Result<BatchSummary> {
    let template = capture.template(seq.object())?;
    let outcomes: Vec<Outcome> = frames
        .par_iter()
        .map(|f| {
            let out = output_paths(seq, f, out).object_contact_npz(&f.object_folder());
            let o = if !force && out.is_file() {
                Outcome::Skipped
            } else {
                match contacts::annotate_frame(f, body, &template, opts)
                    .and_then(|c| contacts::write_contacts(&out, &c).map(|_| c))
                {
                    Ok(c) => Outcome::Done(if c.num_contacts() == 0 {
                        vec!["no contact".into()]
                    } else {
                        vec![]
                    }),
                    Err(e) => Outcome::Failed(e.to_string()),
                }
            };
            tick();
            o
        })
        .collect();
    Ok(collect(seq, frames, outcomes))
}
