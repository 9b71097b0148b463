//! Loading predicted and ground-truth meshes of a frame in BEHAVE's layout (`.ply` preferred,
//! else the `.pkl` parameters posed through the body model or the object template), and the
//! CHORE visibility ratio.

use std::path::Path;

use behave_body::Body;
use behave_data::ObjectTemplate;
use behave_data::capture::Frame;
use behave_data::contacts::params_for_body;
use behave_data::fits::{read_object_fit, read_person_fit};
use behave_data::layout::object_folder_candidates;
use behave_geom::TriMesh;

use crate::metrics::FrameMeshes;

/// CHORE's k1 visibility ratio `#(obj_rend_mask) / #(obj_rend_full)`, `None` without masks.
pub fn visibility_k1(frame: &Frame) -> Option<f64> {
    let vis = frame.object_mask(1).ok()?;
    let full = frame.object_full_mask(1).ok()?;
    let n_full = full.count();
    (n_full > 0).then(|| vis.count() as f64 / n_full as f64)
}

/// Ground-truth meshes of a dataset frame (`person/fit02`, `<cat>/fit01`; `.ply` preferred, else the `.pkl` posed).
pub fn gt_meshes(
    f: &Frame,
    body: &Body,
    template: Option<&ObjectTemplate>,
) -> Result<FrameMeshes, String> {
    let dir = &f.paths.dir;
    let folder = f.object_folder();
    let person = mesh_or_params(&f.paths.person_fit_ply(), &f.paths.person_fit_pkl(), |p| {
        person_from_pkl(p, body)
    })?
    .ok_or_else(|| format!("{}: no person_fit", dir.display()))?;
    let object =
        mesh_or_params(&f.paths.object_fit_ply(&folder), &f.paths.object_fit_pkl(&folder), |p| {
            object_from_pkl(p, template)
        })?
        .ok_or_else(|| format!("{}: no object fit", dir.display()))?;
    Ok(FrameMeshes { body: person, object })
}

/// Predicted meshes in `dir` (a frame folder of a prediction tree), `Ok(None)` when there is no prediction.
pub fn pred_meshes(
    dir: &Path,
    object: &str,
    fit: &str,
    obj_fit: &str,
    body: &Body,
    template: Option<&ObjectTemplate>,
) -> Result<Option<FrameMeshes>, String> {
    let pdir = dir.join("person").join(fit);
    let person = mesh_or_params(&pdir.join("person_fit.ply"), &pdir.join("person_fit.pkl"), |p| {
        person_from_pkl(p, body)
    })?;
    let mut obj = None;
    for folder in object_folder_candidates(object) {
        let odir = dir.join(&folder).join(obj_fit);
        let m = mesh_or_params(
            &odir.join(format!("{folder}_fit.ply")),
            &odir.join(format!("{folder}_fit.pkl")),
            |p| object_from_pkl(p, template),
        )?;
        if m.is_some() {
            obj = m;
            break;
        }
    }
    match (person, obj) {
        (None, None) => Ok(None),
        (Some(b), Some(o)) => Ok(Some(FrameMeshes { body: b, object: o })),
        (None, Some(_)) => Err(format!("{}: object predicted but no person_fit", dir.display())),
        (Some(_), None) => Err(format!("{}: person predicted but no object fit", dir.display())),
    }
}

/// Reads a mesh file when it exists, else builds the mesh from the parameter file, else `None`.
fn mesh_or_params(
    ply: &Path,
    pkl: &Path,
    from_params: impl Fn(&Path) -> Result<TriMesh, String>,
) -> Result<Option<TriMesh>, String> {
    let m = if ply.is_file() {
        behave_geom::ply::read(ply).map_err(|e| e.to_string())?
    } else if pkl.is_file() {
        from_params(pkl)?
    } else {
        return Ok(None);
    };
    if let Some(i) = m.vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(format!(
            "{}: vertex {i} is not finite",
            if ply.is_file() { ply } else { pkl }.display()
        ));
    }
    Ok(Some(m))
}

fn person_from_pkl(path: &Path, body: &Body) -> Result<TriMesh, String> {
    let params = params_for_body(body, &read_person_fit(path).map_err(|e| e.to_string())?);
    let posed = body.forward(&params).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(body.mesh(&posed))
}

fn object_from_pkl(path: &Path, template: Option<&ObjectTemplate>) -> Result<TriMesh, String> {
    let t = template.ok_or_else(|| format!("{}: no object template to pose", path.display()))?;
    Ok(t.posed(&read_object_fit(path).map_err(|e| e.to_string())?))
}

/// The predicted contact file next to the predicted object fit
/// (`dir/<folder>/<obj_fit>/<folder>_fit_contact.npz`, BEHAVE's folder candidates in order), if any.
pub fn pred_contact_path(dir: &Path, object: &str, obj_fit: &str) -> Option<std::path::PathBuf> {
    object_folder_candidates(object)
        .into_iter()
        .map(|folder| dir.join(&folder).join(obj_fit).join(format!("{folder}_fit_contact.npz")))
        .find(|p| p.is_file())
}

/// The ground-truth contact file of a dataset frame (`<cat>/fit01/<cat>_fit_contact.npz`).
pub fn gt_contact_path(f: &Frame) -> std::path::PathBuf {
    f.paths.object_contact_npz(&f.object_folder())
}

/// A sequence's predictions as 30 fps parameter files, `PRED/<seq>/smpl_fit_all.npz` and
/// `PRED/<seq>/object_fit_all.npz` (BEHAVE's extended-release layout), keyed by `frame_times`.
#[derive(Debug, Clone, Default)]
pub struct SeqPrediction {
    rows: std::collections::HashMap<String, (behave_body::BodyParams, behave_data::ObjectPose)>,
}

impl SeqPrediction {
    /// Reads both files from `dir` (`PRED/<seq>`): `Ok(None)` when neither exists, an error
    /// naming the file when one is missing or unreadable.
    pub fn read(dir: &Path) -> Result<Option<SeqPrediction>, String> {
        use behave_data::layout::{OBJECT_FIT_ALL, SMPL_FIT_ALL};
        let (sp, op) = (dir.join(SMPL_FIT_ALL), dir.join(OBJECT_FIT_ALL));
        match (sp.is_file(), op.is_file()) {
            (false, false) => return Ok(None),
            (true, false) => {
                return Err(format!("{}: no {OBJECT_FIT_ALL} beside it", sp.display()));
            }
            (false, true) => return Err(format!("{}: no {SMPL_FIT_ALL} beside it", op.display())),
            (true, true) => {}
        }
        let smpl = behave_data::fits::read_smpl_fit_all(&sp).map_err(|e| e.to_string())?;
        let obj = behave_data::fits::read_object_fit_all(&op).map_err(|e| e.to_string())?;
        let rows = behave_data::fits::align_by_frame_times(&smpl, &obj)
            .into_iter()
            .map(|a| (a.frame, (smpl.params[a.smpl_row].clone(), obj.poses[a.object_row])))
            .collect();
        Ok(Some(SeqPrediction { rows }))
    }

    /// The meshes of `frame`, `Ok(None)` when the files have no row for it.
    pub fn meshes(
        &self,
        frame: &str,
        body: &Body,
        template: Option<&ObjectTemplate>,
    ) -> Result<Option<FrameMeshes>, String> {
        let Some((params, pose)) = self.rows.get(frame) else { return Ok(None) };
        let posed = body
            .forward(&params_for_body(body, params))
            .map_err(|e| format!("smpl_fit_all {frame}: {e}"))?;
        let t = template
            .ok_or_else(|| format!("object_fit_all {frame}: no object template to pose"))?;
        let m = FrameMeshes { body: body.mesh(&posed), object: t.posed(pose) };
        if m.body
            .vertices
            .iter()
            .chain(&m.object.vertices)
            .any(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(format!("{frame}: non-finite vertices from the 30 fps parameters"));
        }
        Ok(Some(m))
    }
}
