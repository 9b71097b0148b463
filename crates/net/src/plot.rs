//! A loss-curve PNG (train in blue, validation in orange; log-scale y) with no font dependency.

use crate::train::EpochLog;

/// Renders the per-epoch losses as a 480×320 PNG. Non-finite values are skipped.
pub fn loss_curve_png(log: &[EpochLog]) -> Vec<u8> {
    let (w, h) = (480u32, 320u32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let (x0, y0, x1, y1) = (40i64, 20i64, w as i64 - 20, h as i64 - 30);
    let axis = image::Rgb([0, 0, 0]);
    line(&mut img, x0, y1, x1, y1, axis);
    line(&mut img, x0, y0, x0, y1, axis);
    let vals: Vec<f32> = log
        .iter()
        .flat_map(|l| [l.train_loss, l.val_loss.unwrap_or(f32::NAN)])
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    if vals.is_empty() {
        return encode(&img);
    }
    let lo = vals.iter().cloned().fold(f32::INFINITY, f32::min).ln();
    let hi = vals.iter().cloned().fold(f32::NEG_INFINITY, f32::max).ln().max(lo + 1e-3);
    let n = log.len().max(2) - 1;
    let to_px = |i: usize, v: f32| -> (i64, i64) {
        let x = x0 + ((x1 - x0) as f64 * i as f64 / n as f64) as i64;
        let y = y1 - ((y1 - y0) as f64 * ((v.ln() - lo) / (hi - lo)) as f64) as i64;
        (x, y)
    };
    for (series, colour) in [(0, image::Rgb([30, 90, 200])), (1, image::Rgb([230, 120, 20]))] {
        let pts: Vec<(i64, i64)> = log
            .iter()
            .enumerate()
            .filter_map(|(i, l)| {
                let v = if series == 0 { l.train_loss } else { l.val_loss.unwrap_or(f32::NAN) };
                (v.is_finite() && v > 0.0).then(|| to_px(i, v))
            })
            .collect();
        for p in &pts {
            for dx in -2..=2 {
                for dy in -2..=2 {
                    put(&mut img, p.0 + dx, p.1 + dy, colour);
                }
            }
        }
        for seg in pts.windows(2) {
            line(&mut img, seg[0].0, seg[0].1, seg[1].0, seg[1].1, colour);
        }
    }
    encode(&img)
}

fn put(img: &mut image::RgbImage, x: i64, y: i64, c: image::Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn line(img: &mut image::RgbImage, x0: i64, y0: i64, x1: i64, y1: i64, c: image::Rgb<u8>) {
    let steps = (x1 - x0).abs().max((y1 - y0).abs()).max(1);
    for s in 0..=steps {
        let x = x0 + (x1 - x0) * s / steps;
        let y = y0 + (y1 - y0) * s / steps;
        put(img, x, y, c);
    }
}

fn encode(img: &image::RgbImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    // Encoding an in-memory RGB buffer cannot fail for valid dimensions.
    let _ = img.write_to(&mut out, image::ImageFormat::Png);
    out.into_inner()
}
