//! The body-model type shared by SMPL, SMPL-H, SMPL-X and the open default body, its
//! parameters ([`BodyParams`]) and the output of a forward pass ([`Posed`]).

use crate::error::{BodyError, Result};

/// Which family a [`Body`] belongs to (decides pose layout and joint naming).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyKind {
    /// SMPL: 24 joints, 72-D pose.
    Smpl,
    /// SMPL-H (MANO v1.2 or extended SMPL+H): 52 joints, 156-D pose (BEHAVE's ground truth).
    SmplH,
    /// SMPL-X: 55 joints, 165-D pose (expressions ignored unless loaded).
    SmplX,
    /// The open default body built from CC0 MakeHuman assets: SMPL's 24-joint tree.
    Open,
}

/// Gender variant of a model file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Gender {
    /// Male model.
    Male,
    /// Female model.
    Female,
    /// Gender-neutral model.
    Neutral,
}

/// Where an OpenPose BODY_25 keypoint comes from on the body.
#[derive(Debug, Clone, PartialEq)]
pub enum KeypointSource {
    /// A posed joint, by index.
    Joint(usize),
    /// A convex combination of posed vertices `Σ w_i v_i` (weights sum to 1).
    Vertices(Vec<(u32, f64)>),
    /// Not defined for this model (e.g. licensed models without a BODY_25 regressor).
    Missing,
}

/// A skinned, linear-blend body model in SMPL's form (reference `body_models.md` §1.7).
///
/// Invariants (checked by [`Body::validate`]):
/// - `v_template.len() == V`, every face index `< V`;
/// - `shapedirs.len() == V * 3 * num_betas`, layout `[(v * 3 + c) * num_betas + k]` (metres per unit beta);
/// - `posedirs` is empty (no pose correctives) or `V * 3 * 9 * (J - 1)`, layout `[(v * 3 + c) * P + p]`,
///   with the pose feature `p = 9 (j - 1) + 3 r + c'` being `R_j[r][c'] - δ` (row-major);
/// - `j_regressor.len() == J`, each row a sparse list `(vertex, weight)` applied to the *shaped* vertices;
/// - `weights.len() == V`, each a sparse list `(joint, weight)` summing to 1;
/// - `parents.len() == J`, `parents[0] == -1` and `parents[j] < j` for `j >= 1`.
///
/// Units: metres. Frame: SMPL's canonical frame (Y up, facing +Z, T-pose at zero pose).
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Human-readable name (file name or `open-male`, ...).
    pub name: String,
    /// Model family.
    pub kind: BodyKind,
    /// Gender variant.
    pub gender: Gender,
    /// Template (mean-shape, rest-pose) vertices, metres.
    pub v_template: Vec<[f64; 3]>,
    /// Triangles.
    pub faces: Vec<[u32; 3]>,
    /// Number of shape coefficients (betas) in `shapedirs`.
    pub num_betas: usize,
    /// Shape blend directions, `V * 3 * num_betas`.
    pub shapedirs: Vec<f64>,
    /// Pose corrective directions, empty or `V * 3 * 9 (J - 1)`.
    pub posedirs: Vec<f64>,
    /// Sparse joint regressor rows over shaped vertices.
    pub j_regressor: Vec<Vec<(u32, f64)>>,
    /// Sparse skinning weights per vertex.
    pub weights: Vec<Vec<(u16, f64)>>,
    /// Kinematic tree: parent of each joint, `-1` for the root.
    pub parents: Vec<i32>,
    /// Joint names, one per joint.
    pub joint_names: Vec<String>,
    /// BEHAVE's 14 body-part labels per vertex (reference `behave_format.md` §4), when known.
    pub part_labels: Option<Vec<u8>>,
    /// OpenPose BODY_25 keypoints (25 entries), when known.
    pub keypoints: Option<Vec<KeypointSource>>,
}

impl Body {
    /// Number of vertices.
    pub fn num_vertices(&self) -> usize {
        self.v_template.len()
    }
    /// Number of joints.
    pub fn num_joints(&self) -> usize {
        self.parents.len()
    }
    /// Pose vector length (3 per joint, axis-angle).
    pub fn pose_dim(&self) -> usize {
        3 * self.num_joints()
    }
}

/// Parameters of one body instance: axis-angle pose, shape coefficients and translation.
///
/// `pose` has `3 J` entries (radians, axis-angle per joint in joint order, root first);
/// `betas` has at most `num_betas` entries (missing trailing ones are zero); `trans` is added to
/// every posed vertex and joint (metres), with no root recentering (BEHAVE's convention).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyParams {
    /// Axis-angle per joint, `3 J` values, radians.
    pub pose: Vec<f64>,
    /// Shape coefficients (unit-less), at most `num_betas` values.
    #[serde(default)]
    pub betas: Vec<f64>,
    /// Global translation, metres.
    #[serde(default)]
    pub trans: [f64; 3],
}

impl BodyParams {
    /// The rest pose (zero pose), mean shape (`num_betas` zeros) and zero translation for `body`.
    pub fn zeros(body: &Body) -> Self {
        BodyParams {
            pose: vec![0.0; body.pose_dim()],
            betas: vec![0.0; body.num_betas],
            trans: [0.0; 3],
        }
    }

    /// Checks the parameters against `body`: pose length `3 J`, at most `num_betas` betas and no
    /// NaN / infinite value; the error names the field.
    pub fn validate(&self, body: &Body) -> Result<()> {
        if self.pose.len() != body.pose_dim() {
            return Err(BodyError::params(
                "pose",
                format!(
                    "has {} values, the model {} needs 3 x {} joints = {}",
                    self.pose.len(),
                    body.name,
                    body.num_joints(),
                    body.pose_dim()
                ),
            ));
        }
        if self.betas.len() > body.num_betas {
            return Err(BodyError::params(
                "betas",
                format!(
                    "has {} values, the model {} has only {} shape directions",
                    self.betas.len(),
                    body.name,
                    body.num_betas
                ),
            ));
        }
        for (field, vals) in
            [("pose", &self.pose[..]), ("betas", &self.betas[..]), ("trans", &self.trans[..])]
        {
            if let Some(i) = vals.iter().position(|x| !x.is_finite()) {
                return Err(BodyError::params(field, format!("value {i} is {}", vals[i])));
            }
        }
        Ok(())
    }

    /// Number of scalar parameters for `body`: `3 J + num_betas + 3` (the Jacobian column count).
    pub fn dim(body: &Body) -> usize {
        body.pose_dim() + body.num_betas + 3
    }
}

/// Output of a forward pass: posed vertices and joints in the model's frame plus `trans`, metres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Posed {
    /// Posed vertices (all of them for [`Body::forward`]; the requested ones, in request order,
    /// for [`Body::forward_jacobian`]).
    pub vertices: Vec<[f64; 3]>,
    /// Posed joints, one per joint.
    pub joints: Vec<[f64; 3]>,
}
