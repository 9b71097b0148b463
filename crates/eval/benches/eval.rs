//! Speed of the per-frame metrics: one frame of a body-sized mesh (open body, rest pose) and a
//! box object, alignment + v2v + Chamfer at CHORE's 10k samples. `cargo bench -p behave-eval`.

use behave_eval::metrics::{FrameMeshes, align, chamfer_cm, frame_errors};
use behave_geom::spatial::shapes::uv_sphere;
use behave_geom::timing::median_secs;

fn main() {
    let body = behave_body::open::load(behave_body::Gender::Male).expect("open body");
    let posed = body.forward(&behave_body::BodyParams::zeros(&body)).expect("forward");
    let gt =
        FrameMeshes { body: body.mesh(&posed), object: uv_sphere([0.5, 0.0, 0.0], 0.2, 24, 48) };
    let mut pred = gt.clone();
    for v in pred.body.vertices.iter_mut().chain(pred.object.vertices.iter_mut()) {
        v[0] += 0.03;
    }
    let t_align = median_secs(20, || align(&[(&pred, &gt)]).map(|_| ()).unwrap_or(()));
    let t_cd = median_secs(10, || {
        chamfer_cm(&pred.body, &gt.body, 10_000, 0).ok();
    });
    let (s, so) = align(&[(&pred, &gt)]).expect("align");
    let t_frame = median_secs(5, || {
        frame_errors(&pred, &gt, &s, so, 10_000, 0).ok();
    });
    println!(
        "align (body {} + object {} vertices): {:.3} ms",
        gt.body.vertices.len(),
        gt.object.vertices.len(),
        1e3 * t_align
    );
    println!("chamfer_cm body, 10k samples per mesh: {:.3} ms", 1e3 * t_cd);
    println!(
        "frame_errors (4 Chamfer pairs aligned+unaligned, 10k samples): {:.3} ms",
        1e3 * t_frame
    );
}
