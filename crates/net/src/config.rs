//! Network configurations: `paper` (BEHAVE's HOTNet sizes), `lite` (the CPU default) and `tiny` (tests).

use serde::{Deserialize, Serialize};

/// Size and sampling settings of the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetConfig {
    /// Name (`paper`, `lite`, `tiny`).
    pub name: String,
    /// Voxel grid resolution per axis over `[-1, 1]³` m.
    pub resolution: usize,
    /// Channels of the five encoder stages (BEHAVE: 32/64/64/128/128).
    pub channels: [usize; 5],
    /// Hidden width of the decoder MLPs (BEHAVE: 256).
    pub hidden: usize,
    /// Hidden width per part of the grouped correspondence decoder.
    pub corr_hidden: usize,
    /// Displacement of the 6 off-centre feature samples, metres (BEHAVE: 0.0722).
    pub displacement: f32,
    /// Number of body parts (BEHAVE: 14).
    pub num_parts: usize,
    /// Distances are clamped to this value (metres) in the distance loss; see the crate docs.
    pub distance_clamp: f32,
}

impl NetConfig {
    /// BEHAVE's sizes: 128³ input, channels 32/64/64/128/128, decoders 256 wide.
    pub fn paper() -> Self {
        NetConfig {
            name: "paper".into(),
            resolution: 128,
            channels: [32, 64, 64, 128, 128],
            hidden: 256,
            corr_hidden: 64,
            displacement: 0.0722,
            num_parts: 14,
            distance_clamp: 0.2,
        }
    }

    /// The CPU default: 64³ input, half of `paper`'s channels in the three coarse stages and a
    /// quarter in the two full-resolution stages (where a CPU spends its time), decoders a quarter
    /// as wide. Sized so that one frame with 30k queries runs in about a second on 2 cores and
    /// training fits in CPU hours (see BENCHMARKS.md and MODEL_CARD.md).
    pub fn lite() -> Self {
        NetConfig {
            name: "lite".into(),
            resolution: 64,
            channels: [8, 16, 32, 32, 64],
            hidden: 64,
            corr_hidden: 8,
            ..Self::paper()
        }
    }

    /// A very small network for tests: 24³ input.
    pub fn tiny() -> Self {
        NetConfig {
            name: "tiny".into(),
            resolution: 24,
            channels: [4, 8, 8, 16, 16],
            hidden: 32,
            corr_hidden: 4,
            ..Self::paper()
        }
    }

    /// Looks a configuration up by name.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "lite" => Some(Self::lite()),
            "tiny" => Some(Self::tiny()),
            _ => None,
        }
    }

    /// Channels of the concatenated point feature: (2 input + encoder channels) × 7 displacements.
    pub fn feature_dim(&self) -> usize {
        (2 + self.channels.iter().sum::<usize>()) * 7
    }
}
