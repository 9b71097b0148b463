//! [`Body::validate`]: checks every invariant documented on [`Body`], naming the field at fault.

use crate::error::{BodyError, Result};
use crate::model::{Body, KeypointSource};

/// Tolerance on `Σ_k weights[v][k] == 1` (float32-stored SMPL files sum to 1 within ~1e-7).
pub const WEIGHT_SUM_TOL: f64 = 1e-4;

impl Body {
    fn bad(&self, field: &'static str, msg: impl Into<String>) -> BodyError {
        BodyError::InvalidModel { body: self.name.clone(), field, msg: msg.into() }
    }

    /// Checks the model's invariants (see [`Body`]): array sizes, index ranges, finite values,
    /// skinning weights summing to 1 and a parent-before-child kinematic tree.
    ///
    /// Loaders call this before returning a model; the forward pass assumes a valid model.
    pub fn validate(&self) -> Result<()> {
        let nv = self.num_vertices();
        let nj = self.num_joints();
        if nv == 0 {
            return Err(self.bad("v_template", "has no vertices"));
        }
        if nj == 0 {
            return Err(self.bad("parents", "has no joints"));
        }
        if nj > u16::MAX as usize {
            return Err(self.bad("parents", format!("{nj} joints do not fit a u16 index")));
        }
        if let Some(i) = self.v_template.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
            return Err(self.bad("v_template", format!("vertex {i} is not finite")));
        }
        if let Some(i) = self.faces.iter().position(|f| f.iter().any(|&x| x as usize >= nv)) {
            return Err(self.bad(
                "faces",
                format!("face {i} = {:?} indexes past {nv} vertices", self.faces[i]),
            ));
        }
        if self.shapedirs.len() != nv * 3 * self.num_betas {
            return Err(self.bad(
                "shapedirs",
                format!(
                    "has {} values, expected V*3*num_betas = {nv}*3*{} = {}",
                    self.shapedirs.len(),
                    self.num_betas,
                    nv * 3 * self.num_betas
                ),
            ));
        }
        if let Some(i) = self.shapedirs.iter().position(|x| !x.is_finite()) {
            return Err(self.bad("shapedirs", format!("value {i} is not finite")));
        }
        let np = 9 * (nj - 1);
        if !self.posedirs.is_empty() && self.posedirs.len() != nv * 3 * np {
            return Err(self.bad(
                "posedirs",
                format!(
                    "has {} values, expected 0 or V*3*9*(J-1) = {}",
                    self.posedirs.len(),
                    nv * 3 * np
                ),
            ));
        }
        if let Some(i) = self.posedirs.iter().position(|x| !x.is_finite()) {
            return Err(self.bad("posedirs", format!("value {i} is not finite")));
        }
        if self.j_regressor.len() != nj {
            return Err(self.bad(
                "j_regressor",
                format!("has {} rows, expected one per joint ({nj})", self.j_regressor.len()),
            ));
        }
        for (j, row) in self.j_regressor.iter().enumerate() {
            if row.is_empty() {
                return Err(self.bad("j_regressor", format!("row {j} is empty")));
            }
            for &(v, w) in row {
                if v as usize >= nv || !w.is_finite() {
                    return Err(self.bad(
                        "j_regressor",
                        format!(
                            "row {j} has entry ({v}, {w}): vertex past {nv} or weight not finite"
                        ),
                    ));
                }
            }
        }
        if self.weights.len() != nv {
            return Err(self.bad(
                "weights",
                format!("has {} rows, expected one per vertex ({nv})", self.weights.len()),
            ));
        }
        for (v, row) in self.weights.iter().enumerate() {
            let mut sum = 0.0;
            for &(j, w) in row {
                if j as usize >= nj || !w.is_finite() {
                    return Err(self.bad(
                        "weights",
                        format!(
                            "vertex {v} has entry ({j}, {w}): joint past {nj} or weight not finite"
                        ),
                    ));
                }
                sum += w;
            }
            if (sum - 1.0).abs() > WEIGHT_SUM_TOL {
                return Err(self.bad("weights", format!("vertex {v}: weights sum to {sum}, not 1")));
            }
        }
        if self.parents[0] != -1 {
            return Err(
                self.bad("parents", format!("root parent is {}, expected -1", self.parents[0]))
            );
        }
        for (j, &p) in self.parents.iter().enumerate().skip(1) {
            if p < 0 || p as usize >= j {
                return Err(self.bad(
                    "parents",
                    format!("joint {j} has parent {p}; parents must precede their children"),
                ));
            }
        }
        if self.joint_names.len() != nj {
            return Err(self.bad(
                "joint_names",
                format!("has {} names for {nj} joints", self.joint_names.len()),
            ));
        }
        if let Some(labels) = &self.part_labels {
            if labels.len() != nv {
                return Err(self
                    .bad("part_labels", format!("has {} labels for {nv} vertices", labels.len())));
            }
            if let Some(i) =
                labels.iter().position(|&l| l as usize >= crate::parts::PART_NAMES.len())
            {
                return Err(self.bad("part_labels", format!("vertex {i} has label {}", labels[i])));
            }
        }
        if let Some(kp) = &self.keypoints {
            if kp.len() != 25 {
                return Err(
                    self.bad("keypoints", format!("has {} entries, BODY_25 needs 25", kp.len()))
                );
            }
            for (i, k) in kp.iter().enumerate() {
                let ok = match k {
                    KeypointSource::Joint(j) => *j < nj,
                    KeypointSource::Vertices(ws) => {
                        !ws.is_empty()
                            && ws.iter().all(|&(v, w)| (v as usize) < nv && w.is_finite())
                    }
                    KeypointSource::Missing => true,
                };
                if !ok {
                    return Err(
                        self.bad("keypoints", format!("keypoint {i} ({k:?}) is out of range"))
                    );
                }
            }
        }
        Ok(())
    }
}
