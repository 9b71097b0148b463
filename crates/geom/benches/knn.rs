//! Benchmark: kiddo-backed `PointIndex`: 30k nearest-neighbour queries on 30k points, plus
//! 8-NN and the tree build. Run with `cargo bench -p behave-geom --bench knn`.
//!
//! Prints the median wall time and the process CPU time per run (all threads; see
//! `benches/closest_point.rs`).

use behave_geom::spatial::PointIndex;
use behave_geom::timing::measure;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
