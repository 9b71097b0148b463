//! The per-sequence layout of an interaction: the subject's body measured once, then where the
//! object rests and is held, the contact points on its surface, and how far the person must
//! bend to reach them, found by a small search that checks reach (forward kinematics) and then
//! clearance (the posed body against the object's distance field).

use super::info::{BIN, BodyDims};
use super::script::{self, Behaviour, Bend, Contact, Effector, Key, ObjectMotion, Plan};
use super::{Ctx, PALM_GAP};
use crate::error::Result;
use crate::skeleton::{Posture, j};
use behave_geom::Rigid;
use nalgebra::{Matrix3, Vector3};

/// Largest shoulder–target distance the layout plans for, as a fraction of the arm's length.
const REACH: f64 = 0.94;
/// Clearance the layout keeps between the body and the object, metres.
const CLEAR: f64 = 0.0;
/// Deepest body penetration into the object a planned lift may leave, metres (a carried object
/// is pushed out to `PUSH_DEPTH`, so a lift against the body reaches that depth).
const LIFT_DEPTH: f64 = super::PUSH_DEPTH + 0.001;
/// Distances of the object's near face in front of the feet the layout tries, metres.
const GAPS: [f64; 6] = [0.20, 0.26, 0.32, 0.40, 0.48, 0.56];

impl Ctx<'_> {
    /// Body translation in `L` for `pose` with the feet (`anchor`) or the pelvis at `xz`, and the
    /// pelvis at the height that puts the feet on the floor (estimated from the joints; the
    /// caller corrects it with the vertices).
    pub(crate) fn place(
        &self,
        dims: &BodyDims,
        pose: &[f64],
        xz: [f64; 2],
        anchor: bool,
    ) -> Vector3<f64> {
        let rest = self.skel.rest[j::PELVIS];
        let mut trans = Vector3::new(xz[0], -dims.pelvis_h, xz[1]) - rest;
        let fk = self.skel.fk(pose, &trans);
        if anchor {
            let ank = (fk.pos[j::L_ANKLE] + fk.pos[j::R_ANKLE]) / 2.0;
            trans.x += xz[0] + dims.feet[0] - ank.x;
            trans.z += xz[1] + dims.feet[1] - ank.z;
        }
        trans.y = -dims.pelvis_height(&fk.pos) - rest.y;
        trans
    }

    /// Measures the subject standing and walking (see [`BodyDims`]).
    pub(crate) fn measure(&self) -> Result<BodyDims> {
        let stand = Posture::standing().pose(&self.root);
        let rest = self.skel.rest[j::PELVIS];
        let t0 = -rest;
        let verts = self.vertices(&stand, &t0)?;
        let pelvis_h = verts.iter().map(|v| v[1]).fold(f64::MIN, f64::max);
        let fk = self.skel.fk(&stand, &t0);
        let h = |k: usize| pelvis_h - fk.pos[k].y;
        let ank = (fk.pos[j::L_ANKLE] + fk.pos[j::R_ANKLE]) / 2.0;
        let up = Vector3::new(0.0, -pelvis_h, 0.0);
        let mut dims = BodyDims {
            pelvis_h,
            shoulder: [fk.pos[j::L_SHOULDER] + up, fk.pos[j::R_SHOULDER] + up],
            arm: (self.skel.rest[j::L_HAND] - self.skel.rest[j::L_SHOULDER]).norm(),
            ankle_h: 0.5 * (h(j::L_ANKLE) + h(j::R_ANKLE)),
            toe_h: 0.5 * (h(j::L_FOOT) + h(j::R_FOOT)),
            front: vec![0.0; 101],
            right: vec![0.0; 101],
            back: vec![0.0; 101],
            spine3: fk.pos[j::SPINE3] + up,
            feet: [ank.x - fk.pos[j::PELVIS].x, ank.z - fk.pos[j::PELVIS].z],
            arm_r: self.dims.arm_r,
            palm_r: self.dims.palm_r,
        };
        // Standing and the two extremes of the gait (the script's swing of ±0.3 rad).
        let mut postures = [Posture::standing(); 3];
        postures[1].hip_flex = [0.3, -0.3];
        postures[1].knee_flex = [0.45, 0.0];
        postures[2].hip_flex = [-0.3, 0.3];
        postures[2].knee_flex = [0.0, 0.45];
        for p in postures {
            let pose = p.pose(&self.root);
            let mut trans = self.place(&dims, &pose, [0.0, 0.0], true);
            let v = self.vertices(&pose, &trans)?;
            trans.y -= self.lift(&v, None);
            for (k, v) in self.vertices(&pose, &trans)?.iter().enumerate() {
                if self.arm[k] {
                    continue;
                }
                let b = ((-v[1] / BIN).floor().max(0.0) as usize).min(100);
                dims.front[b] = dims.front[b].min(v[2]);
                dims.right[b] = dims.right[b].min(v[0]);
                dims.back[b] = dims.back[b].max(v[2]);
            }
        }
        Ok(dims)
    }

    /// Hand targets (`L`) of `contacts` with the object at `object`.
    fn targets(&self, contacts: &[Contact], object: &Rigid) -> Vec<(Effector, Vector3<f64>)> {
        contacts
            .iter()
            .map(|c| {
                let off = self.contact_joint(c.effector).1;
                (c.effector, object.apply(&c.point) + object.r * c.normal * off)
            })
            .collect()
    }

    /// Largest shoulder–target distance over the hand targets, in arm lengths, for shoulders `sh`.
    fn reach_ratio(&self, targets: &[(Effector, Vector3<f64>)], sh: [Vector3<f64>; 2]) -> f64 {
        targets
            .iter()
            .filter(|(e, _)| *e != Effector::RightFoot)
            .map(|(e, p)| (p - sh[(*e == Effector::RightHand) as usize]).norm() / self.dims.arm)
            .fold(0.0, f64::max)
    }

    /// The least bend at which the hands reach `contacts` on the object at `object` without the
    /// body touching it (also in the extremes of the gait when `walking`), if any.
    fn bend_search(&self, contacts: &[Contact], object: &Rigid, walking: bool) -> Option<Bend> {
        let targets = self.targets(contacts, object);
        let mut cands: Vec<Bend> = (0..=10)
            .flat_map(|a| {
                (0..=10).map(move |b| Bend { squat: a as f64 / 10.0, stoop: b as f64 / 10.0 })
            })
            .collect();
        // Least effort first; a squat (knees forward, toward the object) costs more than a stoop.
        let effort = |b: &Bend| 1.4 * b.squat + b.stoop;
        cands.sort_by(|x, y| (effort(x), x.squat).partial_cmp(&(effort(y), y.squat)).unwrap());
        let mut exact = 0;
        for b in cands {
            let posture = script::bend(&Posture::standing(), b);
            let pose = posture.pose(&self.root);
            let trans = self.place(&self.dims, &pose, [0.0, 0.0], true);
            let fk = self.skel.fk(&pose, &trans);
            if self.reach_ratio(&targets, [fk.pos[j::L_SHOULDER], fk.pos[j::R_SHOULDER]]) > REACH {
                continue;
            }
            exact += 1;
            if exact > 8 {
                break;
            }
            let phases: &[f64] = if walking { &[0.0, 0.5, 1.5] } else { &[0.0] };
            if phases.iter().all(|&ph| {
                let amp = if ph == 0.0 { 0.0 } else { 1.0 };
                let p = script::gait(&posture, ph * std::f64::consts::PI, amp);
                self.clear(contacts, object, p)
            }) {
                return Some(b);
            }
        }
        None
    }

    /// Whether the body in `posture`, resting on the floor with its hands on `contacts`, stays
    /// clear of the object at `object` and reaches the contacts.
    fn clear(&self, contacts: &[Contact], object: &Rigid, posture: Posture) -> bool {
        let key = Key {
            pelvis_xz: [0.0, 0.0],
            anchor_feet: true,
            posture,
            object: ObjectMotion::Free { r: object.r, t: object.t },
            contacts: contacts.iter().map(|c| Contact { weight: 1.0, ..*c }).collect(),
            supports: false,
            carried: false,
            lift_amount: 0.0,
            reach_bend: None,
        };
        let Ok((_, sol)) = self.solve_with(key) else { return false };
        let fk = self.skel.fk(&sol.pose, &sol.trans);
        let reached = self
            .targets(contacts, object)
            .iter()
            .all(|(e, p)| (fk.pos[self.contact_joint(*e).0] - p).norm() < 0.004);
        reached && self.collider.deepest(object, &sol.verts, CLEAR).is_none()
    }

    /// Right hip and knee flexion (on the standing posture) that bring the toes nearest to the
    /// foot contact `c` on the object at `object` (a grid search over the two angles).
    fn foot_reach(&self, c: &Contact, object: &Rigid) -> [f64; 2] {
        let target = self.targets(std::slice::from_ref(c), object)[0].1;
        let mut best = (f64::MAX, [0.0; 2]);
        for a in 0..=30 {
            for b in 0..=32 {
                let (h, k) = (a as f64 * 0.04, b as f64 * 0.05);
                let mut p = Posture::standing();
                p.hip_flex[1] = h;
                p.knee_flex[1] = k;
                let pose = p.pose(&self.root);
                let trans = self.place(&self.dims, &pose, [0.0, 0.0], false);
                let d = (self.skel.fk(&pose, &trans).pos[j::R_FOOT] - target).norm();
                if d < best.0 {
                    best = (d, [h, k]);
                }
            }
        }
        best.1
    }

    /// Bounds of the object's template box turned by `r` (no translation).
    fn turned_bounds(&self, r: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let o = &self.info;
        let mut lo = Vector3::repeat(f64::MAX);
        let mut hi = Vector3::repeat(f64::MIN);
        for k in 0..8 {
            let p = Vector3::new(
                if k & 1 == 0 { o.lo.x } else { o.hi.x },
                if k & 2 == 0 { o.lo.y } else { o.hi.y },
                if k & 4 == 0 { o.lo.z } else { o.hi.z },
            );
            let q = r * p;
            lo = lo.inf(&q);
            hi = hi.sup(&q);
        }
        (lo, hi)
    }

    /// Two-hand grips on the object turned by `r`: on its left (+x) and right (−x) sides at the
    /// grip height (or, for thin objects, on top near the sides), at the object's middle in z
    /// (`middle`) or near its near (+z) side, on the surface.
    fn side_grips(&self, r: &Matrix3<f64>, middle: bool) -> Vec<Contact> {
        let o = &self.info;
        let (lo, hi) = self.turned_bounds(r);
        let cx = 0.5 * (lo.x + hi.x);
        let half = 0.5 * (hi.x - lo.x);
        let zg = if middle { 0.5 * (lo.z + hi.z) } else { hi.z - (0.5 * (hi.z - lo.z)).min(0.08) };
        let thin = o.grip_h < 0.06;
        [(Effector::LeftHand, 1.0), (Effector::RightHand, -1.0)]
            .into_iter()
            .map(|(e, sx)| {
                let probe = if thin {
                    Vector3::new(cx + sx * (half - 0.06), -o.height - 0.3, zg)
                } else {
                    Vector3::new(cx + sx * (half + 0.3), o.grip_y, zg)
                };
                let (point, normal) = self.collider.probe(&(r.transpose() * probe));
                Contact { effector: e, point, normal, weight: 1.0, palm: Vector3::zeros() }
            })
            .collect()
    }

    /// The object turned by `r` on the floor straight ahead, its near face `gap` in front.
    fn ahead(&self, r: &Matrix3<f64>, gap: f64) -> Rigid {
        let (lo, hi) = self.turned_bounds(r);
        Rigid { r: *r, t: Vector3::new(-0.5 * (lo.x + hi.x), 0.0, -gap - hi.z) }
    }

    /// Probed contact points near `(x, y, z)` from direction `dir` (template frame).
    fn probed(&self, e: Effector, at: Vector3<f64>, dir: Vector3<f64>) -> Contact {
        let (point, normal) = self.collider.probe(&(at + dir * 0.3));
        Contact { effector: e, point, normal, weight: 1.0, palm: Vector3::zeros() }
    }

    /// The object (turned by `r`) held in front with both hands: centred, its near face `gap`
    /// in front of the body, the grips at the lowest height from `pref_h` up that the arms
    /// reach standing.
    fn front_hold(&self, contacts: &[Contact], r: &Matrix3<f64>, pref_h: f64, gap: f64) -> Rigid {
        let o = &self.info;
        let (lo, hi) = self.turned_bounds(r);
        let mut best = (f64::MAX, Rigid::identity());
        let mut h = pref_h;
        while h <= 1.36 {
            let dy = h - o.grip_h;
            let zn = self.dims.front(dy, dy + o.height) - gap;
            let hold = Rigid { r: *r, t: Vector3::new(-0.5 * (lo.x + hi.x), -dy, zn - hi.z) };
            let ratio = self.reach_ratio(&self.targets(contacts, &hold), self.dims.shoulder);
            if ratio <= REACH {
                return hold;
            }
            if ratio < best.0 {
                best = (ratio, hold);
            }
            h += 0.02;
        }
        best.1
    }

    /// The object on the floor in front at the nearest of a few distances where the person can
    /// reach `contacts`, and the bend that does; `at(gap)` places the object for a distance.
    fn floor_reach(
        &self,
        contacts: &[Contact],
        at: impl Fn(f64) -> Rigid,
        walking: bool,
    ) -> (Rigid, Bend) {
        for gap in GAPS {
            let rest = at(gap);
            if let Some(b) = self.bend_search(contacts, &rest, walking) {
                return (rest, b);
            }
        }
        (at(0.32), Bend { squat: 0.6, stoop: 0.6 })
    }

    /// Like [`Ctx::floor_reach`] for an object that is lifted to a hold: the first of `holds`
    /// (in order of preference) and the nearest rest distance whose approach and lift keep the
    /// object out of the body and in the hands ([`Ctx::lift_excess`] zero); where none does,
    /// the one that comes nearest. Returns `(rest, hold, bend, whether it does)`.
    fn lift_reach(
        &self,
        contacts: &[Contact],
        at: impl Fn(f64) -> Rigid,
        holds: &[Rigid],
    ) -> (Rigid, Rigid, Bend, bool) {
        // The bend at each rest distance does not depend on the hold: searched once, lazily.
        let mut bends: Vec<Option<Option<Bend>>> = vec![None; GAPS.len()];
        let mut best = None;
        let mut bound = f64::MAX;
        for hold in holds {
            for (g, gap) in GAPS.iter().enumerate() {
                let rest = at(*gap);
                let b = *bends[g].get_or_insert_with(|| self.bend_search(contacts, &rest, false));
                let Some(b) = b else { continue };
                let e = self.lift_excess(contacts, &rest, hold, b, bound);
                if e == 0.0 {
                    return (rest, hold.clone(), b, true);
                }
                if e < bound {
                    bound = e;
                    best = Some((rest, hold.clone(), b));
                }
            }
        }
        let (rest, hold, b) =
            best.unwrap_or((at(0.32), holds[0].clone(), Bend { squat: 0.6, stoop: 0.6 }));
        (rest, hold, b, false)
    }

    /// How far reaching for the object at `rest` and lifting it to `hold` goes beyond keeping
    /// it out of the body (3 mm on the approach, `LIFT_DEPTH` lifted) and in the hands (3 mm),
    /// at the worst of a few instants of the approach and the lift, metres (0: it keeps both);
    /// stops once beyond `bound`.
    fn lift_excess(
        &self,
        contacts: &[Contact],
        rest: &Rigid,
        hold: &Rigid,
        bend: Bend,
        bound: f64,
    ) -> f64 {
        let mut plan = Plan {
            rest: rest.clone(),
            hold: hold.clone(),
            contacts: contacts.to_vec(),
            bend,
            ..Plan::default()
        };
        // The hands keep their grip as the sequence will (see `make_plan`).
        self.set_palms(&mut plan);
        let [a, b, ..] = script::LIFT;
        // The approach (the legs and arms bending toward the object), then the lift.
        let approach = [0.17, 0.145, 0.12].map(|s| (s, 0.003, false));
        let lift =
            [0.33, 0.48, 0.55, 0.6, 0.66, 0.76, 0.95].map(|f| (a + (b - a) * f, LIFT_DEPTH, true));
        let mut worst = 0.0f64;
        for (s, depth, held) in approach.into_iter().chain(lift) {
            let key = script::key(self.beh, &plan, &self.info, s, 0.0);
            let Ok((key, sol)) = self.solve_with(key) else { return f64::MAX };
            if let Some(d) = self.collider.deepest(&sol.object, &sol.verts, -depth) {
                worst = worst.max(-d.depth - depth);
            }
            if held {
                let fk = self.skel.fk(&sol.pose, &sol.trans);
                for (e, p) in self.targets(&key.contacts, &sol.object) {
                    worst = worst.max((fk.pos[self.contact_joint(e).0] - p).norm() - 0.003);
                }
            }
            if worst > bound {
                break;
            }
        }
        worst
    }

    /// The layout of this sequence's behaviour, with each hand's palm axis taken from the
    /// posture that first reaches the object (at rest, or held for objects held throughout).
    pub(crate) fn make_plan(&self) -> Plan {
        let mut plan = self.layout();
        self.set_palms(&mut plan);
        plan
    }

    /// Sets each contact's palm axis from the posture at the first scripted instant with every
    /// contact held (`t` only drives periodic motions), if any.
    fn set_palms(&self, plan: &mut Plan) {
        let Some(s) = (0..=100).map(|k| k as f64 / 100.0).find(|&s| {
            let key = script::key(self.beh, plan, &self.info, s, 0.0);
            !key.contacts.is_empty() && key.contacts.iter().all(|c| c.weight > 0.999)
        }) else {
            return;
        };
        let key = script::key(self.beh, plan, &self.info, s, 0.0);
        if let Ok((_, sol)) = self.solve_with(key) {
            let fk = self.skel.fk(&sol.pose, &sol.trans);
            for c in plan.contacts.iter_mut() {
                let k = self.contact_joint(c.effector).0;
                c.palm = fk.rot[k].transpose() * (sol.object.r * c.normal);
            }
        }
    }

    /// Where the object rests and is held, the contacts, and the bend (see [`Ctx::make_plan`]).
    fn layout(&self) -> Plan {
        let o = self.info.clone();
        let ident = Matrix3::identity();
        let ahead = |gap: f64| self.ahead(&ident, gap);
        let up = -Vector3::y();
        let ez = Vector3::z();
        match self.beh {
            Behaviour::TwoHands { hug, play, start_lifted, .. } => {
                // Long objects are held by their ends, pointing away from the body; chairs (the
                // seat well below the top) with the backrest away, out of the stooping head's way.
                let r = if o.width > 0.5 && o.depth < 0.5 {
                    script::yaw(std::f64::consts::FRAC_PI_2)
                } else if o.seat_h < 0.8 * o.height {
                    script::yaw(std::f64::consts::PI)
                } else {
                    ident
                };
                // Grip heights for a 1.44 m shoulder height, scaled to the subject's.
                let (pref, gap) = match (hug, play, start_lifted) {
                    (true, _, _) => (1.1, 0.012),
                    (_, true, _) => (1.0, 0.05),
                    (_, _, true) => (1.0, 0.12),
                    _ => (0.85, 0.04),
                };
                let pref = pref * -self.dims.shoulder[0].y / 1.44;
                // Thin objects are hugged by their middle, or (where the person cannot lift it
                // so) near their near side like any other.
                let middle: &[bool] = if hug && o.depth <= 0.3 { &[true, false] } else { &[false] };
                let mut first = None;
                for &m in middle {
                    let contacts = self.side_grips(&r, m);
                    let hold = self.front_hold(&contacts, &r, pref, gap);
                    if start_lifted {
                        return Plan { rest: hold.clone(), hold, contacts, ..Plan::default() };
                    }
                    // Held farther out where the body would meet the object on the way up.
                    let holds = [
                        hold,
                        self.front_hold(&contacts, &r, pref, gap + 0.05),
                        self.front_hold(&contacts, &r, pref, gap + 0.10),
                    ];
                    let (rest, hold, bend, ok) =
                        self.lift_reach(&contacts, |g| self.ahead(&r, g), &holds);
                    let plan = Plan { rest, hold, contacts, bend, ..Plan::default() };
                    if ok {
                        return plan;
                    }
                    first.get_or_insert(plan);
                }
                first.unwrap()
            }
            Behaviour::OneHand => self.one_hand_plan(),
            Behaviour::Slide { foot: true, .. } => {
                let y = -(o.height * 0.4).min(0.10);
                let x = -0.09 + o.centre.x;
                let c = self.probed(Effector::RightFoot, Vector3::new(x, y, o.hi.z), ez);
                let dist = match self.beh {
                    Behaviour::Slide { dist, .. } => dist,
                    _ => 0.0,
                };
                let rest = ahead(0.24);
                // At the end of the push the pelvis has leant 0.4 of the way forward.
                let end = Rigid { r: rest.r, t: rest.t - ez * (0.6 * dist) };
                let foot = [self.foot_reach(&c, &rest), self.foot_reach(&c, &end)];
                Plan { rest: rest.clone(), hold: rest, contacts: vec![c], foot, ..Plan::default() }
            }
            Behaviour::Slide { one_hand: true, .. } => {
                let c = Contact {
                    effector: Effector::RightHand,
                    point: o.handle,
                    normal: o.handle_n,
                    weight: 1.0,
                    palm: Vector3::zeros(),
                };
                let at = |gap: f64| Rigid {
                    r: ident,
                    t: Vector3::new(-0.22 - o.handle.x, 0.0, -gap - o.handle.z),
                };
                let (rest, bend) = self.floor_reach(&[c], at, true);
                Plan { rest: rest.clone(), hold: rest, contacts: vec![c], bend, ..Plan::default() }
            }
            Behaviour::Slide { .. } => {
                let hy = -(o.height - 0.05).min(1.0);
                let dx = (o.width * 0.3).min(0.2);
                let contacts = vec![
                    self.probed(Effector::LeftHand, Vector3::new(o.centre.x + dx, hy, o.hi.z), ez),
                    self.probed(Effector::RightHand, Vector3::new(o.centre.x - dx, hy, o.hi.z), ez),
                ];
                let (rest, bend) = self.floor_reach(&contacts, ahead, true);
                Plan { rest: rest.clone(), hold: rest, contacts, bend, ..Plan::default() }
            }
            Behaviour::Lean => {
                let y = -o.height;
                let z = o.hi.z - 0.08;
                let contacts = vec![
                    self.probed(Effector::LeftHand, Vector3::new(o.centre.x + 0.17, y, z), up),
                    self.probed(Effector::RightHand, Vector3::new(o.centre.x - 0.17, y, z), up),
                ];
                let (rest, bend) = self.floor_reach(&contacts, ahead, false);
                Plan { rest: rest.clone(), hold: rest, contacts, bend, ..Plan::default() }
            }
            Behaviour::Sit { cycles } => {
                // Seated with the knees 10 cm beyond the seat's front edge, the buttocks on it,
                // and forward by as many centimetres (up to 5) as keep the back out of a backrest.
                let thigh = (self.skel.rest[j::L_KNEE] - self.skel.rest[j::L_HIP]).norm();
                let (front, preferred) = (-o.depth / 2.0, o.seat_z - o.centre.z + 0.04);
                let seat = preferred.min(front + thigh - 0.10).max(front + 0.10);
                let mut plan = Plan { seat, ..Plan::default() };
                // The middle of the first sit (see `script::key`).
                let s = 0.55 / cycles.max(1) as f64;
                for _ in 0..5 {
                    let key = script::key(self.beh, &plan, &self.info, s, 0.0);
                    let Ok((_, sol)) = self.solve_with(key) else { break };
                    if plan.seat - 0.01 < front + 0.10
                        || self.collider.deepest(&sol.object, &sol.verts, -0.002).is_none()
                    {
                        break;
                    }
                    plan.seat -= 0.01;
                }
                plan
            }
            Behaviour::Back => {
                // The side facing the back (+z) just behind the back at the pack's heights.
                let sp = self.dims.spine3;
                let band = (-sp.y - 0.36, -sp.y + o.height - 0.36);
                let back = self.dims.back(band.0, band.1) - sp.z;
                Plan { back: back + (o.hi.z - o.centre.z) + 0.012, ..Plan::default() }
            }
            Behaviour::Free => {
                let rest = Rigid {
                    r: script::yaw(0.4),
                    t: Vector3::new(0.55 - o.centre.x, 0.0, -0.35 - o.centre.z),
                };
                Plan { rest: rest.clone(), hold: rest, ..Plan::default() }
            }
        }
    }

    /// One hand on the handle: picked up in front on the right, carried hanging at the right side.
    fn one_hand_plan(&self) -> Plan {
        let o = &self.info;
        let c = Contact {
            effector: Effector::RightHand,
            point: o.handle,
            normal: o.handle_n,
            weight: 1.0,
            palm: Vector3::zeros(),
        };
        // Turned a quarter so the thin side faces the leg, with the handle's normal outward.
        let mut r = script::yaw(std::f64::consts::FRAC_PI_2);
        if (r * o.handle_n).x > 1e-6 {
            r = script::yaw(-std::f64::consts::FRAC_PI_2);
        }
        let hp = r * o.handle;
        // x range of the turned object.
        let corners: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                let p = Vector3::new(
                    if k & 1 == 0 { o.lo.x } else { o.hi.x },
                    if k & 2 == 0 { o.lo.y } else { o.hi.y },
                    if k & 4 == 0 { o.lo.z } else { o.hi.z },
                );
                r * p
            })
            .collect();
        let max_x = corners.iter().map(|p| p.x).fold(f64::MIN, f64::max);
        // On the floor at the right front: the handle 0.22 m right of the feet, or further
        // where the object's inner side would come within 4 cm of the legs' width (the
        // thighs keep it when the person squats).
        let legs = self.dims.right_side(0.0, self.dims.pelvis_h);
        let x = (-0.22 - hp.x).min(legs - 0.04 - max_x);
        let at = |gap: f64| Rigid { r, t: Vector3::new(x, 0.0, -gap - hp.z) };
        let n = r * o.handle_n;
        let sh = self.dims.shoulder[1];
        // Hanging at the right side, `clear` outside the body's side, the shoulder–hand distance
        // `frac` of the planned reach.
        let hold_at = |clear: f64, frac: f64| {
            let mut dy = 0.02f64;
            let mut hold = Rigid::identity();
            for _ in 0..3 {
                let side = self.dims.right_side(dy, dy + o.height);
                let tx = side - clear - max_x;
                let target_x = tx + hp.x + n.x * (self.dims.palm_r + PALM_GAP);
                let dz = 0.02;
                let lat = target_x - sh.x;
                let v =
                    ((REACH * frac * self.dims.arm).powi(2) - lat * lat - dz * dz).max(0.0).sqrt();
                let target_h = -(sh.y) - v;
                dy = (target_h - (-hp.y) - (-n.y) * (self.dims.palm_r + PALM_GAP)).max(0.02);
                hold = Rigid {
                    r,
                    t: Vector3::new(
                        tx,
                        -dy,
                        sh.z - dz - hp.z - n.z * (self.dims.palm_r + PALM_GAP),
                    ),
                };
            }
            hold
        };
        // Farther out, or higher (the elbow bent), where the arm or the body would meet the
        // object.
        let holds = [
            hold_at(0.03, 0.97),
            hold_at(0.06, 0.97),
            hold_at(0.03, 0.88),
            hold_at(0.06, 0.88),
            hold_at(0.06, 0.8),
            hold_at(0.09, 0.88),
            hold_at(0.09, 0.8),
        ];
        let (rest, hold, bend, _) = self.lift_reach(&[c], at, &holds);
        Plan { rest, hold, contacts: vec![c], bend, ..Plan::default() }
    }
}
