//! The converter: wheel → three compact variant assets (`open-{male,female,neutral}.bin`) plus
//! `NOTICE`. Samples adult phenotypes per variant (seeded), T-poses each sample, fits a PCA
//! shape space on the vertices and joints together, quantises it, fits the sparse joint
//! regressor to the stored space and derives part labels and BODY_25 keypoints.

use super::asset::{self, OpenAsset};
use super::error::{OpenError, Result};
use super::shape::{AdultShapes, Phenotype, Population};
use super::{annot, pca, rig, topology, tpose, wheel};
use rand::SeedableRng;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Settings of a build (defaults are the committed asset's).
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// Training samples per variant.
    pub num_train: usize,
    /// Held-out samples per variant (error report).
    pub num_test: usize,
    /// Smallest number of betas.
    pub min_betas: usize,
    /// Largest number of betas (used when the target error is not met earlier).
    pub max_betas: usize,
    /// Target held-out mean vertex error, millimetres.
    pub target_mm: f64,
    /// Seed of the phenotype sampler.
    pub seed: u64,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            num_train: 800,
            num_test: 200,
            min_betas: 10,
            max_betas: 16,
            target_mm: 1.0,
            seed: 2022,
        }
    }
}

/// What one variant's build measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VariantReport {
    /// `open-male`, ...
    pub name: String,
    /// Written file.
    pub file: PathBuf,
    /// Compressed asset size, bytes.
    pub bytes: usize,
    /// Number of betas kept.
    pub num_betas: usize,
    /// Fraction of the training variance the kept betas explain.
    pub explained_variance: f64,
    /// Held-out mean vertex reconstruction error (stored precision), mm.
    pub mean_vertex_error_mm: f64,
    /// Held-out 99th percentile of vertex errors, mm.
    pub p99_vertex_error_mm: f64,
    /// Held-out maximum vertex error, mm.
    pub max_vertex_error_mm: f64,
    /// Held-out mean joint reconstruction error, mm.
    pub mean_joint_error_mm: f64,
    /// Max |regressor(v(β)) − J(β)| over random β ~ N(0, 1), mm (exactness in the PCA space).
    pub regressor_max_residual_mm: f64,
    /// Mean |regressor(true sample vertices) − true sample joints| on held-out samples, mm.
    pub regressor_sample_error_mm: f64,
    /// Template height (max y − min y) at betas = 0, metres.
    pub height_m: f64,
}

/// What the whole build produced.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BuildReport {
    /// Mesh vertices.
    pub num_vertices: usize,
    /// Mesh triangles.
    pub num_triangles: usize,
    /// Edges used by one triangle (0 = closed).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles (0 = edge-manifold).
    pub nonmanifold_edges: usize,
    /// Macro-detail targets read.
    pub num_targets: usize,
    /// Per variant.
    pub variants: Vec<VariantReport>,
    /// The written NOTICE file.
    pub notice: PathBuf,
}

fn flat(v: &[[f64; 3]]) -> impl Iterator<Item = f64> + '_ {
    v.iter().flatten().copied()
}

/// Builds the three variants from the anny 0.6.2 wheel with default options.
pub fn build_from_wheel(wheel: &Path, out_dir: &Path) -> Result<BuildReport> {
    build_with(wheel, out_dir, &BuildOptions::default())
}

/// Builds the three variants with explicit options.
pub fn build_with(wheel_path: &Path, out_dir: &Path, opt: &BuildOptions) -> Result<BuildReport> {
    if opt.num_test == 0
        || opt.min_betas == 0
        || opt.min_betas > opt.max_betas
        || opt.num_train <= opt.max_betas
    {
        return Err(OpenError::Build(format!(
            "bad options: need num_test >= 1, 1 <= min_betas <= max_betas < num_train, got {opt:?}"
        )));
    }
    let mut wh = wheel::Wheel::open(wheel_path)?;
    let obj_entry = "3dobjs/base.obj";
    let mesh = wheel::parse_obj(&wh.read_text(obj_entry)?, obj_entry)?;
    let topo = topology::build(&mesh, topology::TopologyOptions { eyes: true, tongue: true })?;
    let (boundary_edges, _, nonmanifold_edges) = topology::edge_stats(&topo.triangles);
    let rig_entry = "rigs/standard/rig.cmu_mb.json";
    let rig_bones = wheel::parse_rig(&wh.read_text(rig_entry)?, rig_entry)?;
    rig::check_tree(&rig_bones)?;
    let heads = rig::head_regressors(&rig_bones, &mesh)?;
    let w_entry = "rigs/standard/weights.cmu_mb.json";
    let raw_w = wheel::parse_weights(&wh.read_text(w_entry)?, w_entry)?;
    let weights = rig::merged_weights(&raw_w, &topo.base_index, mesh.vertices.len(), 1e-4)?;
    let mut remap = vec![u32::MAX; mesh.vertices.len()];
    for (new, &old) in topo.base_index.iter().enumerate() {
        remap[old as usize] = new as u32;
    }
    let eye_ids = |g: &str| -> Vec<u32> {
        mesh.group_vertices(g)
            .unwrap_or_default()
            .into_iter()
            .map(|b| remap[b as usize])
            .filter(|&i| i != u32::MAX)
            .collect()
    };
    let eyes = [eye_ids("helper-l-eye"), eye_ids("helper-r-eye")];
    let shapes = AdultShapes::load(&mut wh, mesh.vertices.clone())?;
    std::fs::create_dir_all(out_dir)
        .map_err(|source| OpenError::Io { path: out_dir.to_path_buf(), source })?;
    let ctx = Ctx {
        topo: &topo,
        heads: &heads,
        weights: &weights,
        shapes: &shapes,
        eyes: [&eyes[0], &eyes[1]],
    };
    let mut variants = Vec::new();
    for (i, (pop, name)) in [
        (Population::Male, "open-male"),
        (Population::Female, "open-female"),
        (Population::Mixed, "open-neutral"),
    ]
    .into_iter()
    .enumerate()
    {
        variants.push(ctx.variant(pop, name, opt.seed + i as u64, opt, out_dir)?);
    }
    let report = BuildReport {
        num_vertices: topo.num_vertices(),
        num_triangles: topo.triangles.len(),
        boundary_edges,
        nonmanifold_edges,
        num_targets: shapes.num_targets(),
        variants,
        notice: out_dir.join("NOTICE"),
    };
    write(&report.notice, super::notice::text(&report, opt).as_bytes())?;
    Ok(report)
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    behave_jobs::atomic_write(path, bytes).map_err(|e| OpenError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })
}

struct Ctx<'a> {
    topo: &'a topology::Topology,
    heads: &'a [Vec<(u32, f64)>],
    weights: &'a [Vec<(u16, f64)>],
    shapes: &'a AdultShapes,
    eyes: [&'a [u32]; 2],
}

impl Ctx<'_> {
    /// One T-posed sample: `[vertices (3V); joints (72)]`.
    fn sample(&self, p: &Phenotype) -> Vec<f64> {
        let rest = self.shapes.rest_positions(p);
        let joints = rig::regress(self.heads, &rest);
        let verts = self.topo.positions(&rest);
        let rots = tpose::tpose_rotations(&joints);
        let (pv, pj) = tpose::skin(&verts, &joints, self.weights, &rots);
        flat(&pv).chain(flat(&pj)).collect()
    }

    fn variant(
        &self,
        pop: Population,
        name: &str,
        seed: u64,
        opt: &BuildOptions,
        out_dir: &Path,
    ) -> Result<VariantReport> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let phen: Vec<Phenotype> =
            (0..opt.num_train + opt.num_test).map(|_| Phenotype::sample(pop, &mut rng)).collect();
        let samples: Vec<Vec<f64>> = phen.par_iter().map(|p| self.sample(p)).collect();
        let (train, test) = samples.split_at(opt.num_train);
        let full = pca::fit(train, opt.max_betas)?;
        let nv = self.topo.num_vertices();
        let mut k = opt.max_betas;
        for kk in opt.min_betas..=opt.max_betas {
            let errs = vertex_errors(&full, kk, test, nv);
            if mean(&errs) * 1e3 <= opt.target_mm {
                k = kk;
                break;
            }
        }
        let mut a = quantise(&full, k, nv, name);
        a.faces = self.topo.triangles.iter().map(|t| t.map(|i| i as u16)).collect();
        a.weights = self
            .weights
            .iter()
            .map(|w| w.iter().map(|&(j, x)| (j as u8, x as f32)).collect())
            .collect();
        // Measure in stored precision: project with the float basis, reconstruct from storage.
        let stored = dequantised(&a);
        let (mut verr, mut jerr, mut rerr) = (Vec::new(), Vec::new(), Vec::new());
        for s in test {
            let betas = &full.project(s)[..k];
            let r = stored.reconstruct(betas);
            for (i, e) in per_point(&r, s).into_iter().enumerate() {
                if i < nv { verr.push(e) } else { jerr.push(e) }
            }
        }
        a.j_regressor = fit_regressor(&stored, nv, k)?;
        for s in test {
            let (v, j) = s.split_at(3 * nv);
            let jr = apply_regressor(&a.j_regressor, v);
            rerr.extend(per_point(&jr, j));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        let mut max_res = 0.0f64;
        for _ in 0..100 {
            let b: Vec<f64> = (0..k).map(|_| super::shape::normal(&mut rng)).collect();
            let r = stored.reconstruct(&b);
            let (v, j) = r.split_at(3 * nv);
            let jr = apply_regressor(&a.j_regressor, v);
            max_res = per_point(&jr, j).into_iter().fold(max_res, f64::max);
        }
        let tv: Vec<[f64; 3]> = a.v_template.iter().map(|p| p.map(f64::from)).collect();
        a.parts = annot::part_labels(self.weights)?;
        a.keypoints = annot::body25(&tv, &a.parts, self.eyes)?;
        let ys = tv.iter().map(|p| p[1]);
        let height = ys.clone().fold(f64::MIN, f64::max) - ys.fold(f64::MAX, f64::min);
        verr.sort_by(f64::total_cmp);
        let mut rep = VariantReport {
            name: name.to_string(),
            file: out_dir.join(format!("{name}.bin")),
            bytes: 0,
            num_betas: k,
            explained_variance: full.explained[..k].iter().sum(),
            mean_vertex_error_mm: mean(&verr) * 1e3,
            p99_vertex_error_mm: verr[(verr.len() - 1) * 99 / 100] * 1e3,
            max_vertex_error_mm: verr.last().copied().unwrap_or(0.0) * 1e3,
            mean_joint_error_mm: mean(&jerr) * 1e3,
            regressor_max_residual_mm: max_res * 1e3,
            regressor_sample_error_mm: mean(&rerr) * 1e3,
            height_m: height,
        };
        a.metadata = super::notice::metadata(&rep, pop, opt, full.std[..k].to_vec());
        let bytes = asset::encode(&a)?;
        rep.bytes = bytes.len();
        write(&rep.file, &bytes)?;
        Ok(rep)
    }
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() { 0.0 } else { x.iter().sum::<f64>() / x.len() as f64 }
}

/// Euclidean distance per 3-D point between two flat vectors.
fn per_point(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.chunks_exact(3)
        .zip(b.chunks_exact(3))
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .collect()
}

fn vertex_errors(p: &pca::Pca, k: usize, test: &[Vec<f64>], nv: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for s in test {
        let b = &p.project(s)[..k];
        let r = p.reconstruct(b);
        out.extend(per_point(&r[..3 * nv], &s[..3 * nv]));
    }
    out
}

/// Stores the first `k` components: f32 template and joints, i16 vertex directions.
fn quantise(p: &pca::Pca, k: usize, nv: usize, name: &str) -> OpenAsset {
    let d = p.mean.len();
    let tri = |x: &[f64]| -> Vec<[f32; 3]> {
        x.chunks_exact(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect()
    };
    let scale: Vec<f32> = (0..k)
        .map(|kk| {
            let m = p.dirs[kk][..3 * nv].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            (m / 32767.0).max(1e-12) as f32
        })
        .collect();
    let mut shapedirs_q = vec![0i16; 3 * nv * k];
    for r in 0..3 * nv {
        for kk in 0..k {
            let q = (p.dirs[kk][r] / scale[kk] as f64).round().clamp(-32767.0, 32767.0);
            shapedirs_q[r * k + kk] = q as i16;
        }
    }
    let mut j_shapedirs = vec![0f32; (d - 3 * nv) * k];
    for r in 0..d - 3 * nv {
        for kk in 0..k {
            j_shapedirs[r * k + kk] = p.dirs[kk][3 * nv + r] as f32;
        }
    }
    let faces = Vec::new();
    OpenAsset {
        name: name.to_string(),
        metadata: String::new(),
        v_template: tri(&p.mean[..3 * nv]),
        faces,
        num_betas: k,
        scale,
        shapedirs_q,
        weights: Vec::new(),
        j_regressor: Vec::new(),
        j_template: tri(&p.mean[3 * nv..]),
        j_shapedirs,
        parts: Vec::new(),
        keypoints: Vec::new(),
    }
}

/// The stored basis back in f64, as a [`pca::Pca`] over `[vertices; joints]`.
fn dequantised(a: &OpenAsset) -> pca::Pca {
    let k = a.num_betas;
    let nv = a.v_template.len();
    let mean: Vec<f64> =
        a.v_template.iter().chain(&a.j_template).flatten().map(|&x| x as f64).collect();
    let dirs = (0..k)
        .map(|kk| {
            let v = (0..3 * nv).map(|r| a.shapedir(r * k + kk));
            let j = (0..a.j_shapedirs.len() / k).map(|r| a.j_shapedirs[r * k + kk] as f64);
            v.chain(j).collect()
        })
        .collect();
    pca::Pca { mean, dirs, std: vec![1.0; k], explained: vec![0.0; k] }
}

/// Number of candidate vertices per joint regressor row: twice the constraint count.
fn num_candidates(k: usize) -> usize {
    (2 * (3 * (k + 1) + 1)).max(48)
}

/// Fits each joint's sparse regressor row to the stored template and directions (see
/// [`pca::regressor_row`]) over the joint's nearest template vertices.
fn fit_regressor(stored: &pca::Pca, nv: usize, k: usize) -> Result<Vec<Vec<(u16, f32)>>> {
    let nj = (stored.mean.len() - 3 * nv) / 3;
    let pt = |x: &[f64], i: usize| [x[3 * i], x[3 * i + 1], x[3 * i + 2]];
    (0..nj)
        .into_par_iter()
        .map(|j| {
            let jt = pt(&stored.mean[3 * nv..], j);
            let mut order: Vec<(f64, usize)> = (0..nv)
                .map(|i| {
                    let p = pt(&stored.mean, i);
                    ((0..3).map(|c| (p[c] - jt[c]).powi(2)).sum(), i)
                })
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0));
            let cand: Vec<usize> = order.iter().take(num_candidates(k)).map(|x| x.1).collect();
            let mut xs = vec![cand.iter().map(|&i| pt(&stored.mean, i)).collect::<Vec<_>>()];
            let mut js = vec![jt];
            for d in &stored.dirs {
                xs.push(cand.iter().map(|&i| pt(d, i)).collect());
                js.push(pt(&d[3 * nv..], j));
            }
            let w = pca::regressor_row(&xs, &js)?;
            Ok(cand.iter().zip(w).map(|(&i, w)| (i as u16, w as f32)).collect())
        })
        .collect()
}

/// Applies stored regressor rows to flat vertex positions; returns flat joints.
fn apply_regressor(reg: &[Vec<(u16, f32)>], v: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(3 * reg.len());
    for row in reg {
        let mut p = [0.0; 3];
        for &(i, w) in row {
            for c in 0..3 {
                p[c] += w as f64 * v[3 * i as usize + c];
            }
        }
        out.extend(p);
    }
    out
}
