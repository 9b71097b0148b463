//! The dataset survey behind `behave info`: sequences, frames, cameras, objects, subjects, and
//! what is missing or malformed. Cheap checks (file existence, `info.json`, calibration, PLY
//! headers of lifted clouds) always run; `deep` also decodes every image (empty, full or
//! truncated masks, corrupt or truncated images, image sizes against the calibration) and parses
//! the fits, ground-truth PLYs, contact npz files, keypoints and 30 fps npz (malformed files).
//! Frame folders not named like BEHAVE's and leftover temporary files are reported too.

use std::io::Read;
use std::path::Path;

use rayon::prelude::*;

use crate::capture::{Capture, Frame, Sequence};
use crate::imageio;
use crate::layout::{self, SeqName};

/// Survey of one sequence.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SequenceReport {
    /// Sequence name.
    pub name: String,
    /// Object (`info.json` `cat`).
    pub object: String,
    /// Subject (`SubYY` from the name), when the name parses.
    pub subject: Option<String>,
    /// `info.json` gender.
    pub gender: String,
    /// Kinect ids.
    pub kinects: Vec<u32>,
    /// Number of frame folders.
    pub frames: usize,
    /// Number of 1 fps keyframes (`t*.000`).
    pub keyframes: usize,
    /// Frames with a person fit.
    pub person_fits: usize,
    /// Frames with an object fit.
    pub object_fits: usize,
    /// Frame rate from the frame names ([`frame_rate`]), frames per second.
    pub fps: Option<f64>,
    /// Whether the per-sequence `smpl_fit_all.npz` / `object_fit_all.npz` exist (BEHAVE's
    /// extended release has them at 30 fps; their rate is the frames' rate, see `fps`).
    pub has_30fps: bool,
    /// Calibration problem, if any.
    pub calibration_error: Option<String>,
    /// Missing files, `<frame>/<file>`.
    pub missing: Vec<String>,
    /// Malformed files with the error.
    pub malformed: Vec<String>,
    /// Masks without foreground (`deep` only), `<frame>/<file>`.
    pub empty_masks: Vec<String>,
    /// Lifted clouds with no point, `<frame>/<file>`.
    pub empty_clouds: Vec<String>,
    /// Sub-folders skipped because they are not named like a BEHAVE frame (`t0003.000`).
    pub odd_folders: Vec<String>,
}

/// Survey of a dataset.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CaptureReport {
    /// Per-sequence surveys.
    pub sequences: Vec<SequenceReport>,
    /// Sequences that could not be opened, with the error.
    pub broken: Vec<String>,
    /// Object folders under `objects/`.
    pub objects: Vec<String>,
    /// Objects whose template is missing or unreadable, with the error.
    pub bad_templates: Vec<String>,
    /// `split.json` sizes (train, test), when present.
    pub split: Option<(usize, usize)>,
    /// `split.json` problem, if any.
    pub split_error: Option<String>,
    /// Temporary files left by an interrupted run (`*.<pid>.tmp`, [`behave_jobs::stale`]).
    pub tmp_files: Vec<String>,
}

impl CaptureReport {
    /// Distinct subjects over the surveyed sequences, sorted.
    pub fn subjects(&self) -> Vec<String> {
        let mut s: Vec<String> = self.sequences.iter().filter_map(|q| q.subject.clone()).collect();
        s.sort();
        s.dedup();
        s
    }
    /// Total number of problems (missing, malformed, empty, broken).
    pub fn problems(&self) -> usize {
        self.broken.len()
            + self.bad_templates.len()
            + self.split_error.iter().count()
            + self
                .sequences
                .iter()
                .map(|s| {
                    s.missing.len()
                        + s.malformed.len()
                        + s.empty_masks.len()
                        + s.empty_clouds.len()
                        + s.odd_folders.len()
                        + s.calibration_error.iter().count()
                })
                .sum::<usize>()
            + self.tmp_files.len()
    }
}

/// The vertex count in a PLY header (`element vertex N`), `None` if unreadable.
pub fn ply_vertex_count(path: &Path) -> Option<usize> {
    let mut buf = vec![0u8; 4096];
    let n = std::fs::File::open(path).ok()?.read(&mut buf).ok()?;
    let text = String::from_utf8_lossy(&buf[..n]);
    let end = text.find("end_header")?;
    text[..end].lines().find_map(|l| l.trim().strip_prefix("element vertex ")?.trim().parse().ok())
}

#[derive(Default)]
struct FrameReport {
    missing: Vec<String>,
    malformed: Vec<String>,
    empty_masks: Vec<String>,
    empty_clouds: Vec<String>,
    person_fit: bool,
    object_fit: bool,
}

/// An error when an image of `size` does not have the calibration's `want` size.
fn size_check(path: &Path, size: (u32, u32), want: Option<(u32, u32)>) -> Option<String> {
    let want = want?;
    (size != want).then(|| {
        format!(
            "{}: image is {}×{} but calibration.json says {}×{}",
            path.display(),
            size.0,
            size.1,
            want.0,
            want.1
        )
    })
}

/// Deep checks of a PLY that must hold a finite, non-empty mesh (a ground-truth fit).
fn check_ply(path: &Path, r: &mut FrameReport) {
    match behave_geom::ply::read(path) {
        Ok(m) if m.vertices.is_empty() => {
            r.malformed.push(format!("{}: no vertices", path.display()))
        }
        Ok(m) if m.vertices.iter().any(|v| v.iter().any(|x| !x.is_finite())) => {
            r.malformed.push(format!("{}: non-finite vertex coordinates", path.display()))
        }
        Ok(_) => {}
        Err(e) => r.malformed.push(e.to_string()),
    }
}

fn frame_report(
    f: &Frame,
    kinects: &[u32],
    sizes: &[(u32, (u32, u32))],
    deep: bool,
) -> FrameReport {
    let mut r = FrameReport::default();
    let rel =
        |p: &Path| format!("{}/{}", f.name, p.strip_prefix(&f.paths.dir).unwrap_or(p).display());
    for &k in kinects {
        let want = sizes.iter().find(|(kk, _)| *kk == k).map(|(_, s)| *s);
        for p in [f.color_path(k), f.depth_path(k)] {
            if !p.is_file() {
                r.missing.push(rel(&p));
            }
        }
        let masks = [
            (f.person_mask_path(k), layout::person_mask_file(k)),
            (f.object_mask_path(k), layout::object_mask_file(k)),
        ];
        for (p, name) in masks {
            match p {
                None => r.missing.push(format!("{}/{name}", f.name)),
                Some(p) if deep => match imageio::read_mask(&p) {
                    Ok(m) => {
                        let share = m.count() as f64 / m.data.len().max(1) as f64;
                        if m.count() == 0 {
                            r.empty_masks.push(rel(&p));
                        } else if share > crate::lift::MAX_MASK_SHARE {
                            r.malformed.push(format!(
                                "{}: mask covers {:.0}% of the image (full or inverted)",
                                p.display(),
                                100.0 * share
                            ));
                        }
                        r.malformed.extend(size_check(&p, (m.width, m.height), want));
                    }
                    Err(e) => r.malformed.push(e.to_string()),
                },
                Some(_) => {}
            }
        }
        if deep {
            if f.depth_path(k).is_file() {
                match f.depth(k) {
                    Ok(d) => {
                        r.malformed.extend(size_check(&f.depth_path(k), (d.width, d.height), want))
                    }
                    Err(e) => r.malformed.push(e.to_string()),
                }
            }
            if f.color_path(k).is_file() {
                match f.color(k) {
                    Ok(c) => {
                        r.malformed.extend(size_check(&f.color_path(k), (c.width, c.height), want))
                    }
                    Err(e) => r.malformed.push(e.to_string()),
                }
            }
        }
        let op = f.paths.file(&layout::openpose_file(k));
        if !op.is_file() {
            r.missing.push(rel(&op));
        }
        if deep
            && op.is_file()
            && let Err(e) = crate::openpose::OpenPose::read(&op)
        {
            r.malformed.push(e.to_string());
        }
    }
    r.person_fit = f.paths.person_fit_pkl().is_file();
    let folder = f.object_folder();
    r.object_fit = f.paths.object_fit_pkl(&folder).is_file();
    if deep {
        if r.person_fit
            && let Err(e) = f.person_fit()
        {
            r.malformed.push(e.to_string());
        }
        if r.object_fit
            && let Err(e) = f.object_fit()
        {
            r.malformed.push(e.to_string());
        }
        for p in [f.paths.person_fit_ply(), f.paths.object_fit_ply(&folder)] {
            if p.is_file() {
                check_ply(&p, &mut r);
            }
        }
        let contact = f.paths.object_contact_npz(&folder);
        if contact.is_file()
            && let Err(e) = crate::contacts::read_contacts(&contact)
        {
            r.malformed.push(e.to_string());
        }
    }
    for p in [f.paths.person_cloud(), f.paths.object_cloud(&folder)] {
        if p.is_file() {
            match ply_vertex_count(&p) {
                Some(0) => r.empty_clouds.push(rel(&p)),
                Some(_) => {}
                None => r.malformed.push(format!("{}: unreadable PLY header", p.display())),
            }
        }
    }
    r
}

/// The frame rate of a sequence from its frame names (`t0003.000` = 3.000 s): the inverse of the
/// median spacing of consecutive frame times; `None` below two timed frames.
pub fn frame_rate(frames: &[String]) -> Option<f64> {
    let mut t: Vec<f64> =
        frames.iter().filter_map(|n| n.strip_prefix('t')?.parse::<f64>().ok()).collect();
    t.sort_by(f64::total_cmp);
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|&x| x > 1e-6).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(1.0 / d[d.len() / 2])
}

/// Surveys one sequence; `tick` is called once per frame.
pub fn sequence_report(seq: &Sequence, deep: bool, tick: &(dyn Fn() + Sync)) -> SequenceReport {
    let kinects = seq.kinects();
    let mut s = SequenceReport {
        name: seq.name.clone(),
        object: seq.object().to_string(),
        subject: SeqName::parse(&seq.name).map(|n| n.subject),
        gender: seq.info.gender.clone(),
        kinects: kinects.clone(),
        frames: seq.frames.len(),
        keyframes: seq.keyframes().len(),
        fps: frame_rate(&seq.frames),
        has_30fps: seq.dir.join(layout::SMPL_FIT_ALL).is_file()
            && seq.dir.join(layout::OBJECT_FIT_ALL).is_file(),
        ..Default::default()
    };
    let sizes: Vec<(u32, (u32, u32))> = match seq.calibration() {
        Ok(c) => c
            .iter()
            .map(|k| (k.kinect, (k.camera.intrinsics.width, k.camera.intrinsics.height)))
            .collect(),
        Err(e) => {
            s.calibration_error = Some(e.to_string());
            Vec::new()
        }
    };
    s.odd_folders = seq
        .odd_folders()
        .into_iter()
        .map(|n| format!("{}: not named like a BEHAVE frame (t0003.000), skipped", n))
        .collect();
    if deep {
        if let Err(e) = seq.smpl_fit_all() {
            s.malformed.push(e.to_string());
        }
        if let Err(e) = seq.object_fit_all() {
            s.malformed.push(e.to_string());
        }
    }
    let frames = seq.frame_list();
    let reports: Vec<FrameReport> = frames
        .par_iter()
        .map(|f| {
            let r = frame_report(f, &kinects, &sizes, deep);
            tick();
            r
        })
        .collect();
    for r in reports {
        s.missing.extend(r.missing);
        s.malformed.extend(r.malformed);
        s.empty_masks.extend(r.empty_masks);
        s.empty_clouds.extend(r.empty_clouds);
        s.person_fits += r.person_fit as usize;
        s.object_fits += r.object_fit as usize;
    }
    s
}

/// Surveys a dataset (all sequences, or only `only`); `tick` is called once per frame.
pub fn capture_report(
    capture: &Capture,
    only: Option<&str>,
    deep: bool,
    tick: &(dyn Fn() + Sync),
) -> CaptureReport {
    let mut r = CaptureReport::default();
    for name in capture.sequences.iter().filter(|n| only.is_none_or(|o| o == n.as_str())) {
        match capture.sequence(name) {
            Ok(seq) => r.sequences.push(sequence_report(&seq, deep, tick)),
            Err(e) => r.broken.push(e.to_string()),
        }
    }
    if let Some(o) = only
        && !capture.sequences.iter().any(|n| n == o)
    {
        r.broken.push(format!(
            "{}: no such sequence (or it has no info.json)",
            capture.paths().sequence_dir(o).display()
        ));
    }
    if only.is_none() {
        // Sequence folders that `Capture::open` ignored because they lack an info.json.
        if let Ok(rd) = std::fs::read_dir(capture.root.join(layout::SEQUENCES_DIR)) {
            let mut lacking: Vec<String> = rd
                .flatten()
                .filter(|e| e.path().is_dir() && !e.path().join(layout::INFO_FILE).is_file())
                .map(|e| format!("{}: missing {}", e.path().display(), layout::INFO_FILE))
                .collect();
            lacking.sort();
            r.broken.extend(lacking);
        }
    }
    r.objects = capture.objects().unwrap_or_default();
    let mut used: Vec<String> = r.sequences.iter().map(|s| s.object.clone()).collect();
    used.sort();
    used.dedup();
    for o in used {
        if let Err(e) = capture.template(&o) {
            r.bad_templates.push(e.to_string());
        }
    }
    r.tmp_files = behave_jobs::stale::find_tmp_files(&capture.root)
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    match capture.split() {
        Ok(Some(s)) => r.split = Some((s.train.len(), s.test.len())),
        Ok(None) => {}
        Err(e) => r.split_error = Some(e.to_string()),
    }
    r
}
