//! The simulator's ground truth agrees with itself, read back through `behave_data` and posed
//! through `behave_body` (as a user of the files would): `person_fit.pkl` posed by the open body
//! of the sequence's gender gives `person_fit.ply`, `<cat>_fit.pkl` applied to the template gives
//! `<cat>_fit.ply`, and the rows of `smpl_fit_all.npz` / `object_fit_all.npz` are the per-frame
//! pkls.

use behave_data::Capture;
use behave_data::contacts::params_for_body;
use behave_geom::ply;
use behave_synth::generate::SynthConfig;

fn max_dist(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    assert_eq!(a.len(), b.len(), "vertex counts differ");
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|k| (p[k] as f64 - q[k] as f64).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn pkl_ply_and_sequence_npz_agree() {
    let dir = tempfile::tempdir().unwrap();
    // The default (open) body, two subjects of both genders' draws, three frames, tiny images.
    let cfg = SynthConfig {
        sequences: 2,
        frames: 3,
        width: 160,
        height: 120,
        seed: 5,
        objects: vec!["boxmedium".into()],
        ..SynthConfig::default()
    };
    behave_synth::generate(&cfg, dir.path()).unwrap();
    let cap = Capture::open(dir.path()).unwrap();
    assert_eq!(cap.sequences.len(), 2);
    for name in &cap.sequences {
        let seq = cap.sequence(name).unwrap();
        let body = behave_body::open::load(seq.gender()).unwrap();
        let template = cap.template(seq.object()).unwrap();
        let smpl_all = seq.smpl_fit_all().unwrap().expect("smpl_fit_all.npz");
        let obj_all = seq.object_fit_all().unwrap().expect("object_fit_all.npz");
        assert_eq!(smpl_all.gender, seq.gender());
        let frames = seq.frame_list();
        assert_eq!(frames.len(), 3);
        assert_eq!(smpl_all.frame_times.len(), 3);
        assert_eq!(obj_all.frame_times.len(), 3);
        let mut moved = 0.0f64;
        for (k, frame) in frames.iter().enumerate() {
            // Body: the pkl's 156-D SMPL-H pose posed through the 24-joint open body.
            let params = frame.person_fit().unwrap();
            assert_eq!(params.pose.len(), 156);
            let posed = body.forward(&params_for_body(&body, &params)).unwrap();
            let mesh = body.mesh(&posed);
            let ply_body = ply::read(&frame.paths.person_fit_ply()).unwrap();
            let d = max_dist(&mesh.vertices, &ply_body.vertices);
            // f32 vertices on disk: agreement to well under 0.1 mm.
            assert!(d < 1e-5, "{name}/{}: person pkl vs ply {d} m", frame.name);
            assert_eq!(mesh.faces, ply_body.faces);
            // Object: the template placed by the pkl's (angle, trans).
            let pose = frame.object_fit().unwrap();
            let ply_obj = ply::read(&frame.paths.object_fit_ply(&frame.object_folder())).unwrap();
            let d = max_dist(&template.posed(&pose).vertices, &ply_obj.vertices);
            assert!(d < 1e-5, "{name}/{}: object pkl vs ply {d} m", frame.name);
            // Sequence files: row k is this frame.
            assert_eq!(smpl_all.frame_times[k], frame.name);
            assert_eq!(obj_all.frame_times[k], frame.name);
            let row = &smpl_all.params[k];
            // The npz rows are float32: agreement to float32 rounding of values of order 1.
            assert!(max_diff(&row.pose, &params.pose) < 1e-6, "{name}/{} pose", frame.name);
            let nb = row.betas.len().min(params.betas.len());
            assert!(nb >= 10, "{nb} betas");
            assert!(max_diff(&row.betas[..nb], &params.betas[..nb]) < 1e-6);
            assert!(max_diff(&row.trans, &params.trans) < 1e-6, "{name}/{} trans", frame.name);
            let op = &obj_all.poses[k];
            assert!(
                max_diff(&op.angle, &pose.angle) < 1e-6 && max_diff(&op.trans, &pose.trans) < 1e-6
            );
            if k > 0 {
                moved = moved.max(max_diff(&params.pose, &frames[0].person_fit().unwrap().pose));
            }
        }
        // The frames differ (a constant sequence would make the row check vacuous).
        assert!(moved > 1e-3, "{name}: the body does not move");
    }
}
