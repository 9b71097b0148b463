//! Benchmark: `Similarity::fit` (BEHAVE's similarity Procrustes) on 20k point pairs.
//! Run with `cargo bench -p behave-geom --bench procrustes`; prints the median wall time.

use behave_geom::nalgebra::Vector3;
use behave_geom::timing::median_secs;
use behave_geom::{Similarity, rotation};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let n = 20_000;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let src: Vec<[f64; 3]> =
        (0..n).map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect();
    let truth = Similarity {
        s: 1.2,
        r: rotation::exp(&Vector3::new(0.3, -0.2, 1.0)),
        t: Vector3::new(0.1, 0.2, 2.0),
    };
    let dst: Vec<[f64; 3]> = src
        .iter()
        .map(|p| {
            let q = truth.apply(&Vector3::new(p[0], p[1], p[2]));
            [q.x + rng.random_range(-1e-3..1e-3), q.y, q.z]
        })
        .collect();
    let mut s = 0.0;
    let t = median_secs(50, || {
        let fit =
            Similarity::fit(std::hint::black_box(&src), std::hint::black_box(&dst)).expect("fit");
        s = fit.s;
    });
    println!("procrustes: Similarity::fit on {n} points: median {:.3} ms (scale {s:.4})", t * 1e3);
}
