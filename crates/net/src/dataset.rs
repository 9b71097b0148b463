//! Training data from any BEHAVE-layout capture with fits (the simulator's, or the real release).
//!
//! Per frame: the ground-truth body mesh (the frame's `person_fit.pkl` posed through `body`), the
//! object fit (template + `angle`/`trans`), the lifted clouds (`person/person.ply` and
//! `<cat>/<cat>.ply` when present, else lifted from the RGB-D views), then [`make_sample`].
//! Samples are cached per frame as `<cache>/<seq>/<frame>.npz`, so reruns skip finished frames
//! (resumable; `force` rebuilds). Frames are processed in parallel.

use std::path::{Path, PathBuf};

use behave_body::Body;
use behave_data::capture::{Capture, Frame, Sequence};
use behave_data::contacts::params_for_body;
use behave_data::lift::{LiftCamera, LiftOptions, lift_frame};
use behave_geom::nalgebra::Vector3;
use behave_pyio::NdArray;
use rayon::prelude::*;

use crate::error::{NetError, Result};
use crate::targets::{
    GroundTruth, QuerySpec, TrainingSample, canonical_axes, make_sample, orientation_targets,
};

/// A frame that could not be turned into a sample, with the reason.
#[derive(Debug, Clone)]
pub struct FrameFailure {
    /// `<seq>/<frame>`.
    pub frame: String,
    /// What went wrong.
    pub error: String,
}

/// Builds (or loads from the cache) the samples of `sequences`. `tick` is called once per frame.
#[allow(clippy::too_many_arguments)]
pub fn load_samples(
    capture: &Capture,
    body: &Body,
    sequences: &[String],
    cache_dir: &Path,
    spec: &QuerySpec,
    seed: u64,
    force: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<TrainingSample>, Vec<FrameFailure>)> {
    let parts = body
        .part_labels
        .clone()
        .ok_or_else(|| NetError::Data(format!("body model {} has no part labels", body.name)))?;
    let canonical: Vec<[f32; 3]> =
        body.v_template.iter().map(|v| [v[0] as f32, v[1] as f32, v[2] as f32]).collect();
    let mut jobs: Vec<(Sequence, Frame, PathBuf, u64)> = Vec::new();
    for (si, name) in sequences.iter().enumerate() {
        let seq = capture.sequence(name).map_err(|e| NetError::Data(e.to_string()))?;
        for (fi, frame) in seq.frame_list().into_iter().enumerate() {
            let cache = cache_dir.join(&seq.name).join(format!("{}.npz", frame.name));
            let s = seed ^ ((si as u64) << 32) ^ fi as u64;
            jobs.push((seq.clone(), frame, cache, s));
        }
    }
    let results: Vec<std::result::Result<TrainingSample, FrameFailure>> = jobs
        .par_iter()
        .map(|(seq, frame, cache, s)| {
            let make = || {
                build(capture, seq, frame, body, &parts, &canonical, spec, *s).and_then(|sample| {
                    write_cache(cache, &sample)?;
                    Ok(sample)
                })
            };
            // A cache that cannot be read (corrupt, or written by an older version without
            // the symmetry-aware targets) is rebuilt, with a warning.
            let r = if !force && cache.exists() {
                read_cache(cache).or_else(|err| {
                    tracing::warn!("{err}; rebuilding the sample");
                    make()
                })
            } else {
                make()
            };
            tick();
            r.map_err(|e| FrameFailure {
                frame: format!("{}/{}", seq.name, frame.name),
                error: e.to_string(),
            })
        })
        .collect();
    let mut ok = Vec::new();
    let mut failed = Vec::new();
    for r in results {
        match r {
            Ok(s) => ok.push(s),
            Err(f) => failed.push(f),
        }
    }
    Ok((ok, failed))
}

#[allow(clippy::too_many_arguments)]
fn build(
    capture: &Capture,
    seq: &Sequence,
    frame: &Frame,
    body: &Body,
    parts: &[u8],
    canonical: &[[f32; 3]],
    spec: &QuerySpec,
    seed: u64,
) -> Result<TrainingSample> {
    let de = |e: behave_data::DataError| NetError::Data(e.to_string());
    let body_mesh = gt_body_mesh(frame, body)?;
    let template = capture.template(seq.object()).map_err(de)?;
    let pose = frame.object_fit().map_err(de)?;
    let object_mesh = template.posed(&pose);
    let rotation = behave_geom::rotation::exp(&Vector3::from(pose.angle));
    let orientation = orientation_targets(
        &canonical_axes(&template.mesh.vertices),
        &rotation,
        &template.symmetry,
    );
    let (human, object) = clouds(capture, seq, frame)?;
    let gt = GroundTruth {
        body: &body_mesh,
        body_parts: parts,
        body_canonical: canonical,
        object: &object_mesh,
        object_orientation: orientation,
        object_name: seq.object(),
    };
    make_sample(human, object, &gt, spec, seed)
}

/// The frame's ground-truth body mesh. The fit's own mesh `person/fit02/person_fit.ply` is used
/// when it has `body`'s topology: it was made with the subject's gendered model, which `body`
/// (one model for the whole dataset, e.g. the neutral open body) is not — posing `body` with a
/// male subject's parameters misplaces the surface by centimetres. Without that file the fit's
/// parameters are posed through `body` (pass the subject's model then).
fn gt_body_mesh(frame: &Frame, body: &Body) -> Result<behave_geom::TriMesh> {
    let ply = frame.paths.person_fit_ply();
    if ply.exists() {
        let m = behave_geom::ply::read(&ply)
            .map_err(|e| NetError::Data(format!("{}: {e}", ply.display())))?;
        if m.vertices.len() == body.num_vertices() {
            return Ok(behave_geom::TriMesh {
                vertices: m.vertices,
                faces: body.faces.clone(),
                colors: None,
            });
        }
        tracing::warn!(
            "{}: {} vertices, not the body model's {}; posing the fit's parameters instead",
            ply.display(),
            m.vertices.len(),
            body.num_vertices()
        );
    }
    let de = |e: behave_data::DataError| NetError::Data(e.to_string());
    let params = params_for_body(body, &frame.person_fit().map_err(de)?);
    let posed =
        body.forward(&params).map_err(|e| NetError::Data(format!("cannot pose the body: {e}")))?;
    Ok(body.mesh(&posed))
}

/// A frame's human and object clouds (world metres).
type Clouds = (Vec<[f32; 3]>, Vec<[f32; 3]>);

/// The frame's fused clouds: the release's `person.ply` / `<cat>.ply` when present, else lifted.
fn clouds(capture: &Capture, seq: &Sequence, frame: &Frame) -> Result<Clouds> {
    let folder = frame.object_folder();
    let (pp, op) = (frame.paths.person_cloud(), frame.paths.object_cloud(&folder));
    if pp.exists() && op.exists() {
        let h = behave_geom::ply::read(&pp)?;
        let o = behave_geom::ply::read(&op)?;
        return Ok((h.vertices, o.vertices));
    }
    let de = |e: behave_data::DataError| NetError::Data(e.to_string());
    let cams: Vec<LiftCamera> =
        seq.calibration().map_err(de)?.iter().map(LiftCamera::new).collect();
    let opts = behave_data::batch::lift_options_for(capture, seq, &LiftOptions::default());
    let lifted = lift_frame(frame, &cams, &opts).map_err(de)?;
    Ok((lifted.person.points, lifted.object.points))
}

fn flat3(v: &[[f32; 3]]) -> Vec<f32> {
    v.iter().flatten().copied().collect()
}

fn write_cache(path: &Path, s: &TrainingSample) -> Result<()> {
    let e = |x: behave_pyio::Error| NetError::Io { path: path.to_path_buf(), msg: x.to_string() };
    let n = s.points.len();
    let arrays = [
        (
            "human_cloud",
            NdArray::from_f32(&[s.human_cloud.len(), 3], flat3(&s.human_cloud)).map_err(e)?,
        ),
        (
            "object_cloud",
            NdArray::from_f32(&[s.object_cloud.len(), 3], flat3(&s.object_cloud)).map_err(e)?,
        ),
        ("points", NdArray::from_f32(&[n, 3], flat3(&s.points)).map_err(e)?),
        ("dist_human", NdArray::from_f32(&[n], s.dist_human.clone()).map_err(e)?),
        ("dist_object", NdArray::from_f32(&[n], s.dist_object.clone()).map_err(e)?),
        ("parts", NdArray::from_u8(&[n], s.parts.clone()).map_err(e)?),
        ("correspondence", NdArray::from_f32(&[n, 3], flat3(&s.correspondence)).map_err(e)?),
        ("orientation", NdArray::from_f32(&[3, 3], s.orientation.to_vec()).map_err(e)?),
        (
            "orientation_alternatives",
            NdArray::from_f32(
                &[s.orientation_alternatives.len(), 3, 3],
                s.orientation_alternatives.iter().flatten().copied().collect::<Vec<f32>>(),
            )
            .map_err(e)?,
        ),
        (
            "orientation_rows",
            NdArray::from_u8(&[3], s.orientation_rows.map(u8::from).to_vec()).map_err(e)?,
        ),
        ("object", NdArray::from_u8(&[s.object.len()], s.object.as_bytes().to_vec()).map_err(e)?),
    ];
    let items: Vec<(&str, &NdArray)> = arrays.iter().map(|(k, a)| (*k, a)).collect();
    behave_pyio::npz::write(path, &items, true).map_err(e)
}

fn read_cache(path: &Path) -> Result<TrainingSample> {
    let e = |msg: String| NetError::Io { path: path.to_path_buf(), msg };
    let mut all = behave_pyio::npz::read(path).map_err(|x| e(x.to_string()))?;
    let mut take = |k: &str| all.remove(k).ok_or_else(|| e(format!("missing array `{k}`")));
    let f32s = |a: NdArray, k: &str| a.to_f32().map_err(|x| e(format!("`{k}`: {x}")));
    let tri = |v: Vec<f32>| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
    let human_cloud = tri(f32s(take("human_cloud")?, "human_cloud")?);
    let object_cloud = tri(f32s(take("object_cloud")?, "object_cloud")?);
    let points = tri(f32s(take("points")?, "points")?);
    let dist_human = f32s(take("dist_human")?, "dist_human")?;
    let dist_object = f32s(take("dist_object")?, "dist_object")?;
    let parts: Vec<u8> = take("parts")?
        .to_i64()
        .map_err(|x| e(x.to_string()))?
        .iter()
        .map(|&p| p.clamp(0, 255) as u8)
        .collect();
    let correspondence = tri(f32s(take("correspondence")?, "correspondence")?);
    let o = f32s(take("orientation")?, "orientation")?;
    // Caches written before the symmetry-aware targets lack these arrays: an error, so that the
    // caller rebuilds the sample (see `load_samples`).
    let alts = f32s(take("orientation_alternatives")?, "orientation_alternatives")?;
    let bytes = |a: NdArray, k: &str| -> Result<Vec<u8>> {
        Ok(a.to_i64()
            .map_err(|x| e(format!("`{k}`: {x}")))?
            .iter()
            .map(|&v| v.clamp(0, 255) as u8)
            .collect())
    };
    let rows = bytes(take("orientation_rows")?, "orientation_rows")?;
    let object = String::from_utf8(bytes(take("object")?, "object")?)
        .map_err(|_| e("`object` is not UTF-8".into()))?;
    if alts.is_empty() || alts.len() % 9 != 0 || rows.len() != 3 {
        return Err(e(
            "`orientation_alternatives` or `orientation_rows` has the wrong shape".into()
        ));
    }
    let n = points.len();
    if dist_human.len() != n
        || dist_object.len() != n
        || parts.len() != n
        || correspondence.len() != n
        || o.len() != 9
    {
        return Err(e("array lengths disagree".into()));
    }
    Ok(TrainingSample {
        human_cloud,
        object_cloud,
        points,
        dist_human,
        dist_object,
        parts,
        correspondence,
        orientation: std::array::from_fn(|k| o[k]),
        orientation_alternatives: alts
            .chunks_exact(9)
            .map(|c| std::array::from_fn(|k| c[k]))
            .collect(),
        orientation_rows: std::array::from_fn(|k| rows[k] != 0),
        object,
    })
}
