//! The `wgpu` backend runs, not only compiles (issue #13 item 6): a `tiny` network trains a few
//! steps on burn's wgpu device and its inference there agrees with the CPU paths.
//!
//! Built only with the feature: `cargo test --release -p behave-net --features wgpu --test wgpu`.
//! Without a GPU it runs on a CPU Vulkan driver (Debian: `apt-get install mesa-vulkan-drivers`,
//! Mesa's lavapipe). On a machine with no usable adapter at all the test says so and returns
//! (a runtime check); set `BEHAVE_REQUIRE_WGPU=1` to make that a failure instead. Cost and the
//! measured numbers: docs/network.md ("GPU backend").

#![cfg(feature = "wgpu")]

use behave_geom::TriMesh;
use behave_geom::nalgebra::Matrix3;
use behave_geom::spatial::shapes::{cuboid, uv_sphere};
use behave_net::targets::{OrientationTarget, canonical_axes, make_sample, posed_axes};
use behave_net::{GroundTruth, NetConfig, Predictor, QuerySpec, TrainConfig, TrainingSample};

/// A sphere "body" and a box "object" (as in tests/net.rs).
fn sample(spec: &QuerySpec, seed: u64) -> TrainingSample {
    let body = uv_sphere([0.0, 0.0, 2.0], 0.4, 12, 18);
    let parts: Vec<u8> = body.vertices.iter().map(|v| ((v[1] + 0.4) / 0.8 * 13.99) as u8).collect();
    let canonical: Vec<[f32; 3]> = body.vertices.iter().map(|v| [v[0], v[1], v[2] - 2.0]).collect();
    let object: TriMesh = cuboid([0.45, -0.2, 1.8], [0.75, 0.1, 2.1]);
    let axes = posed_axes(&canonical_axes(&object.vertices), &Matrix3::identity());
    let gt = GroundTruth {
        body: &body,
        body_parts: &parts,
        body_canonical: &canonical,
        object: &object,
        object_orientation: OrientationTarget::single(axes),
        object_name: "box",
    };
    let human = body.sample_surface(2000, 1).points;
    let obj = object.sample_surface(800, 2).points;
    make_sample(human, obj, &gt, spec, seed).unwrap()
}

fn max_abs_diff(a: impl IntoIterator<Item = f32>, b: impl IntoIterator<Item = f32>) -> f32 {
    a.into_iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
fn tiny_trains_on_wgpu_and_its_inference_matches_the_cpu() {
    let device = match behave_net::device::by_name("wgpu") {
        Ok(d) => d,
        Err(e) => {
            assert!(
                std::env::var_os("BEHAVE_REQUIRE_WGPU").is_none(),
                "BEHAVE_REQUIRE_WGPU is set but: {e}"
            );
            eprintln!("SKIPPED (no wgpu adapter): {e}");
            return;
        }
    };
    // A second request reuses the initialised runtime (burn's can be initialised only once).
    assert!(behave_net::device::by_name("wgpu").is_ok());

    let spec = QuerySpec { num_points: 2000, ..QuerySpec::default() };
    let s = sample(&spec, 11);
    let mut cfg = TrainConfig::new(NetConfig::tiny());
    cfg.device = "wgpu".into();
    cfg.engine = behave_net::train::TrainEngine::Burn;
    cfg.epochs = 12;
    cfg.points_per_sample = 1000;
    cfg.learning_rate = 3e-3;
    cfg.max_rotation = 0.0;
    cfg.dropout = 0.0;
    cfg.noise = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let train = vec![s.clone()];
    let mut losses = Vec::new();
    let mut distance = Vec::new();
    let started = std::time::Instant::now();
    let (_, state) =
        behave_net::train(&train, std::slice::from_ref(&s), &cfg, dir.path(), false, |_, _, l| {
            losses.push(l.total);
            distance.push(l.distance);
        })
        .unwrap();
    let train_s = started.elapsed().as_secs_f64();
    assert_eq!(state.epochs_done, cfg.epochs);
    assert_eq!(losses.len(), cfg.epochs);
    assert!(losses.iter().all(|l| l.is_finite()), "{losses:?}");
    let (first, last) = (losses[0], *losses.last().unwrap());
    assert!(last < 0.7 * first, "wgpu training: loss {first} → {last} only ({losses:?})");
    assert!(state.log.iter().all(|e| e.val_loss.is_some_and(f32::is_finite)));

    // Inference on wgpu (the tensor path) against the CPU: the `flex` tensor path and the host
    // kernels, from the same saved weights.
    let model = dir.path().join("model.bpk");
    let gpu = Predictor::load_on(&model, Some(&NetConfig::tiny()), device).unwrap();
    let cpu = Predictor::load(&model, Some(&NetConfig::tiny())).unwrap();
    let input = cpu.input(&s.human_cloud, &s.object_cloud).unwrap();
    let pts = &s.points[..600];
    let started = std::time::Instant::now();
    let g = gpu.predict_reference(&input, pts);
    let infer_s = started.elapsed().as_secs_f64();
    let f = cpu.predict_reference(&input, pts);
    let h = cpu.predict(&input, pts);
    assert_eq!(g.dist_human.len(), pts.len());
    for (name, other) in [("flex", &f), ("host", &h)] {
        let d = max_abs_diff(
            g.dist_human.iter().chain(&g.dist_object).copied(),
            other.dist_human.iter().chain(&other.dist_object).copied(),
        );
        let p = max_abs_diff(g.part_probs.iter().copied(), other.part_probs.iter().copied());
        let c = max_abs_diff(
            g.correspondence.iter().flatten().copied(),
            other.correspondence.iter().flatten().copied(),
        );
        let o = max_abs_diff(
            g.orientation.iter().flatten().copied(),
            other.orientation.iter().flatten().copied(),
        );
        eprintln!(
            "wgpu vs {name}: max |Δ| distance {d:e} m, parts {p:e}, corr {c:e}, orient {o:e}"
        );
        assert!(d < 1e-3 && p < 1e-3 && c < 1e-3 && o < 1e-3, "wgpu disagrees with {name}");
    }
    // The network learnt on wgpu: the distance term of the training loss fell to under half, and
    // the validation loss (eval mode: BatchNorm running statistics) fell. (Eval-mode distances do
    // not yet beat a constant guess after 12 steps, on `flex` either: the running statistics lag.)
    let (d0, d1) = (distance[0], *distance.last().unwrap());
    assert!(d1 < 0.5 * d0, "wgpu training: distance loss {d0} → {d1} only ({distance:?})");
    let val: Vec<f32> = state.log.iter().filter_map(|e| e.val_loss).collect();
    assert!(val[val.len() - 1] < val[0], "wgpu validation loss did not fall: {val:?}");
    eprintln!(
        "wgpu: loss {first} → {last}, distance {d0} → {d1}, validation {} → {}",
        val[0],
        val[val.len() - 1]
    );
    eprintln!(
        "wgpu: {} training steps ({} points) + validation in {train_s:.2} s, inference of {} points in {infer_s:.2} s",
        losses.len(),
        cfg.points_per_sample,
        pts.len()
    );
}
