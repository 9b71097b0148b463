//! Writers of the pickle / npy / npz files of the layout (fit pkls, 30 fps npz, ray tables),
//! built on `behave_pyio`. Re-exported from [`crate::write`].

use std::path::Path;

use behave_body::BodyParams;
use behave_geom::{RayTable, TriMesh};
use behave_pyio::NdArray;

use crate::error::{DataError, Result};
use crate::layout::{self, CapturePaths, FramePaths};
use crate::npzio::{self, NpzEntry};
use crate::write::{ObjectFitAll, ObjectPose, SmplFitAll, check_finite, write_bytes, write_mesh};

/// Writes `calibs/intrinsics/<k>/pointcloud_table.npy`: a `(H, W, 2)` float32 array of
/// normalised rays `(x/z, y/z)` (NaN = no ray), BEHAVE's back-projection table.
pub fn write_ray_table(root: &Path, k: u32, table: &RayTable) -> Result<()> {
    let (w, h) = (table.width as usize, table.height as usize);
    let flat: Vec<f32> = table.rays.iter().flatten().copied().collect();
    let arr = NdArray::from_f32(&[h, w, 2], flat)?;
    let bytes = behave_pyio::npy::to_bytes(&arr)?;
    write_bytes(&CapturePaths::new(root).ray_table(k), &bytes)
}

/// Writes `person/fit02/person_fit.pkl` (`pose` (156,), `betas` (10,), `trans` (3,), float32,
/// a pickled dict of numpy arrays) and, when given, the posed mesh `person_fit.ply`.
/// `params.pose` must have 156 values (SMPL-H); betas are padded with zeros to 10.
pub fn write_person_fit(
    frame: &FramePaths,
    params: &BodyParams,
    mesh: Option<&TriMesh>,
) -> Result<()> {
    if params.pose.len() != 156 {
        return Err(DataError::Invalid(format!(
            "person fit `pose`: {} values, BEHAVE stores SMPL-H's 156 (convert with behave_body::smplh)",
            params.pose.len()
        )));
    }
    if params.betas.len() > 10 {
        return Err(DataError::Invalid(format!(
            "person fit `betas`: {} values, at most 10",
            params.betas.len()
        )));
    }
    check_finite("person fit `pose`", &params.pose)?;
    check_finite("person fit `betas`", &params.betas)?;
    check_finite("person fit `trans`", &params.trans)?;
    let mut betas = params.betas.clone();
    betas.resize(10, 0.0);
    let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let pose = NdArray::from_f32(&[156], f32s(&params.pose))?;
    let betas = NdArray::from_f32(&[10], f32s(&betas))?;
    let trans = NdArray::from_f32(&[3], f32s(&params.trans))?;
    let bytes =
        behave_pyio::pickle::dump_arrays(&[("pose", &pose), ("betas", &betas), ("trans", &trans)])?;
    write_bytes(&frame.person_fit_pkl(), &bytes)?;
    if let Some(m) = mesh {
        write_mesh(&frame.person_fit_ply(), m)?;
    }
    Ok(())
}

/// Writes `<folder>/fit01/<folder>_fit.pkl` (`angle` (3,), `trans` (3,), float32) and, when
/// given, the posed template `<folder>_fit.ply`; `folder` is [`layout::object_folder`] of the object.
pub fn write_object_fit(
    frame: &FramePaths,
    folder: &str,
    pose: &ObjectPose,
    mesh: Option<&TriMesh>,
) -> Result<()> {
    check_finite("object fit `angle`", &pose.angle)?;
    check_finite("object fit `trans`", &pose.trans)?;
    let angle = NdArray::from_f32(&[3], pose.angle.map(|x| x as f32).to_vec())?;
    let trans = NdArray::from_f32(&[3], pose.trans.map(|x| x as f32).to_vec())?;
    let bytes = behave_pyio::pickle::dump_arrays(&[("angle", &angle), ("trans", &trans)])?;
    write_bytes(&frame.object_fit_pkl(folder), &bytes)?;
    if let Some(m) = mesh {
        write_mesh(&frame.object_fit_ply(folder), m)?;
    }
    Ok(())
}

/// Writes `smpl_fit_all.npz` into `seq_dir`: `poses` (T,156), `betas` (T,10), `trans` (T,3)
/// float32, `gender` (0-d string) and `frame_times` (T strings).
pub fn write_smpl_fit_all(seq_dir: &Path, fits: &SmplFitAll) -> Result<()> {
    let t = fits.params.len();
    if fits.frame_times.len() != t {
        return Err(DataError::Invalid(format!(
            "smpl_fit_all: {} frame_times for {t} parameter rows",
            fits.frame_times.len()
        )));
    }
    let (mut poses, mut betas, mut trans) = (Vec::new(), Vec::new(), Vec::new());
    for (i, p) in fits.params.iter().enumerate() {
        if p.pose.len() != 156 || p.betas.len() > 10 {
            return Err(DataError::Invalid(format!(
                "smpl_fit_all row {i}: pose {} (want 156), betas {} (want ≤ 10)",
                p.pose.len(),
                p.betas.len()
            )));
        }
        check_finite(&format!("smpl_fit_all row {i}"), &p.pose)?;
        poses.extend(p.pose.iter().map(|&x| x as f32));
        betas.extend((0..10).map(|k| p.betas.get(k).copied().unwrap_or(0.0) as f32));
        trans.extend(p.trans.iter().map(|&x| x as f32));
    }
    let poses = NdArray::from_f32(&[t, 156], poses)?;
    let betas = NdArray::from_f32(&[t, 10], betas)?;
    let trans = NdArray::from_f32(&[t, 3], trans)?;
    let gender = NpzEntry::Strings {
        shape: vec![],
        values: vec![layout::gender_str(fits.gender).to_string()],
    };
    let times = NpzEntry::Strings { shape: vec![t], values: fits.frame_times.clone() };
    let (poses, betas, trans) =
        (NpzEntry::Array(poses), NpzEntry::Array(betas), NpzEntry::Array(trans));
    let arrays = [
        ("poses", &poses),
        ("betas", &betas),
        ("trans", &trans),
        ("gender", &gender),
        ("frame_times", &times),
    ];
    write_bytes(&seq_dir.join(layout::SMPL_FIT_ALL), &npzio::to_bytes(&arrays, true)?)
}

/// Writes `object_fit_all.npz` into `seq_dir`: `angles` (T,3), `trans` (T,3) float32 and
/// `frame_times` (T strings).
pub fn write_object_fit_all(seq_dir: &Path, fits: &ObjectFitAll) -> Result<()> {
    let t = fits.poses.len();
    if fits.frame_times.len() != t {
        return Err(DataError::Invalid(format!(
            "object_fit_all: {} frame_times for {t} pose rows",
            fits.frame_times.len()
        )));
    }
    let mut angles = Vec::with_capacity(3 * t);
    let mut trans = Vec::with_capacity(3 * t);
    for p in &fits.poses {
        angles.extend(p.angle.iter().map(|&x| x as f32));
        trans.extend(p.trans.iter().map(|&x| x as f32));
    }
    let angles = NdArray::from_f32(&[t, 3], angles)?;
    let trans = NdArray::from_f32(&[t, 3], trans)?;
    let times = NpzEntry::Strings { shape: vec![t], values: fits.frame_times.clone() };
    let (angles, trans) = (NpzEntry::Array(angles), NpzEntry::Array(trans));
    let arrays = [("angles", &angles), ("trans", &trans), ("frame_times", &times)];
    write_bytes(&seq_dir.join(layout::OBJECT_FIT_ALL), &npzio::to_bytes(&arrays, true)?)
}
