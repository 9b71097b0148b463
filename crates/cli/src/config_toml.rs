//! `behave track --print-config`: the fitting configuration as TOML with a comment per field.
//!
//! The comments come from the doc comments of `behave_fit`'s configuration structs (copied into
//! [`FIELD_DOCS`]); a field without an entry there is still printed, with a comment that names
//! its section, and the unit test `every_default_field_is_documented` flags it.

use anyhow::Context;
use serde_json::Value;

/// One comment per configuration field, keyed by its `section.key` path.
const FIELD_DOCS: &[(&str, &str)] = &[
    ("solver", "Solver caps and tolerances (Levenberg–Marquardt)."),
    (
        "terms",
        "Term weights and robust losses. Residual units: metres for 3-D terms, pixels for 2-D keypoints, radians for pose terms.",
    ),
    ("init", "Initialisation."),
    ("sampling", "Data sub-sampling (bounds the cost per iteration)."),
    ("network", "Network queries and guidance of the `behave` method."),
    (
        "terms.extra",
        "Further terms by name: network_corr (default weight 0), network_object (5e3, Geman-McClure sigma 0.05), network_contact (0); e.g. [terms.extra.network_corr] weight = 300.0",
    ),
    ("solver.max_iters", "Maximum outer iterations (Jacobian evaluations)."),
    ("solver.rel_tol", "Stop when the relative cost decrease of an accepted step is below this."),
    ("solver.step_tol", "Stop when the step norm (radians/metres mixed) is below this."),
    ("solver.lambda0", "Initial damping λ (relative to the diagonal of JᵀWJ)."),
    ("solver.max_retries", "Maximum damping retries per iteration."),
    (
        "terms.scan_to_body",
        "Body scan→model point-to-plane (metres). Default 1e4, Geman–McClure σ = 5 cm.",
    ),
    (
        "terms.body_to_scan",
        "Body model→scan for camera-visible vertices (metres). Default 5e3, Geman–McClure σ = 5 cm.",
    ),
    (
        "terms.keypoints_2d",
        "Multi-view 2-D keypoints, OpenPose-confidence weighted (pixels at full 2048×1536 scale are normalised by image width / 2048). Default 0.01, Huber δ = 10 px.",
    ),
    (
        "terms.keypoints_3d",
        "3-D keypoints (triangulated; used by the initialiser's IK). Default 1e3, Huber δ = 10 cm.",
    ),
    ("terms.pose_prior", "Gaussian pose prior (Mahalanobis, unitless). Default 1.0."),
    ("terms.joint_limits", "Soft joint-limit hinge (radians). Default 100."),
    (
        "terms.shape_prior",
        "Shape prior ‖β‖². Default 1e3 (1.0 before session 8 let β drift to 8–11).",
    ),
    (
        "terms.obj_scan_to_mesh",
        "Object scan→mesh point-to-plane (metres). Default 1e4, Geman–McClure σ = 5 cm.",
    ),
    (
        "terms.obj_mesh_to_scan",
        "Object mesh→scan for camera-visible vertices (metres). Default 5e3, Geman–McClure σ = 5 cm.",
    ),
    ("terms.penetration", "Body–object interpenetration (metres of depth). Default 0 (off)."),
    (
        "terms.temporal_body",
        "Temporal smoothness of the body to the previous frame (radians/metres). Default 0 (off).",
    ),
    (
        "terms.temporal_object",
        "Temporal smoothness of the object to the previous frame (robust). Default 1e3, Geman–McClure σ = 0.5.",
    ),
    (
        "init.min_keypoint_conf",
        "Minimum OpenPose confidence of a 2-D keypoint used for triangulation and E^J2D.",
    ),
    (
        "init.reinit_cost_ratio",
        "Re-initialise a frame from scratch when its final cost exceeds this multiple of the previous frame's final cost (and keep the better of the two fits).",
    ),
    (
        "init.reinit_quality",
        "Also re-initialise when the warm fit's mean cost per residual (body or object) exceeds this absolute value: a warm start that follows a poor previous frame passes the ratio test while still being poor (good fits of simulated frames score 0.2–0.8).",
    ),
    (
        "init.body_hypotheses",
        "Cold body starts try several global orientations (the keypoints' torso fit, the same turned to face the other way, upright facing either way along the person cloud's thinnest horizontal axis, and with the network and network.use_parts the rotation of its canonical correspondences), each fitted briefly; the lowest cost is kept. false: the torso fit (else upright) alone.",
    ),
    ("init.hypothesis_iters", "Solver iterations of each brief body hypothesis fit. Default 3."),
    (
        "init.near_tie",
        "In tracking, a cold object hypothesis whose cost is within this fraction of the lowest counts as equivalent (near-symmetric objects); among equivalents the one nearest the previous frame's rotation is kept. Default 0.1.",
    ),
    (
        "init.prefer_upright",
        "On a first cold start, when the lowest-cost object hypothesis is upside down or on its side (template vertical more than 90° from the world's) and one within near_tie of its cost is upright, the lowest upright one is kept (nearly end-symmetric objects; objects start a sequence standing; world y is the vertical). The network's orientation, within network.rotation_tolerance, comes first. Default true.",
    ),
    (
        "init.warm_start",
        "Whether a frame starts from the previous frame's fit (tracking). false: every frame is fitted on its own from a cold start, as the paper's per-frame evaluation. Default true.",
    ),
    (
        "network.rotation_hypothesis",
        "Whether the rotation of the mean predicted axes joins the cold start's object hypotheses (the orientation term's off switch; also off when axes_max_dist = 0). Default true.",
    ),
    (
        "network.use_parts",
        "Whether the predicted part probabilities weight the correspondence term (the largest probability as confidence). false: every correspondence has confidence 1. Default true.",
    ),
    (
        "sampling.max_body_points",
        "Maximum person scan points used per frame (deterministic stride subsampling).",
    ),
    ("sampling.max_object_points", "Maximum object scan points used per frame."),
    (
        "network.body_points",
        "Observed person points queried (and used by the correspondence term). Default 3000.",
    ),
    (
        "network.object_points",
        "Observed object points queried (orientation and contacts only). Default 1000.",
    ),
    ("network.grid_res", "Object distance grid nodes per axis (≥ 2). Default 28 (21952 queries)."),
    (
        "network.grid_margin",
        "Margin added around the object grid box on every side, metres. Default 0.05.",
    ),
    (
        "network.object_samples",
        "Template surface samples in the object distance term. Default 500.",
    ),
    (
        "network.max_body_dist",
        "Person points whose predicted body distance exceeds this (metres) are not used by the correspondence term (the network says they are not on the person). Default 0.1.",
    ),
    (
        "network.corr_vector_below",
        "Below this predicted body distance (metres) the correspondence residual is the full 3-D offset `p − M(c)`; above, it is `(‖p − M(c)‖ − d) · û` (BEHAVE's `corr`). Default 0.01.",
    ),
    (
        "network.axes_max_dist",
        "Query points predicted closer than this to the object (metres) enter the mean predicted axes (BEHAVE: 0.02). Default 0.02; 0 disables the orientation hypothesis.",
    ),
    (
        "network.contact_dist",
        "Query points predicted closer than this to both surfaces (metres) are contact candidates (BEHAVE's 2 cm rule). Default 0.02.",
    ),
    (
        "network.rotation_tolerance",
        "A cold start keeps the object rotation from the predicted axes when its cost is within this fraction of the best principal-axis hypothesis (symmetric objects leave several rotations with near-equal costs; the network's answer breaks the tie). Default 0.05.",
    ),
    (
        "network.diffused_res",
        "Resolution of the diffused body (nodes per axis) used to pose canonical correspondences. Default 64 (BEHAVE's `VolumetricSMPL`).",
    ),
];

/// Comments of leaf keys that recur in many tables, keyed by the last path segment.
const LEAF_DOCS: &[(&str, &str)] = &[
    ("weight", "Weight w_t >= 0 of the term (0 disables it)."),
    (
        "loss",
        "Robust loss on each residual group: kind = \"l2\", \"huber\" (delta) or \"geman_mcclure\" (sigma).",
    ),
    ("kind", "Loss kind: l2, huber or geman_mcclure."),
    ("sigma", "Geman-McClure scale sigma > 0 (residual units)."),
    ("delta", "Huber threshold delta > 0 where the loss turns linear (residual units)."),
];

/// The comment of `path`: [`FIELD_DOCS`], else [`LEAF_DOCS`] by the last segment.
fn doc(path: &str) -> Option<&'static str> {
    FIELD_DOCS.iter().find(|(p, _)| *p == path).map(|(_, d)| *d).or_else(|| {
        let last = path.rsplit('.').next().unwrap_or(path);
        LEAF_DOCS.iter().find(|(p, _)| *p == last).map(|(_, d)| *d)
    })
}

fn comment(out: &mut String, path: &str) {
    let text =
        doc(path).map(str::to_string).unwrap_or_else(|| format!("`{path}` (see crates/fit)."));
    out.push_str(&format!("# {text}\n"));
}

fn scalar(v: &Value) -> anyhow::Result<String> {
    Ok(match v {
        Value::Bool(b) => b.to_string(),
        Value::Number(n) if n.is_f64() => {
            let x = n.as_f64().unwrap_or(0.0);
            if x.fract() == 0.0 && x.abs() < 1e15 { format!("{x:.1}") } else { format!("{x}") }
        }
        Value::Number(n) => n.to_string(),
        Value::String(s) => serde_json::to_string(s)?,
        Value::Array(a) => {
            let items: anyhow::Result<Vec<String>> = a.iter().map(scalar).collect();
            format!("[{}]", items?.join(", "))
        }
        Value::Null | Value::Object(_) => anyhow::bail!("not a TOML scalar"),
    })
}

fn table(out: &mut String, path: &str, map: &serde_json::Map<String, Value>) -> anyhow::Result<()> {
    let key = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
    for (k, v) in map {
        match v {
            Value::Object(_) => {}
            Value::Null => {
                comment(out, &key(k));
                out.push_str(&format!("# {k} = (unset)\n"));
            }
            _ => {
                comment(out, &key(k));
                out.push_str(&format!("{k} = {}\n", scalar(v)?));
            }
        }
    }
    for (k, v) in map {
        if let Value::Object(m) = v {
            out.push('\n');
            comment(out, &key(k));
            out.push_str(&format!("[{}]\n", key(k)));
            table(out, &key(k), m)?;
        }
    }
    Ok(())
}

/// The configuration as commented TOML (parses back to the same configuration).
pub fn commented(cfg: &behave_fit::FitConfig) -> anyhow::Result<String> {
    let v = serde_json::to_value(cfg).context("serialising the configuration")?;
    let map = v.as_object().context("the configuration is not a table")?;
    let mut out = String::from(
        "# behave track: fitting configuration (the defaults). Pass an edited copy with\n\
         # --config FILE.toml; missing fields take these defaults, an empty file means all of them.\n",
    );
    table(&mut out, "", map)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths(prefix: &str, v: &Value, out: &mut Vec<String>) {
        if let Value::Object(m) = v {
            for (k, x) in m {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                out.push(p.clone());
                paths(&p, x, out);
            }
        }
    }

    #[test]
    fn round_trips_to_the_defaults() {
        let cfg = behave_fit::FitConfig::default();
        let text = commented(&cfg).unwrap();
        assert_eq!(behave_fit::FitConfig::parse(&text, true).unwrap(), cfg, "{text}");
        // A comment line directly above every key and table header.
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if !l.is_empty() && !l.starts_with('#') {
                assert!(i > 0 && lines[i - 1].starts_with("# "), "no comment above `{l}`");
            }
        }
    }

    #[test]
    fn every_default_field_is_documented() {
        let mut all = Vec::new();
        paths("", &serde_json::to_value(behave_fit::FitConfig::default()).unwrap(), &mut all);
        let missing: Vec<&String> = all.iter().filter(|p| doc(p).is_none()).collect();
        assert!(missing.is_empty(), "fields without a comment in FIELD_DOCS: {missing:?}");
    }
}
