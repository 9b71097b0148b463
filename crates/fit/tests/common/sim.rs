//! One simulated sequence prepared for frame-by-frame fitting, shared by the accuracy test and
//! the `behave` bench (the bench includes this file by path): the capture, the open body of
//! its subject's gender, the object shape, each frame's fitting input (lifted clouds, cameras,
//! keypoints) and its ground-truth meshes.

use behave_body::Body;
use behave_data::ObjectTemplate;
use behave_data::lift::LiftCamera;
use behave_eval::metrics::FrameMeshes;
use behave_fit::frame::FrameInput;
use behave_fit::geometry::ObjectShape;
use behave_fit::terms::keypoints2d::View;
use nalgebra::Vector3;

/// A frame's ground truth: the posed body and object meshes and the object's rotation.
pub struct Gt {
    pub meshes: FrameMeshes,
    pub rotation: nalgebra::Matrix3<f64>,
}

/// A simulated sequence ready to fit (the capture lives in `_dir` as long as this does).
/// The test and the bench each read only some fields.
#[allow(dead_code)]
pub struct SimSequence {
    pub name: String,
    pub body: Body,
    pub template: ObjectTemplate,
    pub shape: std::sync::Arc<ObjectShape>,
    pub inputs: Vec<FrameInput>,
    pub gts: Vec<Gt>,
    _dir: tempfile::TempDir,
}

/// Simulates `synth` (its first sequence is used) and loads every frame's input and truth.
pub fn simulate(synth: &behave_synth::SynthConfig) -> SimSequence {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = dir.path().join("capture");
    let sim = behave_synth::generate(synth, &data).expect("simulate");
    let capture = behave_data::Capture::open(&data).expect("capture");
    let seq = capture.sequence(&sim.sequences[0]).expect("sequence");
    let body = behave_body::open::load(seq.gender()).expect("body");
    let template = capture.template(seq.object()).expect("template");
    let shape = ObjectShape::from_template(&template).expect("shape");
    let object_box = behave_data::lift::object_box(seq.object(), &template.mesh);
    let calib = seq.calibration().expect("calibration");
    let views: Vec<View> =
        calib.iter().map(|c| View { camera: c.camera.clone(), keypoints: Vec::new() }).collect();
    let cams: Vec<LiftCamera> = calib.iter().map(LiftCamera::new).collect();
    let frames: Vec<_> = seq.frames.iter().map(|n| seq.frame(n)).collect();
    let inputs = frames
        .iter()
        .map(|f| behave_fit::track::load_input(f, &views, &cams, object_box).0)
        .collect();
    let gts = frames
        .iter()
        .map(|f| {
            let p = behave_data::contacts::params_for_body(&body, &f.person_fit().expect("fit02"));
            let posed = body.forward(&p).expect("forward");
            let pose = f.object_fit().expect("fit01");
            Gt {
                meshes: FrameMeshes { body: body.mesh(&posed), object: template.posed(&pose) },
                rotation: behave_geom::rotation::exp(&Vector3::from(pose.angle)),
            }
        })
        .collect();
    SimSequence { name: seq.name.clone(), body, template, shape, inputs, gts, _dir: dir }
}
