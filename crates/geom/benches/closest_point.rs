//! Benchmark: 30k closest-point queries (`MeshIndex::closest_many`) against a 13 862-vertex /
//! 27 720-triangle UV sphere, plus BVH build and refit. Run with
//! `cargo bench -p behave-geom --bench closest_point`.
//!
//! Prints the median wall time (`behave_geom::timing::median_secs`) and, because the build
//! machine is shared, the process CPU time per run (all threads, from `/proc/self/stat`): on an
//! otherwise idle machine the wall time is about CPU time / threads.

use behave_geom::spatial::{MeshIndex, shapes};
use behave_geom::timing::measure;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let mesh = shapes::uv_sphere([0.0, 0.0, 2.0], 0.5, 100, 140);
    let (nv, nf) = (mesh.vertices.len(), mesh.faces.len());
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // Fitting-like queries: surface samples displaced by up to ±3 cm.
    let near: Vec<[f32; 3]> = mesh
        .sample_surface(30_000, 1)
        .points
        .iter()
        .map(|p| p.map(|c| c + rng.random_range(-0.03..0.03)))
        .collect();
    // Hard queries: uniform in a box twice the sphere's size (many deep inside, where every
    // triangle is almost equally far).
    let far: Vec<[f32; 3]> = (0..30_000)
        .map(|_| {
            [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(1.0..3.0)]
        })
        .collect();
    let threads = rayon::current_num_threads();
    println!("closest_point: mesh {nv} vertices / {nf} triangles, {threads} threads");
    measure("MeshIndex::new (BVH build)", 10, || {
        std::hint::black_box(MeshIndex::new(&mesh).expect("index"));
    });
    let mut index = MeshIndex::new(&mesh).expect("index");
    let mut sum = 0.0f32;
    measure("closest_many, 30k near the surface (±3 cm)", 30, || {
        sum += index.closest_many(std::hint::black_box(&near))[0].distance
    });
    measure("closest one by one, same 30k", 5, || {
        for q in &near {
            sum += index.closest(*q).distance;
        }
    });
    measure("closest_many, 30k uniform in 2× bbox", 3, || {
        sum += index.closest_many(std::hint::black_box(&far))[0].distance
    });
    let moved: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|v| [v[0] * 1.1, v[1] + 0.01 * v[0], v[2]]).collect();
    measure("refit after moving all vertices", 30, || {
        index.refit(std::hint::black_box(&moved)).expect("refit")
    });
    println!("  (checksum {sum:.1})");
}
