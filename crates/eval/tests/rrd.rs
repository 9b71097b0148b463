//! A sequence written as a rerun recording and read back with rerun's own decoder (feature
//! `rerun`: `cargo test --release -p behave-eval --features rerun --test rrd`).

#![cfg(feature = "rerun")]

mod fixture;

use behave_data::Capture;
use behave_eval::rrd::{self, RrdExport, entity};
use fixture::*;

#[test]
fn recording_holds_cameras_images_meshes_and_contacts_per_frame() {
    let fx = Fixture::new();
    for (i, name) in FRAMES.iter().enumerate() {
        // Predictions for frames 0..3 only; a contact file for frame 0 only (the others get
        // their contacts from the meshes).
        if i < 3 {
            write_prediction(&fx.sequences(), name, "fit02", &fx.gt_body[i], &fx.gt_object[i]);
        }
    }
    let pred = fx.sequences();
    let contact = pred.join(SEQ).join(FRAMES[0]).join(OBJ).join("fit02");
    write_contact_file(
        &contact.join(format!("{OBJ}_fit_contact.npz")),
        &fx.gt_object[0].vertices[..3],
    );
    let cap = Capture::open(&fx.root).unwrap();
    let seq = cap.sequence(SEQ).unwrap();
    let template = cap.template(OBJ).unwrap();
    let out = fx._dir.path().join("out").join("seq.rrd");
    let export = RrdExport { pred: Some((&pred, "fit02", "fit02")), ..RrdExport::default() };
    let w = rrd::write_sequence_rrd(&seq, &fx.body, Some(&template), &export, &out).unwrap();
    assert_eq!((w.frames, w.pred_frames, w.gt_frames), (4, 3, 4));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(bytes.len() as u64, w.bytes);
    // No temporary file is left next to the output.
    assert_eq!(std::fs::read_dir(out.parent().unwrap()).unwrap().count(), 1);

    let summary = rrd::read_rrd(&bytes).unwrap();
    let get = |path: &str| {
        summary.get(path).unwrap_or_else(|| panic!("{path} missing; have {:?}", summary.keys()))
    };
    let has = |path: &str, archetype: &str| {
        assert!(
            get(path).archetypes.contains(&format!("rerun.archetypes.{archetype}")),
            "{path}: {:?}",
            get(path).archetypes
        );
    };
    let all: std::collections::BTreeSet<i64> = (0..4).collect();
    // The y-up world and the camera are static.
    has(entity::ROOT, "ViewCoordinates");
    has(entity::WORLD, "Transform3D");
    has(&entity::camera(1), "Transform3D");
    has(&entity::image(1), "Pinhole");
    for p in [entity::ROOT, entity::WORLD] {
        assert!(get(p).has_static && get(p).frames.is_empty(), "{p}");
    }
    // The image of every frame, on the frame timeline.
    has(&entity::image(1), "EncodedImage");
    assert_eq!(get(&entity::image(1)).frames, all);
    // Ground truth in every frame, the prediction where there is one.
    for what in ["body", "object"] {
        has(&entity::fit("gt", what), "Mesh3D");
        has(&entity::fit("pred", what), "Mesh3D");
        assert_eq!(get(&entity::fit("gt", what)).frames, all);
        assert_eq!(get(&entity::fit("pred", what)).frames, (0..3).collect());
    }
    has(&entity::fit("pred", "contacts"), "Points3D");
    assert_eq!(get(&entity::fit("pred", "contacts")).frames, (0..3).collect());
    // The fixture has no depth images or keypoints: no clouds, no keypoints, and no error.
    assert!(!summary.contains_key(entity::PERSON_CLOUD));
    assert!(!summary.contains_key(&entity::keypoints(1)));
    // Nothing outside world/.
    assert!(
        summary.keys().all(|k| k.starts_with("world") || k.starts_with("__")),
        "{:?}",
        summary.keys()
    );

    // Ground truth only, two frames, y-down.
    let names: Vec<String> = FRAMES[1..3].iter().map(|s| s.to_string()).collect();
    let export = RrdExport { y_up: false, frames: Some(&names), ..RrdExport::default() };
    let w = rrd::write_sequence_rrd(&seq, &fx.body, Some(&template), &export, &out).unwrap();
    assert_eq!((w.frames, w.pred_frames, w.gt_frames), (2, 0, 2));
    let summary = rrd::read_rrd(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(summary[&entity::fit("gt", "body")].frames, (0..2).collect());
    assert!(!summary.contains_key(&entity::fit("pred", "body")));

    // Not a recording: an error, not a panic.
    assert!(rrd::read_rrd(b"not an rrd file").is_err());
    assert!(rrd::read_rrd(&bytes[..bytes.len() / 2]).is_err());
}
