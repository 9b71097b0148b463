//! Overlays: predicted (and optionally ground-truth) body and object drawn over the camera images,
//! plus a side view, with the geometry kernel's rasteriser.
//!
//! Each view is the camera's colour image with the meshes blended on top (body blue, object
//! orange, Lambert-shaded by the face normal against the viewing ray, 35 % image / 65 % mesh);
//! contact points are drawn as red dots. The side view looks at the body from the +x side of the
//! world (k1's right) with a synthetic pinhole camera, on a white background. Large images are
//! downscaled by an integer factor so that a view is at most 640 pixels wide.

use behave_geom::nalgebra::{Matrix3, Vector3};
use behave_geom::raster::render;
use behave_geom::{Camera, Intrinsics, Rigid, TriMesh};
use image::{Rgb, RgbImage};

use crate::metrics::FrameMeshes;

const BODY: [f32; 3] = [70.0, 130.0, 230.0];
const OBJECT: [f32; 3] = [245.0, 150.0, 40.0];

/// Draws `meshes` over `background` (or white) as seen by `camera`, with `contacts` as red dots.
pub fn overlay(
    camera: &Camera,
    background: Option<&RgbImage>,
    meshes: &FrameMeshes,
    contacts: &[[f32; 3]],
) -> RgbImage {
    let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
    let mut img = match background {
        Some(b) if b.width() == w && b.height() == h => b.clone(),
        _ => RgbImage::from_pixel(w, h, Rgb([255, 255, 255])),
    };
    let buf = render(&[(&meshes.body, 0), (&meshes.object, 1)], camera);
    let normals = [meshes.body.face_normals(), meshes.object.face_normals()];
    let to_cam = camera.cam_to_world.inverse();
    for v in 0..h {
        for u in 0..w {
            let i = (v * w + u) as usize;
            let inst = buf.instance[i];
            if inst > 1 {
                continue;
            }
            let n = normals[inst as usize][buf.face[i] as usize];
            let nc = to_cam.r * Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
            let ray = Vector3::new(
                (u as f64 - camera.intrinsics.cx) / camera.intrinsics.fx,
                (v as f64 - camera.intrinsics.cy) / camera.intrinsics.fy,
                1.0,
            )
            .normalize();
            let shade = 0.35 + 0.65 * nc.dot(&ray).abs() as f32;
            let base = if inst == 0 { BODY } else { OBJECT };
            let px = img.get_pixel_mut(u, v);
            for c in 0..3 {
                px[c] = (0.35 * px[c] as f32 + 0.65 * base[c] * shade).clamp(0.0, 255.0) as u8;
            }
        }
    }
    for p in contacts {
        if let Some([x, y]) =
            camera.project_world(&Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        {
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let (xx, yy) = (x.round() as i64 + dx, y.round() as i64 + dy);
                    if xx >= 0 && yy >= 0 && (xx as u32) < w && (yy as u32) < h {
                        img.put_pixel(xx as u32, yy as u32, Rgb([220, 20, 20]));
                    }
                }
            }
        }
    }
    img
}

/// A synthetic camera looking at `target` from `distance` metres along world +x (k1's right),
/// with world y down kept as image down.
pub fn side_camera(target: [f32; 3], distance: f64, width: u32, height: u32) -> Camera {
    let t = Vector3::new(target[0] as f64, target[1] as f64, target[2] as f64);
    let centre = t + Vector3::new(distance, 0.0, 0.0);
    // Camera axes in world: z (forward) = -x, y (down) = +y, x (right) = y × z.
    let z = Vector3::new(-1.0, 0.0, 0.0);
    let y = Vector3::new(0.0, 1.0, 0.0);
    let x = y.cross(&z);
    let r = Matrix3::from_columns(&[x, y, z]);
    let f = width as f64 * 1.2;
    let intrinsics = Intrinsics {
        width,
        height,
        fx: f,
        fy: f,
        cx: (width as f64 - 1.0) / 2.0,
        cy: (height as f64 - 1.0) / 2.0,
        dist: [0.0; 8],
    };
    Camera { intrinsics, cam_to_world: Rigid { r, t: centre } }
}

/// Downscale factor so that a `width`-pixel image is at most 640 wide.
pub fn downscale_factor(width: u32) -> u32 {
    width.div_ceil(640).max(1)
}

/// A camera and image downscaled by an integer factor (pixel centres stay consistent).
pub fn downscale(
    camera: &Camera,
    image: Option<&RgbImage>,
    factor: u32,
) -> (Camera, Option<RgbImage>) {
    if factor <= 1 {
        return (camera.clone(), image.cloned());
    }
    let f = factor as f64;
    let mut c = camera.clone();
    let i = &mut c.intrinsics;
    i.width /= factor;
    i.height /= factor;
    i.fx /= f;
    i.fy /= f;
    i.cx = (i.cx + 0.5) / f - 0.5;
    i.cy = (i.cy + 0.5) / f - 0.5;
    let img = image.map(|im| {
        image::imageops::resize(im, i.width, i.height, image::imageops::FilterType::Triangle)
    });
    (c, img)
}

/// PNG bytes of an image.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, String> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).map_err(|e| format!("encoding PNG: {e}"))?;
    Ok(out.into_inner())
}

/// Places tiles left to right in rows of `per_row`.
pub fn mosaic(tiles: &[RgbImage], per_row: usize) -> RgbImage {
    let tw = tiles.iter().map(|t| t.width()).max().unwrap_or(1);
    let th = tiles.iter().map(|t| t.height()).max().unwrap_or(1);
    let per_row = per_row.max(1);
    let rows = tiles.len().div_ceil(per_row).max(1);
    let cols = per_row.min(tiles.len().max(1));
    let mut out = RgbImage::from_pixel(tw * cols as u32, th * rows as u32, Rgb([40, 40, 40]));
    for (k, t) in tiles.iter().enumerate() {
        let (x, y) = ((k % per_row) as i64 * tw as i64, (k / per_row) as i64 * th as i64);
        image::imageops::overlay(&mut out, t, x, y);
    }
    out
}

/// The body's bounding-box centre (for the side view).
pub fn centre(m: &TriMesh) -> [f32; 3] {
    let (lo, hi) = m.bounds();
    [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0]
}

/// Renders one frame of a sequence: every camera with the prediction over its image plus the side
/// view; with `with_gt`, a second row with the ground truth. `pred_root` mirrors `sequences/`.
pub fn render_frame(
    seq: &behave_data::Sequence,
    frame: &behave_data::Frame,
    body: &behave_body::Body,
    template: Option<&behave_data::ObjectTemplate>,
    pred_root: &std::path::Path,
    fit: &str,
    obj_fit: &str,
    with_gt: bool,
) -> Result<RgbImage, String> {
    let calib = seq.calibration().map_err(|e| e.to_string())?;
    let dir = pred_root.join(&seq.name).join(&frame.name);
    let pred = crate::evaluate::pred_meshes(&dir, seq.object(), fit, obj_fit, body, template)?
        .ok_or_else(|| format!("no prediction in {}", dir.display()))?;
    let contacts: Vec<[f32; 3]> = {
        let folder = frame.object_folder();
        let p = dir.join(&folder).join(obj_fit).join(format!("{folder}_fit_contact.npz"));
        behave_data::contacts::read_contacts(&p)
            .map(|c| {
                c.object_points.iter().zip(&c.label).filter(|(_, l)| **l).map(|(p, _)| *p).collect()
            })
            .unwrap_or_default()
    };
    let gt = if with_gt { Some(crate::evaluate::gt_meshes(frame, body, template)?) } else { None };
    let mut rows: Vec<(&FrameMeshes, &[[f32; 3]])> = vec![(&pred, &contacts)];
    if let Some(g) = &gt {
        rows.push((g, &[]));
    }
    let mut tiles = Vec::new();
    for (meshes, cts) in &rows {
        for k in &calib {
            let image = frame
                .color(k.kinect)
                .ok()
                .and_then(|c| RgbImage::from_raw(c.width, c.height, c.data));
            let f = downscale_factor(k.camera.intrinsics.width);
            let (cam, img) = downscale(&k.camera, image.as_ref(), f);
            tiles.push(overlay(&cam, img.as_ref(), meshes, cts));
        }
        let w = tiles.last().map(|t| t.width()).unwrap_or(640);
        let h = tiles.last().map(|t| t.height()).unwrap_or(480);
        tiles.push(overlay(&side_camera(centre(&meshes.body), 3.0, w, h), None, meshes, cts));
    }
    Ok(mosaic(&tiles, calib.len() + 1))
}
