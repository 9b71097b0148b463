//! The per-sequence layout of an interaction: the subject's body measured once, then where the
//! object rests and is held, the contact points on its surface, and how far the person must
//! bend to reach them, found by a small search that checks reach (forward kinematics) and then
//! clearance (the posed body against the object's distance field).

use super::info::{BIN, BodyDims};
use super::script::{self, Behaviour, Contact, Effector, Plan};
use super::turn;
use super::{Ctx, PALM_GAP};
use crate::error::Result;
use crate::skeleton::{Posture, j};
use behave_geom::Rigid;
use nalgebra::{Matrix3, Vector3};

/// Largest shoulder–target distance the layout plans for, as a fraction of the arm's length.
pub(super) const REACH: f64 = 0.94;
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
    pub(super) fn targets(
        &self,
        contacts: &[Contact],
        object: &Rigid,
    ) -> Vec<(Effector, Vector3<f64>)> {
        contacts
            .iter()
            .map(|c| {
                let off = self.contact_joint(c.effector).1;
                (c.effector, object.apply(&c.point) + object.r * c.normal * off)
            })
            .collect()
    }

    /// Largest shoulder–target distance over the hand targets, in arm lengths, for shoulders `sh`.
    pub(super) fn reach_ratio(
        &self,
        targets: &[(Effector, Vector3<f64>)],
        sh: [Vector3<f64>; 2],
    ) -> f64 {
        targets
            .iter()
            .filter(|(e, _)| *e != Effector::RightFoot)
            .map(|(e, p)| (p - sh[(*e == Effector::RightHand) as usize]).norm() / self.dims.arm)
            .fold(0.0, f64::max)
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

    /// An empty layout carrying the sequence's turn direction ([`Plan::turn`]).
    pub(super) fn blank_plan(&self) -> Plan {
        Plan { turn: self.turn, ..Plan::default() }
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
    pub(super) fn set_palms(&self, plan: &mut Plan) {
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
                // A box turned over in the hands is held by the middle of its sides, farther
                // out by what its corners sweep nearer the body (see `turn::turned_over`).
                let flips = turn::turns_over(&o, self.beh);
                let gap = if flips { gap + turn::flip_clearance(&o) } else { gap };
                // Thin objects are hugged by their middle, or (where the person cannot lift it
                // so) near their near side like any other.
                let middle: &[bool] = if flips {
                    &[true]
                } else if hug && o.depth <= 0.3 {
                    &[true, false]
                } else {
                    &[false]
                };
                let mut first = None;
                for &m in middle {
                    let contacts = self.side_grips(&r, m);
                    let hold = self.front_hold(&contacts, &r, pref, gap);
                    if start_lifted {
                        return Plan { rest: hold, hold, contacts, ..self.blank_plan() };
                    }
                    // Held farther out where the body would meet the object on the way up.
                    let holds = [
                        hold,
                        self.front_hold(&contacts, &r, pref, gap + 0.05),
                        self.front_hold(&contacts, &r, pref, gap + 0.10),
                    ];
                    let (rest, hold, bend, ok) =
                        self.lift_reach(&contacts, |g| self.ahead(&r, g), &holds);
                    let plan = Plan { rest, hold, contacts, bend, ..self.blank_plan() };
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
                Plan { rest, hold: rest, contacts: vec![c], foot, ..self.blank_plan() }
            }
            Behaviour::Slide { one_hand: true, .. } => {
                let c = self.handle_contact();
                let at = |gap: f64| Rigid {
                    r: ident,
                    t: Vector3::new(-0.22 - o.handle.x, 0.0, -gap - o.handle.z),
                };
                let (rest, bend) = self.floor_reach(&[c], at, true);
                Plan { rest, hold: rest, contacts: vec![c], bend, ..self.blank_plan() }
            }
            Behaviour::Slide { .. } => {
                let hy = -(o.height - 0.05).min(1.0);
                let dx = (o.width * 0.3).min(0.2);
                let contacts = vec![
                    self.probed(Effector::LeftHand, Vector3::new(o.centre.x + dx, hy, o.hi.z), ez),
                    self.probed(Effector::RightHand, Vector3::new(o.centre.x - dx, hy, o.hi.z), ez),
                ];
                let (rest, bend) = self.floor_reach(&contacts, ahead, true);
                Plan { rest, hold: rest, contacts, bend, ..self.blank_plan() }
            }
            Behaviour::Lean => {
                let y = -o.height;
                let z = o.hi.z - 0.08;
                let contacts = vec![
                    self.probed(Effector::LeftHand, Vector3::new(o.centre.x + 0.17, y, z), up),
                    self.probed(Effector::RightHand, Vector3::new(o.centre.x - 0.17, y, z), up),
                ];
                let (rest, bend) = self.floor_reach(&contacts, ahead, false);
                Plan { rest, hold: rest, contacts, bend, ..self.blank_plan() }
            }
            Behaviour::Sit { cycles } => {
                // Seated with the knees 10 cm beyond the seat's front edge, the buttocks on it,
                // and forward by as many centimetres (up to 5) as keep the back out of a backrest.
                let thigh = (self.skel.rest[j::L_KNEE] - self.skel.rest[j::L_HIP]).norm();
                let (front, preferred) = (-o.depth / 2.0, o.seat_z - o.centre.z + 0.04);
                let seat = preferred.min(front + thigh - 0.10).max(front + 0.10);
                let mut plan = Plan { seat, ..self.blank_plan() };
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
                Plan { back: back + (o.hi.z - o.centre.z) + 0.002, ..self.blank_plan() }
            }
            Behaviour::Free => {
                let rest = Rigid {
                    r: script::yaw(0.4),
                    t: Vector3::new(0.55 - o.centre.x, 0.0, -0.35 - o.centre.z),
                };
                Plan { rest, hold: rest, ..self.blank_plan() }
            }
        }
    }

    /// The right hand, fully weighted, on the object's handle (palm axis left to the sequence).
    fn handle_contact(&self) -> Contact {
        Contact {
            effector: Effector::RightHand,
            point: self.info.handle,
            normal: self.info.handle_n,
            weight: 1.0,
            palm: Vector3::zeros(),
        }
    }

    /// One hand on the handle: picked up in front on the right, carried hanging at the right side.
    fn one_hand_plan(&self) -> Plan {
        let o = &self.info;
        let c = self.handle_contact();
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
        Plan { rest, hold, contacts: vec![c], bend, ..self.blank_plan() }
    }
}
