//! Where the simulator's time goes: a clock per stage of frame generation, summed over all
//! threads, reported in [`crate::Summary::stages`] and by the `synth` benchmark.
//!
//! With several threads a stage's time is the wall time of the calling thread, which can include
//! unrelated work rayon steals while the stage waits on its own parallel parts; run with one
//! thread (`RAYON_NUM_THREADS=1`) for a breakdown that adds up to CPU time.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The stages of generating a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Motion simulation (per sequence).
    Motion = 0,
    /// Posing the body (forward kinematics, skinning), the object, face normals, 3-D keypoints.
    Pose,
    /// Rasterisation and shading of the four views.
    Render,
    /// Depth noise, dropouts, flying pixels, mask boundary errors.
    Sensor,
    /// 2-D keypoint detection (projection, occlusion test, noise).
    Keypoints,
    /// Image and JSON encoding (JPEG, PNG).
    Encode,
    /// The per-sequence files written on the compute threads (`info.json`, 30 fps fits); the
    /// per-frame files are written by background I/O threads ([`crate::writer`]), not counted.
    Write,
    /// Contact annotation and its npz.
    Contacts,
    /// Person and object fits (pkl and mesh PLY).
    Fits,
}

/// Number of [`Stage`]s.
const N: usize = 9;

/// Seconds per stage, summed over threads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// See [`Stage::Motion`].
    pub motion: f64,
    /// See [`Stage::Pose`].
    pub pose: f64,
    /// See [`Stage::Render`].
    pub render: f64,
    /// See [`Stage::Sensor`].
    pub sensor: f64,
    /// See [`Stage::Keypoints`].
    pub keypoints: f64,
    /// See [`Stage::Encode`].
    pub encode: f64,
    /// See [`Stage::Write`].
    pub write: f64,
    /// See [`Stage::Contacts`].
    pub contacts: f64,
    /// See [`Stage::Fits`].
    pub fits: f64,
}

impl StageTimes {
    /// `(name, seconds)` per stage, in pipeline order.
    pub fn named(&self) -> [(&'static str, f64); N] {
        [
            ("motion", self.motion),
            ("pose", self.pose),
            ("render", self.render),
            ("sensor", self.sensor),
            ("keypoints", self.keypoints),
            ("encode", self.encode),
            ("write", self.write),
            ("contacts", self.contacts),
            ("fits", self.fits),
        ]
    }

    /// Sum over stages, seconds.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|x| x.1).sum()
    }
}

/// Thread-safe accumulators (nanoseconds per stage).
#[derive(Debug, Default)]
pub struct StageClock {
    ns: [AtomicU64; N],
}

impl StageClock {
    /// A start time for [`StageClock::stop`].
    pub fn start(&self) -> Instant {
        Instant::now()
    }

    /// Adds the time since `t0` to `stage`.
    pub fn stop(&self, stage: Stage, t0: Instant) {
        let ns = t0.elapsed().as_nanos().min(u64::MAX as u128) as u64;
        self.ns[stage as usize].fetch_add(ns, Ordering::Relaxed);
    }

    /// The accumulated times.
    pub fn times(&self) -> StageTimes {
        let s = |i: usize| self.ns[i].load(Ordering::Relaxed) as f64 * 1e-9;
        StageTimes {
            motion: s(0),
            pose: s(1),
            render: s(2),
            sensor: s(3),
            keypoints: s(4),
            encode: s(5),
            write: s(6),
            contacts: s(7),
            fits: s(8),
        }
    }
}
