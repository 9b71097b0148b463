//! The open default body: an SMPL-like 24-joint model built from the CC0 MakeHuman (MPFB2)
//! assets shipped in the `anny` 0.6.2 wheel (reference `body_models.md` §2–§4).
//!
//! Two halves:
//! - the converter ([`build_from_wheel`]) reads the wheel zip, rebuilds Anny's default topology,
//!   samples adult phenotypes, T-poses them and fits a PCA shape space, then writes a compact
//!   binary asset per variant to `crates/body/assets/` (plus `NOTICE`);
//! - the loader (`load`) decodes the committed asset (embedded with `include_bytes!`).

pub mod annot;
pub mod asset;
pub mod build;
pub mod error;
mod notice;
pub mod pca;
pub mod rig;
pub mod shape;
pub mod topology;
pub mod tpose;
pub mod wheel;

pub use build::{BuildOptions, BuildReport, VariantReport, build_from_wheel, build_with};
pub use error::OpenError;

use crate::{Body, BodyError, BodyKind, Gender};
use asset::OpenAsset;

/// The committed assets (CC0-derived, built by [`build_from_wheel`]; see `assets/NOTICE`).
const MALE: &[u8] = include_bytes!("../../assets/open-male.bin");
const FEMALE: &[u8] = include_bytes!("../../assets/open-female.bin");
const NEUTRAL: &[u8] = include_bytes!("../../assets/open-neutral.bin");

impl From<OpenError> for BodyError {
    fn from(e: OpenError) -> Self {
        BodyError::Open(e.to_string())
    }
}

/// Model name of each variant (`open-male`, `open-female`, `open-neutral`).
pub fn name(gender: Gender) -> &'static str {
    match gender {
        Gender::Male => "open-male",
        Gender::Female => "open-female",
        Gender::Neutral => "open-neutral",
    }
}

/// Decodes the committed asset of a variant in its stored form (includes the joint template
/// and joint shape directions the regressor was fitted to, and the build's JSON metadata).
pub fn load_asset(gender: Gender) -> crate::Result<OpenAsset> {
    let bytes = match gender {
        Gender::Male => MALE,
        Gender::Female => FEMALE,
        Gender::Neutral => NEUTRAL,
    };
    Ok(asset::decode(bytes, name(gender))?)
}

/// Converts a decoded asset into a validated [`Body`] (`kind = Open`, SMPL's 24-joint tree).
pub fn to_body(a: &OpenAsset, gender: Gender) -> crate::Result<Body> {
    let k = a.num_betas;
    let weights = a
        .weights
        .iter()
        .map(|w| {
            let s: f64 = w.iter().map(|x| x.1 as f64).sum();
            w.iter().map(|&(j, x)| (j as u16, x as f64 / s)).collect()
        })
        .collect();
    let body = Body {
        name: a.name.clone(),
        kind: BodyKind::Open,
        gender,
        v_template: a.v_template.iter().map(|p| p.map(f64::from)).collect(),
        faces: a.faces.iter().map(|f| f.map(u32::from)).collect(),
        num_betas: k,
        shapedirs: (0..a.shapedirs_q.len()).map(|i| a.shapedir(i)).collect(),
        posedirs: Vec::new(),
        j_regressor: a
            .j_regressor
            .iter()
            .map(|r| r.iter().map(|&(i, w)| (i as u32, w as f64)).collect())
            .collect(),
        weights,
        parents: rig::SMPL_PARENTS.to_vec(),
        joint_names: rig::SMPL_JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
        part_labels: Some(a.parts.clone()),
        keypoints: Some(a.keypoints.clone()),
    };
    body.validate()?;
    Ok(body)
}

/// The committed open body of a gender: decoded from the embedded asset, no file, network or
/// Python needed. Units metres, SMPL axes and T-pose, 24 SMPL joints, no pose correctives.
pub fn load(gender: Gender) -> crate::Result<Body> {
    to_body(&load_asset(gender)?, gender)
}

#[cfg(test)]
mod tests;
