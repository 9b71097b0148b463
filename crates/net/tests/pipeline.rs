//! The network's data and training plumbing on a simulated capture (issue #21, item 5):
//! capture → samples → cache → reload (`net::dataset`), the validation metrics recomputed by
//! hand (`net::metrics`), training `--resume` against an uninterrupted run (the documented
//! difference: Adam's moments restart), and a quality floor of the shipped weights.

use behave_data::Capture;
use behave_geom::spatial::MeshIndex;
use behave_net::metrics::{NEAR_SURFACE, evaluate};
use behave_net::{NetConfig, Predictor, QuerySpec, TrainConfig, TrainingSample};
use std::path::Path;

/// A tiny capture: one sequence (Date03 subject 3, boxmedium, seed 0), 2 frames, 160×120.
fn capture(dir: &Path) -> Capture {
    let cfg = behave_synth::SynthConfig {
        sequences: 1,
        frames: 2,
        width: 160,
        height: 120,
        subjects: vec![3],
        objects: vec!["boxmedium".into()],
        seed: 0,
        ..Default::default()
    };
    behave_synth::generate(&cfg, dir).unwrap();
    Capture::open(dir).unwrap()
}

fn samples(cap: &Capture, cache: &Path, force: bool) -> Vec<TrainingSample> {
    let body = behave_body::open::load(behave_body::Gender::Neutral).unwrap();
    let spec = QuerySpec { num_points: 3000, ..QuerySpec::default() };
    let ticks = std::sync::atomic::AtomicUsize::new(0);
    let (ok, failed) = behave_net::dataset::load_samples(
        cap,
        &body,
        &cap.sequences,
        cache,
        &spec,
        7,
        force,
        &|| {
            ticks.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        },
    )
    .unwrap();
    assert!(failed.is_empty(), "{failed:?}");
    assert_eq!(ticks.into_inner(), 2);
    ok
}

#[test]
fn capture_to_samples_to_cache_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let cap = capture(&dir.path().join("cap"));
    let cache = dir.path().join("cache");
    let built = samples(&cap, &cache, false);
    assert_eq!(built.len(), 2);
    let seq = cap.sequence(&cap.sequences[0]).unwrap();
    for (s, frame) in built.iter().zip(seq.frame_list()) {
        let f = cache.join(&seq.name).join(format!("{}.npz", frame.name));
        assert!(f.is_file(), "{}", f.display());
        // The targets are the frame's own ground truth: distances to its object fit mesh and
        // (the frame's fit02 mesh) its body, brute force here.
        let obj =
            behave_geom::ply::read(&frame.paths.object_fit_ply(&frame.object_folder())).unwrap();
        let body = behave_geom::ply::read(&frame.paths.person_fit_ply()).unwrap();
        let (oi, bi) = (MeshIndex::new(&obj).unwrap(), MeshIndex::new(&body).unwrap());
        for k in (0..s.points.len()).step_by(37) {
            let p = s.points[k];
            assert!((oi.closest(p).distance - s.dist_object[k]).abs() < 1e-4, "point {k}");
            assert!((bi.closest(p).distance - s.dist_human[k]).abs() < 1e-4, "point {k}");
        }
        let near = s.dist_human.iter().filter(|&&d| d < NEAR_SURFACE).count();
        assert!(near > 300, "only {near} query points near the body");
        assert!(s.human_cloud.len() > 100 && s.object_cloud.len() > 20);
    }
    // Reload from the cache: the same samples, bit for bit; forcing a rebuild gives them again
    // (deterministic for the seed).
    assert_eq!(samples(&cap, &cache, false), built);
    assert_eq!(samples(&cap, &cache, true), built);
    // A corrupt (or outdated) cache file is rebuilt, with a warning: the same sample again,
    // and a valid file in its place.
    let bad = cache.join(&seq.name).join(format!("{}.npz", seq.frames[0]));
    std::fs::write(&bad, b"not an npz").unwrap();
    assert_eq!(samples(&cap, &cache, false), built);
    assert!(behave_pyio::npz::read(&bad).is_ok(), "the corrupt cache file was not rewritten");
}

/// The metrics of `evaluate`, recomputed from the predictor's raw answers.
struct ByHand {
    samples: usize,
    dist_human_mae_cm: f64,
    dist_object_mae_cm: f64,
    part_accuracy: f64,
    correspondence_cm: f64,
    /// Mean symmetry-aware orientation error over the samples with a prediction, degrees.
    orientation_deg: Option<f64>,
}

fn by_hand(p: &Predictor, samples: &[TrainingSample]) -> ByHand {
    let np = p.config().num_parts;
    let (mut dh, mut nh, mut dob, mut no, mut acc, mut corr, mut used) =
        (0.0, 0, 0.0, 0, 0, 0.0, 0);
    let mut orient = Vec::new();
    for s in samples {
        let Ok(input) = p.input(&s.human_cloud, &s.object_cloud) else { continue };
        used += 1;
        let pred = p.predict(&input, &s.points);
        for i in 0..s.points.len() {
            if s.dist_human[i] < 0.05 {
                nh += 1;
                dh += f64::from((pred.dist_human[i] - s.dist_human[i]).abs());
                let probs = &pred.part_probs[i * np..(i + 1) * np];
                let best = (0..np).max_by(|&a, &b| probs[a].total_cmp(&probs[b])).unwrap();
                acc += usize::from(best == s.parts[i] as usize);
                let (c, t) = (pred.correspondence[i], s.correspondence[i]);
                corr += f64::from(
                    ((c[0] - t[0]).powi(2) + (c[1] - t[1]).powi(2) + (c[2] - t[2]).powi(2)).sqrt(),
                );
            }
            if s.dist_object[i] < 0.05 {
                no += 1;
                dob += f64::from((pred.dist_object[i] - s.dist_object[i]).abs());
            }
        }
        // Orientation (the box: every axis defined): the smallest angle, over the equivalent
        // targets, between the SO(3) projections of the averaged prediction and the target,
        // from the trace of their relative rotation.
        assert_eq!(s.orientation_rows, [true; 3], "the box has all axes defined");
        assert!(s.orientation_alternatives.len() >= 2, "the box is symmetric");
        let Some(mean) = Predictor::mean_orientation(&pred, 0.02) else { continue };
        let m = |a: &[f32; 9]| {
            behave_geom::rotation::project_to_so3(&behave_geom::nalgebra::Matrix3::from_fn(
                |r, c| f64::from(a[r * 3 + c]),
            ))
        };
        let angle = s
            .orientation_alternatives
            .iter()
            .map(|t| {
                let r = m(&mean).transpose() * m(t);
                ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
            })
            .fold(f64::INFINITY, f64::min);
        orient.push(angle);
    }
    ByHand {
        samples: used,
        dist_human_mae_cm: 100.0 * dh / nh.max(1) as f64,
        dist_object_mae_cm: 100.0 * dob / no.max(1) as f64,
        part_accuracy: acc as f64 / nh.max(1) as f64,
        correspondence_cm: 100.0 * corr / nh.max(1) as f64,
        orientation_deg: (!orient.is_empty())
            .then(|| orient.iter().sum::<f64>() / orient.len() as f64),
    }
}

/// Floors of the shipped weights on the capture above (2 frames of a Date03 subject at 160×120;
/// the samples' points within 5 cm of a surface). Re-measured for the session-8 `lite-s8` weights
/// (`cargo test --release -p behave-net --test pipeline metrics -- --nocapture`): human distance
/// MAE 7.57 cm, object distance MAE 0.93 cm, part accuracy 0.372 (correspondence 41.4 cm,
/// orientation 78.1°, not floored). The session-4 weights had 4.80 cm, 1.33 cm and 0.315 here:
/// on this sparse 160×120 capture, far from the 640×480 frames both were trained on, the new
/// weights' human distances are worse, while on the 60 held-out 640×480 validation frames they
/// are better (1.00 against 1.51 cm, MODEL_CARD.md). Floors: the measured value with a 25–50 %
/// margin. **Re-measure when the shipped weights change.**
const SHIPPED_MAX_DIST_HUMAN_MAE_CM: f64 = 9.5;
/// Object distance MAE floor (cm), as above.
const SHIPPED_MAX_DIST_OBJECT_MAE_CM: f64 = 2.0;
/// Part accuracy floor (fraction), as above.
const SHIPPED_MIN_PART_ACCURACY: f64 = 0.3;

#[test]
fn metrics_by_hand_and_shipped_weights_quality_floor() {
    let dir = tempfile::tempdir().unwrap();
    let cap = capture(&dir.path().join("cap"));
    let mut set = samples(&cap, &dir.path().join("cache"), false);
    let shipped = behave_net::shipped::predictor().unwrap();
    let got = evaluate(&shipped, &set).unwrap();
    println!("shipped weights: {got:?}");
    let want = by_hand(&shipped, &set);
    assert_eq!((got.samples, want.samples), (2, 2));
    for (a, b, what) in [
        (got.dist_human_mae_cm, want.dist_human_mae_cm, "human MAE"),
        (got.dist_object_mae_cm, want.dist_object_mae_cm, "object MAE"),
        (got.part_accuracy, want.part_accuracy, "part accuracy"),
        (got.correspondence_cm, want.correspondence_cm, "correspondence"),
    ] {
        assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{what}: {a} vs {b}");
    }
    match (got.orientation.mean_deg, want.orientation_deg) {
        (Some(a), Some(b)) => assert!((a - b).abs() < 1e-6 * (1.0 + b), "orientation {a} vs {b}"),
        (a, b) => assert_eq!(a, b, "orientation defined in one computation only"),
    }
    assert!(got.dist_human_mae_cm < SHIPPED_MAX_DIST_HUMAN_MAE_CM, "{got:?}");
    assert!(got.dist_object_mae_cm < SHIPPED_MAX_DIST_OBJECT_MAE_CM, "{got:?}");
    assert!(got.part_accuracy > SHIPPED_MIN_PART_ACCURACY, "{got:?}");
    // A sample whose clouds do not fit the grid is left out, not scored.
    let mut far = set[0].clone();
    for p in &mut far.object_cloud {
        p[0] += 50.0;
    }
    set.push(far);
    assert_eq!(evaluate(&shipped, &set).unwrap().samples, 2);
}

/// Resuming from a mid-run checkpoint restores the weights and the epoch counter; Adam's moments
/// restart (docs/network.md). So: the first epoch is identical, the resumed run continues on the
/// same data order and augmentation, and its final weights differ from the uninterrupted run's
/// only through the optimiser restart (a small loss difference, not equal weights). If the
/// optimiser state is ever checkpointed, the weights must become equal: change the assertion.
#[test]
fn resume_continues_from_the_checkpoint_with_fresh_adam_moments() {
    let dir = tempfile::tempdir().unwrap();
    let cap = capture(&dir.path().join("cap"));
    let set = samples(&cap, &dir.path().join("cache"), false);
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    cfg.points_per_sample = 500;
    cfg.epochs = 2;
    let (u, a) = (dir.path().join("uninterrupted"), dir.path().join("resumed"));
    let (_, su) = behave_net::train(&set, &[], &cfg, &u, false, |_, _, _| {}).unwrap();
    let mut one = cfg.clone();
    one.epochs = 1;
    behave_net::train(&set, &[], &one, &a, false, |_, _, _| {}).unwrap();
    let epoch1 = std::fs::read(a.join("model.bpk")).unwrap();
    let mut steps = Vec::new();
    let (_, sa) =
        behave_net::train(&set, &[], &cfg, &a, true, |e, s, _| steps.push((e, s))).unwrap();
    // Only epoch 2 ran, over both samples.
    assert_eq!(steps, [(2, 0), (2, 1)]);
    assert_eq!(sa.epochs_done, 2);
    assert_eq!(sa.log.len(), 2);
    assert_eq!(sa.log[0].train_loss, su.log[0].train_loss, "epoch 1 differs");
    assert_ne!(std::fs::read(a.join("model.bpk")).unwrap(), epoch1, "epoch 2 did not train");
    // The documented difference: fresh Adam moments at the resume.
    assert_ne!(
        std::fs::read(a.join("model.bpk")).unwrap(),
        std::fs::read(u.join("model.bpk")).unwrap(),
        "resumed weights equal the uninterrupted run's: is Adam's state checkpointed now?"
    );
    let (l_u, l_a) = (su.log[1].train_loss, sa.log[1].train_loss);
    assert!((l_u - l_a).abs() < 0.25 * l_u, "epoch-2 loss {l_a} vs uninterrupted {l_u}");
}
