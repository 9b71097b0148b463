//! A small BEHAVE-layout capture written by the tests themselves: the real Date04 extrinsics
//! (reference Appendix B), BEHAVE's k1 intrinsics scaled down, a box "person" and a sphere
//! "yogaball" rendered into every camera (depth in mm, masks from instance ids, flat colours).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use behave_body::{BodyParams, Gender};
use behave_data::layout::{self, CapturePaths, FramePaths};
use behave_data::write::{self, ObjectFitAll, ObjectPose, SmplFitAll};
use behave_data::{OpenPose, SeqInfo, Split};
use behave_geom::spatial::shapes;
use behave_geom::{Camera, Intrinsics, Rigid, TriMesh};

/// Appendix B, PG `assets/behave_cams` = DPT "day 4" (local → world, row-major R, t in metres).
pub const DAY4: [([f64; 9], [f64; 3]); 4] = [
    (
        [
            -0.10153006011608547,
            0.019336641206071023,
            -0.9946445300707627,
            -0.011282787658231578,
            0.9997243968707996,
            0.02058710771274921,
            0.9947684884411452,
            0.013312573311902049,
            -0.10128390689705759,
        ],
        [2.4029417954677847, 0.0006033381196006956, 2.3380179860610997],
    ),
    ([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
    (
        [
            -0.017350607889147076,
            -0.026920036050998547,
            0.9994870024492014,
            0.00019428987272378874,
            0.9996373713560952,
            0.026927458842665578,
            -0.9998494479957091,
            0.0006613979823255235,
            -0.017339085771358613,
        ],
        [-2.3940588412022525, -0.1613792875051818, 2.3802714351100476],
    ),
    (
        [
            -0.9981333653659891,
            -0.015666431144359776,
            0.05902836503211517,
            -0.013929478981873385,
            0.9994611058176012,
            0.029723182419673092,
            -0.05946221118037236,
            0.028845465727886644,
            -0.9978137023254812,
        ],
        [-0.08189590808177183, -0.10562289543456643, 4.5437411730360555],
    ),
];

/// Appendix B, DPT "day 3".
pub const DAY3: [([f64; 9], [f64; 3]); 4] = [
    (
        [
            0.0474064217091424,
            -0.009122383458866162,
            -0.9988340269037521,
            0.03170146783561972,
            0.9994683077189502,
            -0.007623568881195128,
            0.9983724996802564,
            -0.03130309865570115,
            0.04767040902645254,
        ],
        [2.0346436516706716, 0.15098991250346783, 1.9081762437475864],
    ),
    ([1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
    (
        [
            -0.05503728305632398,
            -0.06289408322381485,
            0.9965014961199079,
            -0.05425386983381036,
            0.9967281872221686,
            0.059911922059518126,
            -0.9970092352038844,
            -0.050766673046848176,
            -0.058269458774904456,
        ],
        [-2.433083212764053, -0.11688068364320307, 2.2651873033288368],
    ),
    (
        [
            -0.9975029504614801,
            -0.05057702292283562,
            -0.04929329135802324,
            -0.04867391090404321,
            0.9980501745867711,
            -0.03907300096770227,
            0.051173374111438255,
            -0.03657613647693955,
            -0.9980197753664364,
        ],
        [-0.1568367955944705, 0.09637531452186283, 4.1251535116391835],
    ),
];

/// The text of a real-format `config.json`.
pub fn config_text(r: &[f64; 9], t: &[f64; 3]) -> String {
    let f = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
    format!("{{\"rotation\": [{}], \"translation\": [{}]}}", f(r), f(t))
}

/// Writes the extrinsics of a day under `calibs/<date>/config/<k>/config.json` as text files.
pub fn write_day(root: &Path, date: &str, day: &[([f64; 9], [f64; 3]); 4]) {
    let p = CapturePaths::new(root);
    for (k, (r, t)) in day.iter().enumerate() {
        let path = p.config_json(date, k as u32);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, config_text(r, t)).unwrap();
    }
}

/// The fixture's sequence name (a ball, so its folder is `sports ball`).
pub const SEQ: &str = "Date04_Sub01_yogaball_play";
/// The fixture's frames (two 1 fps keyframes and one 30 fps frame).
pub const FRAMES: [&str; 3] = ["t0003.000", "t0003.033", "t0004.000"];

/// What the fixture contains, for checks.
pub struct Fixture {
    pub root: PathBuf,
    pub person: TriMesh,
    pub object_world: TriMesh,
    pub template_raw: TriMesh,
    pub pose: ObjectPose,
    pub params: BodyParams,
    pub cameras: Vec<Camera>,
}

pub fn day_rigid(day: &[([f64; 9], [f64; 3]); 4], k: usize) -> Rigid {
    let (r, t) = day[k];
    Rigid::new(behave_geom::rotation::from_row_major(&r), t.into())
}

/// The person box (world metres).
pub fn person_mesh() -> TriMesh {
    shapes::cuboid([-0.2, -0.8, 2.1], [0.2, 0.8, 2.4])
}

/// Builds the fixture at `w × h` pixels.
pub fn build(root: &Path, w: u32, h: u32) -> Fixture {
    let paths = CapturePaths::new(root);
    write_day(root, "Date04", &DAY4);
    let k = Intrinsics::behave_k1().scaled(w, h);
    let mut cameras = Vec::new();
    for kk in 0..4u32 {
        write::write_intrinsics(root, kk, &k).unwrap();
        cameras.push(Camera::new(k, day_rigid(&DAY4, kk as usize)));
    }
    // Uncentred template: a sphere around (0.05, -0.02, 0.01).
    let template_raw = shapes::uv_sphere([0.05, -0.02, 0.01], 0.15, 16, 24);
    write::write_template(root, "yogaball", &template_raw).unwrap();
    let pose = ObjectPose { angle: [0.2, 0.5, -0.1], trans: [0.32, 0.25, 1.96] };
    let tmpl = behave_data::ObjectTemplate::from_mesh("yogaball", template_raw.clone()).unwrap();
    let object_world = tmpl.posed(&pose);
    let person = person_mesh();
    let seq_dir = paths.sequence_dir(SEQ);
    let info = SeqInfo::standard("Date04", "yogaball", Gender::Male, vec![0, 1, 2, 3]);
    write::write_info(&seq_dir, &info).unwrap();
    write::write_split(root, &Split { train: vec![SEQ.into()], test: vec![] }).unwrap();
    let mut pose156: Vec<f64> = (0..156).map(|i| ((i as f64) * 0.37).sin() * 0.1).collect();
    pose156[0] = std::f64::consts::PI;
    let params = BodyParams { pose: pose156, betas: vec![0.5, -0.25], trans: [0.01, 0.2, 2.25] };
    for (fi, name) in FRAMES.iter().enumerate() {
        let frame = paths.frame(SEQ, name);
        render_frame(&frame, &cameras, &person, &object_world);
        write::write_person_fit(&frame, &params, Some(&person)).unwrap();
        write::write_object_fit(&frame, "sports ball", &pose, Some(&object_world)).unwrap();
        let mut op = OpenPose::empty();
        op.body[8] = [fi as f32 * 10.0, 20.0, 0.9];
        for kk in 0..4 {
            write::write_openpose(&frame.file(&layout::openpose_file(kk)), &op).unwrap();
        }
    }
    let times: Vec<String> = FRAMES.iter().map(|s| s.to_string()).collect();
    let smpl = SmplFitAll {
        frame_times: times.clone(),
        params: vec![params.clone(); 3],
        gender: Gender::Male,
    };
    write::write_smpl_fit_all(&seq_dir, &smpl).unwrap();
    // The object track misses the middle frame (BEHAVE issue #30).
    let obj = ObjectFitAll {
        frame_times: vec![times[0].clone(), times[2].clone()],
        poses: vec![pose; 2],
    };
    write::write_object_fit_all(&seq_dir, &obj).unwrap();
    Fixture { root: root.to_path_buf(), person, object_world, template_raw, pose, params, cameras }
}

/// Renders the scene into a frame folder: cameras 0 and 1 get JPEG masks (the release's
/// names), cameras 2 and 3 PNG masks (`person_mask.png`, `obj_mask.png`).
pub fn render_frame(frame: &FramePaths, cameras: &[Camera], person: &TriMesh, object: &TriMesh) {
    for (kk, cam) in cameras.iter().enumerate() {
        let k = kk as u32;
        let (w, h) = (cam.intrinsics.width, cam.intrinsics.height);
        let rb = behave_geom::raster::render(&[(person, 1), (object, 2)], cam);
        let depth = write::depth_to_mm(&rb.depth);
        let pm: Vec<bool> = rb.instance.iter().map(|&i| i == 1).collect();
        let om: Vec<bool> = rb.instance.iter().map(|&i| i == 2).collect();
        let rgb: Vec<u8> = rb
            .instance
            .iter()
            .flat_map(|&i| match i {
                1 => [220u8, 30, 30],
                2 => [30, 30, 220],
                _ => [90, 90, 90],
            })
            .collect();
        write::write_depth(&frame.file(&layout::depth_file(k)), w, h, &depth).unwrap();
        write::write_color(&frame.file(&layout::color_file(k)), w, h, &rgb).unwrap();
        if k < 2 {
            write::write_mask(&frame.file(&layout::person_mask_file(k)), w, h, &pm).unwrap();
            write::write_mask(&frame.file(&layout::object_mask_file(k)), w, h, &om).unwrap();
        } else {
            write::write_mask(&frame.file(&format!("k{k}.person_mask.png")), w, h, &pm).unwrap();
            write::write_mask(&frame.file(&format!("k{k}.obj_mask.png")), w, h, &om).unwrap();
        }
    }
}
