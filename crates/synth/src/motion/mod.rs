//! Motions at 30 fps: scripted keys ([`script`]) → posture → IK onto the object's contact
//! points → the body resting on the floor (or on the seat) → the object pushed out of the body.
//!
//! Placement: each sequence places the person's start frame `L` on the stage (floor) with a
//! seeded yaw of ±45° around facing k1 and a seeded offset of ±0.15 m, so the interaction
//! happens about 2.2 m in front of k1, in view of all four Kinects.
//! Guarantees (tested): hands/feet reach their contact points, the object moves rigidly with
//! them, no body vertex lies deeper than 1 cm inside the object, the body never goes below the
//! floor, consecutive frames differ smoothly.

pub mod script;

use crate::error::{Result, SynthError};
use crate::objects::ObjectModel;
use crate::rig::{CAMERA_HEIGHT, Rig, gravity};
use crate::skeleton::{Skeleton, arm_dofs, j, leg_dofs, solve_ik};
use behave_body::{Body, BodyParams};
use behave_geom::spatial::MeshIndex;
use behave_geom::{Rigid, TriMesh, rotation};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
pub use script::{ACTIONS, Behaviour, Effector, actions_for, behaviour};

/// Motion frame rate, frames per second (BEHAVE's Kinects run at 30 fps).
pub const MOTION_FPS: f64 = 30.0;
/// Deepest allowed body penetration into the object, metres.
pub const MAX_PENETRATION: f32 = 0.008;

/// Object measurements the scripts need (template frame, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectInfo {
    /// Bounding box minimum.
    pub lo: Vector3<f64>,
    /// Bounding box maximum.
    pub hi: Vector3<f64>,
    /// Bounding box centre in x and z (y = 0, on the floor).
    pub centre: Vector3<f64>,
    /// Extent in x.
    pub width: f64,
    /// Height above the floor.
    pub height: f64,
    /// Extent in z.
    pub depth: f64,
    /// Template y of the two-hand side grip.
    pub grip_y: f64,
    /// Height of the side grip above the floor.
    pub grip_h: f64,
    /// One-hand grip point and its outward normal.
    pub handle: Vector3<f64>,
    /// Outward normal at the handle.
    pub handle_n: Vector3<f64>,
    /// Seat height above the floor (top of the sitting surface) and its z.
    pub seat_h: f64,
    /// z of the seat centre.
    pub seat_z: f64,
    /// Large furniture (chairs, tables, yoga ball): lifted less high.
    pub big: bool,
}

impl ObjectInfo {
    /// Measures `m`.
    pub fn new(m: &ObjectModel) -> ObjectInfo {
        let (lo, hi) = m.simplified.mesh.bounds();
        let lo = Vector3::new(lo[0] as f64, lo[1] as f64, lo[2] as f64);
        let hi = Vector3::new(hi[0] as f64, hi[1] as f64, hi[2] as f64);
        let centre = Vector3::new(0.5 * (lo.x + hi.x), 0.0, 0.5 * (lo.z + hi.z));
        let height = -lo.y;
        let name = m.name.as_str();
        let grip_frac = match name {
            "chairblack" | "chairwood" => 0.47 / height,
            "tablesmall" | "tablesquare" | "stool" => 0.97,
            "plasticcontainer" => 0.8,
            "yogaball" | "basketball" | "keyboard" | "yogamat" | "toolbox" => 0.5,
            _ => 0.6,
        };
        let up = -Vector3::y();
        let (handle, handle_n) = match name {
            "suitcase" => (Vector3::new(0.0, -0.69 - 0.013, 0.0), up),
            "toolbox" => (Vector3::new(0.0, -0.26 - 0.013, 0.0), up),
            "backpack" => (Vector3::new(0.0, -0.498, 0.0), up),
            "trashbin" => (Vector3::new(hi.x, -height * 0.97, 0.0), Vector3::x()),
            "monitor" => (Vector3::new(0.0, -0.2, 0.055), Vector3::z()),
            "chairblack" => (Vector3::new(0.0, -0.94, 0.215), up),
            "chairwood" => (Vector3::new(-0.18, -0.88, 0.17), up),
            _ => (Vector3::new(centre.x, -height, centre.z), up),
        };
        let (seat_h, seat_z) = match name {
            "chairblack" => (0.47, 0.0),
            "chairwood" => (0.45, 0.0),
            _ => (height, centre.z),
        };
        let big =
            matches!(name, "chairblack" | "chairwood" | "tablesmall" | "tablesquare" | "yogaball");
        ObjectInfo {
            lo,
            hi,
            centre,
            width: hi.x - lo.x,
            height,
            depth: hi.z - lo.z,
            grip_y: -grip_frac * height,
            grip_h: grip_frac * height,
            handle,
            handle_n,
            seat_h,
            seat_z,
            big,
        }
    }
}

/// One simulated instant: SMPL parameters (72-D pose, world = k1) and the object's
/// template → world transform (`x_world = r x_template + t`).
#[derive(Debug, Clone, PartialEq)]
pub struct MotionFrame {
    /// Body parameters in the k1 world frame.
    pub params: BodyParams,
    /// Object template → world.
    pub object: Rigid,
}

/// Subject `sub` (1-based, `Sub01`..`Sub08`)'s shape: 10 betas drawn from N(0, 0.7²) for the
/// first two and N(0, 0.4²) for the rest, seeded by the subject number only (a subject keeps
/// its shape across sequences and captures).
pub fn subject_betas(sub: u32) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(0xB0D1_0000 + sub as u64);
    (0..10)
        .map(|i| {
            let sd = if i < 2 { 0.7 } else { 0.4 };
            let u: f64 = rng.random_range(-1.0..1.0);
            let v: f64 = rng.random_range(-1.0..1.0);
            sd * (u + v) * 0.866 // triangular, unit variance scaled by sd (deterministic, bounded)
        })
        .collect()
}

fn yaw(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Heights of the object's supporting surfaces (up to the seat) on a 2 cm grid of the stage floor.
struct Support {
    x0: f64,
    z0: f64,
    n: usize,
    h: Vec<f64>,
}

const CELL: f64 = 0.02;

impl Support {
    fn new(mesh: &TriMesh, to_world: &Rigid, stage: &Rigid, seat_h: f64) -> Support {
        let world_to_stage = stage.inverse().compose(to_world);
        let pts: Vec<Vector3<f64>> = mesh
            .vertices
            .iter()
            .map(|v| world_to_stage.apply(&Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)))
            .collect();
        let (x0, z0) = pts.iter().fold((f64::MAX, f64::MAX), |a, p| (a.0.min(p.x), a.1.min(p.z)));
        let n = 64;
        let mut s = Support { x0: x0 - CELL, z0: z0 - CELL, n, h: vec![0.0; n * n] };
        for f in &mesh.faces {
            let [a, b, c] = f.map(|i| pts[i as usize]);
            let len = (b - a).norm().max((c - a).norm()).max((c - b).norm());
            let k = ((len / (CELL * 0.5)).ceil() as usize).clamp(1, 200);
            for i in 0..=k {
                for jj in 0..=(k - i) {
                    let p = a + (b - a) * (i as f64 / k as f64) + (c - a) * (jj as f64 / k as f64);
                    let hgt = -p.y;
                    // Only the sitting surface supports: not the backrest above it, nor the
                    // sides and legs below it (those would lift the shins).
                    if hgt > seat_h + 0.01 || hgt < seat_h - 0.12 {
                        continue;
                    }
                    if let Some(idx) = s.cell(p.x, p.z) {
                        s.h[idx] = s.h[idx].max(hgt);
                    }
                }
            }
        }
        s
    }
    fn cell(&self, x: f64, z: f64) -> Option<usize> {
        let i = ((x - self.x0) / CELL).floor();
        let k = ((z - self.z0) / CELL).floor();
        (i >= 0.0 && k >= 0.0 && (i as usize) < self.n && (k as usize) < self.n)
            .then(|| k as usize * self.n + i as usize)
    }
    fn at(&self, x: f64, z: f64) -> f64 {
        self.cell(x, z).map_or(0.0, |i| self.h[i])
    }
}

/// Simulates `n` frames at 30 fps of `body` (shape `betas`) doing `action` with `model` on `rig`.
pub fn simulate(
    body: &Body,
    betas: &[f64],
    model: &ObjectModel,
    action: &str,
    rig: &Rig,
    n: usize,
    seed: u64,
) -> Result<Vec<MotionFrame>> {
    if n == 0 {
        return Err(SynthError::Arg("a motion needs at least one frame".into()));
    }
    let beh = behaviour(&model.name, action)?;
    let info = ObjectInfo::new(model);
    let skel = Skeleton::new(body, betas)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let psi: f64 = rng.random_range(-45.0f64..45.0).to_radians();
    let (dx, dz): (f64, f64) = (rng.random_range(-0.15..0.15), rng.random_range(-0.15..0.15));
    let walks = matches!(beh, Behaviour::TwoHands { walk, .. } if walk > 0.0)
        || matches!(beh, Behaviour::Slide { dist, foot: false, .. } if dist > 0.0);
    let z_start = if walks { 0.35 } else { 0.15 };
    let place = Rigid { r: yaw(psi), t: Vector3::new(dx, 0.0, z_start + dz) };
    let w = rig.stage.compose(&place);
    let g = gravity();
    let root = w.r * Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    // Standing pelvis height above the soles.
    let mut p0 = BodyParams::zeros(body);
    p0.betas = betas.iter().copied().take(body.num_betas).collect();
    let rest = body.forward(&p0).map_err(|e| SynthError::Other(format!("body forward: {e}")))?;
    let min_y = rest.vertices.iter().map(|v| v[1]).fold(f64::MAX, f64::min);
    let pelvis_h = skel.rest[0].y - min_y;
    let obj_mesh = &model.simplified.mesh;
    let mut frames = Vec::with_capacity(n);
    for i in 0..n {
        let t = i as f64 / MOTION_FPS;
        let s = if n > 1 { i as f64 / (n - 1) as f64 } else { 0.0 };
        let key = script::key(beh, &info, s, t);
        let mut pose = key.posture.pose(&rotation::log(&root));
        let pelvis_l = Vector3::new(key.pelvis_xz[0], -pelvis_h, key.pelvis_xz[1]);
        let mut trans = w.apply(&pelvis_l) - skel.rest[0];
        let fk = skel.fk(&pose, &trans);
        let mut object = match key.object {
            script::ObjectMotion::Free { r, t } => Rigid { r: w.r * r, t: w.apply(&t) },
            script::ObjectMotion::OnBack => {
                let off = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
                let r9 = fk.rot[j::SPINE3];
                let d = Vector3::new(0.0, -0.36, -(0.10 + info.depth / 2.0 + 0.01));
                Rigid { r: r9 * off, t: fk.pos[j::SPINE3] + r9 * (d - off * info.centre) }
            }
        };
        // Rest on the floor (and on the seat when sitting): lift so no vertex is below support.
        let support =
            key.supports.then(|| Support::new(obj_mesh, &object, &rig.stage, info.seat_h));
        let params = |pose: &[f64], trans: &Vector3<f64>| BodyParams {
            pose: pose.to_vec(),
            betas: p0.betas.clone(),
            trans: [trans.x, trans.y, trans.z],
        };
        let posed =
            body.forward(&params(&pose, &trans)).map_err(|e| SynthError::Other(e.to_string()))?;
        let inv_stage = rig.stage.inverse();
        let mut lift = f64::MIN;
        for v in &posed.vertices {
            let p = Vector3::from(*v);
            let h = CAMERA_HEIGHT - g.dot(&p);
            let sup = support.as_ref().map_or(0.0, |s| {
                let q = inv_stage.apply(&p);
                s.at(q.x, q.z)
            });
            lift = lift.max(sup - h);
        }
        trans -= g * lift;
        if let script::ObjectMotion::OnBack = key.object {
            object.t -= g * lift;
        }
        // Contacts by IK.
        let fk = skel.fk(&pose, &trans);
        let mut residual = Vector3::zeros();
        let mut n_full = 0;
        for c in &key.contacts {
            if c.weight <= 1e-6 {
                continue;
            }
            let (eff, dofs, off) = match c.effector {
                Effector::LeftHand => (j::L_HAND, arm_dofs(true), 0.04),
                Effector::RightHand => (j::R_HAND, arm_dofs(false), 0.04),
                Effector::RightFoot => (j::R_FOOT, leg_dofs(false), 0.03),
            };
            let target = object.apply(&(c.point + c.normal * off));
            let e0 = fk.pos[eff];
            let goal = e0 + (target - e0) * c.weight;
            solve_ik(&skel, &mut pose, &trans, eff, &goal, &dofs, 40);
            if c.weight > 0.999 {
                residual += skel.fk(&pose, &trans).pos[eff] - target;
                n_full += 1;
            }
        }
        if key.carried && n_full > 0 {
            // Blend the correction in with the lift so the object never jumps.
            let l = key.lift_amount;
            object.t += residual / n_full as f64 * script::ramp(l, 0.0, 0.5);
        }
        let p = params(&pose, &trans);
        let posed = body.forward(&p).map_err(|e| SynthError::Other(e.to_string()))?;
        let on_floor = !key.carried && key.object != script::ObjectMotion::OnBack;
        push_out(&mut object, obj_mesh, &posed.vertices, on_floor, &g)?;
        frames.push(MotionFrame { params: p, object });
    }
    Ok(frames)
}

/// Moves `object` so no body vertex is more than [`MAX_PENETRATION`] inside it (floor objects
/// are never pushed into the floor); returns the displacement applied.
fn push_out(
    object: &mut Rigid,
    mesh: &TriMesh,
    body: &[[f64; 3]],
    on_floor: bool,
    g: &Vector3<f64>,
) -> Result<Vector3<f64>> {
    let world = mesh.transformed(object);
    let index =
        MeshIndex::new(&world).map_err(|e| SynthError::Other(format!("object index: {e}")))?;
    let world_centre = {
        let (lo, hi) = world.bounds();
        Vector3::new(
            (lo[0] + hi[0]) as f64 / 2.0,
            (lo[1] + hi[1]) as f64 / 2.0,
            (lo[2] + hi[2]) as f64 / 2.0,
        )
    };
    let mut shift = Vector3::zeros();
    for _ in 0..12 {
        let pts: Vec<[f32; 3]> = body
            .iter()
            .map(|v| [(v[0] - shift.x) as f32, (v[1] - shift.y) as f32, (v[2] - shift.z) as f32])
            .collect();
        let sd = index.signed_distance_many(&pts);
        let (k, d) = sd
            .iter()
            .enumerate()
            .fold((0, f32::MAX), |a, (i, &d)| if d < a.1 { (i, d) } else { a });
        if d >= -MAX_PENETRATION * 0.75 {
            break;
        }
        let cp = index.closest(pts[k]).point;
        let dir =
            Vector3::new(pts[k][0] - cp[0], pts[k][1] - cp[1], pts[k][2] - cp[2]).map(|x| x as f64);
        let mut m = dir * ((-d as f64 + 0.003) / (-d as f64).max(1e-6));
        if on_floor && g.dot(&m) > 0.0 {
            // Never push a floor object into the floor: slide it away from the vertex instead.
            let need = m.norm();
            m -= g * g.dot(&m);
            if m.norm() < 0.5 * need {
                let c = world_centre - Vector3::from(body[k]);
                let hz = c - g * g.dot(&c);
                m = hz.normalize() * need;
            }
        }
        shift += m;
    }
    object.t += shift;
    Ok(shift)
}

#[cfg(test)]
mod tests;
