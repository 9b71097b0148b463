//! Per-camera images of one frame: a room (floor and walls), the body and the object rendered
//! with [`behave_geom::raster::render`], Lambert-shaded with a light at the camera.
//!
//! Instance ids: [`ROOM`], [`PERSON`], [`OBJECT`]. Colours: one per body part (BEHAVE's 14
//! labels), one per object part (the recipe's colours), a grey floor and beige walls.

use crate::objects::ObjectModel;
use behave_geom::raster::{RenderBuffers, render};
use behave_geom::{Camera, Rigid, TriMesh};
use nalgebra::Vector3;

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
    pub face_colour: Vec<[u8; 3]>,
    /// Unit normal per face.
    pub normals: Vec<[f32; 3]>,
}

impl<'a> Drawable<'a> {
    /// Prepares `mesh` with a colour per face.
    pub fn new(mesh: &'a TriMesh, face_colour: Vec<[u8; 3]>) -> Self {
        let normals = mesh.face_normals();
        Drawable { mesh, face_colour, normals }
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

/// Everything rendered for one camera.
pub struct Views {
    /// Render of the whole scene.
    pub scene: RenderBuffers,
    /// Render of the object alone (for `obj_rend_full`).
    pub object_only: RenderBuffers,
    /// Shaded RGB, `3 · W · H`.
    pub rgb: Vec<u8>,
    /// Cosine between the surface normal and the viewing ray per pixel (0 where empty).
    pub cos_view: Vec<f32>,
}

/// Renders the room, body and object (`draw[0..3]`, in instance order) through `cam`.
pub fn render_views(draw: &[Drawable; 3], cam: &Camera) -> Views {
    let scene_list: Vec<(&TriMesh, u32)> =
        draw.iter().enumerate().map(|(i, d)| (d.mesh, i as u32)).collect();
    let scene = render(&scene_list, cam);
    let object_only = render(&[(draw[2].mesh, OBJECT)], cam);
    let n = scene.depth.len();
    let mut rgb = vec![0u8; 3 * n];
    let mut cos_view = vec![0f32; n];
    let centre = cam.centre();
    for i in 0..n {
        let inst = scene.instance[i];
        if inst == u32::MAX {
            continue;
        }
        let d = &draw[inst as usize];
        let f = scene.face[i] as usize;
        let face = d.mesh.faces[f];
        let b = scene.bary[i];
        let mut p = Vector3::zeros();
        for k in 0..3 {
            let q = d.mesh.vertices[face[k] as usize];
            p += Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64) * b[k] as f64;
        }
        let view = (p - centre).normalize();
        let nrm = d.normals[f];
        let c = (view.x * nrm[0] as f64 + view.y * nrm[1] as f64 + view.z * nrm[2] as f64).abs();
        cos_view[i] = c as f32;
        let base = d.face_colour[f];
        let shade = 0.35 + 0.65 * c;
        for k in 0..3 {
            rgb[3 * i + k] = (base[k] as f64 * shade).round().clamp(0.0, 255.0) as u8;
        }
    }
    Views { scene, object_only, rgb, cos_view }
}
