//! Occupancy grids with BEHAVE's voxelisation convention (reference behave_format.md §6.1).

use crate::error::{GeomError, Result};

/// Boolean occupancy over the cube `[min, max]^3` sampled at `res` grid points per axis, with
/// several channels (e.g. 0 = any occupancy, 1 = human).
///
/// Convention (BEHAVE `utils/voxelize_ho.py`): grid point `i` on an axis is
/// `numpy.linspace(min, max, res)[i] = min + i * (max - min) / (res - 1)`; the grid is
/// `meshgrid(indexing='ij')`, so the flat index of `(ix, iy, iz)` is `ix * res² + iy * res + iz`
/// with `x` the first coordinate; every point marks its **nearest grid point** (a point outside the
/// cube marks the nearest boundary grid point, as a k-d tree over the grid points would). Exact
/// midpoints round to the higher index.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    /// Lower cube bound on every axis, metres.
    pub min: f32,
    /// Upper cube bound on every axis, metres.
    pub max: f32,
    /// Grid points per axis.
    pub res: usize,
    channels: Vec<Vec<bool>>,
}

impl VoxelGrid {
    /// An empty grid. Errors unless `min < max` (both finite), `2 <= res <= 1024` and `channels >= 1`.
    pub fn new(min: f32, max: f32, res: usize, channels: usize) -> Result<VoxelGrid> {
        if !(min.is_finite() && max.is_finite() && min < max) {
            return Err(GeomError::Invalid(format!(
                "VoxelGrid: bounds must be finite with min < max, got [{min}, {max}]"
            )));
        }
        if !(2..=1024).contains(&res) {
            return Err(GeomError::Invalid(format!(
                "VoxelGrid: res must be in 2..=1024, got {res}"
            )));
        }
        if channels == 0 {
            return Err(GeomError::Invalid("VoxelGrid: at least one channel".into()));
        }
        Ok(VoxelGrid { min, max, res, channels: vec![vec![false; res * res * res]; channels] })
    }

    /// Spacing of grid points, metres: `(max - min) / (res - 1)`.
    pub fn step(&self) -> f64 {
        (f64::from(self.max) - f64::from(self.min)) / (self.res - 1) as f64
    }

    /// Number of channels.
    pub fn num_channels(&self) -> usize {
        self.channels.len()
    }

    /// Flat index `ix * res² + iy * res + iz`.
    pub fn flat(&self, ix: usize, iy: usize, iz: usize) -> usize {
        (ix * self.res + iy) * self.res + iz
    }

    /// Inverse of [`VoxelGrid::flat`].
    pub fn unflat(&self, i: usize) -> [usize; 3] {
        let r = self.res;
        [i / (r * r), (i / r) % r, i % r]
    }

    /// World position of grid point `(ix, iy, iz)`, metres.
    pub fn grid_point(&self, idx: [usize; 3]) -> [f32; 3] {
        let s = self.step();
        idx.map(|i| (f64::from(self.min) + i as f64 * s) as f32)
    }

    /// Continuous grid coordinates of a world point: `(p - min) / step` per axis (grid point `i`
    /// sits at coordinate `i`).
    pub fn world_to_grid(&self, p: [f32; 3]) -> [f64; 3] {
        let s = self.step();
        p.map(|c| (f64::from(c) - f64::from(self.min)) / s)
    }

    /// World position of continuous grid coordinates (inverse of [`VoxelGrid::world_to_grid`]).
    pub fn grid_to_world(&self, g: [f64; 3]) -> [f32; 3] {
        let s = self.step();
        g.map(|c| (f64::from(self.min) + c * s) as f32)
    }

    /// Index of the grid point nearest to `p` (clamped to the grid); `None` for non-finite `p`.
    pub fn nearest_index(&self, p: [f32; 3]) -> Option<[usize; 3]> {
        if p.iter().any(|c| !c.is_finite()) {
            return None;
        }
        let hi = (self.res - 1) as f64;
        Some(self.world_to_grid(p).map(|g| (g + 0.5).floor().clamp(0.0, hi) as usize))
    }

    /// Marks the nearest grid point of every point in `channel`. Errors on a bad channel or a
    /// non-finite point (naming its index); nothing is marked then.
    pub fn insert_points(&mut self, channel: usize, points: &[[f32; 3]]) -> Result<()> {
        if channel >= self.channels.len() {
            return Err(GeomError::Invalid(format!(
                "VoxelGrid: channel {channel} out of {}",
                self.channels.len()
            )));
        }
        let mut flats = Vec::with_capacity(points.len());
        for (k, &p) in points.iter().enumerate() {
            let [x, y, z] = self.nearest_index(p).ok_or_else(|| {
                GeomError::Invalid(format!("VoxelGrid: point {k} is not finite: {p:?}"))
            })?;
            flats.push(self.flat(x, y, z));
        }
        let ch = &mut self.channels[channel];
        for i in flats {
            ch[i] = true;
        }
        Ok(())
    }

    /// Occupancy of one channel, flat order (`res³` values); `None` for a channel out of range.
    pub fn channel(&self, channel: usize) -> Option<&[bool]> {
        self.channels.get(channel).map(Vec::as_slice)
    }

    /// Whether grid point `idx` is set in `channel` (false when either is out of range).
    pub fn get(&self, channel: usize, idx: [usize; 3]) -> bool {
        if idx.iter().any(|&i| i >= self.res) {
            return false;
        }
        let f = self.flat(idx[0], idx[1], idx[2]);
        self.channels.get(channel).is_some_and(|c| c[f])
    }

    /// Number of occupied grid points in `channel` (0 for a channel out of range).
    pub fn count(&self, channel: usize) -> usize {
        self.channels.get(channel).map_or(0, |c| c.iter().filter(|&&b| b).count())
    }

    /// `numpy.packbits` of a channel (big-endian bit order: flat index 0 is the most significant
    /// bit of byte 0), as BEHAVE stores `compressed_occupancies`. `None` for a channel out of range.
    pub fn packbits(&self, channel: usize) -> Option<Vec<u8>> {
        let c = self.channels.get(channel)?;
        Some(
            c.chunks(8)
                .map(|ch| {
                    ch.iter().enumerate().fold(0u8, |b, (k, &on)| b | (u8::from(on) << (7 - k)))
                })
                .collect(),
        )
    }
}

/// One corner of a trilinear cell: its offset (0 or 1 per axis) from the cell's lower corner, its
/// interpolation weight, and the weight's gradient with respect to the query position (1/metre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrilinearCorner {
    /// Offset of the corner from the cell's lower corner, per axis.
    pub offset: [usize; 3],
    /// Interpolation weight (the 8 weights sum to 1).
    pub weight: f64,
    /// ∂weight/∂position per axis; 0 along axes where `inside` is false (clamped queries).
    pub gradient: [f64; 3],
}

/// The 8 corners of the trilinear cell holding a query at fractional position `frac` ∈ [0, 1]³
/// inside it, for cells of `step` metres per axis. Along an axis where `inside` is false (the
/// query was clamped onto the grid), the weights keep no position gradient. Corner order: x
/// slowest, z fastest.
pub fn trilinear_corners(
    frac: [f64; 3],
    inside: [bool; 3],
    step: [f64; 3],
) -> [TrilinearCorner; 8] {
    std::array::from_fn(|corner| {
        let o = [(corner >> 2) & 1, (corner >> 1) & 1, corner & 1];
        let w: [f64; 3] = std::array::from_fn(|a| if o[a] == 1 { frac[a] } else { 1.0 - frac[a] });
        let d: [f64; 3] = std::array::from_fn(|a| match (inside[a], o[a]) {
            (false, _) => 0.0,
            (true, 1) => 1.0 / step[a],
            (true, _) => -1.0 / step[a],
        });
        TrilinearCorner {
            offset: o,
            weight: w[0] * w[1] * w[2],
            gradient: [d[0] * w[1] * w[2], w[0] * d[1] * w[2], w[0] * w[1] * d[2]],
        }
    })
}

#[cfg(test)]
mod trilinear_tests {
    use super::*;

    #[test]
    fn corners_reproduce_a_linear_field_and_its_gradient() {
        // f(x) = 1 + 2x - 3y + 0.5z over a cell of steps (0.1, 0.2, 0.4) m at origin 0.
        let step = [0.1, 0.2, 0.4];
        let f = |p: [f64; 3]| 1.0 + 2.0 * p[0] - 3.0 * p[1] + 0.5 * p[2];
        let frac = [0.3, 0.75, 0.1];
        let corners = trilinear_corners(frac, [true; 3], step);
        let (mut v, mut g, mut wsum) = (0.0, [0.0; 3], 0.0);
        for c in &corners {
            let x = f(std::array::from_fn(|a| c.offset[a] as f64 * step[a]));
            v += c.weight * x;
            wsum += c.weight;
            (0..3).for_each(|a| g[a] += c.gradient[a] * x);
        }
        let p: [f64; 3] = std::array::from_fn(|a| frac[a] * step[a]);
        assert!((wsum - 1.0).abs() < 1e-12);
        assert!((v - f(p)).abs() < 1e-12, "{v} vs {}", f(p));
        for (a, want) in [2.0, -3.0, 0.5].into_iter().enumerate() {
            assert!((g[a] - want).abs() < 1e-9, "axis {a}: {g:?}");
        }
        let clamped = trilinear_corners(frac, [true, false, true], step);
        assert!(clamped.iter().all(|c| c.gradient[1] == 0.0));
    }
}
