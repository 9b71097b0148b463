//! Benchmark: 30k closest-point queries (`MeshIndex::closest_many`) against a 13 862-vertex /
//! 27 720-triangle UV sphere, plus BVH build and refit. Run with
//! `cargo bench -p behave-geom --bench closest_point`; prints median wall times.

use behave_geom::spatial::{MeshIndex, shapes};
use behave_geom::timing::median_secs;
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
    // Harder queries: uniform in a box twice the sphere's size.
    let far: Vec<[f32; 3]> = (0..30_000)
        .map(|_| {
            [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(1.0..3.0)]
        })
        .collect();
    let build = median_secs(10, || {
        std::hint::black_box(MeshIndex::new(&mesh).expect("index"));
    });
    let mut index = MeshIndex::new(&mesh).expect("index");
    let mut sum = 0.0f32;
    let t_near =
        median_secs(20, || sum += index.closest_many(std::hint::black_box(&near))[0].distance);
    let t_seq = median_secs(5, || {
        for q in &near {
            sum += index.closest(*q).distance;
        }
    });
    println!("  (sequential one-by-one, 30k near: {:.3} ms)", t_seq * 1e3);
    let t_far =
        median_secs(20, || sum += index.closest_many(std::hint::black_box(&far))[0].distance);
    let moved: Vec<[f32; 3]> =
        mesh.vertices.iter().map(|v| [v[0] * 1.1, v[1] + 0.01 * v[0], v[2]]).collect();
    let refit = median_secs(20, || index.refit(std::hint::black_box(&moved)).expect("refit"));
    let threads = rayon::current_num_threads();
    println!("closest_point: mesh {nv} vertices / {nf} triangles, {threads} threads");
    println!("  MeshIndex::new (BVH build):            median {:.3} ms", build * 1e3);
    println!("  30k queries near the surface (±3 cm):  median {:.3} ms", t_near * 1e3);
    println!("  30k queries uniform in 2× bbox:        median {:.3} ms", t_far * 1e3);
    println!(
        "  refit after moving all vertices:       median {:.3} ms   (checksum {sum:.1})",
        refit * 1e3
    );
}
