//! The reader of a BEHAVE-layout dataset: [`Capture`] (root) → [`Sequence`] (from `info.json`)
//! → [`Frame`] (a `t*` folder) with BEHAVE's file fallbacks.

use std::path::{Path, PathBuf};

use behave_body::{BodyParams, Gender};

use crate::calib::{self, KinectCalib};
use crate::error::{DataError, Result};
use crate::fits::{self, ObjectTemplate};
use crate::imageio::{self, ColorImage, DepthImage, Mask};
use crate::info::{SeqInfo, Split};
use crate::layout::{self, CapturePaths, FramePaths};
use crate::openpose::OpenPose;
use crate::write::{ObjectFitAll, ObjectPose, SmplFitAll};

/// A dataset root (`calibs/`, `objects/`, `sequences/`, `split.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    /// The root folder.
    pub root: PathBuf,
    /// Sequence folder names under `sequences/` that hold an `info.json`, sorted.
    pub sequences: Vec<String>,
}

fn list_dir(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let rd = std::fs::read_dir(dir).map_err(|e| DataError::io(dir, e))?;
    let mut out = Vec::new();
    for e in rd {
        let e = e.map_err(|e| DataError::io(dir, e))?;
        if let Some(name) = e.file_name().to_str() {
            out.push((name.to_string(), e.path()));
        }
    }
    out.sort();
    Ok(out)
}

impl Capture {
    /// Opens a dataset root; it must contain `sequences/`.
    pub fn open(root: impl AsRef<Path>) -> Result<Capture> {
        let root = root.as_ref().to_path_buf();
        let seq_dir = root.join(layout::SEQUENCES_DIR);
        if !seq_dir.is_dir() {
            return Err(DataError::missing(&seq_dir, "sequences folder of a BEHAVE dataset"));
        }
        let sequences = list_dir(&seq_dir)?
            .into_iter()
            .filter(|(_, p)| p.join(layout::INFO_FILE).is_file())
            .map(|(n, _)| n)
            .collect();
        Ok(Capture { root, sequences })
    }

    /// The conventional paths of this root.
    pub fn paths(&self) -> CapturePaths {
        CapturePaths::new(&self.root)
    }

    /// Opens sequence `name`.
    pub fn sequence(&self, name: &str) -> Result<Sequence> {
        Sequence::open(self.paths().sequence_dir(name))
    }

    /// `split.json`, or `None` when the file does not exist.
    pub fn split(&self) -> Result<Option<Split>> {
        let p = self.paths().split_json();
        if p.is_file() { Split::read(&p).map(Some) } else { Ok(None) }
    }

    /// Folders under `objects/`, sorted.
    pub fn objects(&self) -> Result<Vec<String>> {
        let dir = self.root.join(layout::OBJECTS_DIR);
        if !dir.is_dir() {
            return Ok(Vec::new());
        }
        Ok(list_dir(&dir)?.into_iter().filter(|(_, p)| p.is_dir()).map(|(n, _)| n).collect())
    }

    /// The template file of `obj`: BEHAVE's name ([`layout::template_file`]) or, failing that,
    /// the only `<obj>_f*.ply` in the folder (custom objects).
    pub fn template_path(&self, obj: &str) -> Result<PathBuf> {
        let p = self.paths().template(obj);
        if p.is_file() {
            return Ok(p);
        }
        let dir = self.paths().object_dir(obj);
        if dir.is_dir() {
            let prefix = format!("{obj}_f");
            let found: Vec<PathBuf> = list_dir(&dir)?
                .into_iter()
                .filter(|(n, _)| n.starts_with(&prefix) && n.ends_with(".ply"))
                .map(|(_, p)| p)
                .collect();
            if found.len() == 1 {
                return Ok(found[0].clone());
            }
        }
        Err(DataError::missing(p, format!("simplified template of `{obj}`")))
    }

    /// The centred simplified template of `obj`.
    pub fn template(&self, obj: &str) -> Result<ObjectTemplate> {
        ObjectTemplate::read(&self.template_path(obj)?, obj)
    }
}

/// One sequence: its `info.json` and sorted frame folders.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// Folder name, e.g. `Date03_Sub03_chairwood_hand`.
    pub name: String,
    /// The sequence folder.
    pub dir: PathBuf,
    /// Parsed `info.json`.
    pub info: SeqInfo,
    /// Frame folder names (`t*`), sorted (zero-padded names sort by time).
    pub frames: Vec<String>,
}

impl Sequence {
    /// Opens a sequence folder (reads `info.json`, lists the frames).
    pub fn open(dir: impl AsRef<Path>) -> Result<Sequence> {
        let dir = dir.as_ref().to_path_buf();
        let info = SeqInfo::read(&dir.join(layout::INFO_FILE))?;
        let mut frames: Vec<String> = list_dir(&dir)?
            .into_iter()
            .filter(|(n, p)| p.is_dir() && layout::parse_frame_name(n).is_some())
            .map(|(n, _)| n)
            .collect();
        frames.sort();
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
        Ok(Sequence { name, dir, info, frames })
    }

    /// Sub-folders of the sequence that are not frames (not named `t\d{4}\.\d{3}`, see
    /// [`layout::parse_frame_name`]): skipped by every command, reported by `behave info` and
    /// `behave track`. Sorted.
    pub fn odd_folders(&self) -> Vec<String> {
        let mut out: Vec<String> = list_dir(&self.dir)
            .unwrap_or_default()
            .into_iter()
            .filter(|(n, p)| p.is_dir() && layout::parse_frame_name(n).is_none())
            .map(|(n, _)| n)
            .collect();
        out.sort();
        out
    }

    /// The kinect ids (`info.json` `kinects`, default 0..3).
    pub fn kinects(&self) -> Vec<u32> {
        self.info.kinect_ids()
    }

    /// The object name (`info.json` `cat`).
    pub fn object(&self) -> &str {
        &self.info.cat
    }

    /// The gender of the fits (`info.json` `gender`; checked when parsed).
    pub fn gender(&self) -> Gender {
        self.info.gender().unwrap_or(Gender::Neutral)
    }

    /// The 1 fps keyframes (`t*.000`).
    pub fn keyframes(&self) -> Vec<&str> {
        self.frames.iter().map(String::as_str).filter(|n| layout::is_keyframe(n)).collect()
    }

    /// Frame `name` of this sequence (the folder need not exist yet, e.g. for writing).
    pub fn frame(&self, name: &str) -> Frame {
        Frame {
            name: name.to_string(),
            paths: FramePaths::new(self.dir.join(name)),
            cat: self.info.cat.clone(),
        }
    }

    /// All frames, in order.
    pub fn frame_list(&self) -> Vec<Frame> {
        self.frames.iter().map(|n| self.frame(n)).collect()
    }

    /// The calibration of every kinect of the rig, in `kinects` order.
    pub fn calibration(&self) -> Result<Vec<KinectCalib>> {
        let info_path = self.dir.join(layout::INFO_FILE);
        let cfg = self
            .info
            .config_dir(&self.dir)
            .ok_or_else(|| DataError::field(&info_path, "config", "null: no extrinsics folder"))?;
        let intr = self.info.intrinsic_dir(&self.dir).ok_or_else(|| {
            DataError::field(&info_path, "intrinsic", "null: no intrinsics folder")
        })?;
        self.kinects().into_iter().map(|k| calib::load_kinect(&cfg, &intr, k)).collect()
    }

    /// `smpl_fit_all.npz`, or `None` when absent.
    pub fn smpl_fit_all(&self) -> Result<Option<SmplFitAll>> {
        let p = self.dir.join(layout::SMPL_FIT_ALL);
        if p.is_file() { fits::read_smpl_fit_all(&p).map(Some) } else { Ok(None) }
    }

    /// `object_fit_all.npz`, or `None` when absent.
    pub fn object_fit_all(&self) -> Result<Option<ObjectFitAll>> {
        let p = self.dir.join(layout::OBJECT_FIT_ALL);
        if p.is_file() { fits::read_object_fit_all(&p).map(Some) } else { Ok(None) }
    }
}

/// One frame folder of a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Folder name, e.g. `t0003.000`.
    pub name: String,
    /// Paths inside the folder.
    pub paths: FramePaths,
    /// The sequence's object (`info.json` `cat`), for the object folder fallbacks.
    pub cat: String,
}

impl Frame {
    /// Time of the frame in seconds (from its name).
    pub fn time(&self) -> Option<f64> {
        layout::parse_frame_name(&self.name)
    }
    /// `k{k}.color.jpg`.
    pub fn color_path(&self, k: u32) -> PathBuf {
        self.paths.file(&layout::color_file(k))
    }
    /// `k{k}.depth.png`.
    pub fn depth_path(&self, k: u32) -> PathBuf {
        self.paths.file(&layout::depth_file(k))
    }
    /// The person mask that exists (`.png` before `.jpg`).
    pub fn person_mask_path(&self, k: u32) -> Option<PathBuf> {
        self.paths.first_existing(&layout::person_mask_files(k))
    }
    /// The object mask that exists (`obj_rend_mask.png`, `obj_mask.png`, `obj_rend_mask.jpg`, `obj_mask.jpg`).
    pub fn object_mask_path(&self, k: u32) -> Option<PathBuf> {
        self.paths.first_existing(&layout::object_mask_files(k))
    }
    /// The full (un-occluded) object mask that exists (`obj_rend_full.jpg` before `.png`).
    pub fn object_full_mask_path(&self, k: u32) -> Option<PathBuf> {
        self.paths.first_existing(&layout::object_full_mask_files(k))
    }
    /// Whether every file needed to lift camera `k` exists (colour, depth, both masks).
    pub fn has_camera(&self, k: u32) -> bool {
        self.color_path(k).is_file()
            && self.depth_path(k).is_file()
            && self.person_mask_path(k).is_some()
            && self.object_mask_path(k).is_some()
    }
    /// Decodes `k{k}.color.jpg`.
    pub fn color(&self, k: u32) -> Result<ColorImage> {
        imageio::read_color(&self.color_path(k))
    }
    /// Decodes `k{k}.depth.png` (uint16 mm).
    pub fn depth(&self, k: u32) -> Result<DepthImage> {
        imageio::read_depth(&self.depth_path(k))
    }
    /// Decodes the person mask of camera `k`.
    pub fn person_mask(&self, k: u32) -> Result<Mask> {
        let p = self.person_mask_path(k);
        let p = p.ok_or_else(|| {
            DataError::missing(self.paths.file(&layout::person_mask_file(k)), "person mask")
        })?;
        imageio::read_mask(&p)
    }
    /// Decodes the object mask of camera `k`.
    pub fn object_mask(&self, k: u32) -> Result<Mask> {
        let p = self.object_mask_path(k);
        let p = p.ok_or_else(|| {
            DataError::missing(self.paths.file(&layout::object_mask_file(k)), "object mask")
        })?;
        imageio::read_mask(&p)
    }
    /// Decodes the full object mask of camera `k`.
    pub fn object_full_mask(&self, k: u32) -> Result<Mask> {
        let p = self.object_full_mask_path(k);
        let p = p.ok_or_else(|| {
            DataError::missing(
                self.paths.file(&layout::object_full_mask_file(k)),
                "full object mask",
            )
        })?;
        imageio::read_mask(&p)
    }
    /// Reads `k{k}.color.json` (OpenPose).
    pub fn openpose(&self, k: u32) -> Result<OpenPose> {
        OpenPose::read(&self.paths.file(&layout::openpose_file(k)))
    }
    /// The object folder that exists in this frame (`chair` / `sports ball` first, then the raw
    /// name, BEHAVE's order); the converted name when none exists (for writing).
    pub fn object_folder(&self) -> String {
        let cands = layout::object_folder_candidates(&self.cat);
        cands
            .iter()
            .find(|c| self.paths.object_dir(c).is_dir())
            .cloned()
            .unwrap_or_else(|| layout::object_folder(&self.cat))
    }
    /// Reads `person/fit02/person_fit.pkl`.
    pub fn person_fit(&self) -> Result<BodyParams> {
        let p = self.paths.person_fit_pkl();
        if !p.is_file() {
            return Err(DataError::missing(p, "person fit"));
        }
        fits::read_person_fit(&p)
    }
    /// Reads `<cat>/fit01/<cat>_fit.pkl` (converted folder name first, then the raw one).
    pub fn object_fit(&self) -> Result<ObjectPose> {
        let cands = layout::object_folder_candidates(&self.cat);
        for c in &cands {
            let p = self.paths.object_fit_pkl(c);
            if p.is_file() {
                return fits::read_object_fit(&p);
            }
        }
        Err(DataError::missing(self.paths.object_fit_pkl(&cands[0]), "object fit"))
    }
}
