//! Accuracy regressions of the tracker on a small fixed simulated capture (the demo's sequence,
//! seed 0, Date03 subject 3 with boxmedium, cut to 3 frames at 320×240, 4 Kinects, the
//! simulator's default sensor noise), tracked frame by frame with warm starts like
//! `behave track`:
//! - `fit-input` and `behave` with the shipped weights stay under thresholds set from the
//!   measured numbers with a margin (SMPL v2v, object Chamfer, symmetry-aware object v2v; all
//!   BEHAVE-aligned, cm);
//! - with exact ground-truth fields in place of the network (`guidance::oracle`) and the
//!   correspondence term on, `behave` beats `fit-input` on the same capture.
//!
//! The measured numbers print with `cargo test --release -p behave-fit --test accuracy --
//! --nocapture`. When a threshold moves, write why next to it.

use std::sync::Arc;

use behave_body::diffused::DiffusedBody;
use behave_eval::metrics::{FrameErrors, FrameMeshes, align, frame_errors, sym_v2v_cm, transform};
use behave_fit::FitConfig;
use behave_fit::frame::{Fitter, FrameFit};
use behave_fit::guidance::{self, NetworkInput, Truth};
use behave_fit::prior::PosePrior;
use behave_fit::robust::{Loss, TermConfig};

mod common;

use common::sim::SimSequence;

/// Mean errors of one method over the capture's frames, cm (BEHAVE-aligned).
#[derive(Debug, Clone, Copy)]
struct Means {
    smpl_v2v: f64,
    obj_chamfer: f64,
    obj_v2v_sym: f64,
    obj_v2v: f64,
}

/// Thresholds of one method, cm: the measured means (commit and date in the comment next to the
/// constant) with a margin of about 25 % plus 0.3 cm, so that solver noise across platforms
/// passes and a real regression (e.g. a doubled error) fails.
struct Limits {
    smpl_v2v: f64,
    obj_chamfer: f64,
    obj_v2v_sym: f64,
}

/// `fit-input`. Measured in session 8 with the shape prior at 1e3 (and upright first cold
/// starts): SMPL v2v 3.33, object Chamfer 3.98, symmetry-aware object v2v 3.12 cm; the limits are
/// those plus 25 % plus 0.3 cm. (At 4d7e22b, session 6, with the shape prior at 1: 3.69, 5.35,
/// 4.51 cm; limits then 4.95, 7.0, 5.95.)
const FIT_INPUT: Limits = Limits { smpl_v2v: 4.46, obj_chamfer: 5.28, obj_v2v_sym: 4.2 };

/// `behave` with the shipped weights (`behave_net::shipped`) and the default configuration.
/// Measured in session 8 with the `lite-s8` weights (shape prior 1e3): SMPL v2v 3.44, object
/// Chamfer 4.42, symmetry-aware object v2v 3.55 cm; limits = those + 25 % + 0.3 cm. (The session-4
/// weights, at 4d7e22b: 3.42, 4.81, 3.95 cm.) **Re-measure when the shipped weights change** (run
/// the command in the module doc; set the measured means + 25 % + 0.3 cm, and say so here).
const BEHAVE_SHIPPED: Limits = Limits { smpl_v2v: 4.6, obj_chamfer: 5.83, obj_v2v_sym: 4.74 };

/// With exact fields and the correspondence term on, `behave` must beat `fit-input` by at
/// least this factor on SMPL v2v and on symmetry-aware object v2v. Measured in session 8: SMPL
/// 1.80 vs 3.33 cm (0.54), object 1.81 vs 3.12 cm (0.58); at the `tests` branch (shape prior 1):
/// 2.28 vs 3.24 cm (0.70) and 1.04 vs 3.61 cm (0.29), when the factors were (0.85, 0.5). The
/// stronger shape prior made `fit-input`'s object better, so less is left to gain. (With the
/// default configuration, where the correspondence term is off, exact fields did *not* help on
/// this capture: SMPL 3.47, object 3.90 cm; only the object-distance term and the axes
/// hypothesis act then.)
const ORACLE_GAIN: (f64, f64) = (0.85, 0.75);

#[derive(Clone, Copy, PartialEq, Debug)]
enum Variant {
    FitInput,
    /// Exact fields with the correspondence term on (`network_corr` 5e3, the weight its doc
    /// gives for better-trained weights).
    OracleCorr,
    Shipped,
}

fn run_all() -> Vec<(Variant, Means)> {
    let synth = behave_synth::SynthConfig {
        sequences: 1,
        frames: 3,
        width: 320,
        height: 240,
        subjects: vec![3],
        objects: vec!["boxmedium".into()],
        seed: 0,
        ..Default::default()
    };
    let sim = common::sim::simulate(&synth);
    let SimSequence { body, template, shape, inputs, gts, .. } = sim;
    assert_eq!(inputs.len(), 3);
    let predictor = behave_net::shipped::predictor().expect("shipped weights");
    let cfg = FitConfig::default();
    let prior = PosePrior::for_joints(body.num_joints());
    let diffused = Arc::new(
        DiffusedBody::new(&body, cfg.network.diffused_res, behave_body::diffused::DEFAULT_MARGIN)
            .expect("diffused"),
    );
    let mut out = Vec::new();
    for variant in [Variant::FitInput, Variant::OracleCorr, Variant::Shipped] {
        let mut cfg = cfg.clone();
        if variant == Variant::OracleCorr {
            cfg.terms.extra.insert(
                "network_corr".into(),
                TermConfig { weight: 5e3, loss: Loss::GemanMcClure { sigma: 0.05 } },
            );
        }
        let fitter = Fitter {
            model: &body,
            object: Some(shape.clone()),
            prior: prior.clone(),
            cfg: cfg.clone(),
            diffused: (variant != Variant::FitInput).then(|| diffused.clone()),
        };
        let mut prev: Option<FrameFit> = None;
        let mut errs: Vec<(FrameErrors, f64)> = Vec::new();
        for (input, gt) in inputs.iter().zip(&gts) {
            let mut input = input.clone();
            let g = match variant {
                Variant::FitInput => None,
                Variant::OracleCorr => {
                    let truth = Truth {
                        body: &gt.meshes.body,
                        body_canonical: &body.v_template,
                        object: &gt.meshes.object,
                        object_rotation: gt.rotation,
                    };
                    Some(guidance::oracle(
                        &truth,
                        &input.person,
                        &input.object,
                        Some(&shape),
                        &cfg.network,
                    ))
                }
                Variant::Shipped => Some(guidance::predict(
                    &predictor,
                    &input.person,
                    &input.object,
                    Some(&shape),
                    &cfg.network,
                )),
            };
            if let Some(g) = g {
                input.network = NetworkInput::Ready(Arc::new(g.expect("guidance")));
            }
            let fit = fitter.fit(&input, prev.as_ref()).expect("fit");
            let params = behave_fit::model::to_params(&body, &fit.body).expect("params");
            let posed = body.forward(&params).expect("forward");
            let st = fit.state();
            let pred = FrameMeshes {
                body: body.mesh(&posed),
                object: shape.mesh(&st.obj_rot, &st.obj_trans),
            };
            let (sim, only) = align(&[(&pred, &gt.meshes)]).expect("align");
            assert!(!only);
            let e = frame_errors(&pred, &gt.meshes, &sim, only, 2_000, 1).expect("errors");
            let sym = sym_v2v_cm(
                &transform(&pred.object, &sim).vertices,
                &gt.meshes.object.vertices,
                &template.mesh.vertices,
                &template.symmetry,
            )
            .expect("symmetry-aware v2v");
            errs.push((e, sym));
            prev = Some(fit);
        }
        let n = errs.len() as f64;
        let mean = |f: &dyn Fn(&(FrameErrors, f64)) -> f64| errs.iter().map(f).sum::<f64>() / n;
        let m = Means {
            smpl_v2v: mean(&|e| e.0.smpl_v2v_aligned),
            obj_chamfer: mean(&|e| e.0.obj_chamfer_aligned),
            obj_v2v_sym: mean(&|e| e.1),
            obj_v2v: mean(&|e| e.0.obj_v2v_aligned),
        };
        println!("{variant:?}: {m:?} (cm, aligned, mean of {n} frames)");
        out.push((variant, m));
    }
    out
}

#[test]
fn tracking_accuracy_stays_under_the_measured_thresholds() {
    let all = run_all();
    let get = |v: Variant| all.iter().find(|(w, _)| *w == v).unwrap().1;
    for (v, lim) in [(Variant::FitInput, FIT_INPUT), (Variant::Shipped, BEHAVE_SHIPPED)] {
        let m = get(v);
        assert!(m.smpl_v2v < lim.smpl_v2v, "{v:?}: SMPL v2v {} cm", m.smpl_v2v);
        assert!(m.obj_chamfer < lim.obj_chamfer, "{v:?}: object Chamfer {} cm", m.obj_chamfer);
        assert!(m.obj_v2v_sym < lim.obj_v2v_sym, "{v:?}: sym. object v2v {} cm", m.obj_v2v_sym);
        assert!(m.obj_v2v_sym <= m.obj_v2v + 1e-9, "{v:?}: the symmetry-aware v2v is a minimum");
    }
    // Exact fields: the guided terms with a perfect network beat fitting the input alone.
    let (f, o) = (get(Variant::FitInput), get(Variant::OracleCorr));
    assert!(
        o.smpl_v2v < ORACLE_GAIN.0 * f.smpl_v2v,
        "oracle SMPL v2v {} vs fit-input {}",
        o.smpl_v2v,
        f.smpl_v2v
    );
    assert!(
        o.obj_v2v_sym < ORACLE_GAIN.1 * f.obj_v2v_sym,
        "oracle object v2v {} vs fit-input {}",
        o.obj_v2v_sym,
        f.obj_v2v_sym
    );
}
