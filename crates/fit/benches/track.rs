//! Fit-to-input accuracy and speed on a simulated test set (the paper's "fit to input" baseline).
//!
//! Test set (fixed seeds, chosen before looking at any result): the test date Date03 rig (real
//! BEHAVE extrinsics) at 640×480, test subjects Sub03–05, five objects (boxmedium, chairwood,
//! yogaball, suitcase, toolbox) with each object's default action, 5 frames 0.2 s apart per
//! sequence (25 frames). Motions come from `behave_synth::motion::simulate`; the inputs are
//! made here: each camera renders the ground-truth body + object (`behave_geom::raster`), every
//! 2nd pixel is back-projected with Kinect-like depth noise σ = 1.5 mm + 1.5 mm·z² (seeded), and
//! OpenPose-like keypoints are the projected ground-truth keypoints + N(0, 2 px), confidence 0.8.
//! Frames within a sequence are tracked with warm starts like `behave track`.
//!
//! Reports per-frame means of SMPL / object v2v (unaligned and BEHAVE-aligned: one similarity on
//! the combined body + object vertices), aligned Chamfer (10k samples, CHORE's sum of both
//! directions), and the median wall time per frame (`behave_geom::timing::median_secs`).
//!
//! Run: `cargo bench -p behave-fit --bench track` (set RAYON_NUM_THREADS=2 for the 2-core figure).

use std::sync::Arc;

use behave_body::{Body, BodyParams};
use behave_eval::metrics::{FrameMeshes, align, frame_errors};
use behave_fit::FitConfig;
use behave_fit::frame::{Fitter, FrameFit, FrameInput};
use behave_fit::geometry::ObjectShape;
use behave_fit::model::{BodyModel, Eval};
use behave_fit::prior::PosePrior;
use behave_fit::terms::keypoints2d::View;
use behave_fit::terms::points::keypoint_position;
use behave_geom::{Camera, TriMesh};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const OBJECTS: [&str; 5] = ["boxmedium", "chairwood", "yogaball", "suitcase", "toolbox"];

struct Sample {
    input: FrameInput,
    gt: FrameMeshes,
}

fn observe(
    body: &Body,
    params: &BodyParams,
    obj: &TriMesh,
    cams: &[Camera],
    rng: &mut ChaCha8Rng,
) -> FrameInput {
    let posed = body.forward(params).expect("forward");
    let bmesh = body.mesh(&posed);
    let mut input = FrameInput::default();
    let unit = Normal::new(0.0, 1.0).expect("normal");
    for cam in cams {
        let rb = behave_geom::raster::render(&[(&bmesh, 0), (obj, 1)], cam);
        for v in (0..rb.height).step_by(2) {
            for u in (0..rb.width).step_by(2) {
                let i = (v * rb.width + u) as usize;
                let z = rb.depth[i] as f64;
                if !z.is_finite() {
                    continue;
                }
                let zn = z + (0.0015 + 0.0015 * z * z) * unit.sample(rng);
                let pc = cam.intrinsics.unproject([u as f64, v as f64], zn);
                let pw = cam.cam_to_world_point(&pc);
                let p = [pw.x, pw.y, pw.z];
                if rb.instance[i] == 0 { input.person.push(p) } else { input.object.push(p) }
            }
        }
        let flat = flat_params(body, params);
        let st = behave_fit::State {
            body: flat,
            obj_rot: nalgebra::Matrix3::identity(),
            obj_trans: Vector3::zeros(),
        };
        let e = Eval::new(body, &st, true, None).expect("eval");
        let keypoints = BodyModel::keypoints(body)
            .iter()
            .map(|d| {
                match keypoint_position(&e, d).and_then(|x| cam.project_world(&Vector3::from(x))) {
                    Some(uv) => {
                        [uv[0] + 2.0 * unit.sample(rng), uv[1] + 2.0 * unit.sample(rng), 0.8]
                    }
                    None => [0.0, 0.0, 0.0],
                }
            })
            .collect();
        input.views.push(View { camera: cam.clone(), keypoints });
    }
    input
}

fn flat_params(body: &Body, p: &BodyParams) -> Vec<f64> {
    behave_fit::model::from_params(body, p)
}

fn main() {
    let body = behave_body::resolve("open-male").expect("open body");
    let rig = behave_synth::rig::Rig::new("Date03", 640, 480, false).expect("rig");
    let prior = PosePrior::for_joints(body.num_joints());
    println!("pose prior: {}", prior.source);
    let cfg = FitConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2022);
    let mut sequences: Vec<(Arc<ObjectShape>, Vec<Sample>)> = Vec::new();
    for (i, obj) in OBJECTS.iter().enumerate() {
        let model = behave_synth::objects::build(obj).expect("object");
        let shape = ObjectShape::from_mesh(obj, &model.simplified.mesh).expect("shape");
        let betas = behave_synth::motion::subject_betas(3 + (i % 3) as u32);
        let action = behave_synth::motion::actions_for(obj)[0];
        let frames = behave_synth::motion::simulate(
            &body,
            &betas,
            &model,
            action,
            &rig,
            25,
            7000 + i as u64,
        )
        .expect("motion");
        let c = shape.centre;
        let samples = frames
            .iter()
            .step_by(6)
            .map(|f| {
                // The simulator's object pose maps the (uncentred) template to world.
                let r = f.object.r;
                let t = f.object.apply(&Vector3::from(c));
                let obj_mesh = shape.mesh(&r, &t);
                let input = observe(&body, &f.params, &obj_mesh, &rig.cameras, &mut rng);
                let posed = body.forward(&f.params).expect("forward");
                Sample { input, gt: FrameMeshes { body: body.mesh(&posed), object: obj_mesh } }
            })
            .collect();
        let _ = rng.random::<u32>();
        sequences.push((shape, samples));
    }
    let mut errs = Vec::new();
    let mut times = Vec::new();
    for (shape, samples) in &sequences {
        let fitter = Fitter {
            model: &body,
            object: Some(shape.clone()),
            prior: prior.clone(),
            cfg: cfg.clone(),
            diffused: None,
        };
        let mut prev: Option<FrameFit> = None;
        for s in samples {
            let mut fit = None;
            let secs = behave_geom::timing::median_secs(1, || {
                fit = Some(fitter.fit(&s.input, prev.as_ref()).expect("fit"));
            });
            let fit = fit.expect("fit ran");
            times.push(secs);
            let params = behave_fit::model::to_params(&body, &fit.body).expect("params");
            let posed = body.forward(&params).expect("forward");
            let st = fit.state();
            let pred = FrameMeshes {
                body: body.mesh(&posed),
                object: shape.mesh(&st.obj_rot, &st.obj_trans),
            };
            let (sim, only) = align(&[(&pred, &s.gt)]).expect("align");
            errs.push(frame_errors(&pred, &s.gt, &sim, only, 10_000, 1).expect("errors"));
            prev = Some(fit);
        }
    }
    let n = errs.len() as f64;
    let mean =
        |f: &dyn Fn(&behave_eval::metrics::FrameErrors) -> f64| errs.iter().map(f).sum::<f64>() / n;
    times.sort_by(f64::total_cmp);
    println!(
        "fit-input on {} simulated frames ({} objects, Date03 rig, 4 views, 640x480):",
        errs.len(),
        OBJECTS.len()
    );
    println!(
        "  SMPL v2v  aligned {:6.2} cm   unaligned {:6.2} cm",
        mean(&|e| e.smpl_v2v_aligned),
        mean(&|e| e.smpl_v2v_unaligned)
    );
    println!(
        "  obj  v2v  aligned {:6.2} cm   unaligned {:6.2} cm",
        mean(&|e| e.obj_v2v_aligned),
        mean(&|e| e.obj_v2v_unaligned)
    );
    println!(
        "  Chamfer   SMPL {:6.2} cm   object {:6.2} cm (aligned)",
        mean(&|e| e.smpl_chamfer_aligned),
        mean(&|e| e.obj_chamfer_aligned)
    );
    println!(
        "  time per frame: median {:.3} s, max {:.3} s ({} threads)",
        times[times.len() / 2],
        times[times.len() - 1],
        rayon::current_num_threads()
    );
}
