//! Benchmark: kiddo-backed `PointIndex`: 30k nearest-neighbour queries on 30k points, plus
//! 8-NN and the tree build. Run with `cargo bench -p behave-geom --bench knn`.
//!
//! Prints the median wall time and the process CPU time per run (all threads; see
//! `benches/closest_point.rs`).

use behave_geom::spatial::PointIndex;
use behave_geom::timing::median_secs;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Process CPU seconds (user + system) so far; 0 where `/proc` is unavailable.
fn cpu_secs() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    // Field 3 (state) is index 0 here, so utime (14) and stime (15) are indices 11 and 12.
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

/// Prints (median wall, CPU per run) of `f`, in ms.
fn measure(what: &str, iters: usize, mut f: impl FnMut()) {
    let wall = median_secs(iters, &mut f) * 1e3;
    let c0 = cpu_secs();
    for _ in 0..iters {
        f();
    }
    let cpu = (cpu_secs() - c0) / iters as f64 * 1e3;
    println!("  {what:<30} median {wall:8.3} ms   cpu/run {cpu:8.2} ms");
}

fn main() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut cloud = |n: usize| -> Vec<[f32; 3]> {
        (0..n)
            .map(|_| {
                [
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(1.0..3.0),
                ]
            })
            .collect()
    };
    let points = cloud(30_000);
    let queries = cloud(30_000);
    println!("knn: 30k points, 30k queries, {} threads", rayon::current_num_threads());
    measure("PointIndex::new", 20, || {
        std::hint::black_box(PointIndex::new(std::hint::black_box(&points)).expect("index"));
    });
    let index = PointIndex::new(&points).expect("index");
    let mut sum = 0usize;
    measure("nearest_many (k = 1)", 50, || {
        sum += index.nearest_many(std::hint::black_box(&queries))[0].0
    });
    measure("knn_many (k = 8)", 20, || {
        sum += index.knn_many(std::hint::black_box(&queries), 8)[0].len()
    });
    println!("  (checksum {sum})");
}
