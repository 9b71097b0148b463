//! `behave view --out S.rrd` (issue #20 item 3): without the `rerun` feature a clear error; with
//! it (`cargo test --release -p behave-cli --features rerun --test view`) a recording of a
//! simulated, tracked sequence that rerun's decoder reads back with every expected entity.

mod common;

use common::*;

#[cfg(not(feature = "rerun"))]
#[test]
fn rrd_without_the_feature_says_how_to_build_it() {
    let dir = scratch("view_no_rerun");
    // The check comes before the dataset is read.
    let r = fails(&dir, &["view", "nowhere", "--seq", "s", "--out", "s.rrd"]);
    assert!(r.stderr.contains("--features rerun"), "{}", r.stderr);
    let r = fails(&dir, &["view", "nowhere", "--seq", "s", "--out", "s.obj"]);
    assert!(r.stderr.contains(".glb or .rrd"), "{}", r.stderr);
}

#[cfg(feature = "rerun")]
#[test]
fn rrd_of_a_tracked_sequence_has_cameras_clouds_keypoints_meshes_and_contacts() {
    use behave_eval::rrd::{entity, read_rrd};
    let cap = capture();
    let pred = tracked();
    let dir = scratch("view_rrd");
    let out = dir.join("a.rrd");
    let r = ok(
        &dir,
        &[
            "view",
            s(&cap),
            "--seq",
            SEQ_A,
            "--pred",
            s(&pred),
            "--fit",
            "fit-input",
            "--out",
            s(&out),
        ],
    );
    assert!(
        r.stdout.contains("2 frames, 2 with a prediction, 2 with ground truth"),
        "{}",
        r.stdout
    );
    let summary = read_rrd(&std::fs::read(&out).unwrap()).unwrap();
    let frames: std::collections::BTreeSet<i64> = (0..2).collect();
    let check = |path: &str, archetype: &str| {
        let e = summary.get(path).unwrap_or_else(|| panic!("{path} missing: {:?}", summary.keys()));
        assert!(e.archetypes.contains(&format!("rerun.archetypes.{archetype}")), "{path}: {e:?}");
        e.clone()
    };
    check(entity::ROOT, "ViewCoordinates");
    check(entity::WORLD, "Transform3D");
    // The simulator's four Kinects: frustum, image and 2D keypoints of each, per frame.
    for k in 0..4 {
        check(&entity::camera(k), "Transform3D");
        check(&entity::image(k), "Pinhole");
        assert_eq!(check(&entity::image(k), "EncodedImage").frames, frames, "k{k}");
        assert_eq!(check(&entity::keypoints(k), "Points2D").frames, frames, "k{k}");
    }
    for path in [entity::PERSON_CLOUD, entity::OBJECT_CLOUD] {
        assert_eq!(check(path, "Points3D").frames, frames, "{path}");
    }
    for source in ["pred", "gt"] {
        for what in ["body", "object"] {
            assert_eq!(check(&entity::fit(source, what), "Mesh3D").frames, frames);
        }
        assert_eq!(check(&entity::fit(source, "contacts"), "Points3D").frames, frames);
    }
    // --no-clouds leaves the clouds out.
    let out2 = dir.join("b.rrd");
    ok(&dir, &["view", s(&cap), "--seq", SEQ_A, "--no-clouds", "--out", s(&out2)]);
    let summary = read_rrd(&std::fs::read(&out2).unwrap()).unwrap();
    assert!(!summary.contains_key(entity::PERSON_CLOUD));
    assert!(summary.contains_key(&entity::fit("gt", "body")));
    assert!(!summary.contains_key(&entity::fit("pred", "body")));
}
