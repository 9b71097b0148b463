//! Adam with the defaults of burn's `AdamConfig::new()` (β₁ = 0.9, β₂ = 0.999, ε = 1e-5, no
//! weight decay), in burn's form: `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`, then
//! `θ ← θ − lr · m · √(1−β₂ᵗ)/(1−β₁ᵗ) / (√v + ε√(1−β₂ᵗ))`, all in f32; and its state file
//! (`optimizer.bin` of a run folder), so that a resumed run continues exactly.

use std::path::Path;

use crate::error::{NetError, Result};

const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;
const EPSILON: f32 = 1e-5;
const MAGIC: &[u8; 8] = b"BHADAM01";

/// Adam's state: the step count and both moment estimates per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    time: u64,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Adam {
    /// A fresh state for `len` parameters.
    pub fn new(len: usize) -> Adam {
        Adam { time: 0, m: vec![0.0; len], v: vec![0.0; len] }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.m.len()
    }

    /// Whether the state holds no parameters.
    pub fn is_empty(&self) -> bool {
        self.m.is_empty()
    }

    /// Steps taken.
    pub fn time(&self) -> u64 {
        self.time
    }

    /// One update of `params` with gradients `grads` and learning rate `lr`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32], lr: f32) {
        use rayon::prelude::*;
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.time += 1;
        let t = self.time.min(i32::MAX as u64) as i32;
        let bc2 = (1.0 - BETA_2.powi(t)).sqrt();
        let factor = bc2 / (1.0 - BETA_1.powi(t));
        let eps = EPSILON * bc2;
        params
            .par_chunks_mut(4096)
            .zip(self.m.par_chunks_mut(4096))
            .zip(self.v.par_chunks_mut(4096))
            .zip(grads.par_chunks(4096))
            .for_each(|(((p, m), v), g)| {
                for i in 0..p.len() {
                    m[i] = m[i] * BETA_1 + g[i] * (1.0 - BETA_1);
                    v[i] = v[i] * BETA_2 + g[i] * g[i] * (1.0 - BETA_2);
                    let delta = m[i] * factor / (v[i].sqrt() + eps);
                    p[i] -= delta * lr;
                }
            });
    }

    /// Writes the state to `path` atomically (little-endian: magic, step, length, m, v).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut bytes = Vec::with_capacity(24 + 8 * self.m.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&self.time.to_le_bytes());
        bytes.extend_from_slice(&(self.m.len() as u64).to_le_bytes());
        for x in self.m.iter().chain(&self.v) {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        behave_jobs::atomic_write(path, &bytes)
            .map_err(|e| NetError::Io { path: path.to_path_buf(), msg: e.to_string() })
    }

    /// Reads a state written by [`Adam::save`].
    pub fn load(path: &Path) -> Result<Adam> {
        let err = |msg: String| NetError::Io { path: path.to_path_buf(), msg };
        let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        if bytes.len() < 24 || &bytes[..8] != MAGIC {
            return Err(err("not an optimizer state file (bad magic)".into()));
        }
        let word = |k: usize| u64::from_le_bytes(bytes[k..k + 8].try_into().expect("8 bytes"));
        let (time, len) = (word(8), word(16) as usize);
        if bytes.len() != 24 + 8 * len {
            return Err(err(format!(
                "optimizer state of {len} parameters has {} bytes",
                bytes.len()
            )));
        }
        let floats: Vec<f32> = bytes[24..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        let (m, v) = floats.split_at(len);
        Ok(Adam { time, m: m.to_vec(), v: v.to_vec() })
    }
}
