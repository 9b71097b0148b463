//! Lifting one 4-view frame (decode colour JPEG + depth PNG + two masks per view, back-project,
//! fuse, median-box filter) at 640×480 and 2048×1536. Targets (issue 5, 2 cores): 30 ms and 0.3 s.
//!
//! The frame is the test fixture (box person + ball, real Date04 extrinsics) with realistic
//! image content added: noisy colour texture and a noisy background wall in the depth maps, so
//! JPEG / PNG decoding costs what real captures cost rather than what flat images cost.
//!
//! Run: `cargo bench -p behave-data --bench lift`.

#[path = "../tests/common/mod.rs"]
mod common;

use behave_data::Capture;
use behave_data::layout;
use behave_data::lift::{self, LiftCamera, LiftOptions};
use behave_data::write;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn add_texture(frame: &behave_data::Frame, k: u32, rng: &mut ChaCha8Rng) {
    let c = frame.color(k).unwrap();
    // A smooth pattern plus mild sensor noise: about 2 bits per pixel at quality 95, the size of
    // a real 2048×1536 capture JPEG (≈ 0.5–1 MB), not the worst case of white noise.
    let w = c.width as usize;
    let rgb: Vec<u8> = c
        .data
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let (x, y) = (((i / 3) % w) as f32, ((i / 3) / w) as f32);
            let s = 12.0 * ((x * 0.05).sin() * (y * 0.03).cos() + 1.0);
            (v as f32 * 0.8 + s) as u8 + rng.random_range(0..3)
        })
        .collect();
    write::write_color(&frame.color_path(k), c.width, c.height, &rgb).unwrap();
    let d = frame.depth(k).unwrap();
    let mm: Vec<u16> = d
        .data
        .iter()
        .map(|&v| if v == 0 { 3500 + rng.random_range(0..8) } else { v + rng.random_range(0..3) })
        .collect();
    write::write_depth(&frame.depth_path(k), d.width, d.height, &mm).unwrap();
}

fn bench(w: u32, h: u32, iters: usize) {
    let dir = tempfile::tempdir().unwrap();
    common::build(dir.path(), w, h);
    let cap = Capture::open(dir.path()).unwrap();
    let seq = cap.sequence(common::SEQ).unwrap();
    let frame = seq.frame(common::FRAMES[0]);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for k in 0..4 {
        add_texture(&frame, k, &mut rng);
    }
    let cams: Vec<LiftCamera> = seq.calibration().unwrap().iter().map(LiftCamera::new).collect();
    let opts = behave_data::batch::lift_options_for(&cap, &seq, &LiftOptions::default());
    let mut n = 0;
    let t = behave_geom::timing::median_secs(iters, || {
        let l = lift::lift_frame(&frame, &cams, &opts).unwrap();
        n = l.person.len() + l.object.len();
    });
    let decode = behave_geom::timing::median_secs(iters, || {
        for k in 0..4 {
            std::hint::black_box((frame.color(k).unwrap(), frame.depth(k).unwrap()));
            std::hint::black_box((frame.person_mask(k).unwrap(), frame.object_mask(k).unwrap()));
        }
    });
    let part =
        |f: &dyn Fn(u32)| behave_geom::timing::median_secs(iters, || (0..4).for_each(f)) * 1e3;
    let t_color = part(&|k| drop(std::hint::black_box(frame.color(k).unwrap())));
    let t_depth = part(&|k| drop(std::hint::black_box(frame.depth(k).unwrap())));
    let t_masks = part(&|k| {
        drop(std::hint::black_box((frame.person_mask(k).unwrap(), frame.object_mask(k).unwrap())))
    });
    println!(
        "  decode, 4 views sequential: colour {t_color:.1} ms, depth {t_depth:.1} ms, masks {t_masks:.1} ms"
    );
    let imgs: Vec<_> = (0..4)
        .map(|k| {
            (
                frame.depth(k).unwrap(),
                frame.person_mask(k).unwrap(),
                frame.object_mask(k).unwrap(),
                frame.color(k).unwrap(),
            )
        })
        .collect();
    let t_bp = behave_geom::timing::median_secs(iters, || {
        for (cam, (d, pm, om, c)) in cams.iter().zip(&imgs) {
            let masks = [pm, om];
            let clouds =
                lift::backproject_masks(&cam.rays, &cam.cam_to_world, d, masks, Some(c), [true; 2]);
            std::hint::black_box(clouds.unwrap());
        }
    });
    println!("  back-projection of 4 views (both masks), sequential: {:.1} ms", t_bp * 1e3);
    let bytes: u64 = (0..4)
        .map(|k| {
            [
                frame.color_path(k),
                frame.depth_path(k),
                frame.paths.file(&layout::person_mask_file(k)),
            ]
            .iter()
            .filter_map(|p| std::fs::metadata(p).ok())
            .map(|m| m.len())
            .sum::<u64>()
        })
        .sum();
    println!(
        "lift_frame 4 views {w}x{h}: median {:.1} ms ({n} points; sequential decode of the 16 images alone {:.1} ms, {:.1} MB on disk) on {} threads",
        t * 1e3,
        decode * 1e3,
        bytes as f64 / 1e6,
        rayon::current_num_threads()
    );
}

fn main() {
    bench(640, 480, 15);
    bench(2048, 1536, 5);
}
