//! Per-camera images of one frame: a room (floor and walls), the body and the object rendered
//! with [`behave_geom::raster`], Lambert-shaded with a light at the camera.
//!
//! Instance ids: [`ROOM`], [`PERSON`], [`OBJECT`]. Colours: one per body part (BEHAVE's 14
//! labels), one per object part (the recipe's colours), a grey floor and beige walls.
//!
//! One camera costs two raster passes per frame: the person and the object drawn over a copy of
//! the room's render ([`RoomView`], made once per sequence) give depth, instance id and face id
//! per pixel (no barycentrics), from which the shaded colour, the viewing cosine, the person
//! mask and the occluded object mask all follow; the object's triangles alone give the
//! un-occluded object mask. Shading needs no surface point: the per-pixel unit ray
//! ([`PixelRays`], from the undistorted ray table) dotted with the face normal rotated into the
//! camera frame gives the viewing cosine directly.

use crate::objects::ObjectModel;
use behave_geom::raster::{RenderBuffers, render_ids_into, render_ids_over};
use behave_geom::{Camera, RayTable, Rigid, TriMesh};
use nalgebra::Vector3;
use std::sync::Mutex;

/// Instance id of the room.
pub const ROOM: u32 = 0;
/// Instance id of the person.
pub const PERSON: u32 = 1;
/// Instance id of the object.
pub const OBJECT: u32 = 2;

/// Colours of BEHAVE's 14 body parts (label order of `behave_format.md` §4).
pub const BODY_PART_COLOURS: [[u8; 3]; 14] = [
    [230, 190, 160],
    [60, 60, 70],
    [220, 170, 140],
    [40, 60, 120],
    [210, 160, 130],
    [180, 60, 60],
    [60, 60, 70],
    [220, 170, 140],
    [40, 60, 120],
    [210, 160, 130],
    [180, 60, 60],
    [190, 70, 70],
    [50, 70, 140],
    [50, 70, 140],
];

/// Floor and wall colours of the room (part 0 and 1 of [`room`]).
pub const ROOM_COLOURS: [[u8; 3]; 2] = [[128, 128, 124], [205, 196, 178]];

/// The room around the rig, in world coordinates: a 9 m × 9 m floor and four 3 m walls, each
/// split into 0.5 m cells (so lens distortion stays accurate), with a part per face
/// (0 floor, 1 walls).
pub fn room(stage: &Rigid) -> (TriMesh, Vec<u8>) {
    let mut v: Vec<[f32; 3]> = Vec::new();
    let mut f: Vec<[u32; 3]> = Vec::new();
    let mut parts = Vec::new();
    let mut quad = |o: Vector3<f64>, a: Vector3<f64>, b: Vector3<f64>, part: u8| {
        let (na, nb) =
            (((a.norm() / 0.5).ceil() as usize).max(1), ((b.norm() / 0.5).ceil() as usize).max(1));
        let base = v.len() as u32;
        for i in 0..=na {
            for k in 0..=nb {
                let p = stage.apply(&(o + a * (i as f64 / na as f64) + b * (k as f64 / nb as f64)));
                v.push([p.x as f32, p.y as f32, p.z as f32]);
            }
        }
        let id = |i: usize, k: usize| base + (i * (nb + 1) + k) as u32;
        for i in 0..na {
            for k in 0..nb {
                f.push([id(i, k), id(i + 1, k), id(i + 1, k + 1)]);
                f.push([id(i, k), id(i + 1, k + 1), id(i, k + 1)]);
                parts.push(part);
                parts.push(part);
            }
        }
    };
    let (h, e, z0) = (3.0, 4.5, -0.4);
    let x = Vector3::x() * (2.0 * e);
    let z = Vector3::z() * (2.0 * e);
    let up = -Vector3::y() * h;
    quad(Vector3::new(-e, 0.0, z0 - e), x, z, 0);
    quad(Vector3::new(-e, 0.0, z0 - e), x, up, 1);
    quad(Vector3::new(-e, 0.0, z0 + e), x, up, 1);
    quad(Vector3::new(-e, 0.0, z0 - e), z, up, 1);
    quad(Vector3::new(e, 0.0, z0 - e), z, up, 1);
    (TriMesh { vertices: v, faces: f, colors: None }, parts)
}

/// A mesh ready to draw: world vertices, per-face colour and unit normal.
pub struct Drawable<'a> {
    /// World-space mesh.
    pub mesh: &'a TriMesh,
    /// RGB per face.
    pub face_colour: &'a [[u8; 3]],
    /// Unit normal per face (world frame).
    pub normals: Vec<[f32; 3]>,
}

impl<'a> Drawable<'a> {
    /// Prepares `mesh` with a colour per face (`face_colour.len()` = number of faces).
    pub fn new(mesh: &'a TriMesh, face_colour: &'a [[u8; 3]]) -> Self {
        Drawable { mesh, face_colour, normals: mesh.face_normals() }
    }
}

/// Face colours of a posed body from its per-vertex part labels (first vertex of each face).
pub fn body_face_colours(faces: &[[u32; 3]], labels: Option<&[u8]>) -> Vec<[u8; 3]> {
    faces
        .iter()
        .map(|f| {
            let l = labels.and_then(|l| l.get(f[0] as usize)).copied().unwrap_or(11) as usize;
            BODY_PART_COLOURS[l.min(13)]
        })
        .collect()
}

/// Face colours of an object from its parts.
pub fn object_face_colours(model: &ObjectModel) -> Vec<[u8; 3]> {
    model
        .simplified
        .face_parts
        .iter()
        .map(|&p| model.parts.get(p as usize).map_or([128; 3], |x| x.1))
        .collect()
}

/// Unit viewing ray per pixel in the camera frame, `(x, y, 1) / ‖(x, y, 1)‖` from a
/// [`RayTable`] (so lens distortion is accounted for); zero where the table has no ray.
/// Computed once per intrinsics and shared by every view and frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelRays {
    /// Row-major unit rays, `v * width + u`.
    pub dirs: Vec<[f32; 3]>,
}

impl PixelRays {
    /// Normalises the rays of `table`.
    pub fn new(table: &RayTable) -> PixelRays {
        let dirs = table
            .rays
            .iter()
            .map(|&[x, y]| {
                if x.is_finite() && y.is_finite() {
                    let n = (x * x + y * y + 1.0).sqrt();
                    [x / n, y / n, 1.0 / n]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        PixelRays { dirs }
    }
}

/// The static room seen by one camera, rendered and shaded once per sequence: every frame's
/// view starts from a copy of it and draws only the person and the object (bit-identical to
/// rendering the whole scene each time; see [`behave_geom::raster::render_ids_over`]).
#[derive(Debug, Clone)]
pub struct RoomView {
    scene: RenderBuffers,
    rgb: Vec<u8>,
    cos_view: Vec<f32>,
}

impl RoomView {
    /// Renders and shades `room` (instance [`ROOM`]) through `cam`.
    pub fn new(room: &Drawable, cam: &Camera, rays: &PixelRays) -> RoomView {
        let mut scene = RenderBuffers::empty(0, 0);
        render_ids_over(&[(room.mesh, ROOM)], cam, &mut scene);
        let n = scene.depth.len();
        let (mut rgb, mut cos_view) = (vec![0u8; 3 * n], vec![0f32; n]);
        let normals = camera_normals(&room.normals, cam);
        shade(&scene, &[(ROOM, &normals, room.face_colour)], rays, &mut rgb, &mut cos_view);
        RoomView { scene, rgb, cos_view }
    }

    /// Depth per pixel, metres along the optical axis (`INFINITY` where nothing is hit).
    pub fn depth(&self) -> &[f32] {
        &self.scene.depth
    }

    /// Shaded RGB, `3 · W · H`.
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// |cos| between face normal and viewing ray per pixel (0 where empty).
    pub fn cos_view(&self) -> &[f32] {
        &self.cos_view
    }
}

/// Face normals rotated into the camera frame: `n_c = Rᵀ n_w`.
fn camera_normals(normals: &[[f32; 3]], cam: &Camera) -> Vec<[f32; 3]> {
    let r = cam.cam_to_world.r.cast::<f32>();
    normals
        .iter()
        .map(|n| {
            let c = r.tr_mul(&Vector3::new(n[0], n[1], n[2]));
            [c.x, c.y, c.z]
        })
        .collect()
}

/// What [`shade`] needs of one drawable: instance id, camera-frame face normals, face colours.
type ShadePart<'a> = (u32, &'a [[f32; 3]], &'a [[u8; 3]]);

/// Lambert shading with the light at the camera for the pixels whose instance is one of
/// `parts` (instance, camera-frame face normals, face colours): colour × (0.35 + 0.65 |cos|),
/// where cos is between the face normal and the pixel's viewing ray.
fn shade(
    scene: &RenderBuffers,
    parts: &[ShadePart],
    rays: &PixelRays,
    rgb: &mut [u8],
    cos_view: &mut [f32],
) {
    let pixels = scene.instance.iter().zip(&scene.face).zip(&rays.dirs);
    for (i, ((&inst, &f), ray)) in pixels.enumerate() {
        let Some((_, normals, colours)) = parts.iter().find(|p| p.0 == inst) else { continue };
        let (Some(nrm), Some(base)) = (normals.get(f as usize), colours.get(f as usize)) else {
            continue;
        };
        let c = (ray[0] * nrm[0] + ray[1] * nrm[1] + ray[2] * nrm[2]).abs().min(1.0);
        cos_view[i] = c;
        let shade = 0.35 + 0.65 * c;
        for (o, &b) in rgb[3 * i..3 * i + 3].iter_mut().zip(base) {
            *o = (f32::from(b) * shade + 0.5) as u8;
        }
    }
}

/// `dst = src`, reusing `dst`'s allocation.
fn copy<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

/// Everything rendered for one camera. Reusable: [`ViewBuffers::take`] hands out a pooled one
/// and [`ViewBuffers::give_back`] returns it, so full-resolution buffers are not re-allocated
/// (and page-faulted) for every view.
#[derive(Debug)]
pub struct ViewBuffers {
    /// Render of the whole scene (depth, instance and face per pixel; `bary` is empty).
    pub scene: RenderBuffers,
    /// Render of the object alone (for `obj_rend_full`).
    pub object_only: RenderBuffers,
    /// Shaded RGB, `3 · W · H`.
    pub rgb: Vec<u8>,
    /// |cos| of the angle between the face normal and the viewing ray per pixel (0 where empty).
    pub cos_view: Vec<f32>,
}

static POOL: Mutex<Vec<ViewBuffers>> = Mutex::new(Vec::new());

impl ViewBuffers {
    /// A buffer set from the pool (or a new one).
    pub fn take() -> ViewBuffers {
        POOL.lock().ok().and_then(|mut p| p.pop()).unwrap_or_else(|| ViewBuffers {
            scene: RenderBuffers::empty(0, 0),
            object_only: RenderBuffers::empty(0, 0),
            rgb: Vec::new(),
            cos_view: Vec::new(),
        })
    }

    /// Returns a buffer set to the pool.
    pub fn give_back(self) {
        if let Ok(mut p) = POOL.lock() {
            // Bounded: more than a few sets only appear under deep work stealing.
            if p.len() < 16 {
                p.push(self);
            }
        }
    }

    /// Renders the person and the object (instances [`PERSON`], [`OBJECT`]) over `cam`'s
    /// room view. `rays` are the unit pixel rays of `cam`'s intrinsics.
    pub fn render(
        &mut self,
        room: &RoomView,
        person: &Drawable,
        object: &Drawable,
        cam: &Camera,
        rays: &PixelRays,
    ) {
        copy(&mut self.scene.depth, &room.scene.depth);
        copy(&mut self.scene.instance, &room.scene.instance);
        copy(&mut self.scene.face, &room.scene.face);
        self.scene.bary.clear();
        (self.scene.width, self.scene.height) = (room.scene.width, room.scene.height);
        copy(&mut self.rgb, &room.rgb);
        copy(&mut self.cos_view, &room.cos_view);
        render_ids_over(&[(person.mesh, PERSON), (object.mesh, OBJECT)], cam, &mut self.scene);
        render_ids_into(&[(object.mesh, OBJECT)], cam, &mut self.object_only);
        let (pn, on) = (camera_normals(&person.normals, cam), camera_normals(&object.normals, cam));
        let parts = [(PERSON, &pn[..], person.face_colour), (OBJECT, &on[..], object.face_colour)];
        shade(&self.scene, &parts, rays, &mut self.rgb, &mut self.cos_view);
    }
}
