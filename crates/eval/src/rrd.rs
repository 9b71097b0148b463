//! A sequence as a rerun recording (`.rrd`), for looking at a capture and its fits in 3D
//! (feature `rerun`, off by default; `behave view DATASET --seq S --out S.rrd`).
//!
//! Written with the rerun logging SDK only (no viewer, no network); the file opens in the rerun
//! viewer (`rerun S.rrd`, e.g. from `pip install rerun-sdk`, version 0.36 or later). Entities, all
//! under `world/` (see [`entity`] for the paths):
//!
//! - `world`: `ViewCoordinates` right-handed y-up (static). Below it `world/behave` carries a
//!   static 180° rotation about x, so BEHAVE's y-down, z-forward world (k1 colour camera) shows
//!   upright while every logged coordinate stays in BEHAVE's world frame; with `y_up = false`
//!   the rotation is the identity and `world` is declared right-handed y-down (`RDF`).
//! - `world/behave/k{k}`: the camera → world transform of `config.json` (static);
//!   `world/behave/k{k}/image`: its pinhole (intrinsics, resolution; static, drawn as a
//!   frustum) and per frame the captured colour image (the JPEG/PNG file as is) and, below it,
//!   `keypoints`, the frame's 2D BODY_25 keypoints of that camera (confidence > 0).
//! - `world/behave/cloud/person`, `.../cloud/object`: the frame's lifted, coloured clouds
//!   ([`behave_data::lift::lift_frame`], optionally voxel-downsampled).
//! - `world/behave/pred/body`, `.../pred/object`, `world/behave/gt/body`, `.../gt/object`: the
//!   predicted and ground-truth meshes (bodies blue / green; objects coloured per face by their
//!   template's face normal, as in the overlays, so symmetric flips are visible).
//! - `world/behave/pred/contacts`, `world/behave/gt/contacts`: contact points on the object
//!   and their closest body points (the fits' `<cat>_fit_contact.npz`; computed from the meshes
//!   by BEHAVE's 2 cm rule when a prediction has none).
//!
//! Every per-frame entity is logged on the sequence timeline `frame` (0, 1, ... in the
//! sequence's frame order) and, where the frame name carries one, on the duration timeline
//! `capture_time` (seconds). [`read_rrd`] decodes a file back into a per-entity summary
//! (archetypes and frame indices), for tests and tools.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use behave_geom::TriMesh;
use rerun::archetypes as rr;

use crate::metrics::FrameMeshes;
use crate::render::FrameContacts;

/// Entity paths of a recording (see the module doc).
pub mod entity {
    /// Root entity (view coordinates).
    pub const ROOT: &str = "world";
    /// BEHAVE's world frame below the root (the y-up rotation).
    pub const WORLD: &str = "world/behave";
    /// Camera `k`'s transform entity.
    pub fn camera(k: u32) -> String {
        format!("{WORLD}/k{k}")
    }
    /// Camera `k`'s pinhole and image entity.
    pub fn image(k: u32) -> String {
        format!("{WORLD}/k{k}/image")
    }
    /// Camera `k`'s 2D keypoints.
    pub fn keypoints(k: u32) -> String {
        format!("{WORLD}/k{k}/image/keypoints")
    }
    /// Lifted person cloud.
    pub const PERSON_CLOUD: &str = "world/behave/cloud/person";
    /// Lifted object cloud.
    pub const OBJECT_CLOUD: &str = "world/behave/cloud/object";
    /// A mesh or the contacts of `source` (`pred` or `gt`), `what` = `body`, `object`, `contacts`.
    pub fn fit(source: &str, what: &str) -> String {
        format!("{WORLD}/{source}/{what}")
    }
}

/// What [`write_sequence_rrd`] logs.
#[derive(Debug, Clone)]
pub struct RrdExport<'a> {
    /// Prediction folder mirroring `sequences/` and its person / object fit folders; `None`
    /// logs the ground truth only.
    pub pred: Option<(&'a Path, &'a str, &'a str)>,
    /// Log the ground-truth meshes and contacts too (always when `pred` is `None`).
    pub with_gt: bool,
    /// Turn the world y-up for viewing (see the module doc).
    pub y_up: bool,
    /// Log the lifted clouds (lifting reads every depth image and mask of the frame).
    pub clouds: bool,
    /// Voxel size (metres) the lifted clouds are downsampled to; `None` keeps every point.
    pub voxel: Option<f32>,
    /// Frames to log (names); `None`: every frame of the sequence.
    pub frames: Option<&'a [String]>,
}

impl Default for RrdExport<'_> {
    fn default() -> Self {
        RrdExport {
            pred: None,
            with_gt: true,
            y_up: true,
            clouds: true,
            voxel: Some(0.01),
            frames: None,
        }
    }
}

/// What [`write_sequence_rrd`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RrdWritten {
    /// Frames logged.
    pub frames: usize,
    /// Frames with a predicted mesh.
    pub pred_frames: usize,
    /// Frames with a ground-truth mesh.
    pub gt_frames: usize,
    /// File size, bytes.
    pub bytes: u64,
}

const BODY_PRED: [u8; 4] = [69, 130, 230, 255];
const BODY_GT: [u8; 4] = [51, 191, 77, 255];
const CONTACT_OBJECT: [u8; 4] = [230, 25, 25, 255];
const CONTACT_BODY: [u8; 4] = [230, 25, 230, 255];

fn err(e: impl std::fmt::Display) -> String {
    format!("rerun: {e}")
}

/// Logs a sequence (see the module doc) to `out`, written through a temporary sibling and a
/// rename (a killed run leaves no partial `out`). Errors name the file or frame at fault;
/// a frame whose images are missing is logged without them, a frame without any requested mesh
/// or image is still on the timeline. Errors when the sequence has no calibration or no frame.
pub fn write_sequence_rrd(
    seq: &behave_data::Sequence,
    body: &behave_body::Body,
    template: Option<&behave_data::ObjectTemplate>,
    what: &RrdExport,
    out: &Path,
) -> Result<RrdWritten, String> {
    let calib = seq.calibration().map_err(|e| e.to_string())?;
    let names: Vec<String> =
        what.frames.map(<[String]>::to_vec).unwrap_or_else(|| seq.frames.clone());
    if names.is_empty() {
        return Err(format!("{}: no frames", seq.name));
    }
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
    }
    let mut tmp_name = out.file_name().unwrap_or_default().to_os_string();
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = out.with_file_name(tmp_name);
    let result = (|| {
        let rec = rerun::RecordingStreamBuilder::new("behave")
            .recording_id(seq.name.clone())
            .send_properties(false)
            .save(&tmp)
            .map_err(|e| format!("{}: {e}", tmp.display()))?;
        let written = log_sequence(&rec, seq, &calib, body, template, what, &names)?;
        rec.flush_blocking().map_err(err)?;
        // Swapping the file sink out closes it: the writer thread finishes the file.
        rec.disconnect();
        drop(rec);
        let file = std::fs::File::open(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
        file.sync_all().map_err(|e| format!("{}: {e}", tmp.display()))?;
        let bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
        std::fs::rename(&tmp, out).map_err(|e| format!("{}: {e}", out.display()))?;
        Ok(RrdWritten { bytes, ..written })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn log_sequence(
    rec: &rerun::RecordingStream,
    seq: &behave_data::Sequence,
    calib: &[behave_data::calib::KinectCalib],
    body: &behave_body::Body,
    template: Option<&behave_data::ObjectTemplate>,
    what: &RrdExport,
    names: &[String],
) -> Result<RrdWritten, String> {
    let view =
        if what.y_up { rr::ViewCoordinates::RIGHT_HAND_Y_UP() } else { rr::ViewCoordinates::RDF() };
    rec.log_static(entity::ROOT, &view).map_err(err)?;
    let flip = if what.y_up { [1.0, -1.0, -1.0] } else { [1.0, 1.0, 1.0] };
    let flip = [[flip[0], 0.0, 0.0], [0.0, flip[1], 0.0], [0.0, 0.0, flip[2]]];
    rec.log_static(entity::WORLD, &rr::Transform3D::from_mat3x3(flip)).map_err(err)?;
    for k in calib {
        let c = &k.camera;
        let r = c.cam_to_world.r;
        // rerun's Mat3x3 is built from columns.
        let cols: [[f32; 3]; 3] =
            std::array::from_fn(|j| std::array::from_fn(|i| r[(i, j)] as f32));
        let t = c.cam_to_world.t;
        let tf = rr::Transform3D::from_translation_mat3x3(
            [t[0] as f32, t[1] as f32, t[2] as f32],
            rerun::datatypes::Mat3x3::from(cols),
        );
        rec.log_static(entity::camera(k.kinect), &tf).map_err(err)?;
        let i = &c.intrinsics;
        let pinhole = rr::Pinhole::from_focal_length_and_resolution(
            [i.fx as f32, i.fy as f32],
            [i.width as f32, i.height as f32],
        )
        .with_principal_point([i.cx as f32, i.cy as f32])
        .with_camera_xyz(rerun::components::ViewCoordinates::RDF)
        .with_image_plane_distance(0.3);
        rec.log_static(entity::image(k.kinect), &pinhole).map_err(err)?;
    }
    let lift_cams: Vec<behave_data::lift::LiftCamera> = if what.clouds {
        calib.iter().map(behave_data::lift::LiftCamera::new).collect()
    } else {
        vec![]
    };
    let lift_opts = behave_data::lift::LiftOptions {
        object_box: template
            .map(|t| behave_data::lift::object_box(seq.object(), &t.mesh))
            .unwrap_or(behave_data::lift::LiftOptions::default().object_box),
        voxel: what.voxel,
        ..Default::default()
    };
    let mut out = RrdWritten { frames: 0, pred_frames: 0, gt_frames: 0, bytes: 0 };
    for (idx, name) in names.iter().enumerate() {
        let frame = seq.frame(name);
        rec.set_time_sequence("frame", idx as i64);
        if let Some(t) = frame.time() {
            rec.set_duration_secs("capture_time", t);
        }
        for k in calib {
            let path = frame.color_path(k.kinect);
            if let Ok(bytes) = std::fs::read(&path) {
                let media = match path.extension().and_then(|e| e.to_str()) {
                    Some("png") => rerun::components::MediaType::png(),
                    _ => rerun::components::MediaType::jpeg(),
                };
                let img = rr::EncodedImage::from_file_contents(bytes).with_media_type(media);
                rec.log(entity::image(k.kinect), &img).map_err(err)?;
            }
            if let Ok(op) = frame.openpose(k.kinect) {
                let (pts, ids): (Vec<[f32; 2]>, Vec<u16>) = op
                    .body
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| p[2] > 0.0)
                    .map(|(j, p)| ([p[0], p[1]], j as u16))
                    .unzip();
                let kp = rr::Points2D::new(pts)
                    .with_keypoint_ids(ids)
                    .with_radii([rerun::components::Radius::new_ui_points(4.0)])
                    .with_colors([[255u8, 220, 0, 255]]);
                rec.log(entity::keypoints(k.kinect), &kp).map_err(err)?;
            }
        }
        if what.clouds {
            match behave_data::lift::lift_frame(&frame, &lift_cams, &lift_opts) {
                Ok(l) => {
                    for (path, cloud) in
                        [(entity::PERSON_CLOUD, &l.person), (entity::OBJECT_CLOUD, &l.object)]
                    {
                        let pts = rr::Points3D::new(cloud.points.iter().copied())
                            .with_colors(cloud.colors.iter().map(|c| [c[0], c[1], c[2], 255]))
                            .with_radii([0.004f32]);
                        rec.log(path, &pts).map_err(err)?;
                    }
                }
                Err(e) => tracing::warn!("{}: clouds not logged: {e}", frame.paths.dir.display()),
            }
        }
        let folder = frame.object_folder();
        let contact_file = format!("{folder}_fit_contact.npz");
        if let Some((root, fit, obj_fit)) = what.pred {
            let dir = root.join(&seq.name).join(name);
            match crate::evaluate::pred_meshes(&dir, seq.object(), fit, obj_fit, body, template) {
                Ok(Some(m)) => {
                    let mut c =
                        FrameContacts::read(&dir.join(&folder).join(obj_fit).join(&contact_file));
                    if c.object.is_empty() {
                        c = crate::view::contacts_of(&m);
                    }
                    log_fit(rec, "pred", &m, &c, BODY_PRED, template)?;
                    out.pred_frames += 1;
                }
                Ok(None) => {}
                Err(e) => tracing::warn!("{}: prediction not logged: {e}", dir.display()),
            }
        }
        if (what.with_gt || what.pred.is_none())
            && let Ok(m) = crate::evaluate::gt_meshes(&frame, body, template)
        {
            let c = FrameContacts::read(
                &frame.paths.dir.join(&folder).join("fit01").join(&contact_file),
            );
            log_fit(rec, "gt", &m, &c, BODY_GT, template)?;
            out.gt_frames += 1;
        }
        out.frames += 1;
    }
    Ok(out)
}

fn mesh3d(mesh: &TriMesh, colour: [u8; 4]) -> rr::Mesh3D {
    rr::Mesh3D::new(mesh.vertices.iter().copied())
        .with_triangle_indices(mesh.faces.iter().copied())
        .with_vertex_normals(mesh.vertex_normals())
        .with_albedo_factor(colour)
}

/// The object with one colour per face (its vertices repeated per face, flat normals).
fn object_mesh3d(mesh: &TriMesh, template: Option<&behave_data::ObjectTemplate>) -> rr::Mesh3D {
    let colours = crate::render::orientation_colours(mesh, template);
    let normals = mesh.face_normals();
    let n = mesh.faces.len();
    let mut pos = Vec::with_capacity(3 * n);
    let mut col = Vec::with_capacity(3 * n);
    let mut nor = Vec::with_capacity(3 * n);
    for (f, face) in mesh.faces.iter().enumerate() {
        let c = colours[f].map(|v| v as u8);
        for &v in face {
            pos.push(mesh.vertices[v as usize]);
            col.push([c[0], c[1], c[2], 255]);
            nor.push(normals[f]);
        }
    }
    let tris = (0..n as u32).map(|f| [3 * f, 3 * f + 1, 3 * f + 2]);
    rr::Mesh3D::new(pos)
        .with_triangle_indices(tris)
        .with_vertex_normals(nor)
        .with_vertex_colors(col)
}

fn log_fit(
    rec: &rerun::RecordingStream,
    source: &str,
    m: &FrameMeshes,
    c: &FrameContacts,
    body_colour: [u8; 4],
    template: Option<&behave_data::ObjectTemplate>,
) -> Result<(), String> {
    rec.log(entity::fit(source, "body"), &mesh3d(&m.body, body_colour)).map_err(err)?;
    rec.log(entity::fit(source, "object"), &object_mesh3d(&m.object, template)).map_err(err)?;
    let colours = std::iter::repeat_n(CONTACT_OBJECT, c.object.len())
        .chain(std::iter::repeat_n(CONTACT_BODY, c.body.len()));
    let pts = rr::Points3D::new(c.object.iter().chain(&c.body).copied())
        .with_colors(colours)
        .with_radii([0.008f32]);
    rec.log(entity::fit(source, "contacts"), &pts).map_err(err)
}

/// What one entity of a recording holds (from [`read_rrd`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EntitySummary {
    /// Archetypes logged on the entity (`rerun.archetypes.Mesh3D`, ...).
    pub archetypes: BTreeSet<String>,
    /// Indices on the `frame` timeline at which the entity was logged.
    pub frames: BTreeSet<i64>,
    /// Whether the entity has static (timeless) data.
    pub has_static: bool,
    /// Rows logged in all, summed over chunks (a row is one log call's data).
    pub rows: usize,
}

/// Decodes `.rrd` bytes into a per-entity summary (entity path → what it holds). Errors when
/// the bytes are not a rerun recording, a chunk does not decode, or the recording is
/// truncated (bytes left that are not a whole message).
pub fn read_rrd(bytes: &[u8]) -> Result<BTreeMap<String, EntitySummary>, String> {
    use re_log_encoding::DecoderApp;
    let mut decoder = DecoderApp::decode_eager(bytes).map_err(err)?;
    let mut out: BTreeMap<String, EntitySummary> = BTreeMap::new();
    for msg in decoder.by_ref() {
        let msg = msg.map_err(err)?;
        let rerun::log::LogMsg::ArrowMsg(_, arrow) = msg else { continue };
        let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).map_err(err)?;
        let path = chunk.entity_path().to_string();
        let path = path.trim_start_matches('/').to_owned();
        let e = out.entry(path).or_default();
        e.rows += chunk.num_rows();
        if chunk.is_static() {
            e.has_static = true;
        }
        for d in chunk.component_descriptors() {
            if let Some(a) = d.archetype {
                e.archetypes.insert(a.to_string());
            }
        }
        if let Some(col) = chunk.timelines().get(&rerun::TimelineName::from_static_str("frame")) {
            e.frames.extend(col.times_raw().iter().copied());
        }
    }
    // rerun's decoder ends quietly at a partial last message: a truncated recording is
    // recognised by the bytes left undecoded.
    let used = decoder.num_bytes_processed();
    if used != bytes.len() as u64 {
        return Err(format!(
            "truncated or trailing data: {used} of {} bytes decode as whole messages",
            bytes.len()
        ));
    }
    Ok(out)
}
