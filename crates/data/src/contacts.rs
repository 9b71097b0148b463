//! Contact annotation (reference §4, BEHAVE's `compute_contacts.py`): seeded area-weighted
//! samples on the object fit; a sample is in contact when its SIGNED distance to the body
//! surface is below 2 cm (points inside the body count). Per sample we keep the closest body
//! point, its body part (the majority of the closest face's vertex labels, ties broken by the
//! vertex with the largest barycentric weight) and its canonical position (the same face and
//! barycentrics on the T-posed mean-shape template `Body::v_template`).
//!
//! Output `<cat>_fit_contact.npz` is laid out as the official `compute_contacts.py` writes it:
//! `np.savez(outfile, {...})`, i.e. one entry `arr_0`, a 0-d object array holding a pickled dict
//! (`object_points`, `contact_label`, `contact_vertices`, plus this crate's `contact_parts`,
//! `contact_canonical`, `signed_distance`), so `np.load(f, allow_pickle=True)['arr_0'].item()`
//! works. The reader accepts that and the older behave-rs layout of named arrays.

use std::path::Path;

use behave_geom::TriMesh;
use behave_geom::spatial::MeshIndex;
use behave_pyio::{NdArray, Value};
use rayon::prelude::*;

use crate::error::{DataError, Result};
use crate::npzio::{self, NpzEntry};

/// BEHAVE's contact threshold on the signed distance, metres.
pub const CONTACT_THRESHOLD: f32 = 0.02;
/// BEHAVE's number of object samples.
pub const CONTACT_SAMPLES: usize = 10_000;

/// Contact options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactOptions {
    /// Number of area-weighted samples on the object mesh.
    pub samples: usize,
    /// Contact when the signed distance is below this (metres).
    pub threshold: f32,
    /// Sampling seed.
    pub seed: u64,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions { samples: CONTACT_SAMPLES, threshold: CONTACT_THRESHOLD, seed: 0 }
    }
}

/// Per-sample contact annotation of one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Contacts {
    /// Samples on the object fit, world metres.
    pub object_points: Vec<[f32; 3]>,
    /// Signed distance of each sample to the body surface (negative inside), metres.
    pub signed_distance: Vec<f32>,
    /// True when the sample is in contact (signed distance < threshold).
    pub label: Vec<bool>,
    /// Closest point on the body surface, world metres (BEHAVE's `contact_vertices`).
    pub closest: Vec<[f32; 3]>,
    /// Body part (BEHAVE's 14 labels) of the closest point; -1 when the body has no labels.
    pub parts: Vec<i32>,
    /// The closest point on the canonical (T-posed, mean-shape) body, metres; NaN when unknown.
    pub canonical: Vec<[f32; 3]>,
}

impl Contacts {
    /// Number of samples in contact.
    pub fn num_contacts(&self) -> usize {
        self.label.iter().filter(|&&b| b).count()
    }
}

/// The body a frame's object is compared against.
#[derive(Debug, Clone, Copy)]
pub struct ContactBody<'a> {
    /// The posed body mesh (world coordinates); closed-ish so the sign is meaningful.
    pub mesh: &'a TriMesh,
    /// Part label per vertex (BEHAVE's 14 parts), when known.
    pub part_labels: Option<&'a [u8]>,
    /// Canonical (T-pose, mean shape) vertex positions with the same topology, when known.
    pub canonical: Option<&'a [[f64; 3]]>,
}

/// The part of a face: the label shared by at least two of its vertices, else the label of the
/// vertex with the largest barycentric weight.
pub fn face_part(labels: &[u8], face: [u32; 3], bary: [f32; 3]) -> i32 {
    let l = face.map(|v| labels.get(v as usize).copied());
    let (Some(a), Some(b), Some(c)) = (l[0], l[1], l[2]) else {
        return -1;
    };
    if a == b || a == c {
        return a as i32;
    }
    if b == c {
        return b as i32;
    }
    let mut best = 0;
    for i in 1..3 {
        if bary[i] > bary[best] {
            best = i;
        }
    }
    [a, b, c][best] as i32
}

/// Annotates contacts between an object mesh (world) and a body (world).
pub fn annotate(object: &TriMesh, body: &ContactBody, opts: &ContactOptions) -> Result<Contacts> {
    annotate_with_index(object, body, &MeshIndex::new(body.mesh)?, opts)
}

/// [`annotate`] with a closest-point index of `body.mesh` built (or refitted, for a moving body of
/// fixed topology) by the caller, so a sequence can reuse one index. `index` must be of
/// `body.mesh`; an index of another face count is an error.
pub fn annotate_with_index(
    object: &TriMesh,
    body: &ContactBody,
    index: &MeshIndex,
    opts: &ContactOptions,
) -> Result<Contacts> {
    if opts.samples == 0 || opts.samples > 10_000_000 {
        return Err(DataError::Invalid(format!(
            "contacts: samples must be in 1..=10000000, got {}",
            opts.samples
        )));
    }
    if !(opts.threshold.is_finite() && opts.threshold > 0.0) {
        return Err(DataError::Invalid(format!(
            "contacts: threshold must be a finite distance > 0 m, got {}",
            opts.threshold
        )));
    }
    if index.num_faces() != body.mesh.faces.len() {
        return Err(DataError::Invalid(format!(
            "contacts: the index has {} faces, the body mesh {}",
            index.num_faces(),
            body.mesh.faces.len()
        )));
    }
    if object.faces.is_empty() || object.area() <= 0.0 {
        return Err(DataError::Invalid("contacts: the object mesh has no surface".into()));
    }
    let nv = body.mesh.vertices.len();
    if body.part_labels.is_some_and(|l| l.len() != nv)
        || body.canonical.is_some_and(|c| c.len() != nv)
    {
        return Err(DataError::Invalid(format!(
            "contacts: body has {nv} vertices but {:?} part labels and {:?} canonical vertices",
            body.part_labels.map(<[u8]>::len),
            body.canonical.map(<[[f64; 3]]>::len)
        )));
    }
    let samples = object.sample_surface(opts.samples, opts.seed);
    let res: Vec<_> =
        samples.points.par_iter().with_min_len(128).map(|&p| index.closest_signed(p)).collect();
    let mut out = Contacts { object_points: samples.points.clone(), ..Default::default() };
    for (cp, sd) in res {
        if !cp.is_valid() {
            return Err(DataError::Invalid(
                "contacts: a sample or body vertex is not finite".into(),
            ));
        }
        out.signed_distance.push(sd);
        out.label.push(sd < opts.threshold);
        out.closest.push(cp.point);
        let face = body.mesh.faces[cp.face as usize];
        out.parts.push(body.part_labels.map_or(-1, |l| face_part(l, face, cp.bary)));
        out.canonical.push(match body.canonical {
            Some(c) => {
                let mut q = [0.0f64; 3];
                for (k, &vi) in face.iter().enumerate() {
                    for a in 0..3 {
                        q[a] += cp.bary[k] as f64 * c[vi as usize][a];
                    }
                }
                q.map(|x| x as f32)
            }
            None => [f32::NAN; 3],
        });
    }
    Ok(out)
}

fn flat3(v: &[[f32; 3]]) -> Vec<f32> {
    v.iter().flatten().copied().collect()
}

/// The contact arrays by key: `object_points` (N,3) f32, `contact_label` (N,) bool,
/// `contact_vertices` (N,3) f32 (closest body points), `contact_parts` (N,) int32 (-1 unknown),
/// `contact_canonical` (N,3) f32, `signed_distance` (N,) f32.
fn contact_arrays(c: &Contacts) -> Result<Vec<(&'static str, NdArray)>> {
    let n = c.object_points.len();
    Ok(vec![
        ("object_points", NdArray::from_f32(&[n, 3], flat3(&c.object_points))?),
        ("contact_label", NdArray::from_bool(&[n], c.label.clone())?),
        ("contact_vertices", NdArray::from_f32(&[n, 3], flat3(&c.closest))?),
        ("contact_parts", NdArray::from_i32(&[n], c.parts.clone())?),
        ("contact_canonical", NdArray::from_f32(&[n, 3], flat3(&c.canonical))?),
        ("signed_distance", NdArray::from_f32(&[n], c.signed_distance.clone())?),
    ])
}

/// Encodes `<cat>_fit_contact.npz` in the official layout: one `arr_0` entry, a 0-d object array
/// whose item is the dict of [`contact_arrays`]-keyed arrays (what `np.savez(f, dict)` writes).
pub fn to_npz_bytes(c: &Contacts) -> Result<Vec<u8>> {
    let dict = Value::Dict(
        contact_arrays(c)?
            .into_iter()
            .map(|(k, a)| (Value::Str(k.into()), Value::Array(a)))
            .collect(),
    );
    let arr0 = NpzEntry::Array(NdArray::object_scalar(dict));
    // Stored, not deflated: what BEHAVE's `np.savez` writes.
    npzio::to_bytes(&[("arr_0", &arr0)], false)
}

/// Encodes the older behave-rs layout (one named npz entry per array), still read by
/// [`read_contacts`]; kept for files written before the official layout.
pub fn to_named_npz_bytes(c: &Contacts) -> Result<Vec<u8>> {
    let arrays = contact_arrays(c)?;
    let entries: Vec<(&str, NpzEntry)> =
        arrays.into_iter().map(|(k, a)| (k, NpzEntry::Array(a))).collect();
    let refs: Vec<(&str, &NpzEntry)> = entries.iter().map(|(k, e)| (*k, e)).collect();
    npzio::to_bytes(&refs, false)
}

/// Writes `<cat>_fit_contact.npz` atomically.
pub fn write_contacts(path: &Path, c: &Contacts) -> Result<()> {
    crate::write::write_bytes(path, &to_npz_bytes(c)?)
}

fn points3(path: &Path, key: &str, a: &NdArray) -> Result<Vec<[f32; 3]>> {
    let v = a.to_f32().map_err(|e| DataError::field(path, key, e.to_string()))?;
    if a.shape.len() != 2 || a.shape[1] != 3 {
        return Err(DataError::field(path, key, format!("shape {:?}, want (N, 3)", a.shape)));
    }
    Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

fn labels(path: &Path, key: &str, a: &NdArray) -> Result<Vec<bool>> {
    let v = a.to_f64().map_err(|e| DataError::field(path, key, e.to_string()))?;
    Ok(v.into_iter().map(|x| x != 0.0).collect())
}

/// Reads a contact npz: this crate's named arrays, or the official `arr_0` pickled dict
/// (then parts, canonical points and signed distances are absent: -1 / NaN).
pub fn read_contacts(path: &Path) -> Result<Contacts> {
    let m = npzio::read(path)?;
    let get = |map: &dyn Fn(&str) -> Option<NdArray>, key: &str| -> Result<NdArray> {
        map(key).ok_or_else(|| DataError::field(path, key, "missing array"))
    };
    let dict: Option<Value> =
        m.get("arr_0").and_then(|e| e.array()).and_then(|a| a.item().cloned());
    type Lookup<'a> = Box<dyn Fn(&str) -> Option<NdArray> + 'a>;
    let lookup: Lookup<'_> = match &dict {
        Some(d) => {
            let d = d.clone();
            Box::new(move |k: &str| d.get(k).and_then(|v| v.to_ndarray().ok()))
        }
        None => Box::new(|k: &str| m.get(k).and_then(|e| e.array().cloned())),
    };
    let object_points = points3(path, "object_points", &get(&*lookup, "object_points")?)?;
    let label = labels(path, "contact_label", &get(&*lookup, "contact_label")?)?;
    let closest = points3(path, "contact_vertices", &get(&*lookup, "contact_vertices")?)?;
    let n = object_points.len();
    if label.len() != n || closest.len() != n {
        return Err(DataError::field(
            path,
            "contact_label",
            format!("{} points, {} labels, {} closest points", n, label.len(), closest.len()),
        ));
    }
    let parts = match lookup("contact_parts") {
        Some(a) => a
            .to_i64()
            .map_err(|e| DataError::field(path, "contact_parts", e.to_string()))?
            .into_iter()
            .map(|x| x as i32)
            .collect(),
        None => vec![-1; n],
    };
    let canonical = match lookup("contact_canonical") {
        Some(a) => points3(path, "contact_canonical", &a)?,
        None => vec![[f32::NAN; 3]; n],
    };
    let signed_distance = match lookup("signed_distance") {
        Some(a) => {
            a.to_f32().map_err(|e| DataError::field(path, "signed_distance", e.to_string()))?
        }
        None => vec![f32::NAN; n],
    };
    if parts.len() != n || canonical.len() != n || signed_distance.len() != n {
        return Err(DataError::field(
            path,
            "contact_parts",
            "array lengths differ from object_points",
        ));
    }
    Ok(Contacts { object_points, signed_distance, label, closest, parts, canonical })
}

/// Adapts fit parameters to `body`'s pose layout: BEHAVE's 156-D SMPL-H pose is converted to
/// 72-D for 24-joint bodies (SMPL, the open body) and back; betas are cut to `num_betas`.
pub fn params_for_body(
    body: &behave_body::Body,
    params: &behave_body::BodyParams,
) -> behave_body::BodyParams {
    let mut p = params.clone();
    let want = body.pose_dim();
    if p.pose.len() == 156 && want == 72 {
        p.pose = behave_body::smplh::smplh_to_smpl_pose(&p.pose);
    } else if p.pose.len() == 72 && want == 156 {
        p.pose = behave_body::smplh::smpl_to_smplh_pose(&p.pose);
    }
    p.betas.truncate(body.num_betas);
    p
}

/// Annotates one frame: poses `body` with the frame's `person_fit.pkl` and the object
/// template with its `<cat>_fit.pkl`, then runs [`annotate`] with the body's part labels and
/// its template (`v_template`) as the canonical body.
pub fn annotate_frame(
    frame: &crate::capture::Frame,
    body: &behave_body::Body,
    template: &crate::fits::ObjectTemplate,
    opts: &ContactOptions,
) -> Result<Contacts> {
    let params = params_for_body(body, &frame.person_fit()?);
    let posed = body.forward(&params).map_err(|e| {
        DataError::field(
            frame.paths.person_fit_pkl(),
            "pose",
            format!("cannot pose {}: {e}", body.name),
        )
    })?;
    let body_mesh = body.mesh(&posed);
    let object = template.posed(&frame.object_fit()?);
    let cb = ContactBody {
        mesh: &body_mesh,
        part_labels: body.part_labels.as_deref(),
        canonical: Some(&body.v_template),
    };
    annotate(&object, &cb, opts)
}
