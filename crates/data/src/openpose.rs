//! OpenPose keypoints `k{k}.color.json` (reference §1.5): `body_joints` 25×[x, y, conf] (BODY_25),
//! `face_joints` 70×3, `left_hand_joints` / `right_hand_joints` 21×3, pixel coordinates of the
//! original colour image.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{DataError, Result, read_bytes};

/// Number of BODY_25 joints.
pub const BODY_JOINTS: usize = 25;
/// Number of face keypoints.
pub const FACE_JOINTS: usize = 70;
/// Number of keypoints per hand.
pub const HAND_JOINTS: usize = 21;

/// One camera's OpenPose detections: per keypoint `[x, y, confidence]` (pixels, pixels, 0..1).
#[derive(Debug, Clone, PartialEq)]
pub struct OpenPose {
    /// BODY_25 joints (25).
    pub body: Vec<[f32; 3]>,
    /// Face keypoints (70).
    pub face: Vec<[f32; 3]>,
    /// Left-hand keypoints (21).
    pub left_hand: Vec<[f32; 3]>,
    /// Right-hand keypoints (21).
    pub right_hand: Vec<[f32; 3]>,
}

#[derive(Serialize, Deserialize)]
struct RawOpenPose {
    body_joints: Vec<f32>,
    face_joints: Vec<f32>,
    left_hand_joints: Vec<f32>,
    right_hand_joints: Vec<f32>,
}

impl OpenPose {
    /// All keypoints undetected (zeros), with the release's counts.
    pub fn empty() -> OpenPose {
        OpenPose {
            body: vec![[0.0; 3]; BODY_JOINTS],
            face: vec![[0.0; 3]; FACE_JOINTS],
            left_hand: vec![[0.0; 3]; HAND_JOINTS],
            right_hand: vec![[0.0; 3]; HAND_JOINTS],
        }
    }

    /// Body joints with confidence below `min_conf` zeroed (BEHAVE uses 0.5, CHORE 0.3).
    pub fn body_thresholded(&self, min_conf: f32) -> Vec<[f32; 3]> {
        self.body.iter().map(|j| if j[2] < min_conf { [0.0; 3] } else { *j }).collect()
    }

    /// Parses the JSON text; `path` is used in errors.
    pub fn parse(path: &Path, text: &[u8]) -> Result<OpenPose> {
        let raw: RawOpenPose = serde_json::from_slice(text)
            .map_err(|e| DataError::field(path, "openpose", e.to_string()))?;
        let split = |v: Vec<f32>, n: usize, field: &str| -> Result<Vec<[f32; 3]>> {
            if v.len() != 3 * n {
                return Err(DataError::field(
                    path,
                    field,
                    format!("{} values, want {}", v.len(), 3 * n),
                ));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(DataError::field(path, field, "non-finite value"));
            }
            Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        };
        Ok(OpenPose {
            body: split(raw.body_joints, BODY_JOINTS, "body_joints")?,
            face: split(raw.face_joints, FACE_JOINTS, "face_joints")?,
            left_hand: split(raw.left_hand_joints, HAND_JOINTS, "left_hand_joints")?,
            right_hand: split(raw.right_hand_joints, HAND_JOINTS, "right_hand_joints")?,
        })
    }

    /// Reads a `k{k}.color.json` file.
    pub fn read(path: &Path) -> Result<OpenPose> {
        OpenPose::parse(path, &read_bytes(path)?)
    }

    /// The JSON text (Python `json.dump` style) with flat keypoint lists.
    pub fn to_json(&self) -> Result<String> {
        let flat = |v: &[[f32; 3]], n: usize, field: &str| -> Result<Vec<f32>> {
            if v.len() != n {
                return Err(DataError::Invalid(format!(
                    "openpose `{field}`: {} keypoints, want {n}",
                    v.len()
                )));
            }
            Ok(v.iter().flatten().copied().collect())
        };
        let raw = RawOpenPose {
            body_joints: flat(&self.body, BODY_JOINTS, "body_joints")?,
            face_joints: flat(&self.face, FACE_JOINTS, "face_joints")?,
            left_hand_joints: flat(&self.left_hand, HAND_JOINTS, "left_hand_joints")?,
            right_hand_joints: flat(&self.right_hand, HAND_JOINTS, "right_hand_joints")?,
        };
        Ok(crate::info::to_python_json(&raw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_counts() {
        let mut op = OpenPose::empty();
        op.body[8] = [1018.5, 779.25, 0.9];
        op.body[4] = [10.0, 20.0, 0.4];
        op.right_hand[20] = [1.0, 2.0, 0.75];
        let s = op.to_json().unwrap();
        let back = OpenPose::parse(Path::new("k1.color.json"), s.as_bytes()).unwrap();
        assert_eq!(back, op);
        let th = back.body_thresholded(0.5);
        assert_eq!(th[4], [0.0; 3]);
        assert_eq!(th[8], [1018.5, 779.25, 0.9]);
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["body_joints"].as_array().unwrap().len(), 75);
        assert_eq!(v["face_joints"].as_array().unwrap().len(), 210);
        assert_eq!(v["left_hand_joints"].as_array().unwrap().len(), 63);
    }

    #[test]
    fn wrong_lengths_name_the_field() {
        let p = Path::new("/f/k2.color.json");
        let bad = r#"{"body_joints": [1, 2], "face_joints": [], "left_hand_joints": [], "right_hand_joints": []}"#;
        let e = OpenPose::parse(p, bad.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("k2.color.json") && e.contains("body_joints"), "{e}");
        let e = OpenPose::parse(p, b"{}").unwrap_err().to_string();
        assert!(e.contains("body_joints"), "{e}");
    }
}
