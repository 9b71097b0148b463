//! Benchmark: rasterising a 27 720-triangle mesh (a UV sphere of radius 0.35 m at 2 m) to
//! depth/instance/face/barycentrics at 640×480, plus a distorted camera, 2048×1536, and
//! rendering into reused buffers. Run with `cargo bench -p behave-geom --bench raster`.
//!
//! Prints the median wall time and the process CPU time per run (all threads; see
//! `benches/closest_point.rs`).

use behave_geom::nalgebra::Vector3;
use behave_geom::spatial::shapes;
use behave_geom::timing::measure;
use behave_geom::{Camera, Intrinsics, Rigid, raster};

fn main() {
    let mesh = shapes::uv_sphere([0.05, -0.02, 2.0], 0.35, 100, 140);
    let pose = Rigid::from_axis_angle(&Vector3::new(0.05, 0.02, 0.0), Vector3::zeros());
    let k = Intrinsics::behave_k1().scaled(640, 480);
    let cam = Camera::new(k, pose);
    let big = Camera::new(Intrinsics::behave_k1(), pose);
    let mut kd = k;
    kd.dist = [0.5, -2.6, 0.0005, -0.0003, 1.5, 0.38, -2.4, 1.4];
    let distorted = Camera::new(kd, pose);
    let scene = [(&mesh, 1)];
    let covered = raster::render(&scene, &cam).covered().iter().filter(|&&b| b).count();
    println!(
        "raster: {} triangles, 640×480 covers {covered} pixels, {} threads",
        mesh.faces.len(),
        rayon::current_num_threads()
    );
    measure("render 640×480 pinhole", 100, || {
        std::hint::black_box(raster::render(std::hint::black_box(&scene), &cam));
    });
    measure("render 640×480 distorted", 100, || {
        std::hint::black_box(raster::render(std::hint::black_box(&scene), &distorted));
    });
    measure("render 2048×1536 pinhole", 20, || {
        std::hint::black_box(raster::render(std::hint::black_box(&scene), &big));
    });
    let mut reuse = raster::RenderBuffers::empty(0, 0);
    measure("render_into 640×480 (reused buffers)", 100, || {
        raster::render_into(std::hint::black_box(&scene), &cam, &mut reuse)
    });
    measure("render_into 2048×1536 (reused buffers)", 20, || {
        raster::render_into(std::hint::black_box(&scene), &big, &mut reuse)
    });
    measure("RenderBuffers::empty(2048, 1536) alone", 20, || {
        std::hint::black_box(raster::RenderBuffers::empty(2048, 1536));
    });
}
