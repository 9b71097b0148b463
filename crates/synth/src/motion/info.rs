//! Measurements of the object (template frame) and of the subject's body (the person's frame
//! `L`) that the scripts lay the interactions out with.

use crate::objects::ObjectModel;
use crate::skeleton::j;
use nalgebra::Vector3;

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
    /// Large furniture (chairs, tables, yoga ball).
    pub big: bool,
    /// A ball (basketball, yoga ball): a sphere of diameter `height` that rolls on the floor.
    pub ball: bool,
    /// A rolled mat (yoga mat): a cylinder of diameter `height` lying along x that rolls on
    /// the floor about its axis before it is picked up.
    pub mat: bool,
    /// A box the person turns over in the hands when lifting it (the small and medium boxes):
    /// gripped at the middle of its sides and half-turned about the line between the hands
    /// (see [`super::turn::turned_over`]).
    pub flips: bool,
    /// An object the person tips over in the hands when lifting it (the stool): on its side
    /// and back (see [`super::turn::tipped`]).
    pub tips: bool,
    /// Amplitude of a one-hand carry's swing on its handle, degrees ([`super::turn::SWING`];
    /// more for the toolbox, whose load hangs well below its handle).
    pub swing: f64,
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
            // The seat's edge, 3 cm under its top.
            "chairblack" => 0.44 / height,
            "chairwood" => 0.435 / height,
            // Just under the top (tables: the edge of the top; stool: the seat; bin: the rim).
            "tablesmall" | "tablesquare" => 0.975,
            "stool" => 0.95,
            "trashbin" => 0.93,
            "plasticcontainer" => 0.8,
            "yogaball" | "basketball" | "keyboard" | "yogamat" | "toolbox" => 0.5,
            // Turned over in the hands: about the middle, so the half turn keeps its volume.
            "boxsmall" | "boxtiny" | "boxmedium" => 0.5,
            _ => 0.6,
        };
        let up = -Vector3::y();
        let (handle, handle_n) = match name {
            "suitcase" => (Vector3::new(0.0, -0.69 - 0.013, 0.0), up),
            "toolbox" => (Vector3::new(0.0, -0.26 - 0.013, 0.0), up),
            "backpack" => (Vector3::new(0.0, -0.498, 0.0), up),
            "trashbin" => (Vector3::new(hi.x, -height * 0.97, 0.0), Vector3::x()),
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
            ball: matches!(name, "basketball" | "yogaball"),
            mat: name == "yogamat",
            flips: matches!(name, "boxsmall" | "boxtiny" | "boxmedium"),
            tips: name == "stool",
            swing: if name == "toolbox" { super::turn::TOOLBOX_SWING } else { super::turn::SWING },
        }
    }

    /// The measurements of a plain box `lo`–`hi` (template frame; a ball if `ball`), for tests.
    #[cfg(test)]
    pub fn from_box(lo: Vector3<f64>, hi: Vector3<f64>, ball: bool) -> ObjectInfo {
        let height = -lo.y;
        ObjectInfo {
            lo,
            hi,
            centre: Vector3::new(0.5 * (lo.x + hi.x), 0.0, 0.5 * (lo.z + hi.z)),
            width: hi.x - lo.x,
            height,
            depth: hi.z - lo.z,
            grip_y: -0.5 * height,
            grip_h: 0.5 * height,
            handle: Vector3::new(0.0, -height, 0.0),
            handle_n: -Vector3::y(),
            seat_h: height,
            seat_z: 0.5 * (lo.z + hi.z),
            big: false,
            ball,
            mat: false,
            flips: false,
            tips: false,
            swing: super::turn::SWING,
        }
    }
}

/// Height of one profile bin, metres.
pub const BIN: f64 = 0.02;

/// The subject's body measured in its standing posture in `L` (y down, facing −z, feet on the
/// floor at the origin), with the torso and legs' extent per height for laying objects out
/// next to the body without touching it.
#[derive(Debug, Clone)]
pub struct BodyDims {
    /// Pelvis joint height standing, metres.
    pub pelvis_h: f64,
    /// Shoulder joints `[left, right]` standing, `L`.
    pub shoulder: [Vector3<f64>; 2],
    /// Shoulder → palm joint length, metres.
    pub arm: f64,
    /// Heights of the ankle and toe joints above the floor standing (for the floor contact
    /// estimate of [`BodyDims::pelvis_height`]).
    pub ankle_h: f64,
    /// See `ankle_h`.
    pub toe_h: f64,
    /// Radii of the upper arm and the forearm (largest vertex distance from the bone), metres.
    pub arm_r: [f64; 2],
    /// Half-thickness of the palm (largest vertex distance from the wrist → palm bone), metres.
    pub palm_r: f64,
    /// Mean ankle position (x, z) relative to the pelvis standing, metres.
    pub feet: [f64; 2],
    /// Per [`BIN`] of height: the frontmost (smallest) z of the torso and legs, over standing
    /// and walking postures.
    pub front: Vec<f64>,
    /// Per bin: the rightmost (smallest) x of the torso and legs.
    pub right: Vec<f64>,
    /// Per bin: the rearmost (largest) z of the torso and legs.
    pub back: Vec<f64>,
    /// Upper-spine joint standing, `L`.
    pub spine3: Vector3<f64>,
}

impl BodyDims {
    fn range(&self, h0: f64, h1: f64) -> std::ops::RangeInclusive<usize> {
        let n = self.front.len() - 1;
        let b0 = ((h0 / BIN).floor().max(0.0) as usize).min(n);
        let b1 = ((h1 / BIN).ceil().max(0.0) as usize).min(n);
        b0..=b1.max(b0)
    }

    /// Frontmost z of the torso and legs between heights `h0` and `h1` (0 where there is none).
    pub fn front(&self, h0: f64, h1: f64) -> f64 {
        self.range(h0, h1).map(|b| self.front[b]).fold(0.0, f64::min)
    }

    /// Rearmost z of the torso and legs between heights `h0` and `h1` (0 where there is none).
    pub fn back(&self, h0: f64, h1: f64) -> f64 {
        self.range(h0, h1).map(|b| self.back[b]).fold(0.0, f64::max)
    }

    /// Rightmost x of the torso and legs between heights `h0` and `h1` (0 where there is none).
    pub fn right_side(&self, h0: f64, h1: f64) -> f64 {
        self.range(h0, h1).map(|b| self.right[b]).fold(0.0, f64::min)
    }

    /// Pelvis height that puts the lower of the feet on the floor, from joint positions `pos`
    /// of a posture (any translation): the ankles and toes keep their standing heights above
    /// the sole.
    pub fn pelvis_height(&self, pos: &[Vector3<f64>]) -> f64 {
        let p = pos[j::PELVIS].y;
        [(j::L_ANKLE, self.ankle_h), (j::R_ANKLE, self.ankle_h), (j::L_FOOT, self.toe_h)]
            .into_iter()
            .chain([(j::R_FOOT, self.toe_h)])
            .map(|(k, h)| pos[k].y - p + h)
            .fold(f64::MIN, f64::max)
    }
}

/// Whether body vertices skinned mostly to joint `k` belong to an arm (shoulder and below).
pub fn is_arm(k: usize) -> bool {
    (j::L_SHOULDER..=j::R_HAND).contains(&k)
}
