//! Fitting configuration: per-term weights and robust losses, solver caps, initialisation and
//! tracking settings. Read from TOML (`.toml`) or JSON (anything else) with every field optional;
//! missing fields take the documented defaults of [`FitConfig::default`].
//!
//! Example (TOML):
//! ```toml
//! [solver]
//! max_iters = 15
//! [terms.scan_to_body]
//! weight = 1.0
//! loss = { kind = "geman_mcclure", sigma = 0.05 }
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{FitError, Result};
use crate::robust::Loss;
use crate::solver::SolverConfig;

pub use crate::robust::TermConfig;

/// Weights and losses of all terms. Residual units: metres for 3-D terms, pixels for E^J2D,
/// radians for pose terms, unitless for betas. Defaults are chosen so that a 1 cm surface
/// residual, a ~3 px reprojection residual and a 1σ prior deviation cost about the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Terms {
    /// Body scan→model point-to-plane (metres). Default 1e4, Geman–McClure σ = 5 cm.
    pub scan_to_body: TermConfig,
    /// Body model→scan for camera-visible vertices (metres). Default 5e3, Geman–McClure σ = 5 cm.
    pub body_to_scan: TermConfig,
    /// Multi-view 2-D keypoints, OpenPose-confidence weighted (pixels at full 2048×1536 scale
    /// are normalised by image width / 2048). Default 0.01, Huber δ = 10 px.
    pub keypoints_2d: TermConfig,
    /// 3-D keypoints (triangulated; used by the initialiser's IK). Default 1e3, Huber δ = 10 cm.
    pub keypoints_3d: TermConfig,
    /// Gaussian pose prior (Mahalanobis, unitless). Default 1.0.
    pub pose_prior: TermConfig,
    /// Soft joint-limit hinge (radians). Default 100.
    pub joint_limits: TermConfig,
    /// Shape prior ‖β‖². Default 1e3: at 1.0 (before session 8) the shape coefficients drifted
    /// to |β| of 8–11 (the simulated subjects' are within ±1) to absorb clothing and occlusion;
    /// 1e3 lowered the held-out SMPL v2v at 4 cameras from 3.04 to 2.69 cm (BENCHMARKS.md).
    pub shape_prior: TermConfig,
    /// Object scan→mesh point-to-plane (metres). Default 1e4, Geman–McClure σ = 5 cm.
    pub obj_scan_to_mesh: TermConfig,
    /// Object mesh→scan for camera-visible vertices (metres). Default 5e3, Geman–McClure σ = 5 cm.
    pub obj_mesh_to_scan: TermConfig,
    /// Body–object interpenetration (metres of depth). Default 0 (off).
    pub penetration: TermConfig,
    /// Temporal smoothness of the body to the previous frame (radians/metres). Default 0 (off).
    pub temporal_body: TermConfig,
    /// Temporal prior of the object to the previous frame (unitless rotation-matrix entries
    /// and metres, one 12-D group). Default 1e3, Geman–McClure σ = 0.5: a turn of a few
    /// degrees costs little, any large turn (a flip) costs about `w σ²` = 250, enough to break
    /// near-ties between symmetric poses while a clearly better data fit still wins.
    pub temporal_object: TermConfig,
    /// Settings of further terms by name: the network-guided terms of the `behave` method
    /// ([`crate::terms::network`]). Names and defaults (used for any name not given):
    /// - `network_corr`: observed person point ↔ diffused body at the predicted canonical
    ///   correspondence (metres, 3-D groups). Default 0 (off): the shipped `lite` weights'
    ///   correspondence head is weak (22.9 cm mean error on validation, MODEL_CARD.md), and on
    ///   the demo capture turning the term on made SMPL v2v worse (weight 5e3: 3.4 → 11.8 cm,
    ///   300: 11.4 cm). Geman–McClure σ = 5 cm; 5e3 puts a 1 cm residual on the scale of the
    ///   scan terms, for better-trained weights.
    /// - `network_object`: predicted object distance at template samples (metres). Default 5e3,
    ///   Geman–McClure σ = 5 cm (with the shipped weights the demo's object v2v drops from 25.4
    ///   to 10.4 cm aligned, together with the predicted-axes rotation hypothesis).
    /// - `network_contact`: predicted contacts pull body and object together (metres, 3-D).
    ///   Default 0 (off).
    pub extra: BTreeMap<String, TermConfig>,
}

/// Names of the [`Terms::extra`] terms and their defaults.
pub const EXTRA_TERMS: [(&str, TermConfig); 3] = [
    ("network_corr", TermConfig { weight: 0.0, loss: Loss::GemanMcClure { sigma: 0.05 } }),
    ("network_object", TermConfig { weight: 5e3, loss: Loss::GemanMcClure { sigma: 0.05 } }),
    ("network_contact", TermConfig { weight: 0.0, loss: Loss::GemanMcClure { sigma: 0.05 } }),
];

impl Terms {
    /// The settings of extra term `name`: the configured ones, else the default of
    /// [`EXTRA_TERMS`] (weight 0 for an unknown name).
    pub fn extra(&self, name: &str) -> TermConfig {
        self.extra.get(name).copied().unwrap_or_else(|| {
            EXTRA_TERMS
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, t)| *t)
                .unwrap_or(TermConfig { weight: 0.0, loss: Loss::L2 })
        })
    }
}

impl Default for Terms {
    fn default() -> Self {
        let gm = |s| Loss::GemanMcClure { sigma: s };
        Terms {
            scan_to_body: TermConfig::new(1e4, gm(0.05)),
            body_to_scan: TermConfig::new(5e3, gm(0.05)),
            keypoints_2d: TermConfig::new(0.01, Loss::Huber { delta: 10.0 }),
            keypoints_3d: TermConfig::new(1e3, Loss::Huber { delta: 0.1 }),
            pose_prior: TermConfig::new(1.0, Loss::L2),
            joint_limits: TermConfig::new(100.0, Loss::L2),
            shape_prior: TermConfig::new(1e3, Loss::L2),
            obj_scan_to_mesh: TermConfig::new(1e4, gm(0.05)),
            obj_mesh_to_scan: TermConfig::new(5e3, gm(0.05)),
            penetration: TermConfig::new(0.0, Loss::L2),
            temporal_body: TermConfig::new(0.0, Loss::L2),
            temporal_object: TermConfig::new(1e3, gm(0.5)),
            extra: BTreeMap::new(),
        }
    }
}

/// Initialisation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitConfig {
    /// Minimum OpenPose confidence of a 2-D keypoint used for triangulation and E^J2D.
    pub min_keypoint_conf: f64,
    /// Re-initialise a frame from scratch when its final cost exceeds this multiple of the
    /// previous frame's final cost (and keep the better of the two fits).
    pub reinit_cost_ratio: f64,
    /// Also re-initialise when the warm fit's mean cost per residual (body or object) exceeds
    /// this absolute value: a warm start that follows a poor previous frame passes the ratio
    /// test while still being poor (good fits of simulated frames score 0.2–0.8).
    pub reinit_quality: f64,
    /// Cold body starts try several global orientations (the keypoints' torso fit, the same
    /// turned about the vertical to face the other way, and upright facing either way along the
    /// person cloud's thinnest horizontal axis, and with the network and `network.use_parts`
    /// the rotation of its canonical correspondences), each fitted briefly; the lowest cost is
    /// kept.
    /// `false`: the torso fit (else upright) alone.
    pub body_hypotheses: bool,
    /// Solver iterations of each brief body hypothesis fit. Default 3.
    pub hypothesis_iters: usize,
    /// In tracking, a cold object hypothesis whose cost is within this fraction of the lowest
    /// counts as equivalent (near-symmetric objects); among equivalents the one nearest the
    /// previous frame's rotation is kept. Default 0.1.
    pub near_tie: f64,
    /// On a first cold start (no previous frame), when the lowest-cost object hypothesis is
    /// upside down or on its side (its template's vertical axis turned more than 90° from the
    /// world's) and a hypothesis within `near_tie` of that cost is not, the lowest such upright
    /// one is kept: the energy cannot tell apart the ends of a nearly end-symmetric object (a
    /// bin's open top from its base under a partial view), and objects start a sequence standing.
    /// Assumes world y is the vertical (BEHAVE's k1 camera, mounted level). The network's
    /// orientation, when within `network.rotation_tolerance`, still comes first. Default true.
    pub prefer_upright: bool,
    /// Whether a frame starts from the previous frame's fit (tracking). `false`: every frame is
    /// fitted on its own from a cold start, as the paper's per-frame evaluation (`behave
    /// experiment` rows). Default true.
    pub warm_start: bool,
}

impl Default for InitConfig {
    fn default() -> Self {
        InitConfig {
            min_keypoint_conf: 0.3,
            reinit_cost_ratio: 3.0,
            reinit_quality: 1.5,
            body_hypotheses: true,
            hypothesis_iters: 3,
            near_tie: 0.1,
            prefer_upright: true,
            warm_start: true,
        }
    }
}

/// Data sub-sampling (bounds the cost per iteration).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingConfig {
    /// Maximum person scan points used per frame (deterministic stride subsampling).
    pub max_body_points: usize,
    /// Maximum object scan points used per frame.
    pub max_object_points: usize,
}

impl Default for SamplingConfig {
    fn default() -> Self {
        SamplingConfig { max_body_points: 2000, max_object_points: 1500 }
    }
}

/// Settings of the network queries and of the guidance derived from them (`[network]` in a
/// fitting config). The weights of the network-guided terms are in `terms.extra`
/// (see [`Terms::extra`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetworkConfig {
    /// Observed person points queried (and used by the correspondence term). Default 3000.
    pub body_points: usize,
    /// Observed object points queried (orientation and contacts only). Default 1000.
    pub object_points: usize,
    /// Object distance grid nodes per axis (≥ 2). Default 28 (21952 queries).
    pub grid_res: usize,
    /// Margin added around the object grid box on every side, metres. Default 0.05.
    pub grid_margin: f64,
    /// Template surface samples in the object distance term. Default 500.
    pub object_samples: usize,
    /// Person points whose predicted body distance exceeds this (metres) are not used by the
    /// correspondence term (the network says they are not on the person). Default 0.1.
    pub max_body_dist: f64,
    /// Below this predicted body distance (metres) the correspondence residual is the full 3-D
    /// offset `p − M(c)`; above, it is `(‖p − M(c)‖ − d) · û` (BEHAVE's `corr`). Default 0.01.
    pub corr_vector_below: f64,
    /// Query points predicted closer than this to the object (metres) enter the mean predicted
    /// axes (BEHAVE: 0.02). Default 0.02; 0 disables the orientation hypothesis.
    pub axes_max_dist: f64,
    /// Whether the rotation of the mean predicted axes joins the cold start's object
    /// hypotheses (the orientation term's off switch; also off when `axes_max_dist` = 0).
    /// Default true.
    pub rotation_hypothesis: bool,
    /// Whether the predicted part probabilities weight the correspondence term (the largest
    /// probability as confidence). `false`: every correspondence has confidence 1. Default true.
    pub use_parts: bool,
    /// Query points predicted closer than this to both surfaces (metres) are contact candidates
    /// (BEHAVE's 2 cm rule). Default 0.02.
    pub contact_dist: f64,
    /// A cold start keeps the object rotation from the predicted axes when its cost is within
    /// this fraction of the best principal-axis hypothesis (symmetric objects leave several
    /// rotations with near-equal costs; the network's answer breaks the tie). Default 0.05.
    pub rotation_tolerance: f64,
    /// Resolution of the diffused body (nodes per axis) used to pose canonical correspondences.
    /// Default 64 (BEHAVE's `VolumetricSMPL`).
    pub diffused_res: usize,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        NetworkConfig {
            body_points: 3000,
            object_points: 1000,
            grid_res: 28,
            grid_margin: 0.05,
            object_samples: 500,
            max_body_dist: 0.1,
            corr_vector_below: 0.01,
            axes_max_dist: 0.02,
            rotation_hypothesis: true,
            use_parts: true,
            contact_dist: 0.02,
            rotation_tolerance: 0.05,
            diffused_res: 64,
        }
    }
}

impl NetworkConfig {
    /// Checks ranges; the message names the field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(2..=128).contains(&self.grid_res) {
            return Err(format!("network.grid_res must be in 2..=128, got {}", self.grid_res));
        }
        if !(2..=256).contains(&self.diffused_res) {
            return Err(format!(
                "network.diffused_res must be in 2..=256, got {}",
                self.diffused_res
            ));
        }
        let named = [
            ("grid_margin", self.grid_margin),
            ("max_body_dist", self.max_body_dist),
            ("corr_vector_below", self.corr_vector_below),
            ("axes_max_dist", self.axes_max_dist),
            ("contact_dist", self.contact_dist),
            ("rotation_tolerance", self.rotation_tolerance),
        ];
        for (name, v) in named {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("network.{name} must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }
}

/// The whole fitting configuration (`behave track --config F`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct FitConfig {
    /// Solver caps and tolerances.
    pub solver: SolverConfig,
    /// Term weights and losses.
    pub terms: Terms,
    /// Initialisation.
    pub init: InitConfig,
    /// Data sub-sampling.
    pub sampling: SamplingConfig,
    /// Network queries and guidance of the `behave` method.
    pub network: NetworkConfig,
}

impl FitConfig {
    /// Reads a config: TOML when the extension is `.toml`, JSON otherwise.
    pub fn load(path: &Path) -> Result<FitConfig> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| FitError::Config { path: path.into(), msg: e.to_string() })?;
        let is_toml = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"));
        let cfg = Self::parse(&text, is_toml)
            .map_err(|msg| FitError::Config { path: path.into(), msg })?;
        cfg.validate().map_err(|msg| FitError::Config { path: path.into(), msg })?;
        Ok(cfg)
    }

    /// Parses TOML (`is_toml`) or JSON text. On a type error the message names the field as
    /// `section.key` (each key is tried on its own to find the culprit).
    pub fn parse(text: &str, is_toml: bool) -> std::result::Result<FitConfig, String> {
        let value: serde_json::Value = if is_toml {
            toml::from_str(text).map_err(|e| e.to_string())?
        } else {
            serde_json::from_str(text).map_err(|e| e.to_string())?
        };
        match serde_json::from_value::<FitConfig>(value.clone()) {
            Ok(c) => Ok(c),
            Err(e) => Err(locate_error(&value).unwrap_or_else(|| e.to_string())),
        }
    }

    /// Checks weights (finite, ≥ 0) and loss parameters.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let t = &self.terms;
        let named = [
            ("scan_to_body", t.scan_to_body),
            ("body_to_scan", t.body_to_scan),
            ("keypoints_2d", t.keypoints_2d),
            ("keypoints_3d", t.keypoints_3d),
            ("pose_prior", t.pose_prior),
            ("joint_limits", t.joint_limits),
            ("shape_prior", t.shape_prior),
            ("obj_scan_to_mesh", t.obj_scan_to_mesh),
            ("obj_mesh_to_scan", t.obj_mesh_to_scan),
            ("penetration", t.penetration),
            ("temporal_body", t.temporal_body),
            ("temporal_object", t.temporal_object),
        ];
        if let Some(k) = t.extra.keys().find(|k| !EXTRA_TERMS.iter().any(|(n, _)| n == k)) {
            let known: Vec<&str> = EXTRA_TERMS.iter().map(|(n, _)| *n).collect();
            return Err(format!("terms.extra.{k}: unknown term (known: {})", known.join(", ")));
        }
        let extra = t.extra.iter().map(|(k, v)| (k.as_str(), *v));
        for (name, tc) in named.into_iter().chain(extra) {
            if !(tc.weight.is_finite() && tc.weight >= 0.0) {
                return Err(format!("terms.{name}.weight must be finite and >= 0"));
            }
            tc.loss.validate().map_err(|e| format!("terms.{name}.loss: {e}"))?;
        }
        if self.solver.max_iters == 0 {
            return Err("solver.max_iters must be >= 1".into());
        }
        let s = &self.solver;
        if !(s.lambda0.is_finite() && s.lambda0 > 0.0 && s.lambda0 <= 1e12) {
            return Err(format!(
                "solver.lambda0 must be finite and in (0, 1e12], got {}",
                s.lambda0
            ));
        }
        for (name, v) in [("rel_tol", s.rel_tol), ("step_tol", s.step_tol)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("solver.{name} must be finite and >= 0, got {v}"));
            }
        }
        let sp = &self.sampling;
        for (name, v) in
            [("max_body_points", sp.max_body_points), ("max_object_points", sp.max_object_points)]
        {
            if !(1..=1_000_000).contains(&v) {
                return Err(format!("sampling.{name} must be in 1..=1000000, got {v}"));
            }
        }
        let n = &self.network;
        for (name, v) in [
            ("body_points", n.body_points),
            ("object_points", n.object_points),
            ("object_samples", n.object_samples),
        ] {
            if v > 10_000_000 {
                return Err(format!("network.{name} must be at most 10000000, got {v}"));
            }
        }
        let i = &self.init;
        for (name, v) in [
            ("min_keypoint_conf", i.min_keypoint_conf),
            ("reinit_cost_ratio", i.reinit_cost_ratio),
            ("reinit_quality", i.reinit_quality),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("init.{name} must be finite and >= 0, got {v}"));
            }
        }
        if self.init.hypothesis_iters == 0 {
            return Err("init.hypothesis_iters must be >= 1".into());
        }
        if !(self.init.near_tie.is_finite() && self.init.near_tie >= 0.0) {
            return Err(format!(
                "init.near_tie must be finite and >= 0, got {}",
                self.init.near_tie
            ));
        }
        self.network.validate()
    }
}

/// Finds the first `section.key` whose value alone fails to deserialise, with the error.
fn locate_error(value: &serde_json::Value) -> Option<String> {
    let obj = value.as_object()?;
    for (section, sub) in obj {
        let Some(sub_obj) = sub.as_object() else {
            return Some(format!("field `{section}`: expected a table"));
        };
        for (key, v) in sub_obj {
            let mut one = serde_json::Map::new();
            one.insert(key.clone(), v.clone());
            let mut top = serde_json::Map::new();
            top.insert(section.clone(), serde_json::Value::Object(one));
            if let Err(e) = serde_json::from_value::<FitConfig>(serde_json::Value::Object(top)) {
                return Some(format!("field `{section}.{key}`: {e}"));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_and_json_override_only_given_fields() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(
            &p,
            "[solver]\nmax_iters = 7\n[terms.scan_to_body]\nweight = 2.0\nloss = { kind = \"huber\", delta = 0.1 }\n",
        )
        .unwrap();
        let c = FitConfig::load(&p).unwrap();
        assert_eq!(c.solver.max_iters, 7);
        assert_eq!(c.terms.scan_to_body.weight, 2.0);
        assert_eq!(c.terms.scan_to_body.loss, Loss::Huber { delta: 0.1 });
        assert_eq!(c.terms.shape_prior, FitConfig::default().terms.shape_prior);
        let j = dir.path().join("c.json");
        std::fs::write(&j, r#"{"terms": {"penetration": {"weight": 5.0}}}"#).unwrap();
        let c = FitConfig::load(&j).unwrap();
        assert_eq!(c.terms.penetration.weight, 5.0);
        assert_eq!(c.solver, SolverConfig::default());
    }

    #[test]
    fn bad_config_names_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.json");
        std::fs::write(&p, r#"{"terms": {"shape_prior": {"weight": -1.0}}}"#).unwrap();
        let e = FitConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("shape_prior"), "{e}");
        std::fs::write(&p, r#"{"solver": {"max_iters": "x"}}"#).unwrap();
        let e = FitConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("solver.max_iters"), "{e}");
        std::fs::write(&p, r#"{"terms": {"scan_to_bodyy": {"weight": 1.0}}}"#).unwrap();
        let e = FitConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("scan_to_bodyy"), "{e}");
    }
}
