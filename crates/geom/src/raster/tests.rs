//! Rasteriser tests against analytic depth (planes, spheres), ray–triangle truth and occlusion.

use super::*;
use crate::camera::Intrinsics;
use crate::spatial::shapes::{cuboid, uv_sphere};
use crate::transform::Rigid;
use nalgebra::Vector3;

fn pinhole(w: u32, h: u32, f: f64) -> Intrinsics {
    Intrinsics::pinhole(
        w,
        h,
        f,
        f * 1.01,
        (w as f64 - 1.0) / 2.0 + 0.3,
        (h as f64 - 1.0) / 2.0 - 0.2,
    )
}

/// A camera looking from somewhere else, so world ≠ camera frame.
fn moved_camera(k: Intrinsics) -> Camera {
    Camera::new(
        k,
        Rigid::from_axis_angle(&Vector3::new(0.1, -0.25, 0.05), Vector3::new(0.4, -0.2, 0.3)),
    )
}

/// A mesh given in camera coordinates, moved to world coordinates for `camera`.
fn to_world(mut m: TriMesh, camera: &Camera) -> TriMesh {
    for v in &mut m.vertices {
        let p = camera.cam_to_world.apply(&Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64));
        *v = [p.x as f32, p.y as f32, p.z as f32];
    }
    m
}

fn quad(c: [[f32; 3]; 4]) -> TriMesh {
    TriMesh::new(c.to_vec(), vec![[0, 1, 2], [0, 2, 3]])
}

/// Normalised ray of a pixel centre for a pinhole camera.
fn ray(k: &Intrinsics, u: u32, v: u32) -> [f64; 2] {
    [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy]
}

#[test]
fn fronto_parallel_plane_depth_and_coverage() {
    let k = pinhole(64, 48, 50.0);
    let cam = Camera::new(k, Rigid::identity());
    let z = 2.0f32;
    let (x0, x1, y0, y1) = (-0.9f32, 0.7, -0.5, 0.6);
    let m = quad([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]);
    let r = render(&[(&m, 7)], &cam);
    assert_eq!((r.width, r.height, r.depth.len()), (64, 48, 64 * 48));
    let mut n = 0;
    for v in 0..48 {
        for u in 0..64 {
            let i = (v * 64 + u) as usize;
            let [x, y] = ray(&k, u, v).map(|c| c * z as f64);
            let inside = x > x0 as f64 && x < x1 as f64 && y > y0 as f64 && y < y1 as f64;
            let border = (x - x0 as f64).abs().min((x - x1 as f64).abs()) < 1e-6
                || (y - y0 as f64).abs().min((y - y1 as f64).abs()) < 1e-6;
            if border {
                continue;
            }
            assert_eq!(r.depth[i].is_finite(), inside, "pixel {u},{v}");
            if inside {
                n += 1;
                assert_eq!(r.depth[i], z);
                assert_eq!(r.instance[i], 7);
                assert!(r.face[i] < 2);
            } else {
                assert_eq!((r.instance[i], r.face[i]), (u32::MAX, u32::MAX));
            }
        }
    }
    assert!(n > 500);
    let mm = r.depth_mm_u16();
    assert!(mm.iter().zip(&r.depth).all(|(&m, d)| if d.is_finite() { m == 2000 } else { m == 0 }));
    assert_eq!(
        r.mask(7).iter().filter(|&&b| b).count(),
        r.covered().iter().filter(|&&b| b).count()
    );
    assert!(r.mask(3).iter().all(|&b| !b));
}

/// Checks, at every drawn pixel, that the reported face and barycentrics reproduce the pixel:
/// the surface point projects onto the pixel centre and its z is the depth.
fn check_face_bary(r: &RenderBuffers, scene: &[(&TriMesh, u32)], cam: &Camera, tol_px: f64) {
    for v in 0..r.height {
        for u in 0..r.width {
            let i = (v * r.width + u) as usize;
            if !r.depth[i].is_finite() {
                continue;
            }
            let m = scene.iter().find(|(_, id)| *id == r.instance[i]).expect("known instance").0;
            let f = m.faces[r.face[i] as usize];
            let b = r.bary[i].map(f64::from);
            assert!(b.iter().all(|&x| x > -1e-6) && (b.iter().sum::<f64>() - 1.0).abs() < 1e-5);
            let mut pw = Vector3::zeros();
            for k in 0..3 {
                let q = m.vertices[f[k] as usize];
                pw += Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64) * b[k];
            }
            let pc = cam.world_to_cam(&pw);
            let uv = cam.intrinsics.project(&pc).expect("in front");
            assert!(
                (uv[0] - u as f64).abs() < tol_px && (uv[1] - v as f64).abs() < tol_px,
                "{uv:?} vs {u},{v}"
            );
            assert!((pc.z - r.depth[i] as f64).abs() < 1e-5 * pc.z, "z {} vs {}", pc.z, r.depth[i]);
        }
    }
}

#[test]
fn tilted_plane_depth_is_analytic_at_pixel_centres() {
    let k = pinhole(80, 60, 60.0);
    let cam = moved_camera(k);
    // Plane n·X = d in the camera frame.
    let n = Vector3::new(0.35f64, -0.2, -1.0).normalize();
    let d = -1.8 * n.z.abs();
    let on_plane = |x: f64, y: f64| {
        // z from n·(x, y, z) = d.
        let z = (d - n.x * x - n.y * y) / n.z;
        [x as f32, y as f32, z as f32]
    };
    let m = to_world(
        quad([on_plane(-1.0, -0.8), on_plane(1.2, -0.8), on_plane(1.2, 0.9), on_plane(-1.0, 0.9)]),
        &cam,
    );
    let r = render(&[(&m, 1)], &cam);
    let mut count = 0;
    for v in 0..60 {
        for u in 0..80 {
            let i = (v * 80 + u) as usize;
            if !r.depth[i].is_finite() {
                continue;
            }
            count += 1;
            let [x, y] = ray(&k, u, v);
            let z = d / (n.x * x + n.y * y + n.z);
            assert!((r.depth[i] as f64 - z).abs() < 2e-6 * z, "{} vs {z}", r.depth[i]);
        }
    }
    assert!(count > 1500);
    check_face_bary(&r, &[(&m, 1)], &cam, 1e-3);
}

/// Depth along the pixel ray `(x, y, 1)` to the sphere (the nearer root, if the ray hits) and the
/// cosine between the ray and the surface normal there (small near the silhouette).
fn ray_sphere(ray: [f64; 2], c: Vector3<f64>, radius: f64) -> Option<(f64, f64)> {
    let dir = Vector3::new(ray[0], ray[1], 1.0);
    let (a, b, cc) = (dir.dot(&dir), -2.0 * dir.dot(&c), c.dot(&c) - radius * radius);
    let disc = b * b - 4.0 * a * cc;
    (disc > 0.0).then(|| {
        let z = (-b - disc.sqrt()) / (2.0 * a);
        let normal = (dir * z - c) / radius;
        (z, -normal.dot(&dir) / dir.norm())
    })
}

#[test]
fn sphere_depth_matches_ray_sphere_intersection() {
    let k = pinhole(160, 120, 150.0);
    let cam = moved_camera(k);
    let (c, radius) = (Vector3::new(0.05, -0.03, 1.5), 0.3);
    let m =
        to_world(uv_sphere([c.x as f32, c.y as f32, c.z as f32], radius as f32, 100, 140), &cam);
    let r = render(&[(&m, 2)], &cam);
    let mut n = 0;
    for v in 0..120 {
        for u in 0..160 {
            let i = (v * 160 + u) as usize;
            let hit = ray_sphere(ray(&k, u, v), c, radius);
            // The inscribed mesh is at most the sagitta (< 0.04 mm here) inside the sphere, which
            // the ray sees as at most sagitta / cos; skip grazing pixels near the silhouette.
            match hit {
                Some((z, cos)) if cos > 0.5 => {
                    n += 1;
                    let got = r.depth[i] as f64;
                    assert!(got >= z - 1e-5 && got - z < 2e-4, "pixel {u},{v}: {got} vs {z}");
                }
                None => assert!(!r.depth[i].is_finite()),
                _ => {}
            }
        }
    }
    assert!(n > 1500);
    check_face_bary(&r, &[(&m, 2)], &cam, 1e-3);
}

#[test]
fn occlusion_instances_and_both_sides() {
    let k = pinhole(96, 72, 80.0);
    let cam = moved_camera(k);
    let ball = to_world(uv_sphere([0.0, 0.0, 1.5], 0.25, 20, 30), &cam);
    // A wall behind the ball, and a small box hidden completely behind the ball.
    let wall = to_world(
        quad([[-3.0, -3.0, 3.0], [3.0, -3.0, 3.0], [3.0, 3.0, 3.0], [-3.0, 3.0, 3.0]]),
        &cam,
    );
    let hidden = to_world(cuboid([-0.05, -0.05, 2.0], [0.05, 0.05, 2.1]), &cam);
    let scene = [(&wall, 10), (&hidden, 11), (&ball, 12)];
    let r = render(&scene, &cam);
    assert!(r.mask(11).iter().all(|&b| !b), "hidden box is visible");
    let ball_px = r.mask(12).iter().filter(|&&b| b).count();
    let wall_px = r.mask(10).iter().filter(|&&b| b).count();
    assert!(ball_px > 500 && wall_px > 3000);
    assert_eq!(ball_px + wall_px, 96 * 72, "wall fills the view");
    // Face ids belong to their instance's mesh; the ball alone gives the same ball pixels.
    let alone = render(&[(&ball, 12)], &cam);
    assert_eq!(alone.mask(12), r.mask(12));
    for i in 0..r.face.len() {
        let nf = match r.instance[i] {
            10 => wall.faces.len(),
            12 => ball.faces.len(),
            other => panic!("instance {other}"),
        };
        assert!((r.face[i] as usize) < nf);
    }
    // Reversing the ball's faces (normals inward) changes nothing: no backface culling.
    let mut flipped = ball.clone();
    flipped.faces.iter_mut().for_each(|f| f.swap(1, 2));
    let rf = render(&[(&flipped, 12)], &cam);
    assert_eq!(rf.mask(12), alone.mask(12));
    assert_eq!(rf.depth, alone.depth);
    check_face_bary(&r, &scene, &cam, 1e-3);
    // Reused buffers from a different, larger render give identical output.
    let mut reused = render(&scene, &Camera::new(pinhole(130, 100, 90.0), Rigid::identity()));
    render_into(&[(&ball, 12)], &cam, &mut reused);
    assert_eq!(reused, alone);
}

#[test]
fn near_plane_clipping_keeps_the_part_in_front() {
    let k = pinhole(64, 48, 40.0);
    let cam = Camera::new(k, Rigid::identity());
    // A floor y = 0.5 from z = -2 (behind the camera) to z = 6.
    let m = quad([[-4.0, 0.5, -2.0], [4.0, 0.5, -2.0], [4.0, 0.5, 6.0], [-4.0, 0.5, 6.0]]);
    let r = render(&[(&m, 0)], &cam);
    let mut n = 0;
    for v in 0..48 {
        for u in 0..64 {
            let i = (v * 64 + u) as usize;
            let [x, y] = ray(&k, u, v);
            // Ray (x, y, 1)·z hits y = 0.5 at z = 0.5 / y, inside the floor if z ≤ 6 and |x z| ≤ 4.
            let hit = (y > 0.0)
                .then(|| 0.5 / y)
                .filter(|&z| z < 6.0 - 1e-3 && (x * z).abs() < 4.0 - 1e-3);
            let far_edge = y > 0.0
                && ((0.5 / y - 6.0).abs() < 1e-2 || ((x * 0.5 / y).abs() - 4.0).abs() < 1e-2);
            if far_edge {
                continue;
            }
            match hit {
                Some(z) => {
                    n += 1;
                    assert!(
                        (r.depth[i] as f64 - z).abs() < 1e-5 * z,
                        "{u},{v}: {} vs {z}",
                        r.depth[i]
                    );
                }
                None => assert!(!r.depth[i].is_finite(), "{u},{v}"),
            }
        }
    }
    assert!(n > 600);
    check_face_bary(&r, &[(&m, 0)], &cam, 1e-3);
    // Entirely behind the camera: nothing.
    let behind = quad([[-1.0, -1.0, -1.0], [1.0, -1.0, -1.0], [1.0, 1.0, -1.0], [-1.0, 1.0, -1.0]]);
    assert!(render(&[(&behind, 0)], &cam).depth.iter().all(|d| d.is_infinite()));
}

#[test]
fn distorted_camera_matches_undistorted_rays() {
    let mut k = pinhole(120, 90, 100.0);
    k.dist = [0.12, -0.05, 0.001, -0.0015, 0.01, 0.02, -0.01, 0.005];
    let cam = moved_camera(k);
    let (c, radius) = (Vector3::new(-0.05, 0.04, 1.4), 0.35);
    let m =
        to_world(uv_sphere([c.x as f32, c.y as f32, c.z as f32], radius as f32, 100, 140), &cam);
    let r = render(&[(&m, 5)], &cam);
    let mut n = 0;
    for v in 0..90 {
        for u in 0..120 {
            let i = (v * 120 + u) as usize;
            let ray = k.pixel_ray([u as f64, v as f64]).expect("invertible");
            match ray_sphere(ray, c, radius) {
                Some((z, cos)) if cos > 0.5 => {
                    n += 1;
                    assert!((r.depth[i] as f64 - z).abs() < 5e-4, "{u},{v}: {} vs {z}", r.depth[i]);
                }
                None => assert!(!r.depth[i].is_finite()),
                _ => {}
            }
        }
    }
    assert!(n > 1000);
    // Small triangles: the straight-edge approximation is far below a pixel.
    check_face_bary(&r, &[(&m, 5)], &cam, 0.02);
}

#[test]
fn bad_input_is_skipped_or_reported() {
    let cam = Camera::new(pinhole(32, 24, 30.0), Rigid::identity());
    let mut m = quad([[-1.0, -1.0, 2.0], [1.0, -1.0, 2.0], [1.0, 1.0, 2.0], [-1.0, 1.0, 2.0]]);
    m.faces.push([0, 1, 9]);
    assert!(render_checked(&[(&m, 0)], &cam).is_err());
    let r = render(&[(&m, 0)], &cam);
    assert!(r.face.iter().all(|&f| f == u32::MAX || f < 2));
    let mut nan = m.clone();
    nan.faces.pop();
    nan.vertices[1][0] = f32::NAN;
    assert!(render_checked(&[(&nan, 0)], &cam).is_err());
    // The face without the NaN vertex is still drawn.
    let rn = render(&[(&nan, 0)], &cam);
    assert!(rn.face.iter().all(|&f| f == u32::MAX || f == 1) && rn.covered().iter().any(|&b| b));
    let empty = Camera::new(pinhole(0, 0, 30.0), Rigid::identity());
    assert!(render_checked(&[(&m, 0)], &empty).is_err());
    assert!(render(&[(&m, 0)], &empty).depth.is_empty());
}

/// A scene with occlusion, near-plane clipping, large and tiny triangles.
fn mixed_scene(cam: &Camera) -> Vec<TriMesh> {
    vec![
        to_world(cuboid([-1.5, -1.0, 3.0], [1.5, 1.0, 3.2]), cam),
        to_world(uv_sphere([0.05, -0.02, 2.0], 0.35, 100, 140), cam),
        to_world(uv_sphere([0.25, 0.1, 1.6], 0.2, 20, 30), cam),
        to_world(cuboid([-0.1, 0.2, -0.1], [0.2, 0.5, 0.3]), cam),
    ]
}

#[test]
fn ids_only_render_matches_the_full_render() {
    for dist in [false, true] {
        let mut k = Intrinsics::behave_k1().scaled(320, 240);
        if dist {
            k.dist = [0.5, -2.6, 0.0005, -0.0003, 1.5, 0.38, -2.4, 1.4];
        }
        let cam = moved_camera(k);
        let meshes = mixed_scene(&cam);
        let scene: Vec<(&TriMesh, u32)> =
            meshes.iter().enumerate().map(|(i, m)| (m, i as u32 + 1)).collect();
        let full = render(&scene, &cam);
        // Reused buffers that held a different, larger image before.
        let mut ids = render(&scene, &moved_camera(Intrinsics::behave_k1().scaled(400, 300)));
        render_ids_into(&scene, &cam, &mut ids);
        assert!(ids.bary.is_empty());
        assert_eq!((ids.width, ids.height), (320, 240));
        assert_eq!(ids.instance, full.instance);
        assert_eq!(ids.face, full.face);
        assert!(ids.depth.iter().zip(&full.depth).all(|(a, b)| a.to_bits() == b.to_bits()));
        // Background first, the rest drawn over a copy of it: the same buffers.
        let mut over = RenderBuffers::empty(0, 0);
        render_ids_over(&scene[..1], &cam, &mut over);
        let background = over.clone();
        render_ids_over(&scene[1..], &cam, &mut over);
        assert_eq!(
            (over.instance.clone(), over.face.clone()),
            (ids.instance.clone(), ids.face.clone())
        );
        assert!(over.depth.iter().zip(&ids.depth).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_ne!(background.instance, over.instance);
        // Every instance is visible somewhere, including the near-clipped box.
        for id in 1..=4 {
            assert!(full.instance.contains(&id), "instance {id} not drawn (distortion {dist})");
        }
        if !dist {
            check_face_bary(&full, &scene, &cam, 0.02);
        }
    }
}
