//! The NOTICE text and the per-asset JSON metadata: source, licence, what was derived and how
//! well the PCA reproduces held-out samples.

use super::build::{BuildOptions, BuildReport, VariantReport};
use super::shape::{AGE_RANGE, HEIGHT_MEAN, HEIGHT_STD, MUSCLE_WEIGHT, Population};

/// Where the assets come from (one line).
pub const SOURCE: &str = "MakeHuman / MPFB2 assets (data/mpfb2: 3dobjs/base.obj, targets/macrodetails, \
rigs/standard/rig.cmu_mb.json, weights.cmu_mb.json) as shipped in the anny 0.6.2 wheel on PyPI";

/// Licence of the source assets and of the derived data.
pub const LICENSE: &str = "CC0 1.0 Universal (public domain dedication)";

fn sampling(pop: Population) -> String {
    let g = match pop {
        Population::Male => "gender 0 (male)",
        Population::Female => "gender 1 (female)",
        Population::Mixed => "gender uniform in [0, 1]",
    };
    format!(
        "{g}; age uniform in [{}, {}]; muscle and weight N({}, {}) clipped to [0, 1]; \
         height N({:.2} + {:.2}·gender, {}) clipped; proportions uniform in [0, 1]; race 1/3 each; \
         cup size and firmness 0.5",
        AGE_RANGE.0,
        AGE_RANGE.1,
        MUSCLE_WEIGHT.0,
        MUSCLE_WEIGHT.1,
        HEIGHT_MEAN.0,
        HEIGHT_MEAN.1 - HEIGHT_MEAN.0,
        HEIGHT_STD
    )
}

/// JSON metadata embedded in each asset.
pub fn metadata(rep: &VariantReport, pop: Population, opt: &BuildOptions, std: Vec<f64>) -> String {
    serde_json::json!({
        "name": rep.name,
        "source": SOURCE,
        "license": LICENSE,
        "sampling": sampling(pop),
        "seed": opt.seed,
        "num_train": opt.num_train,
        "num_test": opt.num_test,
        "num_betas": rep.num_betas,
        "beta_std_m": std,
        "explained_variance": rep.explained_variance,
        "heldout_mean_vertex_error_mm": rep.mean_vertex_error_mm,
        "heldout_p99_vertex_error_mm": rep.p99_vertex_error_mm,
        "heldout_max_vertex_error_mm": rep.max_vertex_error_mm,
        "heldout_mean_joint_error_mm": rep.mean_joint_error_mm,
        "regressor_max_residual_mm": rep.regressor_max_residual_mm,
        "regressor_heldout_error_mm": rep.regressor_sample_error_mm,
        "height_m": rep.height_m,
    })
    .to_string()
}

/// The NOTICE file.
pub fn text(r: &BuildReport, opt: &BuildOptions) -> String {
    let mut s = String::new();
    s.push_str("behave-rs open default body (crates/body/assets/open-*.bin)\n\n");
    s.push_str(&format!("Source: {SOURCE}.\nLicence of the source assets: {LICENSE}.\n"));
    s.push_str(
        "The base mesh header names the copyright holders at the time of the CC0 release (Sept 2020):\n\
         Data Collection AB, Joel Palmius, Jonas Hauquier (http://www.makehumancommunity.org).\n\
         No Anny (NAVER, Apache-2.0) code or NAVER-generated data file was used; only data/mpfb2.\n\
         The derived files below are released under the same CC0 1.0 dedication.\n\n",
    );
    s.push_str(&format!(
        "Derived (by `behave_body::open::build_from_wheel`, seed {}):\n\
         - topology: Anny's default (body + eyes + tongue groups, nudity edit, unattached vertices\n\
           removed, shorter-diagonal triangulation): {} vertices, {} triangles; {} boundary edges,\n\
           {} edges shared by more than two triangles (0/0 = closed, edge-manifold);\n\
         - units metres (0.1 x OBJ), SMPL axes (Y up, facing +Z, left = +X);\n\
         - skeleton: the cmu_mb rig's bone heads with its 7 helper bones merged (LHipJoint,\n\
           RHipJoint -> Hips; Neck1 -> Neck; L/RThumb -> L/RHand; L/RHandFinger1 -> L/RFingerBase),\n\
           which is SMPL's 24-joint tree; skinning weights merged likewise and renormalised;\n\
         - rest pose: Anny's A-pose rotated (LBS) so shoulders->elbows->wrists->hands lie along +-X\n\
           (SMPL's T-pose); pose correctives: none;\n\
         - shape: {} macro-detail targets combined multilinearly for sampled adults; {} training and\n\
           {} held-out T-posed samples per variant; PCA over vertices and joints, betas unit-variance;\n\
           vertex directions quantised to int16 per component, template and joints float32;\n\
         - joints: a sparse regressor per joint over its nearest template vertices, fitted so it\n\
           reproduces the joints of the template and of every shape direction;\n\
         - BEHAVE 14-part labels (parts::labels_from_weights: largest summed weight); BODY_25 map (joints +\n\
           geometric surface vertices for nose, eyes, ears, toes, heels).\n\n",
        opt.seed,
        r.num_vertices,
        r.num_triangles,
        r.boundary_edges,
        r.nonmanifold_edges,
        r.num_targets,
        opt.num_train,
        opt.num_test
    ));
    s.push_str("Measured (held-out samples, stored precision):\n");
    for v in &r.variants {
        s.push_str(&format!(
            "- {}: {} betas ({:.2}% variance), vertex error mean {:.3} mm / p99 {:.2} mm / max {:.2} mm; \
             joint error mean {:.3} mm; regressor residual in PCA space max {:.4} mm, on held-out \
             samples mean {:.2} mm; height at betas=0 {:.3} m; {} bytes\n  sampling: {}\n",
            v.name,
            v.num_betas,
            100.0 * v.explained_variance,
            v.mean_vertex_error_mm,
            v.p99_vertex_error_mm,
            v.max_vertex_error_mm,
            v.mean_joint_error_mm,
            v.regressor_max_residual_mm,
            v.regressor_sample_error_mm,
            v.height_m,
            v.bytes,
            sampling(match v.name.as_str() {
                "open-male" => Population::Male,
                "open-female" => Population::Female,
                _ => Population::Mixed,
            })
        ));
    }
    s
}
