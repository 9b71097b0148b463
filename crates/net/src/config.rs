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
    /// Orientation of the input grid about the vertical (see [`InputFrame`]); files written
    /// before this setting existed are [`InputFrame::Camera`].
    #[serde(default)]
    pub input_frame: InputFrame,
}

/// How the input grid is turned about the vertical (world y, BEHAVE's gravity axis) before the
/// clouds are voxelised.
///
/// The grid is always centred on the clouds and never scaled; only its yaw differs. Predictions
/// are returned in world coordinates either way (the orientation head's axes are turned back).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InputFrame {
    /// Grid axes are the world (k1 camera) axes, as BEHAVE. The network must learn every yaw a
    /// person and object can have relative to the camera (hence the augmentation about the
    /// vertical).
    #[default]
    Camera,
    /// The grid is turned about the vertical so that the horizontal direction from the object
    /// cloud's centroid to the human cloud's centroid is grid `+z`
    /// ([`crate::input::human_object_yaw`]). The network's input and outputs then no longer
    /// depend on where the camera stands, only on how person and object stand to each other, so a
    /// rotation about the vertical has no effect and need not be learnt. Falls back to the camera
    /// axes when that direction is undefined (too few object points, or centroids within
    /// [`crate::input::MIN_YAW_OFFSET`] horizontally).
    HumanObject,
}

impl InputFrame {
    /// Parses `camera` or `human-object`.
    pub fn by_name(name: &str) -> Option<InputFrame> {
        match name {
            "camera" => Some(InputFrame::Camera),
            "human-object" => Some(InputFrame::HumanObject),
            _ => None,
        }
    }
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
            input_frame: InputFrame::Camera,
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
