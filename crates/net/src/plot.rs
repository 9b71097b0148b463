//! Training curves as a PNG (`loss.png` of a run), drawn with `plotters` and the DejaVu Sans font
//! embedded by the `dejavu` crate (licence in NOTICE): the total training loss, the validation
//! loss and each weighted loss term (distance, parts, correspondence, orientation) per epoch, on
//! a log-scale y axis with a title, axis labels and a legend.

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::train::EpochLog;

/// Width and height of [`loss_curve_png`]'s image, pixels.
pub const SIZE: (u32, u32) = (800, 480);

fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The embedded fonts are valid TrueType; a failure would only leave text undrawn.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// One curve: `(name, colour, dashed, (epoch, value) points)`.
pub type Series = (&'static str, RGBColor, bool, Vec<(f64, f64)>);

/// The series of [`loss_curve_png`], with only finite positive values (a log axis cannot show
/// the others).
pub fn loss_series(log: &[EpochLog]) -> Vec<Series> {
    type Get = fn(&EpochLog) -> Option<f32>;
    let specs: [(&str, RGBColor, bool, Get); 6] = [
        ("train total", RGBColor(30, 90, 200), false, |l| Some(l.train_loss)),
        ("validation total", RGBColor(230, 120, 20), false, |l| l.val_loss),
        ("train: distance", RGBColor(40, 160, 80), true, |l| l.train_terms.map(|t| t.distance)),
        ("train: parts", RGBColor(150, 60, 190), true, |l| l.train_terms.map(|t| t.parts)),
        ("train: correspondence", RGBColor(200, 40, 60), true, |l| {
            l.train_terms.map(|t| t.correspondence)
        }),
        ("train: orientation", RGBColor(110, 110, 110), true, |l| {
            l.train_terms.map(|t| t.orientation)
        }),
    ];
    specs
        .into_iter()
        .map(|(name, c, dashed, get)| {
            let pts: Vec<(f64, f64)> = log
                .iter()
                .filter_map(|l| get(l).map(|v| (l.epoch as f64, v as f64)))
                .filter(|(_, v)| v.is_finite() && *v > 0.0)
                .collect();
            (name, c, dashed, pts)
        })
        .filter(|s| !s.3.is_empty())
        .collect()
}

/// Renders the per-epoch losses as an 800×480 PNG (see the module doc). An empty log gives the
/// axes and title only.
pub fn loss_curve_png(log: &[EpochLog]) -> Vec<u8> {
    register_fonts();
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let series = loss_series(log);
    let vals = series.iter().flat_map(|s| s.3.iter().map(|p| p.1));
    let lo = vals.clone().fold(f64::INFINITY, f64::min);
    let hi = vals.fold(0.0, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > 0.0 { (lo * 0.8, hi * 1.25) } else { (0.01, 1.0) };
    // Raise the top of the log range so that the upper-right legend (about 18 px per series plus
    // a 16 px frame, in a ~390 px plot area) sits above the curves instead of over them.
    let band = ((series.len() as f64 * 18.0 + 16.0) / 390.0).min(0.6);
    let hi = hi * (hi / lo).powf(band / (1.0 - band));
    let last = log.iter().map(|l| l.epoch).max().unwrap_or(1).max(2) as f64;
    // Drawing into an in-memory buffer only fails on a bad layout; the image is then left partly
    // drawn rather than failing a training run.
    let _ = (|| -> Result<(), Box<dyn std::error::Error + '_>> {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Training losses ({} epochs)", log.len()),
                ("sans-serif", 24).into_font().style(FontStyle::Bold),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(1f64..last, (lo..hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("epoch")
            .y_desc("loss (weighted, log scale)")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| {
                // Shortest form: 1000, 10, 2.5, 0.01 (trailing zeros dropped).
                let t = if y.abs() >= 100.0 { format!("{y:.0}") } else { format!("{y:.4}") };
                if t.contains('.') {
                    t.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    t
                }
            })
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (name, c, dashed, pts) in &series {
            let c = *c;
            let style = c.stroke_width(if *dashed { 2 } else { 3 });
            let drawn = if *dashed {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 6, 4, style))?
            } else {
                chart.draw_series(LineSeries::new(pts.clone(), style))?
            };
            drawn.label(*name).legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
        root.present()?;
        Ok(())
    })();
    let img = image::RgbImage::from_raw(w, h, buf).unwrap_or_else(|| image::RgbImage::new(w, h));
    let mut out = std::io::Cursor::new(Vec::new());
    // Encoding an in-memory RGB buffer cannot fail for valid dimensions.
    let _ = img.write_to(&mut out, image::ImageFormat::Png);
    out.into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loss::LossValues;

    fn log(n: usize, with_terms: bool) -> Vec<EpochLog> {
        (1..=n)
            .map(|e| {
                let t = 1.0 / e as f32;
                EpochLog {
                    epoch: e,
                    train_loss: 2.0 * t,
                    val_loss: (e % 2 == 0).then_some(2.5 * t),
                    seconds: 1.0,
                    train_terms: with_terms.then_some(LossValues {
                        total: 2.0 * t,
                        distance: 0.8 * t,
                        parts: 0.6 * t,
                        correspondence: 0.4 * t,
                        orientation: 0.2 * t,
                    }),
                }
            })
            .collect()
    }

    #[test]
    fn every_loss_term_is_a_series_and_is_drawn() {
        let l = log(6, true);
        let s = loss_series(&l);
        assert_eq!(s.len(), 6);
        let counts: Vec<usize> = s.iter().map(|x| x.3.len()).collect();
        assert_eq!(counts, [6, 3, 6, 6, 6, 6]);
        assert_eq!(s[2].3[1], (2.0, (0.8f32 / 2.0) as f64));
        let img = image::load_from_memory(&loss_curve_png(&l)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), SIZE);
        for (name, c, _, _) in &s {
            let n = img
                .pixels()
                .filter(|p| (0..3).all(|k| (p[k] as i32 - [c.0, c.1, c.2][k] as i32).abs() < 20))
                .count();
            assert!(n > 30, "{name}: {n} pixels");
        }
        // Old logs (no terms) draw the totals only; an empty log still gives a PNG.
        assert_eq!(loss_series(&log(3, false)).len(), 2);
        let empty = image::load_from_memory(&loss_curve_png(&[])).unwrap();
        assert_eq!((empty.width(), empty.height()), SIZE);
    }
}
