//! The capture generator: plans sequences, simulates their motion, renders every camera and
//! writes BEHAVE's layout with the data crate's writers (atomic, resumable, deterministic).

use crate::error::{Result, SynthError};
use crate::landmarks::{LandmarkPoints, Landmarks};
use crate::motion::{MotionFrame, actions_for, behaviour, simulate_at, subject_betas};
use crate::objects::{self, ObjectModel, template_centre};
use crate::render::{
    Drawable, OBJECT, PERSON, PixelRays, ROOM_COLOURS, RoomView, ViewBuffers, body_face_colours,
    object_face_colours, room,
};
use crate::rig::Rig;
use crate::sensor::{SensorOptions, depth_to_sensor, mask_with_errors};
use crate::stages::{Stage, StageClock, StageTimes};
use crate::writer::{Batch, Writer};
use behave_body::{Body, BodyParams, Gender};
use behave_data::imageio::{self, MaskFormat};
use behave_data::layout::{self, CapturePaths, FramePaths};
use behave_data::write as w;
use behave_data::{contacts, info::SeqInfo, info::Split};
use behave_geom::spatial::MeshIndex;
use behave_geom::{RayTable, TriMesh, rotation};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::path::Path;

/// Which body model the subjects use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyChoice {
    /// The committed open default body (`behave_body::open`), by subject gender.
    Open,
    /// The small procedural capsule body ([`crate::capsule`]): fast previews and tests.
    Capsule,
}

/// What to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthConfig {
    /// Number of sequences.
    pub sequences: usize,
    /// Frames written per sequence.
    pub frames: usize,
    /// Written frame rate (1 = BEHAVE's main release, up to 30).
    pub fps: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Master seed.
    pub seed: u64,
    /// Objects to use (empty = all 20), cycled over sequences.
    pub objects: Vec<String>,
    /// Subjects (1..=8) to use (empty = all), cycled over sequences.
    pub subjects: Vec<u32>,
    /// Actions to use (empty = each object's own list).
    pub actions: Vec<String>,
    /// Sensor effects.
    pub sensor: SensorOptions,
    /// Lens distortion on the cameras.
    pub distortion: bool,
    /// Rewrite frames whose files all exist.
    pub force: bool,
    /// Body model.
    pub body: BodyChoice,
    /// Write per-frame contact annotations (`<cat>_fit_contact.npz`).
    pub contacts: bool,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            sequences: 2,
            frames: 5,
            fps: 1.0,
            width: 640,
            height: 480,
            seed: 0,
            objects: Vec::new(),
            subjects: Vec::new(),
            actions: Vec::new(),
            sensor: SensorOptions::realistic(),
            distortion: false,
            force: false,
            body: BodyChoice::Open,
            contacts: true,
        }
    }
}

/// One planned sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct SeqPlan {
    /// `DateXX_SubYY_<obj>_<action>`.
    pub name: String,
    /// Capture date.
    pub date: String,
    /// Subject number (1..=8).
    pub subject: u32,
    /// Object name.
    pub object: String,
    /// Action.
    pub action: String,
}

/// What a run wrote.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Summary {
    /// Sequence names.
    pub sequences: Vec<String>,
    /// Frames written.
    pub frames_written: usize,
    /// Frames skipped because all their files existed.
    pub frames_skipped: usize,
    /// Bytes of the per-frame files written.
    pub bytes: u64,
    /// Time per stage (seconds, summed over threads; see [`StageTimes`]). Writing happens on
    /// background I/O threads ([`crate::writer`]) and is not a stage.
    pub stages: StageTimes,
}

/// Gender of BEHAVE subject `sub`: Sub01–05 male, Sub06–08 female.
pub fn subject_gender(sub: u32) -> Gender {
    if sub >= 6 { Gender::Female } else { Gender::Male }
}

/// Dates cycled over sequences (the test date Date03 first); Date03 uses Sub03–05 as BEHAVE.
const DATE_CYCLE: [&str; 7] =
    ["Date03", "Date04", "Date01", "Date02", "Date05", "Date06", "Date07"];

impl SynthConfig {
    /// Checks the configuration; errors name the bad value.
    pub fn validate(&self) -> Result<()> {
        if self.sequences == 0 {
            return Err(SynthError::Arg("--sequences must be at least 1".into()));
        }
        if self.frames == 0 {
            return Err(SynthError::Arg("--frames must be at least 1".into()));
        }
        if !(self.fps > 0.0 && self.fps <= 30.0) {
            return Err(SynthError::Arg(format!("--fps {} must be in (0, 30]", self.fps)));
        }
        crate::rig::check_resolution(self.width, self.height)?;
        for o in &self.objects {
            objects::check_name(o)?;
        }
        if let Some(s) = self.subjects.iter().find(|s| !(1..=8).contains(*s)) {
            return Err(SynthError::Arg(format!("unknown subject {s}; BEHAVE has Sub01..Sub08")));
        }
        for a in &self.actions {
            behaviour("boxlarge", a)?;
        }
        Ok(())
    }

    /// The sequences this configuration generates, in order.
    pub fn plan(&self) -> Result<Vec<SeqPlan>> {
        self.validate()?;
        let objs: Vec<String> = if self.objects.is_empty() {
            objects::OBJECT_NAMES.iter().map(|s| s.to_string()).collect()
        } else {
            self.objects.clone()
        };
        let subs: Vec<u32> =
            if self.subjects.is_empty() { (1..=8).collect() } else { self.subjects.clone() };
        let mut out = Vec::new();
        for i in 0..self.sequences {
            let object = objs[i % objs.len()].clone();
            let own = actions_for(&object);
            let round = i / objs.len();
            let action = if self.actions.is_empty() {
                own[round % own.len()].to_string()
            } else {
                self.actions[(i + round) % self.actions.len()].clone()
            };
            behaviour(&object, &action)?;
            let subject = subs[i % subs.len()];
            let test_subject = (3..=5).contains(&subject);
            let date = if test_subject && i % 2 == 0 { "Date03" } else { DATE_CYCLE[1 + (i % 6)] };
            let mut name = format!("{date}_Sub{subject:02}_{object}_{action}");
            if out.iter().any(|p: &SeqPlan| p.name == name) {
                name = format!("{name}{}", i / objs.len() + 1);
            }
            out.push(SeqPlan { name, date: date.to_string(), subject, object, action });
        }
        Ok(out)
    }
}

fn data_err(e: impl std::fmt::Display) -> SynthError {
    SynthError::Other(e.to_string())
}

/// Wavefront OBJ text of a mesh (`v` and 1-based `f` lines).
pub fn obj_text(m: &TriMesh) -> String {
    let mut s = String::with_capacity(m.vertices.len() * 32 + m.faces.len() * 24);
    for v in &m.vertices {
        s.push_str(&format!("v {} {} {}\n", v[0], v[1], v[2]));
    }
    for f in &m.faces {
        s.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    s
}

fn load_body(choice: BodyChoice, g: Gender) -> Result<Body> {
    match choice {
        BodyChoice::Capsule => Ok(crate::capsule::capsule_body(g)),
        BodyChoice::Open => {
            behave_body::open::load(g).map_err(|e| SynthError::Other(format!("open body: {e}")))
        }
    }
}

/// Per-frame seed from (seed, sequence, frame, camera): SplitMix64 of the mixed inputs.
pub fn frame_seed(seed: u64, seq: usize, frame: usize, cam: usize) -> u64 {
    let mut z = seed
        ^ (seq as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (frame as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (cam as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Person and occluded-object mask names of camera `k` in the chosen container, and the names
/// in the other container (removed when a frame is rewritten, so a folder never holds both).
fn mask_files(k: u32, jpeg: bool) -> ([String; 2], [String; 2]) {
    let [pm_png, pm_jpg] = layout::person_mask_files(k);
    let om = layout::object_mask_files(k);
    let (om_png, om_jpg) = (om[0].clone(), om[2].clone());
    if jpeg { ([pm_jpg, om_jpg], [pm_png, om_png]) } else { ([pm_png, om_png], [pm_jpg, om_jpg]) }
}

/// Per-frame files (names relative to the frame folder) whose existence marks a finished frame.
fn frame_files(folder: &str, jpeg_masks: bool) -> Vec<String> {
    let mut v: Vec<String> = (0..4u32)
        .flat_map(|k| {
            let [pm, om] = mask_files(k, jpeg_masks).0;
            [
                layout::color_file(k),
                layout::depth_file(k),
                pm,
                om,
                layout::object_full_mask_file(k),
                layout::openpose_file(k),
            ]
        })
        .collect();
    v.push(format!("{}/{}/person_fit.ply", layout::PERSON_DIR, layout::PERSON_FIT_DIR));
    v.push(format!("{folder}/{}/{folder}_fit.ply", layout::OBJECT_FIT_DIR));
    v
}

/// Generates the capture under `out`. Deterministic: the same config gives identical bytes.
pub fn generate(cfg: &SynthConfig, out: &Path) -> Result<Summary> {
    let plan = cfg.plan()?;
    let root = CapturePaths::new(out);
    let k = crate::rig::intrinsics(cfg.width, cfg.height, cfg.distortion);
    let table = RayTable::from_intrinsics(&k);
    for cam in 0..4u32 {
        w::write_intrinsics(out, cam, &k).map_err(data_err)?;
        w::write_ray_table(out, cam, &table).map_err(data_err)?;
    }
    let rays = PixelRays::new(&table);
    let clock = StageClock::default();
    let writer = Writer::new()?;
    let mut names: Vec<&str> = Vec::new();
    for p in &plan {
        if !names.contains(&p.object.as_str()) {
            names.push(&p.object);
        }
    }
    let models: Vec<ObjectModel> = names
        .par_iter()
        .map(|name| {
            let m = objects::build(name)?;
            w::write_template(out, &m.name, &m.simplified.mesh).map_err(data_err)?;
            let obj_path = root.object_dir(&m.name).join(format!("{}.obj", m.name));
            w::write_bytes(&obj_path, obj_text(&m.full.mesh).as_bytes()).map_err(data_err)?;
            Ok(m)
        })
        .collect::<Result<_>>()?;
    let mut dates: Vec<&str> = plan.iter().map(|p| p.date.as_str()).collect();
    dates.sort();
    dates.dedup();
    for (di, d) in dates.iter().enumerate() {
        let rig = Rig::new(d, cfg.width, cfg.height, cfg.distortion)?;
        for (i, c) in rig.cameras.iter().enumerate() {
            w::write_camera_config(out, d, i as u32, &c.cam_to_world).map_err(data_err)?;
        }
        write_background(cfg, out, di, d, &rig, &rays)?;
    }
    let split = Split {
        train: plan.iter().filter(|p| p.date != "Date03").map(|p| p.name.clone()).collect(),
        test: plan.iter().filter(|p| p.date == "Date03").map(|p| p.name.clone()).collect(),
    };
    w::write_split(out, &split).map_err(data_err)?;
    let bar = behave_jobs::progress::bar((plan.len() * cfg.frames) as u64, "synth");
    let mut summary = Summary::default();
    // Sequences run side by side (each with its frames in parallel), so one sequence's serial
    // set-up (body, motion, room renders) overlaps another's frames.
    let done: Vec<Result<Summary>> = plan
        .par_iter()
        .enumerate()
        .map(|(si, p)| {
            let model = models
                .iter()
                .find(|m| m.name == p.object)
                .ok_or_else(|| SynthError::Other("object model missing".into()))?;
            sequence(cfg, out, si, p, model, &rays, &clock, &writer, &bar)
        })
        .collect();
    for (p, s) in plan.iter().zip(done) {
        let s = s?;
        summary.frames_written += s.frames_written;
        summary.frames_skipped += s.frames_skipped;
        summary.sequences.push(p.name.clone());
    }
    summary.bytes = writer.finish()?;
    bar.finish_and_clear();
    summary.stages = clock.times();
    Ok(summary)
}

/// Writes the empty room of `date` as each camera sees it, with the same sensor effects as the
/// frames: `calibs/<date>/background/k{k}.color.jpg` and `k{k}.depth.png`, the folder that
/// `info.json`'s `empty` names. BEHAVE's own background content is not documented; this layout
/// reuses the frame file names so the frame readers load it, and a mean over it (here one
/// frame) serves BEHAVE's optional background removal (`|depth − bkg| < tol`).
fn write_background(
    cfg: &SynthConfig,
    out: &Path,
    di: usize,
    date: &str,
    rig: &Rig,
    rays: &PixelRays,
) -> Result<()> {
    let dir = CapturePaths::new(out).background_dir(date);
    let (room_mesh, room_parts) = room(&rig.stage);
    let colours: Vec<[u8; 3]> =
        room_parts.iter().map(|&p| ROOM_COLOURS[p.min(1) as usize]).collect();
    let room = Drawable::new(&room_mesh, &colours);
    rig.cameras.par_iter().enumerate().try_for_each(|(k, cam)| {
        let view = RoomView::new(&room, cam, rays);
        let mut rng = ChaCha8Rng::seed_from_u64(frame_seed(cfg.seed, usize::MAX - di, 0, k));
        let (wd, ht) = (cfg.width, cfg.height);
        let depth =
            depth_to_sensor(view.depth(), view.cos_view(), wd as usize, &cfg.sensor, &mut rng);
        let k = k as u32;
        let colour = crate::jpeg::encode_rgb(wd, ht, view.rgb(), crate::jpeg::QUALITY)
            .map_err(SynthError::Other)?;
        w::write_bytes(&dir.join(layout::color_file(k)), &colour).map_err(data_err)?;
        let png = imageio::encode_depth_png(wd, ht, &depth).map_err(data_err)?;
        w::write_bytes(&dir.join(layout::depth_file(k)), &png).map_err(data_err)
    })
}

#[allow(clippy::too_many_arguments)]
fn sequence(
    cfg: &SynthConfig,
    out: &Path,
    si: usize,
    p: &SeqPlan,
    model: &ObjectModel,
    rays: &PixelRays,
    clock: &StageClock,
    writer: &Writer,
    bar: &indicatif::ProgressBar,
) -> Result<Summary> {
    let root = CapturePaths::new(out);
    let gender = subject_gender(p.subject);
    let body = load_body(cfg.body, gender)?;
    let betas: Vec<f64> = subject_betas(p.subject).into_iter().take(body.num_betas).collect();
    let rig = Rig::new(&p.date, cfg.width, cfg.height, cfg.distortion)?;
    // The motion is evaluated only at the written instants (the frame names' times).
    let times: Vec<f64> = (0..cfg.frames).map(|fi| fi as f64 / cfg.fps).collect();
    let duration = (cfg.frames - 1) as f64 / cfg.fps;
    let t = clock.start();
    let motion = simulate_at(
        &body,
        &betas,
        model,
        &p.action,
        &rig,
        duration,
        &times,
        frame_seed(cfg.seed, si, usize::MAX, 0),
    )?;
    clock.stop(Stage::Motion, t);
    let seq_dir = root.sequence_dir(&p.name);
    let t = clock.start();
    w::write_info(&seq_dir, &SeqInfo::standard(&p.date, &p.object, gender, vec![0, 1, 2, 3]))
        .map_err(data_err)?;
    let centre = template_centre(model);
    let folder = layout::object_folder(&p.object);
    let to_pose = |m: &MotionFrame| {
        let angle = rotation::log(&m.object.r);
        let c = nalgebra::Vector3::from(centre);
        let t = m.object.r * c + m.object.t;
        behave_data::write::ObjectPose {
            angle: [angle.x, angle.y, angle.z],
            trans: [t.x, t.y, t.z],
        }
    };
    let smplh = |m: &MotionFrame| BodyParams {
        pose: behave_body::smplh::smpl_to_smplh_pose(&m.params.pose),
        betas: m.params.betas.clone(),
        trans: m.params.trans,
    };
    // The "30 fps" parameter files hold the written frames (at --fps 30, BEHAVE's packing).
    let times: Vec<String> = times.iter().map(|t| layout::frame_name(3.0 + t)).collect();
    w::write_smpl_fit_all(
        &seq_dir,
        &behave_data::write::SmplFitAll {
            frame_times: times.clone(),
            params: motion.iter().map(smplh).collect(),
            gender,
        },
    )
    .map_err(data_err)?;
    w::write_object_fit_all(
        &seq_dir,
        &behave_data::write::ObjectFitAll {
            frame_times: times,
            poses: motion.iter().map(to_pose).collect(),
        },
    )
    .map_err(data_err)?;
    clock.stop(Stage::Write, t);
    let (room_mesh, room_parts) = room(&rig.stage);
    let room_colours: Vec<[u8; 3]> =
        room_parts.iter().map(|&p| ROOM_COLOURS[p.min(1) as usize]).collect();
    let scene = SeqScene {
        body: &body,
        model,
        folder: &folder,
        rig: &rig,
        rays,
        rooms: {
            let room = Drawable::new(&room_mesh, &room_colours);
            rig.cameras.iter().map(|c| RoomView::new(&room, c, rays)).collect()
        },
        body_colours: body_face_colours(&body.faces, body.part_labels.as_deref()),
        landmarks: Landmarks::new(&body, &betas),
        obj_colours: object_face_colours(model),
        body_indices: std::sync::Mutex::new(Vec::new()),
        body_base: body_mesh_at(&body, &motion[0])?,
    };
    let files = frame_files(&folder, cfg.sensor.jpeg_masks);
    let results: Vec<Result<bool>> = (0..cfg.frames)
        .into_par_iter()
        .map(|fi| {
            let name = layout::frame_name(3.0 + fi as f64 / cfg.fps);
            let fp = root.frame(&p.name, &name);
            let done = !cfg.force && files.iter().all(|f| fp.file(f).exists());
            // After a write error, stop producing frames ([`Writer::finish`] reports it).
            let r = if done || writer.failed() {
                Ok(false)
            } else {
                let m = &motion[fi];
                let batch = writer.batch();
                frame(cfg, &fp, si, fi, &scene, m, to_pose(m), smplh(m), clock, batch)
                    .map(|()| true)
            };
            bar.inc(1);
            r
        })
        .collect();
    let mut s = Summary::default();
    for r in results {
        if r? {
            s.frames_written += 1;
        } else {
            s.frames_skipped += 1;
        }
    }
    Ok(s)
}

/// The posed body mesh of a motion frame.
fn body_mesh_at(body: &Body, m: &MotionFrame) -> Result<TriMesh> {
    Ok(body.mesh(&body.forward(&m.params).map_err(data_err)?))
}

/// What every frame of a sequence shares.
struct SeqScene<'a> {
    body: &'a Body,
    model: &'a ObjectModel,
    folder: &'a str,
    rig: &'a Rig,
    rays: &'a PixelRays,
    /// The room as each camera sees it.
    rooms: Vec<RoomView>,
    body_colours: Vec<[u8; 3]>,
    obj_colours: Vec<[u8; 3]>,
    landmarks: Landmarks,
    /// Closest-point indices of the posed body, refitted frame to frame (one per thread in
    /// flight; building one costs more than the whole contact query).
    body_indices: std::sync::Mutex<Vec<MeshIndex>>,
    /// The body mesh the indices are built from (the sequence's first written frame).
    body_base: TriMesh,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SynthError + '_ {
    move |e| SynthError::io(path, e)
}

/// Total size of the files under `dir` (recursively), bytes.
fn folder_bytes(dir: &Path) -> u64 {
    let Ok(rd) = std::fs::read_dir(dir) else { return 0 };
    rd.flatten()
        .map(|e| match e.file_type() {
            Ok(t) if t.is_dir() => folder_bytes(&e.path()),
            _ => e.metadata().map(|m| m.len()).unwrap_or(0),
        })
        .sum()
}

/// Computes one frame and queues its files on `batch`; the person fit (the completion marker)
/// is the batch's final job.
#[allow(clippy::too_many_arguments)]
fn frame(
    cfg: &SynthConfig,
    fp: &FramePaths,
    si: usize,
    fi: usize,
    sc: &SeqScene,
    m: &MotionFrame,
    obj_pose: behave_data::write::ObjectPose,
    smplh: BodyParams,
    clock: &StageClock,
    batch: Batch,
) -> Result<()> {
    let t = clock.start();
    let body = sc.body;
    let posed = body.forward(&m.params).map_err(data_err)?;
    let body_mesh = body.mesh(&posed);
    let obj_mesh = sc.model.simplified.mesh.transformed(&m.object);
    let draw =
        [Drawable::new(&body_mesh, &sc.body_colours), Drawable::new(&obj_mesh, &sc.obj_colours)];
    let kp3 = behave_body::keypoints::keypoints(body, &posed);
    let lm = sc.landmarks.points(&posed);
    clock.stop(Stage::Pose, t);
    // The four views and the contact annotation are independent: run them side by side.
    let (views, contacts) = rayon::join(
        || -> Result<()> {
            sc.rig.cameras.par_iter().enumerate().try_for_each(|(k, cam)| {
                view(
                    cfg,
                    fp,
                    si,
                    fi,
                    k as u32,
                    cam,
                    (&sc.rooms[k], sc.rays),
                    &draw,
                    (&kp3, &lm),
                    clock,
                    &batch,
                )
            })
        },
        || -> Result<()> {
            if !cfg.contacts {
                return Ok(());
            }
            let t = clock.start();
            let cb = contacts::ContactBody {
                mesh: &body_mesh,
                part_labels: body.part_labels.as_deref(),
                canonical: Some(&body.v_template),
            };
            let opts = contacts::ContactOptions {
                samples: 2000,
                seed: frame_seed(cfg.seed, si, fi, 99),
                ..Default::default()
            };
            let pooled = sc.body_indices.lock().ok().and_then(|mut p| p.pop());
            // Every index is built from the same base mesh, so all have one tree structure and
            // a refitted index answers (ties included) whichever thread used it before.
            let index = match pooled {
                Some(ix) => Ok(ix),
                None => MeshIndex::new(&sc.body_base),
            }
            .and_then(|mut ix| ix.refit(&body_mesh.vertices).map(|()| ix))
            .map_err(data_err)?;
            let c = contacts::annotate_with_index(&obj_mesh, &cb, &index, &opts);
            if let Ok(mut p) = sc.body_indices.lock() {
                p.push(index);
            }
            let c = c.map_err(data_err)?;
            let bytes = contacts::to_npz_bytes(&c).map_err(data_err)?;
            let path = fp.object_contact_npz(sc.folder);
            batch.add(move || w::write_bytes(&path, &bytes).map(|()| 0).map_err(data_err));
            clock.stop(Stage::Contacts, t);
            Ok(())
        },
    );
    views?;
    contacts?;
    let (fp1, folder) = (fp.clone(), sc.folder.to_string());
    batch.add(move || {
        w::write_object_fit(&fp1, &folder, &obj_pose, Some(&obj_mesh)).map(|()| 0).map_err(data_err)
    });
    // The person fit is written last: its mesh marks the frame as complete.
    let fp2 = fp.clone();
    batch.close(move || {
        w::write_person_fit(&fp2, &smplh, Some(&body_mesh)).map_err(data_err)?;
        Ok(folder_bytes(&fp2.dir))
    });
    Ok(())
}

/// Renders, degrades, encodes and writes the files of camera `k`.
#[allow(clippy::too_many_arguments)]
fn view(
    cfg: &SynthConfig,
    fp: &FramePaths,
    si: usize,
    fi: usize,
    k: u32,
    cam: &behave_geom::Camera,
    (room, rays): (&RoomView, &PixelRays),
    draw: &[Drawable; 2],
    (kp3, lm): (&[Option<[f64; 3]>], &LandmarkPoints),
    clock: &StageClock,
    batch: &Batch,
) -> Result<()> {
    let (wd, ht) = (cfg.width, cfg.height);
    let mut rng = ChaCha8Rng::seed_from_u64(frame_seed(cfg.seed, si, fi, k as usize));
    let t = clock.start();
    let mut v = ViewBuffers::take();
    v.render(room, &draw[0], &draw[1], cam, rays);
    clock.stop(Stage::Render, t);
    let t = clock.start();
    let depth = depth_to_sensor(&v.scene.depth, &v.cos_view, wd as usize, &cfg.sensor, &mut rng);
    let pm = mask_with_errors(&v.scene.mask(PERSON), wd as usize, &cfg.sensor, &mut rng);
    let om = mask_with_errors(&v.scene.mask(OBJECT), wd as usize, &cfg.sensor, &mut rng);
    let full = v.object_only.mask(OBJECT);
    clock.stop(Stage::Sensor, t);
    let t = clock.start();
    let kp = crate::keypoints::detect(kp3, lm, cam, &v.scene, &cfg.sensor, &mut rng);
    clock.stop(Stage::Keypoints, t);
    let t = clock.start();
    let jpeg = cfg.sensor.jpeg_masks;
    let ([pm_name, om_name], stale) = mask_files(k, jpeg);
    let encode_mask = |m: &[bool]| -> Result<Vec<u8>> {
        if jpeg {
            let gray: Vec<u8> = m.iter().map(|&b| if b { 255 } else { 0 }).collect();
            crate::jpeg::encode_gray(wd, ht, &gray, crate::jpeg::QUALITY).map_err(SynthError::Other)
        } else {
            imageio::encode_mask(wd, ht, m, MaskFormat::Png).map_err(data_err)
        }
    };
    let files: [(String, Vec<u8>); 6] = [
        (
            layout::color_file(k),
            crate::jpeg::encode_rgb(wd, ht, &v.rgb, crate::jpeg::QUALITY)
                .map_err(SynthError::Other)?,
        ),
        (layout::depth_file(k), imageio::encode_depth_png(wd, ht, &depth).map_err(data_err)?),
        (pm_name, encode_mask(&pm)?),
        (om_name, encode_mask(&om)?),
        (
            layout::object_full_mask_file(k),
            imageio::encode_mask(wd, ht, &full, MaskFormat::Png).map_err(data_err)?,
        ),
        (layout::openpose_file(k), kp.to_json().map_err(data_err)?.into_bytes()),
    ];
    v.give_back();
    clock.stop(Stage::Encode, t);
    for name in stale {
        let path = fp.file(&name);
        if path.exists() {
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
    }
    for (name, bytes) in files {
        let path = fp.file(&name);
        batch.add(move || w::write_bytes(&path, &bytes).map(|()| 0).map_err(data_err));
    }
    Ok(())
}
