//! Path and naming conventions of the BEHAVE release (reference `behave_format.md` §1), shared by
//! the reader, the writers and the simulator so that every file lands where BEHAVE's own tools look.
//!
//! | what | path (relative to the dataset root) |
//! |---|---|
//! | extrinsics of kinect k (camera → world) | `calibs/DateXX/config/<k>/config.json` |
//! | background frames | `calibs/DateXX/background/t0000.000/k{k}.{color.jpg,depth.png}` |
//! | intrinsics of kinect k | `calibs/intrinsics/<k>/calibration.json` |
//! | ray table of kinect k | `calibs/intrinsics/<k>/pointcloud_table.npy` |
//! | simplified object template | `objects/<obj>/<obj>_f1000.ply` (`_f2500` chairs, `_f2000` tablesquare, `monitor_closed_f1000`) |
//! | sequence metadata | `sequences/<seq>/info.json` |
//! | 30 fps fits | `sequences/<seq>/smpl_fit_all.npz`, `object_fit_all.npz` |
//! | frame folder | `sequences/<seq>/t0003.000/` (`t{:08.3f}`, seconds) |
//! | per-camera files | `k{k}.color.jpg`, `k{k}.depth.png`, `k{k}.person_mask.jpg`, `k{k}.obj_rend_mask.jpg`, `k{k}.obj_rend_full.jpg`, `k{k}.color.json` |
//! | person fit | `<frame>/person/fit02/person_fit.pkl`, `person_fit.ply` |
//! | object fit | `<frame>/<cat>/fit01/<cat>_fit.pkl`, `<cat>_fit.ply` (`<cat>` = `chair`, `sports ball` or the object) |
//! | fused clouds | `<frame>/person/person.ply`, `<frame>/<cat>/<cat>.ply` |
//! | contacts | `<frame>/<cat>/fit01/<cat>_fit_contact.npz` |
//! | split | `split.json` (`{"train": [...], "test": [...]}`) |

use std::path::{Path, PathBuf};

use behave_body::Gender;

/// `calibs/`: extrinsics per date, intrinsics per kinect.
pub const CALIBS_DIR: &str = "calibs";
/// `calibs/intrinsics/`: the date-independent intrinsics.
pub const INTRINSICS_DIR: &str = "intrinsics";
/// `objects/`: scanned and simplified object templates.
pub const OBJECTS_DIR: &str = "objects";
/// `sequences/`: one folder per sequence.
pub const SEQUENCES_DIR: &str = "sequences";
/// The train/test split at the dataset root.
pub const SPLIT_FILE: &str = "split.json";
/// Per-sequence metadata file.
pub const INFO_FILE: &str = "info.json";
/// 30 fps SMPL-H parameters of a sequence.
pub const SMPL_FIT_ALL: &str = "smpl_fit_all.npz";
/// 30 fps object parameters of a sequence.
pub const OBJECT_FIT_ALL: &str = "object_fit_all.npz";
/// Folder of the person's files inside a frame.
pub const PERSON_DIR: &str = "person";
/// The person-fit version folder of the release.
pub const PERSON_FIT_DIR: &str = "fit02";
/// The object-fit version folder of the release.
pub const OBJECT_FIT_DIR: &str = "fit01";
/// Ray-table file name inside `calibs/intrinsics/<k>/`.
pub const RAY_TABLE_FILE: &str = "pointcloud_table.npy";

/// BEHAVE's 20 objects (`data/const.py::OBJ_NAMES`).
pub const OBJECT_NAMES: [&str; 20] = [
    "backpack",
    "basketball",
    "boxlarge",
    "boxlong",
    "boxmedium",
    "boxsmall",
    "boxtiny",
    "chairblack",
    "chairwood",
    "keyboard",
    "monitor",
    "plasticcontainer",
    "stool",
    "suitcase",
    "tablesmall",
    "tablesquare",
    "toolbox",
    "trashbin",
    "yogaball",
    "yogamat",
];

/// The folder (and file stem) used for an object's per-frame files: any name containing `chair`
/// maps to `chair`, any containing `ball` to `sports ball` (detectron2 classes), others are kept.
pub fn object_folder(cat: &str) -> String {
    if cat.contains("chair") {
        "chair".to_string()
    } else if cat.contains("ball") {
        "sports ball".to_string()
    } else {
        cat.to_string()
    }
}

/// The folders a reader tries for an object, in BEHAVE's order: the converted name, then the raw one.
pub fn object_folder_candidates(cat: &str) -> Vec<String> {
    let conv = object_folder(cat);
    if conv == cat { vec![conv] } else { vec![conv, cat.to_string()] }
}

/// File name of an object's simplified template inside `objects/<obj>/` (BEHAVE's
/// `_mesh_template`): `_f2500` for the chairs, `_f2000` for tablesquare, `monitor_closed_f1000`
/// for the monitor and `_f1000` for everything else (custom objects included).
pub fn template_file(obj: &str) -> String {
    match obj {
        "chairblack" | "chairwood" => format!("{obj}_f2500.ply"),
        "tablesquare" => format!("{obj}_f2000.ply"),
        "monitor" => "monitor_closed_f1000.ply".to_string(),
        _ => format!("{obj}_f1000.ply"),
    }
}

/// Frame folder name of time `t` seconds: Python's `'t{:08.3f}'.format(t)`, e.g. `t0003.000`.
pub fn frame_name(t: f64) -> String {
    format!("t{t:08.3}")
}

/// The time in seconds encoded in a frame folder name (`t0003.033` → 3.033); `None` if the name
/// is not of BEHAVE's form `t` + at least 4 digits + `.` + exactly 3 digits (`t\d{4,}\.\d{3}`;
/// `t0004.0001` is not a frame, so it is not tracked as an extra one).
pub fn parse_frame_name(name: &str) -> Option<f64> {
    let rest = name.strip_prefix('t')?;
    let (int, frac) = rest.split_once('.')?;
    if int.len() < 4 || frac.len() != 3 {
        return None;
    }
    if !int.bytes().chain(frac.bytes()).all(|b| b.is_ascii_digit()) {
        return None;
    }
    rest.parse().ok()
}

/// Whether a frame name is a 1 fps keyframe (`t*.000`, VisTracker's glob).
pub fn is_keyframe(name: &str) -> bool {
    parse_frame_name(name).is_some() && name.ends_with(".000")
}

/// A parsed sequence name `DateXX_SubYY_<obj>[_<action>]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeqName {
    /// Capture date folder, e.g. `Date03` (names the extrinsics folder).
    pub date: String,
    /// Subject, e.g. `Sub03` (decides the gender).
    pub subject: String,
    /// Object name, e.g. `chairwood`.
    pub object: String,
    /// Action suffix (may itself contain `_`), e.g. `hand`.
    pub action: Option<String>,
}

impl SeqName {
    /// Parses `Date03_Sub03_chairwood_hand`; `None` when there are fewer than three fields.
    pub fn parse(name: &str) -> Option<SeqName> {
        let mut it = name.splitn(4, '_');
        let date = it.next()?.to_string();
        let subject = it.next()?.to_string();
        let object = it.next()?.to_string();
        if date.is_empty() || subject.is_empty() || object.is_empty() {
            return None;
        }
        let action = it.next().map(str::to_string);
        Some(SeqName { date, subject, object, action })
    }

    /// The sequence name again (`Date03_Sub03_chairwood_hand`).
    pub fn to_name(&self) -> String {
        match &self.action {
            Some(a) => format!("{}_{}_{}_{a}", self.date, self.subject, self.object),
            None => format!("{}_{}_{}", self.date, self.subject, self.object),
        }
    }
}

/// Gender of a BEHAVE subject (`data/const.py::_sub_gender`): Sub01–Sub05 male, Sub06–Sub08
/// female; `None` for other subjects (custom captures must state it in `info.json`).
pub fn subject_gender(subject: &str) -> Option<Gender> {
    let n: u32 = subject.strip_prefix("Sub")?.parse().ok()?;
    match n {
        1..=5 => Some(Gender::Male),
        6..=8 => Some(Gender::Female),
        _ => None,
    }
}

/// The `info.json` spelling of a gender (`male`, `female`, `neutral`).
pub fn gender_str(g: Gender) -> &'static str {
    match g {
        Gender::Male => "male",
        Gender::Female => "female",
        Gender::Neutral => "neutral",
    }
}

/// Parses an `info.json` / npz gender string.
pub fn parse_gender(s: &str) -> Option<Gender> {
    match s.trim().to_ascii_lowercase().as_str() {
        "male" | "m" => Some(Gender::Male),
        "female" | "f" => Some(Gender::Female),
        "neutral" | "n" => Some(Gender::Neutral),
        _ => None,
    }
}

/// Colour image of camera `k`: `k{k}.color.jpg`.
pub fn color_file(k: u32) -> String {
    format!("k{k}.color.jpg")
}
/// FrankMocap-style monocular estimate of camera `k` (`pose` 72, `betas` 10): `k{k}.mocap.json`.
pub fn mocap_json_file(k: u32) -> String {
    format!("k{k}.mocap.json")
}
/// The mesh of that estimate, camera-`k` frame: `k{k}.mocap.ply`.
pub fn mocap_ply_file(k: u32) -> String {
    format!("k{k}.mocap.ply")
}
/// The frame folder name of the simulated empty-room frame under `background/`.
pub const BACKGROUND_FRAME: &str = "t0000.000";
/// Registered depth of camera `k` (uint16 PNG, mm): `k{k}.depth.png`.
pub fn depth_file(k: u32) -> String {
    format!("k{k}.depth.png")
}
/// OpenPose keypoints of camera `k`: `k{k}.color.json`.
pub fn openpose_file(k: u32) -> String {
    format!("k{k}.color.json")
}
/// Person-mask candidates of camera `k`, in BEHAVE's order (`.png` preferred over `.jpg`).
pub fn person_mask_files(k: u32) -> [String; 2] {
    [format!("k{k}.person_mask.png"), format!("k{k}.person_mask.jpg")]
}
/// Object-mask candidates of camera `k`, in BEHAVE's order.
pub fn object_mask_files(k: u32) -> [String; 4] {
    [
        format!("k{k}.obj_rend_mask.png"),
        format!("k{k}.obj_mask.png"),
        format!("k{k}.obj_rend_mask.jpg"),
        format!("k{k}.obj_mask.jpg"),
    ]
}
/// Full (un-occluded) object-mask candidates of camera `k` (`.jpg`, what BEHAVE releases and
/// CHORE's loaders open first, then `.png`, which older behave-rs captures have).
pub fn object_full_mask_files(k: u32) -> [String; 2] {
    [format!("k{k}.obj_rend_full.jpg"), format!("k{k}.obj_rend_full.png")]
}
/// The release's person-mask name for writing (`k{k}.person_mask.jpg`).
pub fn person_mask_file(k: u32) -> String {
    format!("k{k}.person_mask.jpg")
}
/// The release's object-mask name for writing (`k{k}.obj_rend_mask.jpg`).
pub fn object_mask_file(k: u32) -> String {
    format!("k{k}.obj_rend_mask.jpg")
}
/// The full object-mask name for writing (`k{k}.obj_rend_full.jpg`, the name CHORE's
/// evaluation opens).
pub fn object_full_mask_file(k: u32) -> String {
    format!("k{k}.obj_rend_full.jpg")
}

/// Paths inside one frame folder (`sequences/<seq>/<frame>/`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FramePaths {
    /// The frame folder.
    pub dir: PathBuf,
}

impl FramePaths {
    /// Wraps a frame folder.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        FramePaths { dir: dir.into() }
    }
    /// A file of the frame folder by name.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
    /// `person/fit02/person_fit.pkl`.
    pub fn person_fit_pkl(&self) -> PathBuf {
        self.dir.join(PERSON_DIR).join(PERSON_FIT_DIR).join("person_fit.pkl")
    }
    /// `person/fit02/person_fit.ply`.
    pub fn person_fit_ply(&self) -> PathBuf {
        self.dir.join(PERSON_DIR).join(PERSON_FIT_DIR).join("person_fit.ply")
    }
    /// `person/person.ply`: the fused human point cloud.
    pub fn person_cloud(&self) -> PathBuf {
        self.dir.join(PERSON_DIR).join("person.ply")
    }
    /// `<folder>/` for the object folder name `folder` (see [`object_folder`]).
    pub fn object_dir(&self, folder: &str) -> PathBuf {
        self.dir.join(folder)
    }
    /// `<folder>/fit01/<folder>_fit.pkl`.
    pub fn object_fit_pkl(&self, folder: &str) -> PathBuf {
        self.dir.join(folder).join(OBJECT_FIT_DIR).join(format!("{folder}_fit.pkl"))
    }
    /// `<folder>/fit01/<folder>_fit.ply`.
    pub fn object_fit_ply(&self, folder: &str) -> PathBuf {
        self.dir.join(folder).join(OBJECT_FIT_DIR).join(format!("{folder}_fit.ply"))
    }
    /// `<folder>/fit01/<folder>_fit_contact.npz`.
    pub fn object_contact_npz(&self, folder: &str) -> PathBuf {
        self.dir.join(folder).join(OBJECT_FIT_DIR).join(format!("{folder}_fit_contact.npz"))
    }
    /// `<folder>/<folder>.ply`: the fused object point cloud.
    pub fn object_cloud(&self, folder: &str) -> PathBuf {
        self.dir.join(folder).join(format!("{folder}.ply"))
    }
    /// The first existing file among `names` in this folder, or `None`.
    pub fn first_existing(&self, names: &[String]) -> Option<PathBuf> {
        names.iter().map(|n| self.dir.join(n)).find(|p| p.is_file())
    }
}

/// The conventional paths of a dataset root (what the writers use; the reader follows `info.json`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CapturePaths {
    /// The dataset root.
    pub root: PathBuf,
}

impl CapturePaths {
    /// Wraps a dataset root.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        CapturePaths { root: root.into() }
    }
    /// `calibs/<date>/config/<k>/config.json`.
    pub fn config_json(&self, date: &str, k: u32) -> PathBuf {
        self.root.join(CALIBS_DIR).join(date).join("config").join(k.to_string()).join("config.json")
    }
    /// `calibs/<date>/background/`, the folder `info.json`'s `empty` names.
    pub fn background_dir(&self, date: &str) -> PathBuf {
        self.root.join(CALIBS_DIR).join(date).join("background")
    }
    /// `calibs/<date>/background/<BACKGROUND_FRAME>/`: one frame folder of the empty room. The
    /// official `sync_frame.get_seq_bkg(empty, k)` averages `<empty>/<frame>/k{k}.depth.png` over
    /// every sub-folder of `empty`, so background frames live in frame folders too.
    pub fn background_frame_dir(&self, date: &str) -> PathBuf {
        self.background_dir(date).join(BACKGROUND_FRAME)
    }
    /// `calibs/intrinsics/<k>/calibration.json`.
    pub fn calibration_json(&self, k: u32) -> PathBuf {
        self.intrinsics_dir(k).join("calibration.json")
    }
    /// `calibs/intrinsics/<k>/pointcloud_table.npy`.
    pub fn ray_table(&self, k: u32) -> PathBuf {
        self.intrinsics_dir(k).join(RAY_TABLE_FILE)
    }
    /// `calibs/intrinsics/<k>/`.
    pub fn intrinsics_dir(&self, k: u32) -> PathBuf {
        self.root.join(CALIBS_DIR).join(INTRINSICS_DIR).join(k.to_string())
    }
    /// `objects/<obj>/`.
    pub fn object_dir(&self, obj: &str) -> PathBuf {
        self.root.join(OBJECTS_DIR).join(obj)
    }
    /// `objects/<obj>/<template_file(obj)>`.
    pub fn template(&self, obj: &str) -> PathBuf {
        self.object_dir(obj).join(template_file(obj))
    }
    /// `sequences/<seq>/`.
    pub fn sequence_dir(&self, seq: &str) -> PathBuf {
        self.root.join(SEQUENCES_DIR).join(seq)
    }
    /// `sequences/<seq>/info.json`.
    pub fn info_json(&self, seq: &str) -> PathBuf {
        self.sequence_dir(seq).join(INFO_FILE)
    }
    /// `sequences/<seq>/smpl_fit_all.npz`.
    pub fn smpl_fit_all(&self, seq: &str) -> PathBuf {
        self.sequence_dir(seq).join(SMPL_FIT_ALL)
    }
    /// `sequences/<seq>/object_fit_all.npz`.
    pub fn object_fit_all(&self, seq: &str) -> PathBuf {
        self.sequence_dir(seq).join(OBJECT_FIT_ALL)
    }
    /// `sequences/<seq>/<frame>/`.
    pub fn frame(&self, seq: &str, frame: &str) -> FramePaths {
        FramePaths::new(self.sequence_dir(seq).join(frame))
    }
    /// `split.json`.
    pub fn split_json(&self) -> PathBuf {
        self.root.join(SPLIT_FILE)
    }
}

/// Joins a path from `info.json` (relative to the sequence folder) onto the sequence folder;
/// absolute paths are kept (Python's `os.path.join` semantics).
pub fn join_info_path(seq_dir: &Path, rel: &str) -> PathBuf {
    seq_dir.join(rel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_match_python_format() {
        assert_eq!(frame_name(3.0), "t0003.000");
        assert_eq!(frame_name(3.0 + 1.0 / 30.0), "t0003.033");
        assert_eq!(frame_name(3.0 + 2.0 / 30.0), "t0003.067");
        assert_eq!(frame_name(48.2), "t0048.200");
        assert_eq!(frame_name(1234.5), "t1234.500");
        assert_eq!(parse_frame_name("t0003.033"), Some(3.033));
        assert_eq!(parse_frame_name("t0003"), None);
        assert_eq!(parse_frame_name("t0004.0001"), None);
        assert_eq!(parse_frame_name("t4.000"), None);
        assert_eq!(parse_frame_name("t12345.500"), Some(12345.5));
        assert_eq!(parse_frame_name("tx003.000"), None);
        assert_eq!(parse_frame_name("info.json"), None);
        assert!(is_keyframe("t0004.000"));
        assert!(!is_keyframe("t0004.033"));
    }

    #[test]
    fn object_folders_and_templates() {
        assert_eq!(object_folder("chairwood"), "chair");
        assert_eq!(object_folder("yogaball"), "sports ball");
        assert_eq!(object_folder("basketball"), "sports ball");
        assert_eq!(object_folder("backpack"), "backpack");
        assert_eq!(object_folder_candidates("chairblack"), vec!["chair", "chairblack"]);
        assert_eq!(template_file("monitor"), "monitor_closed_f1000.ply");
        assert_eq!(template_file("chairblack"), "chairblack_f2500.ply");
        assert_eq!(template_file("tablesquare"), "tablesquare_f2000.ply");
        assert_eq!(template_file("boxlarge"), "boxlarge_f1000.ply");
        let p = CapturePaths::new("/d");
        assert_eq!(
            p.config_json("Date03", 2),
            PathBuf::from("/d/calibs/Date03/config/2/config.json")
        );
        let f = p.frame("Date03_Sub03_yogaball_play", "t0003.000");
        assert_eq!(
            f.object_fit_pkl("sports ball"),
            PathBuf::from(
                "/d/sequences/Date03_Sub03_yogaball_play/t0003.000/sports ball/fit01/sports ball_fit.pkl"
            )
        );
    }

    #[test]
    fn sequence_names_and_gender() {
        let s = SeqName::parse("Date03_Sub03_chairwood_hand").unwrap();
        assert_eq!(
            (s.date.as_str(), s.subject.as_str(), s.object.as_str()),
            ("Date03", "Sub03", "chairwood")
        );
        assert_eq!(s.action.as_deref(), Some("hand"));
        assert_eq!(s.to_name(), "Date03_Sub03_chairwood_hand");
        let s = SeqName::parse("Date03_Sub05_toolbox").unwrap();
        assert_eq!(s.action, None);
        let s = SeqName::parse("Date01_Sub01_boxlarge_hand_two").unwrap();
        assert_eq!(s.action.as_deref(), Some("hand_two"));
        assert!(SeqName::parse("Date01_Sub01").is_none());
        assert_eq!(subject_gender("Sub05"), Some(Gender::Male));
        assert_eq!(subject_gender("Sub06"), Some(Gender::Female));
        assert_eq!(subject_gender("Sub09"), None);
        assert_eq!(parse_gender(gender_str(Gender::Female)), Some(Gender::Female));
    }
}
