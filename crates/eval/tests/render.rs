//! Overlay rendering of a fixture frame: the body is drawn where it projects, the background
//! elsewhere; plots of a report are valid PNGs.

mod fixture;

use behave_data::Capture;
use behave_eval::render::render_frame;
use behave_geom::nalgebra::Vector3;
use behave_geom::{Camera, Rigid};
use fixture::*;

#[test]
fn body_pixels_are_coloured_where_the_body_projects() {
    let fx = Fixture::new();
    let cap = Capture::open(&fx.root).unwrap();
    let seq = cap.sequence(SEQ).unwrap();
    let template = cap.template(OBJ).unwrap();
    let frame = seq.frame(FRAMES[0]);
    let img = render_frame(
        &seq,
        &frame,
        &fx.body,
        Some(&template),
        &fx.sequences(),
        "fit02",
        "fit01",
        false,
    )
    .unwrap();
    // k1 view plus the side view, one row.
    assert_eq!((img.width(), img.height()), (2 * W, H));
    let cam = Camera { intrinsics: intrinsics(), cam_to_world: Rigid::identity() };
    let is_body = |p: &image::Rgb<u8>| p[2] as i32 > p[0] as i32 + 10;
    let is_background = |p: &image::Rgb<u8>| p.0.iter().all(|&c| (c as i32 - 128).abs() < 12);
    // Pixels hit by projected body vertices; "interior" ones have their 4 neighbours hit too
    // (away from the silhouette and the sub-pixel fingers).
    let mut hit = std::collections::HashSet::new();
    for v in &fx.gt_body[0].vertices {
        let q = Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        if let Some([u, w]) = cam.project_world(&q) {
            hit.insert((u.round() as i64, w.round() as i64));
        }
    }
    let interior: Vec<_> = hit
        .iter()
        .filter(|&&(u, w)| {
            [(1, 0), (-1, 0), (0, 1), (0, -1)].iter().all(|(a, b)| hit.contains(&(u + a, w + b)))
        })
        .filter(|&&(u, w)| u >= 0 && w >= 0 && u < W as i64 && w < H as i64)
        .collect();
    let coloured =
        interior.iter().filter(|&&&(u, w)| is_body(img.get_pixel(u as u32, w as u32))).count();
    assert!(interior.len() > 200, "{} interior body pixels", interior.len());
    assert!(
        coloured as f64 > 0.97 * interior.len() as f64,
        "{coloured} of {} body pixels coloured",
        interior.len()
    );
    // Body colour only near the projection: no body-coloured pixel 2+ pixels from every vertex.
    for x in 0..W as i64 {
        for y in 0..H as i64 {
            if is_body(img.get_pixel(x as u32, y as u32)) {
                let near = (-2..=2).any(|a| (-2..=2).any(|b| hit.contains(&(x + a, y + b))));
                assert!(near, "body colour at {x},{y} away from the body");
            }
        }
    }
    // The object is orange at its centre's projection; the corners show the grey colour image.
    let c = fx.object_trans[0];
    let [u, w] = cam.project_world(&Vector3::new(c[0], c[1], c[2])).unwrap();
    let p = img.get_pixel(u.round() as u32, w.round() as u32);
    assert!(p[0] as i32 > p[2] as i32 + 40, "object pixel {p:?}");
    for (x, y) in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1)] {
        assert!(is_background(img.get_pixel(x, y)), "corner {x},{y}: {:?}", img.get_pixel(x, y));
    }
    // The side view (second tile) shows the body somewhere on white.
    let side_body = (W..2 * W)
        .flat_map(|x| (0..H).map(move |y| (x, y)))
        .filter(|&(x, y)| is_body(img.get_pixel(x, y)))
        .count();
    assert!(side_body > 50, "{side_body}");
    // With ground truth: a second row.
    let both = render_frame(
        &seq,
        &frame,
        &fx.body,
        Some(&template),
        &fx.sequences(),
        "fit02",
        "fit01",
        true,
    )
    .unwrap();
    assert_eq!((both.width(), both.height()), (2 * W, 2 * H));
    // A frame without prediction is an error, not a panic.
    let empty = fx._dir.path().join("none");
    assert!(
        render_frame(&seq, &frame, &fx.body, Some(&template), &empty, "x", "x", false).is_err()
    );
}

#[test]
fn plots_of_a_report_are_pngs() {
    let fx = Fixture::new();
    // Object 5 cm off in every frame: the unaligned object curve and the object bar are drawn.
    let pred = fx._dir.path().join("pred");
    for (i, f) in FRAMES.iter().enumerate() {
        let mut obj = fx.gt_object[i].clone();
        obj.vertices.iter_mut().for_each(|v| v[1] += 0.05);
        write_prediction(&pred, f, "ours", &fx.gt_body[i], &obj);
    }
    let mut cfg = behave_eval::EvalConfig::new(&pred, &fx.root, "ours");
    cfg.chamfer_samples = 200;
    let r = behave_eval::evaluate(&cfg).unwrap();
    let json = serde_json::to_string(&r).unwrap();
    let back: behave_eval::Report = serde_json::from_str(&json).unwrap();
    // Orange-ish pixels (object series) well above the x axis (y = 330): red high, blue low.
    let orange = |img: &image::RgbImage| {
        img.enumerate_pixels()
            .filter(|(_, y, p)| *y < 300 && p[0] > 200 && p[2] < 160 && p[1] > 100)
            .count()
    };
    for png in
        [behave_eval::plot::frame_curves_png(&back), behave_eval::plot::object_bars_png(&back)]
    {
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (900, 360));
        assert!(orange(&img) > 50, "{}", orange(&img));
    }
}
