//! The evaluation's numbers recomputed by hand, independently of `behave_geom::Similarity`:
//! a closed-form Umeyama (1991) similarity written here (centred cross-covariance, SVD, reflection
//! fix, scale from the singular values), the per-vertex mean distance, and the population
//! mean / median / standard deviation, on predictions that are a known similarity of the truth plus
//! a deterministic non-rigid wobble (so aligned errors are not zero).

mod fixture;

use behave_eval::{EvalConfig, Protocol, evaluate};
use behave_geom::TriMesh;
use behave_geom::nalgebra::{Matrix3, Rotation3, Vector3};
use fixture::*;

/// `x ↦ s R x + t`.
struct Sim {
    s: f64,
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Sim {
    fn apply(&self, p: [f32; 3]) -> Vector3<f64> {
        let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        self.s * self.r * v + self.t
    }
}

/// Umeyama's least-squares similarity mapping `src` onto `dst`.
fn umeyama(src: &[[f32; 3]], dst: &[[f32; 3]]) -> Sim {
    assert_eq!(src.len(), dst.len());
    let n = src.len() as f64;
    let v = |p: &[f32; 3]| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    let mx = src.iter().map(v).sum::<Vector3<f64>>() / n;
    let my = dst.iter().map(v).sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    let mut var = 0.0;
    for (a, b) in src.iter().zip(dst) {
        let (x, y) = (v(a) - mx, v(b) - my);
        cov += y * x.transpose();
        var += x.norm_squared();
    }
    cov /= n;
    var /= n;
    let svd = cov.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut d = Matrix3::identity();
    if u.determinant() * vt.determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * vt;
    let s = (svd.singular_values[0] * d[(0, 0)]
        + svd.singular_values[1] * d[(1, 1)]
        + svd.singular_values[2] * d[(2, 2)])
        / var;
    let t = my - s * r * mx;
    Sim { s, r, t }
}

/// Mean vertex distance in cm of `sim(pred)` to `gt`.
fn v2v_cm(sim: &Sim, pred: &[[f32; 3]], gt: &[[f32; 3]]) -> f64 {
    let g = |p: &[f32; 3]| Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
    100.0 * pred.iter().zip(gt).map(|(p, q)| (sim.apply(*p) - g(q)).norm()).sum::<f64>()
        / pred.len() as f64
}

fn identity() -> Sim {
    Sim { s: 1.0, r: Matrix3::identity(), t: Vector3::zeros() }
}

/// The truth moved by a frame-specific similarity (scale 0.9–1.05, a turn of 12–30° about a
/// tilted axis, a 10–40 cm shift) plus a wobble of up to `wobble` metres per vertex.
fn disturbed(m: &TriMesh, frame: usize, wobble: f32) -> TriMesh {
    let f = frame as f64;
    let axis = Vector3::new(0.3, 1.0, 0.2 + 0.1 * f).normalize();
    let r = Rotation3::from_axis_angle(
        &behave_geom::nalgebra::Unit::new_normalize(axis),
        0.2 + 0.1 * f,
    );
    let sim =
        Sim { s: 0.9 + 0.05 * f, r: *r.matrix(), t: Vector3::new(0.1 * f, -0.05, 0.4 - 0.1 * f) };
    let mut out = m.clone();
    for (i, v) in out.vertices.iter_mut().enumerate() {
        let p = sim.apply(*v);
        let k = i as f32 + 7.0 * frame as f32;
        *v = [
            p[0] as f32 + wobble * (1.7 * k).sin(),
            p[1] as f32 + wobble * (0.9 * k).cos(),
            p[2] as f32 + wobble * (2.3 * k).sin(),
        ];
    }
    out
}

/// Population mean, median and standard deviation.
fn stats(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let median =
        if s.len() % 2 == 1 { s[s.len() / 2] } else { 0.5 * (s[s.len() / 2 - 1] + s[s.len() / 2]) };
    let std = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt();
    (mean, median, std)
}

fn config(fx: &Fixture, pred: &std::path::Path) -> EvalConfig {
    let mut cfg = EvalConfig::new(pred, &fx.root, "ours");
    cfg.chamfer_samples = 200;
    cfg
}

/// Aligned SMPL and object v2v (BEHAVE protocol: one similarity per frame on the body and object
/// vertices together), the world-frame v2v, and the overall mean / median / population std, all
/// equal to the hand computation.
#[test]
fn aligned_v2v_equals_an_independent_umeyama() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    let (mut body_a, mut obj_a, mut body_w) = (Vec::new(), Vec::new(), Vec::new());
    for (i, f) in FRAMES.iter().enumerate() {
        let b = disturbed(&fx.gt_body[i], i, 0.004);
        let o = disturbed(&fx.gt_object[i], i, 0.004);
        write_prediction(&pred, f, "ours", &b, &o);
        let src: Vec<[f32; 3]> = b.vertices.iter().chain(&o.vertices).copied().collect();
        let dst: Vec<[f32; 3]> =
            fx.gt_body[i].vertices.iter().chain(&fx.gt_object[i].vertices).copied().collect();
        let sim = umeyama(&src, &dst);
        body_a.push(v2v_cm(&sim, &b.vertices, &fx.gt_body[i].vertices));
        obj_a.push(v2v_cm(&sim, &o.vertices, &fx.gt_object[i].vertices));
        body_w.push(v2v_cm(&identity(), &b.vertices, &fx.gt_body[i].vertices));
    }
    let r = evaluate(&config(&fx, &pred)).unwrap();
    assert_eq!(r.frames_evaluated, 4);
    for (i, rec) in r.per_frame.iter().enumerate() {
        let e = rec.errors.unwrap();
        assert!(!e.smpl_only_alignment);
        // f32 meshes on disk and f32 transformed vertices: agreement to ~1e-5 cm.
        assert!((e.smpl_v2v_aligned - body_a[i]).abs() < 1e-3, "{i}: {e:?} vs {}", body_a[i]);
        assert!((e.obj_v2v_aligned - obj_a[i]).abs() < 1e-3, "{i}: {e:?} vs {}", obj_a[i]);
        assert!((e.smpl_v2v_unaligned - body_w[i]).abs() < 1e-3, "{i}: {e:?}");
        // The wobble is 4 mm per axis: aligned errors are a few mm, far below the world ones.
        assert!(body_a[i] > 0.2 && body_a[i] < 1.0 && body_w[i] > 10.0, "{i}: {}", body_a[i]);
    }
    for (got, want) in
        [(r.overall.smpl_v2v_cm.aligned, &body_a), (r.overall.obj_v2v_cm.aligned, &obj_a)]
    {
        let (mean, median, std) = stats(want);
        assert!((got.mean - mean).abs() < 1e-3, "{got:?} vs {mean}");
        assert!((got.median - median).abs() < 1e-3, "{got:?} vs {median}");
        // Population (÷ n), not sample (÷ n − 1) standard deviation: the two differ by
        // √(4/3) here, far beyond the tolerance.
        assert!((got.std - std).abs() < 1e-4, "{got:?} vs {std}");
        assert!(std > 1e-3, "frames must differ for the std check to mean anything");
    }
    let (mean, _, std) = stats(&body_w);
    assert!((r.overall.smpl_v2v_cm.unaligned.mean - mean).abs() < 1e-3);
    assert!((r.overall.smpl_v2v_cm.unaligned.std - std).abs() < 1e-3);
    // Per sequence and per object: one sequence, one object, the same numbers.
    assert!((r.per_sequence[SEQ].smpl_v2v_cm.aligned.mean - stats(&body_a).0).abs() < 1e-3);
    assert!((r.per_object[OBJ].obj_v2v_cm.aligned.mean - stats(&obj_a).0).abs() < 1e-3);
}

/// When a frame's predicted object has another vertex count, BEHAVE aligns on the body alone:
/// the body's aligned v2v is the body-only Umeyama's, the object v2v is missing (Chamfer only).
#[test]
fn smpl_only_fallback_aligns_on_the_body_alone() {
    let fx = Fixture::new();
    let pred = fx._dir.path().join("pred");
    let mut want = Vec::new();
    for (i, f) in FRAMES.iter().enumerate() {
        let b = disturbed(&fx.gt_body[i], i, 0.004);
        // The object is off by 20 cm: were it in the alignment, the body's error would change.
        let mut o = disturbed(&fx.gt_object[i], i + 2, 0.0);
        o.vertices.push(o.vertices[0]);
        write_prediction(&pred, f, "ours", &b, &o);
        let sim = umeyama(&b.vertices, &fx.gt_body[i].vertices);
        want.push(v2v_cm(&sim, &b.vertices, &fx.gt_body[i].vertices));
    }
    let r = evaluate(&config(&fx, &pred)).unwrap();
    assert_eq!(r.frames_evaluated, 4);
    for (i, rec) in r.per_frame.iter().enumerate() {
        let e = rec.errors.unwrap();
        assert!(e.smpl_only_alignment, "{i}");
        assert!((e.smpl_v2v_aligned - want[i]).abs() < 1e-3, "{i}: {e:?} vs {}", want[i]);
        assert!(e.obj_v2v_aligned.is_nan() && e.obj_chamfer_aligned.is_finite(), "{e:?}");
    }
    assert_eq!(r.overall.obj_v2v_missing, 4);
}

/// CHORE's protocol: frames whose k1 object visibility is below 0.3 are filtered before any
/// statistic, so their (large) errors do not reach the means; the kept frames are scored as in
/// the BEHAVE protocol.
#[test]
fn chore_filtered_frames_do_not_reach_the_means() {
    let fx = Fixture::new();
    fx.write_masks(0, 10, 100); // 0.1: filtered
    fx.write_masks(1, 50, 100); // 0.5: kept
    fx.write_masks(2, 29, 100); // 0.29: filtered
    fx.write_masks(3, 30, 100); // 0.3: kept
    let pred = fx._dir.path().join("pred");
    let mut want = Vec::new();
    for (i, f) in FRAMES.iter().enumerate() {
        // The filtered frames are 10x worse.
        let wobble = if i % 2 == 0 { 0.04 } else { 0.004 };
        let b = disturbed(&fx.gt_body[i], i, wobble);
        let o = disturbed(&fx.gt_object[i], i, wobble);
        write_prediction(&pred, f, "ours", &b, &o);
        if i % 2 == 1 {
            let src: Vec<[f32; 3]> = b.vertices.iter().chain(&o.vertices).copied().collect();
            let dst: Vec<[f32; 3]> =
                fx.gt_body[i].vertices.iter().chain(&fx.gt_object[i].vertices).copied().collect();
            want.push(v2v_cm(&umeyama(&src, &dst), &b.vertices, &fx.gt_body[i].vertices));
        }
    }
    let mut cfg = config(&fx, &pred);
    cfg.protocol = Protocol::Chore;
    let r = evaluate(&cfg).unwrap();
    let st: Vec<&str> = r.per_frame.iter().map(|f| f.status.as_str()).collect();
    assert_eq!(st, ["filtered", "ok", "filtered", "ok"]);
    assert_eq!((r.frames_evaluated, r.frames_filtered), (2, 2));
    let (mean, _, std) = stats(&want);
    let got = r.overall.smpl_v2v_cm.aligned;
    assert!((got.mean - mean).abs() < 1e-3 && (got.std - std).abs() < 1e-3, "{got:?} vs {want:?}");
    cfg.protocol = Protocol::Behave;
    let all = evaluate(&cfg).unwrap();
    assert!(all.overall.smpl_v2v_cm.aligned.mean > 3.0 * mean, "{:?}", all.overall);
}
