//! Face and hand landmarks on the body mesh, for the simulated OpenPose face (70) and hand
//! (2 × 21) detections in `k{k}.color.json`.
//!
//! Landmarks are chosen once per subject on the subject's shaped rest pose (zero pose: the body
//! faces +z, arms along ±x, palms down) and then follow the posed mesh: each is either a joint or
//! a point fixed in the frame of three nearby vertices (see [`Source`]), so it moves rigidly with
//! the surrounding skin.
//!
//! Face (OpenPose's 68 iBUG landmarks plus the two pupils): a canonical frontal layout of the 68
//! points (jaw line 0–16 from the subject's right ear to the left, brows 17–26, nose bridge
//! 27–30, nostrils 31–35, eyes 36–47, outer lips 48–59, inner lips 60–67), in units of the
//! distance between the BODY_25 eye keypoints, horizontally, and scaled vertically so that the
//! nose tip (landmark 30) lands at the BODY_25 nose keypoint's height. Each point is cast onto
//! the head from the front (ray along −forward, the first hit on a head face), so it sits on the
//! face surface; the jaw line is the face outline seen from the front. 68 and 69 (right and left
//! pupil) are the BODY_25 eye keypoints.
//!
//! Hands (OpenPose order: 0 wrist; 1–4 thumb CMC, MCP, IP, tip; 5–8 index MCP, PIP, DIP, tip;
//! 9–12 middle; 13–16 ring; 17–20 little finger). The open body has modelled fingers but no
//! finger joints (its skeleton is SMPL's 24 joints), so the hand keeps the rest pose's flat,
//! spread shape in every frame, and the finger joints are geometric estimates:
//! - digits are found by sweeping a plane from the fingertips towards the wrist: each digit is a
//!   connected part of the mesh beyond the plane, followed until it merges with another (its
//!   web); the digit furthest forward is the thumb, the others are index to little finger by
//!   forward position;
//! - tip = the digit's vertex furthest from the wrist; base = centroid of the digit's vertices at
//!   its web;
//! - fingers: MCP = base moved back along base → tip by a third of that length (the knuckle lies
//!   inside the palm, proximal to the web), PIP and DIP at 45 % and 75 % of MCP → tip;
//! - thumb: MCP = base, IP halfway to the tip, CMC 70 % of the way from the MCP to the wrist;
//! - wrist = the body's wrist joint.
//!
//! Bodies without such geometry (the capsule body has no fingers; a body without BODY_25 eye
//! and nose keypoints has no face frame) get no landmarks, and their face or hand keypoints are
//! written as undetected (zeros), as OpenPose does.

use behave_body::{Body, BodyParams, Posed};
use nalgebra::Vector3;

/// Number of OpenPose face keypoints.
pub const FACE: usize = 70;
/// Number of OpenPose keypoints per hand.
pub const HAND: usize = 21;

/// Where a landmark comes from on a posed body.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// A skeleton joint.
    Joint(usize),
    /// `a + c₀·e₁ + c₁·e₂ + c₂·e₃` in the orthonormal frame of vertices `(a, b, c)`:
    /// `e₁ ∥ b − a`, `e₃ ∥ e₁ × (c − a)`, `e₂ = e₃ × e₁`.
    Frame {
        /// Vertex ids `a, b, c`.
        v: [u32; 3],
        /// Coordinates in the frame, metres.
        c: [f64; 3],
    },
}

type V3 = Vector3<f64>;

fn frame(a: V3, b: V3, c: V3) -> Option<[V3; 3]> {
    let e1 = (b - a).try_normalize(1e-12)?;
    let e3 = e1.cross(&(c - a)).try_normalize(1e-12)?;
    Some([e1, e3.cross(&e1), e3])
}

impl Source {
    /// The landmark on a posed body (metres); `None` if an index is out of range or the anchor
    /// vertices are degenerate.
    pub fn point(&self, posed: &Posed) -> Option<[f64; 3]> {
        match self {
            Source::Joint(j) => posed.joints.get(*j).copied(),
            Source::Frame { v, c } => {
                let p = |i: u32| posed.vertices.get(i as usize).map(|q| V3::from(*q));
                let (a, b, cc) = (p(v[0])?, p(v[1])?, p(v[2])?);
                let e = frame(a, b, cc)?;
                let q = a + e[0] * c[0] + e[1] * c[1] + e[2] * c[2];
                Some([q.x, q.y, q.z])
            }
        }
    }

    /// Fixes `p` (rest pose) to the three best-spread vertices among `candidates` within
    /// `radius` of it (the nearest, the one furthest from it, and the one spanning the largest
    /// triangle with those two).
    fn anchor(p: V3, verts: &[V3], candidates: &[usize], radius: f64) -> Option<Source> {
        let near: Vec<usize> =
            candidates.iter().copied().filter(|&i| (verts[i] - p).norm() <= radius).collect();
        let d = |i: usize| (verts[i] - p).norm_squared();
        let a = *near.iter().min_by(|&&x, &&y| d(x).total_cmp(&d(y)))?;
        let b = *near.iter().max_by(|&&x, &&y| {
            (verts[x] - verts[a]).norm().total_cmp(&(verts[y] - verts[a]).norm())
        })?;
        let area = |i: usize| (verts[b] - verts[a]).cross(&(verts[i] - verts[a])).norm();
        let c = *near.iter().max_by(|&&x, &&y| area(x).total_cmp(&area(y)))?;
        let e = frame(verts[a], verts[b], verts[c])?;
        let r = p - verts[a];
        Some(Source::Frame {
            v: [a as u32, b as u32, c as u32],
            c: [r.dot(&e[0]), r.dot(&e[1]), r.dot(&e[2])],
        })
    }
}

/// A subject's landmark sources (`None` where the body has no geometry for a point).
#[derive(Debug, Clone, PartialEq)]
pub struct Landmarks {
    /// 70 face points.
    pub face: Vec<Option<Source>>,
    /// 21 left-hand points.
    pub left_hand: Vec<Option<Source>>,
    /// 21 right-hand points.
    pub right_hand: Vec<Option<Source>>,
}

/// Landmarks of one posed frame (metres, world).
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkPoints {
    /// 70 face points.
    pub face: Vec<Option<[f64; 3]>>,
    /// 21 left-hand points.
    pub left_hand: Vec<Option<[f64; 3]>>,
    /// 21 right-hand points.
    pub right_hand: Vec<Option<[f64; 3]>>,
}

/// Canonical frontal layout of the 68 face landmarks: x towards the subject's left, y up, in
/// interocular distances from the midpoint of the eyes (nose tip at y = −0.7).
#[rustfmt::skip]
pub const FACE_LAYOUT: [[f64; 2]; 68] = [
    // 0–16 jaw, subject's right ear → chin → left ear (filled by `jaw`)
    [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
    // 17–21 right brow (outer → inner), 22–26 left brow (inner → outer)
    [-0.95, 0.28], [-0.8, 0.36], [-0.6, 0.40], [-0.4, 0.38], [-0.2, 0.33],
    [0.2, 0.33], [0.4, 0.38], [0.6, 0.40], [0.8, 0.36], [0.95, 0.28],
    // 27–30 nose bridge (30 = tip), 31–35 nostrils (right → left)
    [0.0, 0.0], [0.0, -0.23], [0.0, -0.47], [0.0, -0.7],
    [-0.28, -0.80], [-0.14, -0.84], [0.0, -0.86], [0.14, -0.84], [0.28, -0.80],
    // 36–41 right eye (outer corner, upper lid, inner corner, lower lid)
    [-0.75, 0.0], [-0.6, 0.07], [-0.4, 0.07], [-0.25, 0.0], [-0.4, -0.06], [-0.6, -0.06],
    // 42–47 left eye (inner corner, upper lid, outer corner, lower lid)
    [0.25, 0.0], [0.4, 0.07], [0.6, 0.07], [0.75, 0.0], [0.6, -0.06], [0.4, -0.06],
    // 48–59 outer lips from the right corner, over the upper lip, back under the lower lip
    [-0.42, -1.12], [-0.27, -1.04], [-0.1, -1.0], [0.0, -1.02], [0.1, -1.0], [0.27, -1.04],
    [0.42, -1.12], [0.27, -1.22], [0.12, -1.26], [0.0, -1.27], [-0.12, -1.26], [-0.27, -1.22],
    // 60–67 inner lips
    [-0.36, -1.12], [-0.12, -1.09], [0.0, -1.09], [0.12, -1.09], [0.36, -1.12],
    [0.12, -1.15], [0.0, -1.15], [-0.12, -1.15],
];

/// Layout of jaw point `i` (0–16): an arc from ear height on the subject's right, through the
/// chin 1.7 interocular distances below the eyes, to the left.
fn jaw(i: usize) -> [f64; 2] {
    let phi = std::f64::consts::PI * (i as f64 / 16.0) - std::f64::consts::FRAC_PI_2;
    [1.05 * phi.sin(), -0.1 - 1.6 * phi.cos()]
}

/// Möller–Trumbore: distance along `dir` from `o` to triangle `(a, b, c)`.
fn ray_triangle(o: V3, dir: V3, a: V3, b: V3, c: V3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-15 {
        return None;
    }
    let s = o - a;
    let u = s.dot(&p) / det;
    let q = s.cross(&e1);
    let v = dir.dot(&q) / det;
    let t = e2.dot(&q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// Connected components (by mesh edges) of the vertices where `keep` is true.
fn components(n: usize, faces: &[[u32; 3]], keep: &[bool]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for f in faces {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])] {
            let (a, b) = (a as usize, b as usize);
            if a < n && b < n && keep[a] && keep[b] {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                if ra != rb {
                    parent[ra] = rb;
                }
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in (0..n).filter(|&i| keep[i]) {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    groups.into_values().collect()
}

/// The SMPL-tree joint named `name`.
fn joint(body: &Body, name: &str) -> Option<usize> {
    body.joint_names.iter().position(|n| n == name)
}

impl Landmarks {
    /// Chooses the landmarks of `body` with shape `betas` (see the module docs).
    pub fn new(body: &Body, betas: &[f64]) -> Landmarks {
        let none = |n: usize| vec![None; n];
        let mut params = BodyParams::zeros(body);
        for (d, s) in params.betas.iter_mut().zip(betas) {
            *d = *s;
        }
        let Ok(rest) = body.forward(&params) else {
            return Landmarks { face: none(FACE), left_hand: none(HAND), right_hand: none(HAND) };
        };
        let verts: Vec<V3> = rest.vertices.iter().map(|v| V3::from(*v)).collect();
        Landmarks {
            face: face(body, &rest, &verts).unwrap_or_else(|| none(FACE)),
            left_hand: hand(body, &rest, &verts, true).unwrap_or_else(|| none(HAND)),
            right_hand: hand(body, &rest, &verts, false).unwrap_or_else(|| none(HAND)),
        }
    }

    /// The landmarks on a posed body.
    pub fn points(&self, posed: &Posed) -> LandmarkPoints {
        let eval = |s: &[Option<Source>]| -> Vec<Option<[f64; 3]>> {
            s.iter().map(|x| x.as_ref().and_then(|x| x.point(posed))).collect()
        };
        LandmarkPoints {
            face: eval(&self.face),
            left_hand: eval(&self.left_hand),
            right_hand: eval(&self.right_hand),
        }
    }
}

/// The 70 face landmarks (see the module docs), or `None` without nose and eye keypoints.
fn face(body: &Body, rest: &Posed, verts: &[V3]) -> Option<Vec<Option<Source>>> {
    let kp = behave_body::keypoints::keypoints(body, rest);
    let (nose, reye, leye) = (
        V3::from(kp.first()?.as_ref().copied()?),
        V3::from(kp.get(15)?.as_ref().copied()?),
        V3::from(kp.get(16)?.as_ref().copied()?),
    );
    let o = (reye + leye) * 0.5;
    let d = (leye - reye).norm();
    let ex = (leye - reye).try_normalize(1e-9)?;
    let up = V3::y();
    let ey = (up - ex * up.dot(&ex)).try_normalize(1e-9)?;
    let ez = ex.cross(&ey);
    // Vertical scale: the nose tip of the layout (y = −0.7) at the nose keypoint's height.
    let sy = ((nose - o).dot(&ey) / (-0.7 * d)).clamp(0.6, 1.6);
    // Head faces: all three vertices labelled head (BEHAVE part 0), or above the neck joint.
    let neck = joint(body, "neck").and_then(|j| rest.joints.get(j)).map(|j| V3::from(*j));
    let is_head = |i: u32| match (&body.part_labels, neck) {
        (Some(l), _) => l.get(i as usize) == Some(&0),
        (None, Some(n)) => verts[i as usize].y > n.y,
        (None, None) => true,
    };
    let head: Vec<[u32; 3]> =
        body.faces.iter().copied().filter(|f| f.iter().all(|&i| is_head(i))).collect();
    let head_verts: Vec<usize> = {
        let mut v: Vec<usize> = head.iter().flatten().map(|&i| i as usize).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    if head.is_empty() {
        return None;
    }
    let on_face = |xy: [f64; 2]| -> Option<Source> {
        let target = o + ex * (xy[0] * d) + ey * (xy[1] * sy * d);
        let origin = target + ez * 0.5;
        let hit = head
            .iter()
            .filter_map(|f| {
                let [a, b, c] = f.map(|i| verts[i as usize]);
                ray_triangle(origin, -ez, a, b, c).map(|t| (t, *f))
            })
            .min_by(|x, y| x.0.total_cmp(&y.0));
        match hit {
            Some((t, f)) => {
                let p = origin - ez * t;
                let [a, b, c] = f.map(|i| verts[i as usize]);
                let e = frame(a, b, c)?;
                let r = p - a;
                Some(Source::Frame { v: f, c: [r.dot(&e[0]), r.dot(&e[1]), r.dot(&e[2])] })
            }
            // Outside the head's frontal outline: the nearest head vertex seen from the front.
            None => {
                let off = |i: usize| {
                    let r = verts[i] - target;
                    (r - ez * r.dot(&ez)).norm()
                };
                let best = *head_verts.iter().min_by(|&&x, &&y| off(x).total_cmp(&off(y)))?;
                Source::anchor(verts[best], verts, &head_verts, 0.02)
            }
        }
    };
    let mut out: Vec<Option<Source>> =
        (0..68).map(|i| on_face(if i < 17 { jaw(i) } else { FACE_LAYOUT[i] })).collect();
    // The pupils: the BODY_25 eye keypoints themselves.
    for p in [reye, leye] {
        out.push(Source::anchor(p, verts, &head_verts, 0.02));
    }
    Some(out)
}

/// The 21 landmarks of one hand (see the module docs), or `None` if the rest pose does not
/// show five separate digits beyond the wrist.
fn hand(body: &Body, rest: &Posed, verts: &[V3], left: bool) -> Option<Vec<Option<Source>>> {
    let wj = joint(body, if left { "left_wrist" } else { "right_wrist" })?;
    let w = V3::from(*rest.joints.get(wj)?);
    // Left is +x on SMPL-axis bodies; the arm points outwards along ±x in the rest pose.
    let sgn = if left { 1.0 } else { -1.0 };
    let along = |i: usize| (verts[i].x - w.x) * sgn;
    let in_hand: Vec<bool> = (0..verts.len())
        .map(|i| {
            along(i) > 0.0 && (verts[i].y - w.y).abs() < 0.12 && (verts[i].z - w.z).abs() < 0.15
        })
        .collect();
    let idx: Vec<usize> = (0..verts.len()).filter(|&i| in_hand[i]).collect();
    let a_max = idx.iter().map(|&i| along(i)).fold(0.0f64, f64::max);
    if idx.len() < 50 || a_max < 0.05 {
        return None;
    }
    struct Digit {
        tip: usize,
        verts: Vec<usize>,
        web: f64,
        open: bool,
    }
    let faces: Vec<[u32; 3]> = body
        .faces
        .iter()
        .copied()
        .filter(|f| f.iter().all(|&i| in_hand.get(i as usize) == Some(&true)))
        .collect();
    let mut digits: Vec<Digit> = Vec::new();
    let mut t = a_max - 0.001;
    while t > 0.0 {
        let keep: Vec<bool> = (0..verts.len()).map(|i| in_hand[i] && along(i) > t).collect();
        for comp in components(verts.len(), &faces, &keep).into_iter().filter(|c| c.len() >= 6) {
            let inside: Vec<usize> =
                (0..digits.len()).filter(|&k| comp.binary_search(&digits[k].tip).is_ok()).collect();
            match inside.as_slice() {
                [] => {
                    let tip = *comp.iter().max_by(|&&x, &&y| along(x).total_cmp(&along(y)))?;
                    digits.push(Digit { tip, verts: comp, web: t, open: true });
                }
                [k] if digits[*k].open => {
                    digits[*k].verts = comp;
                    digits[*k].web = t;
                }
                many => many.iter().for_each(|&k| digits[k].open = false),
            }
        }
        t -= 0.001;
    }
    // Digits at least 1.5 cm long; exactly five, or the hand has no fingers.
    digits.retain(|d| along(d.tip) - d.web >= 0.015);
    if digits.len() != 5 {
        return None;
    }
    let base = |d: &Digit| -> V3 {
        let ring: Vec<usize> =
            d.verts.iter().copied().filter(|&i| along(i) <= d.web + 0.004).collect();
        ring.iter().map(|&i| verts[i]).sum::<V3>() / ring.len().max(1) as f64
    };
    // Thumb: the furthest forward (+z); then index → little finger by forward position.
    let centre_z =
        |d: &Digit| d.verts.iter().map(|&i| verts[i].z).sum::<f64>() / d.verts.len() as f64;
    digits.sort_by(|a, b| centre_z(b).total_cmp(&centre_z(a)));
    let at = |p: V3| Source::anchor(p, verts, &idx, 0.03);
    let mut out = vec![Some(Source::Joint(wj))];
    let (thumb, fingers) = digits.split_first()?;
    let (tb, tt) = (base(thumb), verts[thumb.tip]);
    out.push(at(tb + (w - tb) * 0.7));
    out.push(at(tb));
    out.push(at(tb + (tt - tb) * 0.5));
    out.push(at(tt));
    for f in fingers {
        let (b, tip) = (base(f), verts[f.tip]);
        let mcp = b - (tip - b) / 3.0;
        out.push(at(mcp));
        out.push(at(mcp + (tip - mcp) * 0.45));
        out.push(at(mcp + (tip - mcp) * 0.75));
        out.push(at(tip));
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use behave_body::Gender;

    #[test]
    fn open_body_has_face_and_hand_landmarks_in_the_right_places() {
        let body = behave_body::open::load(Gender::Female).unwrap();
        let betas = crate::motion::subject_betas(6);
        let lm = Landmarks::new(&body, &betas[..body.num_betas.min(betas.len())]);
        assert!(lm.face.iter().chain(&lm.left_hand).chain(&lm.right_hand).all(Option::is_some));
        let mut params = BodyParams::zeros(&body);
        params.betas = betas.iter().copied().take(body.num_betas).collect();
        let rest = body.forward(&params).unwrap();
        let pts = lm.points(&rest);
        let p = |v: &Option<[f64; 3]>| V3::from(v.unwrap());
        let face: Vec<V3> = pts.face.iter().map(p).collect();
        let head = V3::from(rest.joints[joint(&body, "head").unwrap()]);
        // Every face point within a head's size of the head joint, in front of it.
        for (i, f) in face.iter().enumerate() {
            assert!((f - head).norm() < 0.16, "face {i} {f:?} far from the head {head:?}");
            assert!(f.z > head.z - 0.05, "face {i} behind the head");
        }
        // Subject's right (−x) vs left (+x): eyes, mouth corners, jaw ends; chin below the mouth.
        assert!(face[36].x < face[39].x && face[39].x < face[42].x && face[42].x < face[45].x);
        assert!(face[48].x < face[54].x && face[0].x < face[16].x);
        assert!(face[8].y < face[57].y && face[57].y < face[33].y && face[33].y < face[27].y);
        // The nose tip sticks out furthest.
        assert!(face.iter().all(|f| f.z <= face[30].z + 1e-9));
        // Hands: wrist = the joint; tips beyond their MCPs; thumb in front of the little finger.
        for (hand, wrist, sgn) in
            [(&pts.left_hand, "left_wrist", 1.0), (&pts.right_hand, "right_wrist", -1.0)]
        {
            let h: Vec<V3> = hand.iter().map(p).collect();
            let w = V3::from(rest.joints[joint(&body, wrist).unwrap()]);
            assert!((h[0] - w).norm() < 1e-12);
            for base in [5, 9, 13, 17] {
                let along = |k: usize| (h[k].x - w.x) * sgn;
                assert!(along(base) < along(base + 1) && along(base + 1) < along(base + 3));
                let len = (h[base + 3] - h[base]).norm();
                assert!((0.05..0.13).contains(&len), "finger {base}: {len} m");
            }
            assert!(h[4].z > h[8].z && h[8].z > h[20].z, "thumb, index, little finger order");
            assert!(h.iter().all(|q| (q - w).norm() < 0.25));
        }
    }

    #[test]
    fn frame_sources_follow_a_rigid_motion() {
        let body = behave_body::open::load(Gender::Male).unwrap();
        let lm = Landmarks::new(&body, &[]);
        let mut params = BodyParams::zeros(&body);
        let rest = body.forward(&params).unwrap();
        // A global rotation and translation moves every landmark rigidly.
        params.pose[0] = 0.4;
        params.pose[1] = -0.3;
        params.trans = [0.2, -0.1, 1.5];
        let moved = body.forward(&params).unwrap();
        let (a, b) = (lm.points(&rest), lm.points(&moved));
        let root = |p: &Posed| V3::from(p.joints[0]);
        let r = behave_geom::rotation::exp(&V3::new(0.4, -0.3, 0.0));
        for (x, y) in a.face.iter().zip(&b.face).chain(a.left_hand.iter().zip(&b.left_hand)) {
            let (x, y) = (V3::from(x.unwrap()), V3::from(y.unwrap()));
            let want = r * (x - root(&rest)) + root(&moved);
            assert!((y - want).norm() < 1e-9, "{y:?} vs {want:?}");
        }
    }

    #[test]
    fn the_capsule_body_has_no_hand_landmarks() {
        let body = crate::capsule::capsule_body(Gender::Male);
        let lm = Landmarks::new(&body, &[]);
        assert!(lm.left_hand.iter().chain(&lm.right_hand).all(Option::is_none));
        assert_eq!((lm.face.len(), lm.left_hand.len()), (FACE, HAND));
    }
}
