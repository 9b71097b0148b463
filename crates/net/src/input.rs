//! Network input: the human and object point clouds, centred and voxelised into two channels.

use behave_geom::spatial::VoxelGrid;
use burn::prelude::*;

use crate::config::InputFrame;
use crate::error::{NetError, Result};

/// Fraction of points allowed to fall outside the `[-1, 1]³` m grid after centring; they are
/// dropped. More than this is an error (the clouds are not one person with one object).
pub const MAX_OUTSIDE_FRACTION: f64 = 0.05;

/// Quantile that bounds the robust bounding box of [`NetInput::centre`]: BEHAVE centres on the
/// exact bounding box of cleaned clouds; with sensor outliers (flying pixels, mask leaks) a few
/// stray points would shift that box and push the person out of the grid, so the box ignores the
/// 0.5 % most extreme points on each side of each axis.
pub const CENTRE_QUANTILE: f64 = 0.005;

/// Smallest horizontal distance between the object's and the human's centroids, metres, for which
/// [`human_object_yaw`] defines a direction.
pub const MIN_YAW_OFFSET: f32 = 0.05;

/// Fewest object points for which [`human_object_yaw`] defines a direction.
pub const MIN_YAW_OBJECT_POINTS: usize = 20;

/// The yaw (radians, about world y) of the [`InputFrame::HumanObject`] grid: the angle `θ` with
/// `(sin θ, 0, cos θ)` the horizontal unit direction from the object cloud's centroid to the human
/// cloud's centroid, so that `R_y(-θ)` turns that direction onto `+z`. `0` (the camera axes) when
/// the object has fewer than [`MIN_YAW_OBJECT_POINTS`] points or the centroids are within
/// [`MIN_YAW_OFFSET`] horizontally.
pub fn human_object_yaw(human: &[[f32; 3]], object: &[[f32; 3]]) -> f32 {
    if human.is_empty() || object.len() < MIN_YAW_OBJECT_POINTS {
        return 0.0;
    }
    let mean =
        |c: &[[f32; 3]], a: usize| c.iter().map(|p| p[a] as f64).sum::<f64>() / c.len() as f64;
    let dx = mean(human, 0) - mean(object, 0);
    let dz = mean(human, 2) - mean(object, 2);
    if dx.hypot(dz) < MIN_YAW_OFFSET as f64 {
        return 0.0;
    }
    dx.atan2(dz) as f32
}

/// `R_y(angle) v` for the rotation about world y by `angle` radians (`x' = c x + s z`,
/// `z' = -s x + c z`; `exp([0, angle, 0])`).
pub fn turn_about_vertical(v: [f32; 3], angle: f32) -> [f32; 3] {
    let (s, c) = angle.sin_cos();
    [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]]
}

/// Axes (rows of a row-major 3×3, each a direction in one frame) turned by `R_y(angle)`.
pub fn turn_axes(axes: &[f32; 9], angle: f32) -> [f32; 9] {
    let mut out = [0f32; 9];
    for r in 0..3 {
        let v = turn_about_vertical([axes[r * 3], axes[r * 3 + 1], axes[r * 3 + 2]], angle);
        out[r * 3..r * 3 + 3].copy_from_slice(&v);
    }
    out
}

/// Grid coordinates `R_y(-yaw) (p - centre)` of world point `p` (metres) for a grid centred at
/// `centre` and turned by `yaw` radians (see [`NetInput`]).
pub fn world_to_grid(p: &[f32; 3], centre: [f32; 3], yaw: f32) -> [f32; 3] {
    let d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    if yaw == 0.0 { d } else { turn_about_vertical(d, -yaw) }
}

/// Centre of the robust bounding box of both clouds together (see [`CENTRE_QUANTILE`]).
fn robust_centre(human: &[[f32; 3]], object: &[[f32; 3]]) -> [f32; 3] {
    let n = human.len() + object.len();
    let k_lo = ((n as f64 - 1.0) * CENTRE_QUANTILE).round() as usize;
    let k_hi = ((n as f64 - 1.0) * (1.0 - CENTRE_QUANTILE)).round() as usize;
    std::array::from_fn(|a| {
        let mut v: Vec<f32> = human.iter().chain(object).map(|p| p[a]).collect();
        let lo = *v.select_nth_unstable_by(k_lo, f32::total_cmp).1;
        let hi = *v.select_nth_unstable_by(k_hi, f32::total_cmp).1;
        0.5 * (lo + hi)
    })
}

/// A voxelised frame: channel 0 = human, channel 1 = object, over `[-1, 1]³` m around `centre`,
/// turned by `yaw` about the vertical.
#[derive(Debug, Clone, PartialEq)]
pub struct NetInput {
    /// Centre of the combined bounding box of both clouds in the grid's orientation (robust: per
    /// axis between the [`CENTRE_QUANTILE`] and `1 - CENTRE_QUANTILE` quantiles), world metres;
    /// grid coordinates are `R_y(-yaw) (p_world - centre)` (no scaling, as BEHAVE).
    pub centre: [f32; 3],
    /// Yaw of the grid about world y, radians: 0 for [`InputFrame::Camera`], the
    /// [`human_object_yaw`] for [`InputFrame::HumanObject`].
    pub yaw: f32,
    /// Occupancy, 2 channels, `resolution` grid points per axis.
    pub voxels: VoxelGrid,
    /// Points dropped because they fell outside the grid.
    pub dropped: usize,
}

impl NetInput {
    /// Centres and voxelises the clouds (world metres) at `resolution` grid points per axis.
    ///
    /// Errors when both clouds are empty, when a coordinate is not finite, or when more than
    /// [`MAX_OUTSIDE_FRACTION`] of the points lie outside the grid. An empty object cloud is
    /// allowed (the object channel stays empty).
    pub fn new(human: &[[f32; 3]], object: &[[f32; 3]], resolution: usize) -> Result<NetInput> {
        Self::in_frame(human, object, resolution, InputFrame::Camera)
    }

    /// [`NetInput::new`] with the grid turned as `frame` says (same errors).
    pub fn in_frame(
        human: &[[f32; 3]],
        object: &[[f32; 3]],
        resolution: usize,
        frame: InputFrame,
    ) -> Result<NetInput> {
        let total = human.len() + object.len();
        if total == 0 {
            return Err(NetError::Input("both point clouds are empty".into()));
        }
        if human.is_empty() {
            return Err(NetError::Input("the human point cloud is empty".into()));
        }
        if let Some(p) = human.iter().chain(object).find(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(NetError::Input(format!("non-finite point {p:?}")));
        }
        let yaw = match frame {
            InputFrame::Camera => 0.0,
            InputFrame::HumanObject => human_object_yaw(human, object),
        };
        // In the camera frame (yaw 0) the clouds are used as they are, not copied.
        fn turn(c: &[[f32; 3]], yaw: f32) -> std::borrow::Cow<'_, [[f32; 3]]> {
            if yaw == 0.0 {
                c.into()
            } else {
                c.iter().map(|p| turn_about_vertical(*p, -yaw)).collect::<Vec<_>>().into()
            }
        }
        let (human_g, object_g) = (turn(human, yaw), turn(object, yaw));
        let centre_g = robust_centre(&human_g, &object_g);
        let centre = turn_about_vertical(centre_g, yaw);
        let mut voxels = VoxelGrid::new(-1.0, 1.0, resolution, 2)?;
        let mut dropped = 0;
        for (channel, cloud) in [&*human_g, &*object_g].into_iter().enumerate() {
            let inside: Vec<[f32; 3]> = cloud
                .iter()
                .map(|p| [p[0] - centre_g[0], p[1] - centre_g[1], p[2] - centre_g[2]])
                .filter(|q| q.iter().all(|c| c.abs() <= 1.0))
                .collect();
            dropped += cloud.len() - inside.len();
            voxels.insert_points(channel, &inside)?;
        }
        if dropped as f64 > MAX_OUTSIDE_FRACTION * total as f64 {
            return Err(NetError::Input(format!(
                "{dropped} of {total} points lie outside the 2 m grid around the clouds' centre"
            )));
        }
        Ok(NetInput { centre, yaw, voxels, dropped })
    }

    /// Grid coordinates of world points (`R_y(-yaw) (p - centre)`).
    pub fn to_grid(&self, world: &[[f32; 3]]) -> Vec<[f32; 3]> {
        world.iter().map(|p| self.point_to_grid(p)).collect()
    }

    /// Grid coordinates of one world point (`R_y(-yaw) (p - centre)`).
    pub fn point_to_grid(&self, p: &[f32; 3]) -> [f32; 3] {
        world_to_grid(p, self.centre, self.yaw)
    }

    /// The voxels as a `[1, 2, R, R, R]` float tensor (1 = occupied).
    pub fn tensor(&self, device: &Device) -> Tensor<5> {
        let r = self.voxels.res;
        let mut data = Vec::with_capacity(2 * r * r * r);
        for ch in 0..2 {
            if let Some(c) = self.voxels.channel(ch) {
                data.extend(c.iter().map(|&b| if b { 1.0f32 } else { 0.0 }));
            }
        }
        Tensor::from_data(TensorData::new(data, [1, 2, r, r, r]), device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_and_fills_channels() {
        let human = vec![[0.0, 0.0, 2.0], [0.0, 1.0, 2.0]];
        let object = vec![[0.4, 0.5, 2.0]];
        let inp = NetInput::new(&human, &object, 11).unwrap();
        assert_eq!(inp.centre, [0.2, 0.5, 2.0]);
        assert_eq!(inp.voxels.count(0), 2);
        assert_eq!(inp.voxels.count(1), 1);
        // Object point at grid coords (0.2, 0, 0) -> grid index (6, 5, 5) with step 0.2.
        assert!(inp.voxels.get(1, [6, 5, 5]));
        let t = inp.tensor(&Device::flex());
        assert_eq!(t.dims(), [1, 2, 11, 11, 11]);
        let s: f32 = t.sum().into_scalar::<f32>();
        assert_eq!(s, 3.0);
    }

    #[test]
    fn a_few_stray_points_do_not_move_the_centre() {
        // A 0.4 × 1.8 × 0.4 m column centred at (0.1, -0.2, 2.5) plus 3 stray points 5 m away.
        let mut human: Vec<[f32; 3]> = (0..2000)
            .map(|i| {
                let t = i as f32 / 1999.0;
                [0.1 + 0.2 * (t * 77.0).sin(), -0.2 + 1.8 * (t - 0.5), 2.5 + 0.2 * (t * 53.0).cos()]
            })
            .collect();
        human.extend([[5.0, 0.0, 2.5], [5.1, 0.0, 2.5], [0.0, 0.0, 8.0]]);
        let inp = NetInput::new(&human, &[], 16).unwrap();
        assert_eq!(inp.dropped, 3);
        for (a, want) in [0.1f32, -0.2, 2.5].into_iter().enumerate() {
            assert!((inp.centre[a] - want).abs() < 0.02, "axis {a}: {:?}", inp.centre);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(NetInput::new(&[], &[], 8).is_err());
        assert!(NetInput::new(&[], &[[0.0; 3]], 8).is_err());
        assert!(NetInput::new(&[[f32::NAN, 0.0, 0.0]], &[], 8).is_err());
        // Half the points 5 m away: outside the grid.
        let human = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]];
        let object = vec![[5.0, 0.0, 0.0], [5.0, 0.0, 0.1]];
        let e = NetInput::new(&human, &object, 8).unwrap_err();
        assert!(e.to_string().contains("outside"), "{e}");
    }
}
