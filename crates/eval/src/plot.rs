//! Figures of evaluation reports, drawn with `plotters` (bitmap backend) and the DejaVu Sans font
//! embedded by the `dejavu` crate (licence in NOTICE; no system fonts, nothing fetched):
//!
//! - [`frame_curves_png`]: per-frame errors, one panel for the body and one for the object, every
//!   method on the same axes (solid: aligned v2v; dotted: the symmetry-aware object v2v when the
//!   report carries one);
//! - [`object_bars_png`]: mean aligned body and object v2v per object, named by object;
//! - [`error_cdf_png`]: the cumulative distribution of the per-frame aligned v2v, per method.
//!
//! Every error is in centimetres. The figures read [`MethodErrors`], which is built from a
//! [`Report`] or from its JSON (so fields added to the report later, such as a symmetry-aware
//! object error, are picked up by name without this module depending on them).

use plotters::prelude::*;
use plotters::style::FontStyle;
use serde_json::Value;

use crate::evaluate::Report;

/// Registers the embedded DejaVu Sans (regular and bold) as plotters' `sans-serif` family. Safe
/// to call many times; every drawing function of this crate calls it.
pub fn register_fonts() {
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

/// Colour of the `k`-th method (blue, orange, green, purple, ...).
pub fn method_colour(k: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(40, 100, 220),
        RGBColor(235, 130, 20),
        RGBColor(40, 160, 80),
        RGBColor(150, 60, 190),
        RGBColor(120, 120, 120),
        RGBColor(200, 40, 60),
        RGBColor(20, 170, 190),
        RGBColor(170, 140, 20),
    ];
    C[k % C.len()]
}

/// One scored frame of one method (centimetres).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRow {
    /// `<sequence>/<frame>`.
    pub label: String,
    /// Object category of the frame.
    pub object: String,
    /// Body v2v after the frame's alignment.
    pub smpl: f64,
    /// Object v2v after the frame's alignment.
    pub obj: f64,
    /// Symmetry-aware object v2v after alignment, when the report has one (a key of the frame's
    /// `errors` starting with `obj_v2v_sym`).
    pub obj_sym: Option<f64>,
}

/// The per-frame errors of one method, the input of every figure.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodErrors {
    /// Method name shown in legends.
    pub name: String,
    /// Scored frames in report order.
    pub frames: Vec<FrameRow>,
}

impl MethodErrors {
    /// The scored frames of a report.
    pub fn from_report(name: &str, report: &Report) -> Self {
        let v = serde_json::to_value(report).unwrap_or(Value::Null);
        Self::from_json(name, &v).unwrap_or(Self { name: name.into(), frames: Vec::new() })
    }

    /// The scored frames of an evaluation JSON (docs/eval_json.md): every `per_frame` record with
    /// `errors`. Errors when `per_frame` is missing or a scored frame lacks a v2v field.
    pub fn from_json(name: &str, v: &Value) -> Result<Self, String> {
        let recs = v
            .get("per_frame")
            .and_then(Value::as_array)
            .ok_or_else(|| "evaluation JSON: no `per_frame` list".to_string())?;
        let mut frames = Vec::new();
        for (i, r) in recs.iter().enumerate() {
            let Some(e) = r.get("errors").filter(|e| e.is_object()) else { continue };
            let num = |k: &str| {
                e.get(k)
                    .and_then(Value::as_f64)
                    .ok_or_else(|| format!("evaluation JSON: per_frame[{i}].errors.{k} missing"))
            };
            let text = |k: &str| r.get(k).and_then(Value::as_str).unwrap_or("?").to_string();
            let obj_sym = e.as_object().and_then(|m| {
                let mut keys: Vec<&String> =
                    m.keys().filter(|k| k.starts_with("obj_v2v_sym")).collect();
                // Prefer an aligned variant over a world-frame one.
                keys.sort_by_key(|k| (k.contains("unaligned"), !k.contains("aligned")));
                keys.first().and_then(|k| m[*k].as_f64())
            });
            frames.push(FrameRow {
                label: format!("{}/{}", text("sequence"), text("frame")),
                object: text("object"),
                smpl: num("smpl_v2v_aligned")?,
                obj: num("obj_v2v_aligned")?,
                obj_sym,
            });
        }
        Ok(Self { name: name.into(), frames })
    }
}

fn err(e: impl std::fmt::Display) -> String {
    format!("drawing a figure: {e}")
}

/// Draws into an RGB buffer of `w × h` and encodes it as PNG.
fn draw_png(
    w: u32,
    h: u32,
    f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<Vec<u8>, String> {
    register_fonts();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        f(&root)?;
        root.present().map_err(err)?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| err("buffer size"))?;
    crate::render::encode_png(&img)
}

/// A y range from 0 to a little above the largest finite value (at least `floor`).
fn y_top(vals: impl Iterator<Item = f64>, floor: f64) -> f64 {
    let m = vals.filter(|v| v.is_finite()).fold(0.0, f64::max);
    (m * 1.1).max(floor)
}

/// The factor by which a linear y range is raised so that an upper-right legend of `rows`
/// entries (about 18 px each plus a 16 px frame) stays above the data in a plot area of
/// `plot_h` pixels: the data keep the lower part, the legend the band above it.
fn legend_headroom(rows: usize, plot_h: f64) -> f64 {
    let band = (rows as f64 * 18.0 + 16.0) / plot_h;
    1.0 / (1.0 - band.min(0.6))
}

/// Per-frame error curves of one or more methods: 1000×640 PNG with a title, two panels (body
/// v2v, object v2v; aligned, cm) over the frame index, one line per method plus a dotted
/// symmetry-aware object line where present, and a legend. The x axis counts each method's
/// scored frames in report order (methods scored on the same frames line up).
pub fn frame_curves_png(methods: &[MethodErrors]) -> Result<Vec<u8>, String> {
    draw_png(1000, 640, |root| {
        let names: Vec<&str> = methods.iter().map(|m| m.name.as_str()).collect();
        let title = format!("Per-frame error: {}", names.join(" vs "));
        let root = root
            .titled(&title, ("sans-serif", 26).into_font().style(FontStyle::Bold))
            .map_err(err)?;
        let panels = root.split_evenly((2, 1));
        let n = methods.iter().map(|m| m.frames.len()).max().unwrap_or(0).max(2);
        let first = methods.iter().flat_map(|m| m.frames.first()).next();
        let xdesc = match first {
            Some(f) => format!("frame index (scored frames in report order; 0 = {})", f.label),
            None => "frame index".to_string(),
        };
        type Get = fn(&FrameRow) -> Option<f64>;
        let specs: [(&str, Get, Option<Get>); 2] = [
            ("Body (SMPL) v2v after per-frame alignment", |f| Some(f.smpl), None),
            ("Object v2v after per-frame alignment", |f| Some(f.obj), Some(|f| f.obj_sym)),
        ];
        for (area, (label, get, sym)) in panels.iter().zip(specs) {
            let top = y_top(
                methods.iter().flat_map(|m| {
                    m.frames.iter().flat_map(move |f| [get(f), sym.and_then(|s| s(f))]).flatten()
                }),
                1.0,
            );
            let rows = methods.len() * if sym.is_some() { 2 } else { 1 };
            // Each panel is ~300 px high, of which ~220 px are the plot area.
            let top = top * legend_headroom(rows, 220.0);
            let mut chart = ChartBuilder::on(area)
                .caption(label, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0f64..(n - 1) as f64, 0f64..top)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(xdesc.as_str())
                .x_labels((n - 1).clamp(2, 20))
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_desc("error (cm)")
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for (k, m) in methods.iter().enumerate() {
                let c = method_colour(k);
                let pts: Vec<(f64, f64)> = m
                    .frames
                    .iter()
                    .enumerate()
                    .filter_map(|(i, f)| get(f).map(|v| (i as f64, v)))
                    .collect();
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(err)?
                    .label(format!("{} (mean {:.2} cm)", m.name, mean(pts.iter().map(|p| p.1))))
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(err)?;
                if let Some(s) = sym {
                    let sp: Vec<(f64, f64)> = m
                        .frames
                        .iter()
                        .enumerate()
                        .filter_map(|(i, f)| s(f).map(|v| (i as f64, v)))
                        .collect();
                    if !sp.is_empty() {
                        chart
                            .draw_series(DashedLineSeries::new(sp.clone(), 3, 4, c.stroke_width(2)))
                            .map_err(err)?
                            .label(format!(
                                "{}, symmetry-aware (mean {:.2} cm)",
                                m.name,
                                mean(sp.iter().map(|p| p.1))
                            ))
                            .legend(move |(x, y)| {
                                PathElement::new([(x, y), (x + 8, y)], c.stroke_width(2))
                            });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Per method: mean aligned body v2v, object v2v and symmetry-aware object v2v (when present), cm.
pub type ObjectMeans = Vec<(f64, f64, Option<f64>)>;

/// Mean aligned body and object v2v per object and method (from the scored frames), in object
/// name order.
pub fn per_object_means(methods: &[MethodErrors]) -> Vec<(String, ObjectMeans)> {
    let mut names: Vec<String> =
        methods.iter().flat_map(|m| m.frames.iter().map(|f| f.object.clone())).collect();
    names.sort();
    names.dedup();
    names
        .into_iter()
        .map(|o| {
            let per = methods
                .iter()
                .map(|m| {
                    let fs: Vec<&FrameRow> = m.frames.iter().filter(|f| f.object == o).collect();
                    let sym: Vec<f64> = fs.iter().filter_map(|f| f.obj_sym).collect();
                    (
                        mean(fs.iter().map(|f| f.smpl)),
                        mean(fs.iter().map(|f| f.obj)),
                        (!sym.is_empty()).then(|| mean(sym.into_iter())),
                    )
                })
                .collect();
            (o, per)
        })
        .collect()
}

/// Per-object bars: for every object (named on the x axis) and method, the mean aligned body v2v
/// (light) and object v2v (full colour) in cm, with the value printed on each bar. 1000×480 PNG.
pub fn object_bars_png(methods: &[MethodErrors]) -> Result<Vec<u8>, String> {
    let groups = per_object_means(methods);
    draw_png(1000, 480, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(
                "Mean error per object (aligned v2v)",
                ("sans-serif", 24).into_font().style(FontStyle::Bold),
            )
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(
                0f64..groups.len().max(1) as f64,
                0f64..y_top(
                    groups.iter().flat_map(|(_, p)| p.iter().flat_map(|t| [t.0, t.1])),
                    1.0,
                ) * legend_headroom(2 * methods.len(), 370.0),
            )
            .map_err(err)?;
        let names: Vec<String> = groups.iter().map(|g| g.0.clone()).collect();
        let fmt = move |x: &f64| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 1e-6 {
                names.get(i).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(2 * groups.len().max(1) + 1)
            .x_label_formatter(&fmt)
            .x_desc("object")
            .y_desc("mean error (cm)")
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(err)?;
        let nm = methods.len().max(1) as f64;
        let slot = 0.8 / (2.0 * nm);
        for (k, m) in methods.iter().enumerate() {
            let c = method_colour(k);
            for (part, light) in [(0usize, true), (1, false)] {
                let colour = if light { c.mix(0.45) } else { c.mix(1.0) };
                let mut bars = Vec::new();
                let mut labels = Vec::new();
                for (g, (_, per)) in groups.iter().enumerate() {
                    let v = if part == 0 { per[k].0 } else { per[k].1 };
                    if !v.is_finite() {
                        continue;
                    }
                    let x0 = g as f64 + 0.1 + slot * (2 * k + part) as f64;
                    bars.push(Rectangle::new([(x0, 0.0), (x0 + slot * 0.92, v)], colour.filled()));
                    labels.push(Text::new(
                        format!("{v:.1}"),
                        (x0 + slot * 0.1, v),
                        ("sans-serif", 12).into_font().color(&BLACK).pos(
                            plotters::style::text_anchor::Pos::new(
                                plotters::style::text_anchor::HPos::Left,
                                plotters::style::text_anchor::VPos::Bottom,
                            ),
                        ),
                    ));
                }
                let what = if part == 0 { "body" } else { "object" };
                chart.draw_series(bars).map_err(err)?.label(format!("{}: {what}", m.name)).legend(
                    move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], colour.filled()),
                );
                chart.draw_series(labels).map_err(err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        Ok(())
    })
}

/// Cumulative distribution of the per-frame aligned v2v (cm), body and object side by side, one
/// step curve per method (dotted: symmetry-aware object error where present). 1000×420 PNG.
pub fn error_cdf_png(methods: &[MethodErrors]) -> Result<Vec<u8>, String> {
    draw_png(1000, 420, |root| {
        let root = root
            .titled(
                "Error distribution (fraction of frames with error ≤ x)",
                ("sans-serif", 24).into_font().style(FontStyle::Bold),
            )
            .map_err(err)?;
        let panels = root.split_evenly((1, 2));
        type Get = fn(&FrameRow) -> Option<f64>;
        let specs: [(&str, Get, Option<Get>); 2] = [
            ("Body (SMPL) v2v, aligned", |f| Some(f.smpl), None),
            ("Object v2v, aligned", |f| Some(f.obj), Some(|f| f.obj_sym)),
        ];
        for (area, (label, get, sym)) in panels.iter().zip(specs) {
            let top = y_top(
                methods.iter().flat_map(|m| {
                    m.frames.iter().flat_map(move |f| [get(f), sym.and_then(|s| s(f))]).flatten()
                }),
                1.0,
            );
            let mut chart = ChartBuilder::on(area)
                .caption(label, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(0f64..top, 0f64..1.02)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("error (cm)")
                .y_desc("fraction of frames")
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(err)?;
            for (k, m) in methods.iter().enumerate() {
                let c = method_colour(k);
                let vals: Vec<f64> = m.frames.iter().filter_map(get).collect();
                if let Some(pts) = cdf_steps(&vals, top) {
                    chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(err)?
                        .label(format!("{} ({} frames)", m.name, vals.len()))
                        .legend(move |(x, y)| {
                            PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2))
                        });
                }
                if let Some(s) = sym {
                    let sv: Vec<f64> = m.frames.iter().filter_map(s).collect();
                    if let Some(pts) = cdf_steps(&sv, top) {
                        chart
                            .draw_series(DashedLineSeries::new(pts, 3, 4, c.stroke_width(2)))
                            .map_err(err)?
                            .label(format!("{}, symmetry-aware", m.name))
                            .legend(move |(x, y)| {
                                PathElement::new([(x, y), (x + 8, y)], c.stroke_width(2))
                            });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(err)?;
        }
        Ok(())
    })
}

/// The empirical CDF of `vals` as a step polyline from (0, 0) to (`right`, 1); `None` when empty.
pub fn cdf_steps(vals: &[f64], right: f64) -> Option<Vec<(f64, f64)>> {
    let mut v: Vec<f64> = vals.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mut pts = vec![(0.0, 0.0)];
    for (i, x) in v.iter().enumerate() {
        pts.push((*x, i as f64 / n));
        pts.push((*x, (i + 1) as f64 / n));
    }
    pts.push((right.max(*v.last().unwrap_or(&0.0)), 1.0));
    Some(pts)
}
