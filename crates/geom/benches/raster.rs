//! Benchmark: rasterising a 27 720-triangle mesh (UV sphere filling about a third of the image
//! height) to depth/instance/face/barycentrics at 640×480, plus 2048×1536 and a distorted camera.
//! Run with `cargo bench -p behave-geom --bench raster`.

use behave_geom::nalgebra::Vector3;
use behave_geom::spatial::shapes;
use behave_geom::timing::median_secs;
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
    let run = |c: &Camera| {
        let mut covered = 0;
        let t = median_secs(30, || {
            let r = raster::render(std::hint::black_box(&[(&mesh, 1)]), c);
            covered = r.depth.iter().filter(|d| d.is_finite()).count();
        });
        (t, covered)
    };
    let (t640, c640) = run(&cam);
    let (tdist, _) = run(&distorted);
    let (tbig, covered) = run(&big);
    let mut reuse = raster::RenderBuffers::empty(0, 0);
    let mut into = |c: &Camera| {
        median_secs(30, || raster::render_into(std::hint::black_box(&[(&mesh, 1)]), c, &mut reuse))
    };
    let (i640, ibig) = (into(&cam), into(&big));
    let e640 = median_secs(30, || {
        std::hint::black_box(raster::RenderBuffers::empty(640, 480));
    });
    let ebig = median_secs(30, || {
        std::hint::black_box(raster::RenderBuffers::empty(2048, 1536));
    });
    let threads = rayon::current_num_threads();
    println!("raster: {} triangles, {threads} threads", mesh.faces.len());
    println!("  640×480 pinhole:     median {:.3} ms ({c640} pixels covered)", t640 * 1e3);
    println!("  640×480 distorted:   median {:.3} ms", tdist * 1e3);
    println!("  2048×1536 pinhole:   median {:.3} ms ({covered} pixels covered)", tbig * 1e3);
    println!(
        "  render_into, reused buffers: 640×480 {:.3} ms, 2048×1536 {:.3} ms",
        i640 * 1e3,
        ibig * 1e3
    );
    println!(
        "  (of which empty buffers: 640×480 {:.3} ms, 2048×1536 {:.3} ms)",
        e640 * 1e3,
        ebig * 1e3
    );
}
