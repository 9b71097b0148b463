//! Forward pass and Jacobian timings (medians): the open body (13.7k vertices, 24 joints,
//! 10 betas) and a synthetic SMPL-sized body with pose correctives (6,900 vertices, 207 posedirs).
//! Run: `cargo bench -p behave-body --bench forward`. Single-body calls run on one thread;
//! the batch uses rayon's pool.

use behave_body::diffused::DiffusedBody;
use behave_body::synthetic::{self, SyntheticSpec};
use behave_body::{Body, BodyParams, Gender};
use behave_geom::timing::median_secs;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn params(body: &Body, seed: u64) -> BodyParams {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    BodyParams {
        pose: (0..body.pose_dim()).map(|_| r.random_range(-0.5..0.5)).collect(),
        betas: (0..body.num_betas).map(|_| r.random_range(-1.0..1.0)).collect(),
        trans: [0.0, 0.0, 2.0],
    }
}

fn bench_body(label: &str, body: &Body) {
    let p = params(body, 1);
    let all: Vec<u32> = (0..body.num_vertices() as u32).collect();
    let sub: Vec<u32> =
        (0..body.num_vertices() as u32).step_by(body.num_vertices() / 1000).collect();
    let batch: Vec<BodyParams> = (0..64).map(|s| params(body, s)).collect();
    let f = median_secs(50, || {
        std::hint::black_box(body.forward(&p).unwrap());
    });
    let b = median_secs(10, || {
        std::hint::black_box(body.forward_batch(&batch).unwrap());
    });
    let j = median_secs(20, || {
        std::hint::black_box(body.forward_jacobian(&p, &all).unwrap());
    });
    let js = median_secs(50, || {
        std::hint::black_box(body.forward_jacobian(&p, &sub).unwrap());
    });
    println!(
        "{label} ({} vertices, {} faces, {} joints, {} betas, posedirs {}):",
        body.num_vertices(),
        body.faces.len(),
        body.num_joints(),
        body.num_betas,
        !body.posedirs.is_empty()
    );
    println!("  forward                         {:8.3} ms", f * 1e3);
    println!(
        "  forward_batch(64)               {:8.3} ms ({:.3} ms per body, {} threads)",
        b * 1e3,
        b * 1e3 / 64.0,
        rayon::current_num_threads()
    );
    println!("  forward + full Jacobian (all)   {:8.3} ms", j * 1e3);
    println!("  forward + Jacobian ({} verts) {:8.3} ms", sub.len(), js * 1e3);
}

fn main() {
    let open = behave_body::open::load(Gender::Neutral);
    match &open {
        Ok(body) => bench_body("open-neutral", body),
        Err(e) => {
            println!("open body unavailable ({e}); synthetic body of the same size instead");
            bench_body("synthetic open-sized", &synthetic::body(&SyntheticSpec::open_sized()));
        }
    }
    let smpl = synthetic::body(&SyntheticSpec {
        rings: 15,
        around: 20,
        num_betas: 10,
        posedirs: true,
        max_weights: 4,
        seed: 3,
    });
    bench_body("synthetic SMPL-sized", &smpl);
    if let Ok(body) = &open {
        let mut d = None;
        let t = median_secs(1, || d = Some(DiffusedBody::with_defaults(body).unwrap()));
        let d = d.unwrap();
        let p = params(body, 2);
        let pts: Vec<[f64; 3]> = body.v_template.iter().step_by(3).copied().collect();
        let pp = median_secs(10, || {
            std::hint::black_box(d.pose_points(&pts, &p).unwrap());
        });
        let pj = median_secs(5, || {
            std::hint::black_box(d.pose_points_jacobian(&pts, &p).unwrap());
        });
        println!("diffused open-neutral (64^3):");
        println!("  build                           {:8.1} ms", t * 1e3);
        println!("  pose_points ({} pts)          {:8.3} ms", pts.len(), pp * 1e3);
        println!("  pose_points_jacobian ({} pts) {:8.3} ms", pts.len(), pj * 1e3);
    }
}
