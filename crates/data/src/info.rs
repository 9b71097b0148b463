//! `info.json` (per sequence) and `split.json` (per dataset), read and written in the layout of
//! BEHAVE's `save_seq_info` (reference §1.4, §5.1), with Python `json.dump` spacing.

use std::path::{Path, PathBuf};

use behave_body::Gender;
use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result, read_bytes};
use crate::layout;

/// A sequence's `info.json`. Paths are relative to the sequence folder (BEHAVE's `SeqInfo`
/// joins them with the sequence path); the key order is BEHAVE's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeqInfo {
    /// Extrinsics folder holding `<k>/config.json`, e.g. `../../calibs/Date03/config`.
    #[serde(default)]
    pub config: Option<String>,
    /// Intrinsics folder holding `<k>/calibration.json`, e.g. `../../calibs/intrinsics`.
    #[serde(default)]
    pub intrinsic: Option<String>,
    /// Object name, e.g. `chairwood`.
    pub cat: String,
    /// `male` or `female` (SMPL-H variant of the fits).
    pub gender: String,
    /// Background folder, e.g. `../../calibs/Date03/background`.
    #[serde(default)]
    pub empty: Option<String>,
    /// Kinect ids of the rig; BEHAVE assumes `[0, 1, 2]` (count 3) when the key is missing.
    #[serde(default)]
    pub kinects: Option<Vec<u32>>,
    /// Optional fixed body shape (`null` in the release).
    #[serde(default)]
    pub beta: Option<Vec<f64>>,
}

impl SeqInfo {
    /// The release's `info.json` for a sequence captured on `date` (e.g. `Date03`).
    pub fn standard(date: &str, cat: &str, gender: Gender, kinects: Vec<u32>) -> SeqInfo {
        SeqInfo {
            config: Some(format!("../../{}/{date}/config", layout::CALIBS_DIR)),
            intrinsic: Some(format!("../../{}/{}", layout::CALIBS_DIR, layout::INTRINSICS_DIR)),
            cat: cat.to_string(),
            gender: layout::gender_str(gender).to_string(),
            empty: Some(format!("../../{}/{date}/background", layout::CALIBS_DIR)),
            kinects: Some(kinects),
            beta: None,
        }
    }

    /// Parses `info.json` text; `path` is only used in errors.
    pub fn parse(path: &Path, text: &str) -> Result<SeqInfo> {
        let info: SeqInfo = serde_json::from_str(text).map_err(|e| {
            let field = missing_field(&e).unwrap_or_else(|| "info".to_string());
            DataError::field(path, field, e.to_string())
        })?;
        if info.gender().is_none() {
            return Err(DataError::field(
                path,
                "gender",
                format!("unknown gender `{}`", info.gender),
            ));
        }
        if let Some(k) = &info.kinects
            && k.is_empty()
        {
            return Err(DataError::field(path, "kinects", "empty kinect list"));
        }
        Ok(info)
    }

    /// Reads and parses an `info.json` file.
    pub fn read(path: &Path) -> Result<SeqInfo> {
        let bytes = read_bytes(path)?;
        let text = std::str::from_utf8(&bytes)
            .map_err(|e| DataError::field(path, "info", format!("not UTF-8: {e}")))?;
        SeqInfo::parse(path, text)
    }

    /// The JSON text in Python `json.dump` style (`{"config": "...", "kinects": [0, 1, 2, 3], ...}`).
    pub fn to_json(&self) -> String {
        to_python_json(self)
    }

    /// The kinect ids (default `[0, 1, 2]` when `kinects` is missing, BEHAVE's count of 3).
    pub fn kinect_ids(&self) -> Vec<u32> {
        self.kinects.clone().unwrap_or_else(|| vec![0, 1, 2])
    }

    /// The parsed gender, `None` when unknown.
    pub fn gender(&self) -> Option<Gender> {
        layout::parse_gender(&self.gender)
    }

    /// `config` joined onto the sequence folder.
    pub fn config_dir(&self, seq_dir: &Path) -> Option<PathBuf> {
        self.config.as_deref().map(|c| layout::join_info_path(seq_dir, c))
    }
    /// `intrinsic` joined onto the sequence folder.
    pub fn intrinsic_dir(&self, seq_dir: &Path) -> Option<PathBuf> {
        self.intrinsic.as_deref().map(|c| layout::join_info_path(seq_dir, c))
    }
    /// `empty` joined onto the sequence folder.
    pub fn empty_dir(&self, seq_dir: &Path) -> Option<PathBuf> {
        self.empty.as_deref().map(|c| layout::join_info_path(seq_dir, c))
    }
}

/// The dataset's `split.json`: sequence names for training and testing.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Split {
    /// Training sequences.
    pub train: Vec<String>,
    /// Test sequences.
    pub test: Vec<String>,
}

impl Split {
    /// Reads `split.json`.
    pub fn read(path: &Path) -> Result<Split> {
        let bytes = read_bytes(path)?;
        serde_json::from_slice(&bytes).map_err(|e| {
            let field = missing_field(&e).unwrap_or_else(|| "split".to_string());
            DataError::field(path, field, e.to_string())
        })
    }
    /// The JSON text in Python `json.dump` style.
    pub fn to_json(&self) -> String {
        to_python_json(self)
    }
}

/// The field serde complains about, from its message (``missing field `cat` ``).
fn missing_field(e: &serde_json::Error) -> Option<String> {
    let msg = e.to_string();
    let start = msg.find('`')? + 1;
    let len = msg[start..].find('`')?;
    Some(msg[start..start + len].to_string())
}

/// `serde_json` formatter reproducing Python's default `json.dump` separators (`", "`, `": "`).
struct PyFormatter;

impl serde_json::ser::Formatter for PyFormatter {
    fn begin_array_value<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }
    fn begin_object_key<W: ?Sized + std::io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }
    fn begin_object_value<W: ?Sized + std::io::Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }
}

/// Serialises a value as Python's `json.dumps` would (default separators, no indent).
pub fn to_python_json<T: Serialize + ?Sized>(value: &T) -> String {
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, PyFormatter);
    // Serialising plain data structs into a Vec cannot fail; keep an empty object if it ever does.
    if value.serialize(&mut ser).is_err() {
        return "{}".to_string();
    }
    String::from_utf8(out).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn info_json_has_release_keys_and_spacing() {
        let info = SeqInfo::standard("Date03", "chairwood", Gender::Male, vec![0, 1, 2, 3]);
        let s = info.to_json();
        assert_eq!(
            s,
            r#"{"config": "../../calibs/Date03/config", "intrinsic": "../../calibs/intrinsics", "cat": "chairwood", "gender": "male", "empty": "../../calibs/Date03/background", "kinects": [0, 1, 2, 3], "beta": null}"#
        );
        let back = SeqInfo::parse(Path::new("info.json"), &s).unwrap();
        assert_eq!(back, info);
        let seq = Path::new("/d/sequences/S");
        assert_eq!(
            back.config_dir(seq).unwrap(),
            Path::new("/d/sequences/S/../../calibs/Date03/config")
        );
    }

    #[test]
    fn info_defaults_and_errors() {
        let p = Path::new("x/info.json");
        let i = SeqInfo::parse(p, r#"{"cat": "stool", "gender": "female"}"#).unwrap();
        assert_eq!(i.kinect_ids(), vec![0, 1, 2]);
        assert_eq!(i.gender(), Some(Gender::Female));
        let e = SeqInfo::parse(p, r#"{"gender": "female"}"#).unwrap_err().to_string();
        assert!(e.contains("x/info.json") && e.contains("`cat`"), "{e}");
        let e = SeqInfo::parse(p, r#"{"cat": "a", "gender": "robot"}"#).unwrap_err().to_string();
        assert!(e.contains("`gender`"), "{e}");
        let e = SeqInfo::parse(p, r#"{"cat": "a", "gender": "male", "kinects": []}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("`kinects`"), "{e}");
        assert!(SeqInfo::parse(p, "{not json").is_err());
    }

    #[test]
    fn split_round_trip() {
        let s = Split { train: vec!["a".into(), "b".into()], test: vec!["c".into()] };
        assert_eq!(s.to_json(), r#"{"train": ["a", "b"], "test": ["c"]}"#);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("split.json");
        std::fs::write(&p, s.to_json()).unwrap();
        assert_eq!(Split::read(&p).unwrap(), s);
    }
}
