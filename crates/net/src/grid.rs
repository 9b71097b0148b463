//! Trilinear sampling of 3-D feature grids at query points (burn only ships 2-D `grid_sample`).
//!
//! Convention (`align_corners = true`, zero padding): a feature grid `[B, C, X, Y, Z]` covers the
//! cube `[-1, 1]³`; grid index `i` along an axis of size `R` sits at coordinate `-1 + 2 i / (R - 1)`.
//! Axis order is the grid's own (x, y, z): unlike PyTorch's `grid_sample` no coordinate swap is
//! needed. Samples outside the cube read zeros for the missing corners, as PyTorch's zero padding.
//!
//! The corner indices are computed on the host (they carry no gradient); the interpolation weights
//! are tensor expressions of the query positions, so gradients flow to both the features and the
//! positions (the object fitting differentiates predicted distances with respect to points).
//! Points outside any autodiff graph (training's query points) take a cheaper path with the same
//! values and feature gradients: the weights as host constants, and grids of at most 64 points
//! (the coarsest level) sampled as one product with the dense interpolation matrix. Inference
//! without autodiff samples on the host (`Volume` is the host path's channel-last layout).

use burn::prelude::*;

/// Samples `features` `[B, C, X, Y, Z]` at `points` `[B, N, 3]` (coordinates in `[-1, 1]`),
/// returning `[B, C, N]`.
///
/// Non-finite query coordinates read zeros (treated as outside the grid).
pub fn trilinear(features: Tensor<5>, points: Tensor<3>) -> Tensor<3> {
    if !features.device().is_autodiff() {
        return trilinear_host(features, points);
    }
    // Points in a graph (their own gradient or derived from one) need differentiable weights.
    if !points.is_tracked() {
        return trilinear_fixed_points(features, points);
    }
    trilinear_general(features, points)
}

/// Grids of at most this many points are sampled as a product with the dense interpolation
/// matrix `[voxels, N]` when the points carry no gradient (training: BEHAVE's coarsest level).
const DENSE_MAX_VOXELS: usize = 64;

/// The autodiff path for points without gradient (training): the same weights as
/// [`trilinear_general`], computed on the host as constants (bitwise the same values), and for
/// small grids one matrix product instead of the corner gather.
fn trilinear_fixed_points(features: Tensor<5>, points: Tensor<3>) -> Tensor<3> {
    use rayon::prelude::*;
    let [b, c, sx, sy, sz] = features.dims();
    let [pb, n, three] = points.dims();
    assert_eq!(pb, b, "points and features must have the same batch size");
    assert_eq!(three, 3, "points must be [B, N, 3]");
    let device = features.device();
    let host: Vec<f32> =
        points.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
    let sizes = [sx, sy, sz];
    let vol = sx * sy * sz;
    let corners: Vec<[(i64, f32); 8]> =
        host.par_chunks_exact(3).map(|p| tensor_corners(p, sizes)).collect();
    let flat_feat = features.reshape([b, c, vol]);
    let mut out = Vec::with_capacity(b);
    for bi in 0..b {
        let f = flat_feat.clone().narrow(0, bi, 1).reshape([c, vol]);
        let cs = &corners[bi * n..(bi + 1) * n];
        if vol <= DENSE_MAX_VOXELS {
            let mut s = vec![0f32; vol * n];
            for (i, k) in cs.iter().enumerate() {
                for &(v, w) in k {
                    s[v as usize * n + i] += w;
                }
            }
            let s = Tensor::<2>::from_data(TensorData::new(s, [vol, n]), &device);
            out.push(f.matmul(s).reshape([1, c, n]));
        } else {
            let idx: Vec<i64> = cs.iter().flat_map(|k| k.map(|(v, _)| v)).collect();
            let w: Vec<f32> = cs.iter().flat_map(|k| k.map(|(_, w)| w)).collect();
            let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [n * 8]), &device);
            let w = Tensor::<3>::from_data(TensorData::new(w, [1, n, 8]), &device);
            let corners = f.select(1, idx).reshape([c, n, 8]);
            out.push(corners.mul(w).sum_dim(2).reshape([1, c, n]));
        }
    }
    Tensor::cat(out, 0)
}

/// The 8 (flat index, weight) pairs of [`trilinear_general`] for one point, with its exact
/// arithmetic: corners from the host formula, fractions `(p + 1)·((R − 1)/2) − floor`, weight
/// `(w_x · w_y) · w_z`; corners outside (and non-finite points) get index 0 and weight 0.
fn tensor_corners(p: &[f32], sizes: [usize; 3]) -> [(i64, f32); 8] {
    let mut lo = [0i64; 3];
    let mut w = [[0f32; 2]; 3];
    for a in 0..3 {
        let g = (p[a] + 1.0) * 0.5 * (sizes[a] as f32 - 1.0);
        if !g.is_finite() {
            return [(0, 0.0); 8];
        }
        lo[a] = g.floor() as i64;
        let frac = (p[a] + 1.0) * ((sizes[a] as f32 - 1.0) * 0.5) - lo[a] as f32;
        if !frac.is_finite() {
            return [(0, 0.0); 8];
        }
        w[a] = [-frac + 1.0, frac];
    }
    std::array::from_fn(|k| {
        let off = [(k >> 2) & 1, (k >> 1) & 1, k & 1];
        let idx: [i64; 3] = std::array::from_fn(|a| lo[a] + off[a] as i64);
        if (0..3).all(|a| idx[a] >= 0 && idx[a] < sizes[a] as i64) {
            let flat = (idx[0] * sizes[1] as i64 + idx[1]) * sizes[2] as i64 + idx[2];
            (flat, w[0][off[0]] * w[1][off[1]] * w[2][off[2]])
        } else {
            (0, 0.0)
        }
    })
}

/// The autodiff path with differentiable weights (gradients to features and points).
fn trilinear_general(features: Tensor<5>, points: Tensor<3>) -> Tensor<3> {
    let [b, c, sx, sy, sz] = features.dims();
    let [pb, n, three] = points.dims();
    assert_eq!(pb, b, "points and features must have the same batch size");
    assert_eq!(three, 3, "points must be [B, N, 3]");
    let device = features.device();
    let host: Vec<f32> = points.to_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
    let sizes = [sx, sy, sz];

    // Host side: lower corner per axis and validity of each of the 8 corners.
    let mut base = vec![0f32; b * n * 3];
    let mut flat = vec![0i64; b * n * 8];
    let mut valid = vec![0f32; b * n * 8];
    for bi in 0..b {
        for i in 0..n {
            let p = &host[(bi * n + i) * 3..(bi * n + i) * 3 + 3];
            let mut lo = [0i64; 3];
            let mut finite = true;
            for a in 0..3 {
                let g = (p[a] + 1.0) * 0.5 * (sizes[a] as f32 - 1.0);
                if !g.is_finite() {
                    finite = false;
                    break;
                }
                lo[a] = g.floor() as i64;
                base[(bi * n + i) * 3 + a] = lo[a] as f32;
            }
            for k in 0..8 {
                let idx = [
                    lo[0] + ((k >> 2) & 1) as i64,
                    lo[1] + ((k >> 1) & 1) as i64,
                    lo[2] + (k & 1) as i64,
                ];
                let inside = finite && (0..3).all(|a| idx[a] >= 0 && idx[a] < sizes[a] as i64);
                let o = (bi * n + i) * 8 + k;
                if inside {
                    flat[o] = (idx[0] * sy as i64 + idx[1]) * sz as i64 + idx[2];
                    valid[o] = 1.0;
                }
            }
        }
    }

    // Differentiable fractional offsets: frac = g(points) - floor(g).
    let scale = Tensor::<1>::from_data(
        TensorData::new(sizes.iter().map(|s| (*s as f32 - 1.0) * 0.5).collect::<Vec<_>>(), [3]),
        &device,
    )
    .reshape([1, 1, 3]);
    let g = points.add_scalar(1.0).mul(scale);
    let base = Tensor::<3>::from_data(TensorData::new(base, [b, n, 3]), &device);
    let frac = g.sub(base).mask_fill_nonfinite();
    let one_minus = frac.clone().neg().add_scalar(1.0);
    let fx = [one_minus.clone().narrow(2, 0, 1), frac.clone().narrow(2, 0, 1)];
    let fy = [one_minus.clone().narrow(2, 1, 1), frac.clone().narrow(2, 1, 1)];
    let fz = [one_minus.narrow(2, 2, 1), frac.narrow(2, 2, 1)];
    let mut weights = Vec::with_capacity(8);
    for k in 0..8 {
        let (ix, iy, iz) = ((k >> 2) & 1, (k >> 1) & 1, k & 1);
        weights.push(fx[ix].clone().mul(fy[iy].clone()).mul(fz[iz].clone()));
    }
    let valid = Tensor::<3>::from_data(TensorData::new(valid, [b, n, 8]), &device);
    let weights = Tensor::cat(weights, 2).mul(valid); // [B, N, 8]

    let flat_feat = features.reshape([b, c, sx * sy * sz]);
    let mut out = Vec::with_capacity(b);
    for bi in 0..b {
        let idx = Tensor::<1, Int>::from_data(
            TensorData::new(flat[bi * n * 8..(bi + 1) * n * 8].to_vec(), [n * 8]),
            &device,
        );
        let f = flat_feat.clone().narrow(0, bi, 1).reshape([c, sx * sy * sz]);
        let corners = f.select(1, idx).reshape([c, n, 8]);
        let w = weights.clone().narrow(0, bi, 1).reshape([1, n, 8]);
        out.push(corners.mul(w).sum_dim(2).reshape([1, c, n]));
    }
    Tensor::cat(out, 0)
}

/// The same interpolation computed on the host (inference: no gradients needed), in parallel over
/// channels. Gives the same values as the tensor path.
fn trilinear_host(features: Tensor<5>, points: Tensor<3>) -> Tensor<3> {
    use rayon::prelude::*;
    let [b, c, sx, sy, sz] = features.dims();
    let [_, n, _] = points.dims();
    let device = features.device();
    let f: Vec<f32> = features.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
    let p: Vec<f32> = points.into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default();
    let sizes = [sx, sy, sz];
    let vol = sx * sy * sz;
    // Per point: 8 (flat index, weight) pairs; weight 0 for corners outside the grid.
    let corners: Vec<[(usize, f32); 8]> = (0..b * n)
        .into_par_iter()
        .map(|j| {
            let q = &p[j * 3..j * 3 + 3];
            let mut lo = [0i64; 3];
            let mut fr = [0f32; 3];
            let mut out = [(0usize, 0f32); 8];
            for a in 0..3 {
                let g = (q[a] + 1.0) * 0.5 * (sizes[a] as f32 - 1.0);
                if !g.is_finite() {
                    return out;
                }
                lo[a] = g.floor() as i64;
                fr[a] = g - lo[a] as f32;
            }
            for (k, o) in out.iter_mut().enumerate() {
                let off = [(k >> 2) & 1, (k >> 1) & 1, k & 1];
                let idx = [lo[0] + off[0] as i64, lo[1] + off[1] as i64, lo[2] + off[2] as i64];
                if (0..3).all(|a| idx[a] >= 0 && idx[a] < sizes[a] as i64) {
                    let w: f32 =
                        (0..3).map(|a| if off[a] == 1 { fr[a] } else { 1.0 - fr[a] }).product();
                    *o = (((idx[0] as usize * sy) + idx[1] as usize) * sz + idx[2] as usize, w);
                }
            }
            out
        })
        .collect();
    let mut out = vec![0f32; b * c * n];
    out.par_chunks_mut(n).enumerate().for_each(|(row, dst)| {
        let (bi, ci) = (row / c, row % c);
        let src = &f[(bi * c + ci) * vol..(bi * c + ci + 1) * vol];
        for (i, d) in dst.iter_mut().enumerate() {
            *d = corners[bi * n + i].iter().map(|&(k, w)| w * src[k]).sum();
        }
    });
    Tensor::from_data(TensorData::new(out, [b, c, n]), &device)
}

/// A feature grid on the host, channel-last with a one-voxel zero border: channel `c` of grid
/// point `(x, y, z)` (grid dims `[X, Y, Z]`) is at `(((x+1)(Y+2) + y+1)(Z+2) + z+1)·C + c`. The
/// border reads as the convolutions' zero padding and as trilinear sampling's zeros just outside
/// the grid; [`Volume::SLACK`] trailing zero voxels let the kernels read whole register blocks.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Volume {
    /// Grid points per axis (without the border).
    pub(crate) dims: [usize; 3],
    /// Channels per grid point.
    pub(crate) channels: usize,
    /// The values (border and slack included).
    pub(crate) data: Vec<f32>,
}

impl Volume {
    /// Zero voxels after the padded grid.
    pub(crate) const SLACK: usize = 32;

    /// A zero volume.
    pub(crate) fn zeros(dims: [usize; 3], channels: usize) -> Volume {
        let p = dims.map(|d| d + 2);
        Volume { dims, channels, data: vec![0.0; (p[0] * p[1] * p[2] + Self::SLACK) * channels] }
    }

    /// Dims with the border.
    pub(crate) fn padded_dims(&self) -> [usize; 3] {
        self.dims.map(|d| d + 2)
    }

    /// Floats in the padded grid (without the slack).
    pub(crate) fn padded_len(&self) -> usize {
        self.padded_dims().iter().product::<usize>() * self.channels
    }

    /// Voxel index (in the padded grid) of grid point `(x, y, z)`.
    pub(crate) fn voxel(&self, p: [usize; 3]) -> usize {
        ((p[0] + 1) * (self.dims[1] + 2) + p[1] + 1) * (self.dims[2] + 2) + p[2] + 1
    }

    /// The trilinear corners of the grid-coordinate point `q` (`[-1, 1]³`, the convention of
    /// [`trilinear`]). Corners up to one grid step outside read the zero border, so a point
    /// either has all 8 corners in the padded grid or reads zero (all weights 0).
    #[inline(always)]
    pub(crate) fn corners(&self, q: [f32; 3]) -> Corners {
        let mut lo = [0usize; 3];
        let mut w = [[0f32; 2]; 3];
        for a in 0..3 {
            // As the tensor path: g = (q + 1)·(R − 1)/2, frac = g − floor(g).
            let top = self.dims[a] as f32 - 1.0;
            let g = (q[a] + 1.0) * (top * 0.5);
            let f = g.floor();
            // Lower corner at −1 (border) up to R − 1 (upper corner on the border); NaN fails.
            if !(f >= -1.0 && f <= top) {
                return Corners { base: 0, w: [0.0; 8] };
            }
            lo[a] = (f + 1.0) as usize;
            let frac = g - f;
            w[a] = [-frac + 1.0, frac];
        }
        let base = (lo[0] * (self.dims[1] + 2) + lo[1]) * (self.dims[2] + 2) + lo[2];
        let w = std::array::from_fn(|k| w[0][(k >> 2) & 1] * w[1][(k >> 1) & 1] * w[2][k & 1]);
        Corners { base, w }
    }

    /// Voxel offsets of the 8 corners from [`Corners::base`] (corner `k`: `x + (k>>2 & 1)`,
    /// `y + (k>>1 & 1)`, `z + (k & 1)`).
    pub(crate) fn corner_offsets(&self) -> [usize; 8] {
        let (sx, sy) = ((self.dims[1] + 2) * (self.dims[2] + 2), self.dims[2] + 2);
        std::array::from_fn(|k| ((k >> 2) & 1) * sx + ((k >> 1) & 1) * sy + (k & 1))
    }

    /// Adds `Σ_k w_k · value(corner_k)` of each channel `c` to `dst[c]` (`dst`: one float per
    /// channel; `offsets` from [`Volume::corner_offsets`]). `FMA`: fused multiply-adds (for
    /// callers compiled with FMA).
    #[inline(always)]
    pub(crate) fn accumulate<const FMA: bool>(
        &self,
        cs: &Corners,
        offsets: &[usize; 8],
        dst: &mut [f32],
    ) {
        match self.channels {
            2 => accumulate_n::<2, FMA>(&self.data, cs, offsets, dst),
            8 => accumulate_n::<8, FMA>(&self.data, cs, offsets, dst),
            16 => accumulate_n::<16, FMA>(&self.data, cs, offsets, dst),
            32 => accumulate_n::<32, FMA>(&self.data, cs, offsets, dst),
            64 => accumulate_n::<64, FMA>(&self.data, cs, offsets, dst),
            c => {
                for (o, w) in offsets.iter().zip(cs.w) {
                    let idx = cs.base + o;
                    for (a, v) in dst.iter_mut().zip(&self.data[idx * c..(idx + 1) * c]) {
                        *a += w * v;
                    }
                }
            }
        }
    }
}

/// Trilinear corners of a point in a [`Volume`]: the lower corner's padded voxel index and the
/// 8 weights (all 0 for a point outside the grid).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Corners {
    pub(crate) base: usize,
    pub(crate) w: [f32; 8],
}

#[inline(always)]
fn accumulate_n<const C: usize, const FMA: bool>(
    data: &[f32],
    cs: &Corners,
    offsets: &[usize; 8],
    dst: &mut [f32],
) {
    let mut acc = [0f32; C];
    for (o, w) in offsets.iter().zip(cs.w) {
        let idx = cs.base + o;
        let src: &[f32; C] = data[idx * C..(idx + 1) * C].try_into().expect("C floats");
        for (a, v) in acc.iter_mut().zip(src) {
            *a = if FMA { w.mul_add(*v, *a) } else { *a + w * v };
        }
    }
    for (d, a) in dst.iter_mut().zip(acc) {
        *d += a;
    }
}

/// Replaces non-finite entries by zero (queries with NaN coordinates read zeros).
trait MaskNonFinite {
    fn mask_fill_nonfinite(self) -> Self;
}

impl MaskNonFinite for Tensor<3> {
    fn mask_fill_nonfinite(self) -> Self {
        let bad = self.clone().is_nan().bool_or(self.clone().is_inf());
        self.mask_fill(bad, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid holding the linear field `f(x, y, z) = a·p + b` per channel.
    fn linear_grid(r: [usize; 3], device: &Device) -> (Tensor<5>, [[f32; 4]; 2]) {
        let coef = [[0.5f32, -1.0, 2.0, 0.25], [-0.3, 0.7, 0.1, -1.0]];
        let mut data = Vec::new();
        for c in coef.iter() {
            for ix in 0..r[0] {
                for iy in 0..r[1] {
                    for iz in 0..r[2] {
                        let p = [ix, iy, iz]
                            .iter()
                            .zip(r.iter())
                            .map(|(i, s)| -1.0 + 2.0 * *i as f32 / (*s as f32 - 1.0))
                            .collect::<Vec<_>>();
                        data.push(c[0] * p[0] + c[1] * p[1] + c[2] * p[2] + c[3]);
                    }
                }
            }
        }
        (Tensor::from_data(TensorData::new(data, [1, 2, r[0], r[1], r[2]]), device), coef)
    }

    #[test]
    fn exact_on_linear_fields_and_zero_outside() {
        let device = Device::flex();
        let (grid, coef) = linear_grid([5, 6, 7], &device);
        let pts = vec![0.1f32, -0.2, 0.3, -0.99, 0.99, 0.0, 0.5, 0.5, -0.5, 3.0, 0.0, 0.0];
        let points = Tensor::<3>::from_data(TensorData::new(pts.clone(), [1, 4, 3]), &device);
        let out: Vec<f32> = trilinear(grid, points).to_data().try_to_vec::<f32>().unwrap();
        for c in 0..2 {
            for i in 0..3 {
                let p = &pts[i * 3..i * 3 + 3];
                let want = coef[c][0] * p[0] + coef[c][1] * p[1] + coef[c][2] * p[2] + coef[c][3];
                assert!(
                    (out[c * 4 + i] - want).abs() < 1e-5,
                    "c{c} i{i}: {} vs {want}",
                    out[c * 4 + i]
                );
            }
            assert_eq!(out[c * 4 + 3], 0.0, "outside the grid reads zero");
        }
    }

    #[test]
    fn host_path_equals_tensor_path() {
        let r = [5usize, 4, 6];
        let vals: Vec<f32> =
            (0..2 * r[0] * r[1] * r[2]).map(|i| ((i * 13 % 7) as f32 * 0.7).cos()).collect();
        let pts: Vec<f32> = (0..3 * 40).map(|i| (i * 31 % 17) as f32 / 8.0 - 1.05).collect();
        let run = |device: &Device| -> Vec<f32> {
            let f = Tensor::<5>::from_data(
                TensorData::new(vals.clone(), [1, 2, r[0], r[1], r[2]]),
                device,
            );
            let q = Tensor::<3>::from_data(TensorData::new(pts.clone(), [1, 40, 3]), device);
            trilinear(f, q).into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
        };
        let host = run(&Device::flex());
        let tensor = run(&Device::flex().autodiff());
        for (a, b) in host.iter().zip(&tensor) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn fixed_points_path_equals_general_path() {
        // Training's path (points without gradient: host weights, dense product for small
        // grids) against the general one: same values and feature gradients.
        let device = Device::flex().autodiff();
        for r in [[4usize, 4, 4], [5, 6, 7]] {
            let (b, c, n) = (2usize, 3usize, 60usize);
            let len = b * c * r[0] * r[1] * r[2];
            let vals: Vec<f32> = (0..len).map(|i| ((i * 37 % 11) as f32 * 0.3).sin()).collect();
            let mut pts: Vec<f32> =
                (0..b * n * 3).map(|i| (i * 31 % 17) as f32 / 8.0 - 1.05).collect();
            pts[7] = f32::NAN;
            let run = |general: bool| -> (Vec<f32>, Vec<f32>) {
                let f = Tensor::<5>::from_data(
                    TensorData::new(vals.clone(), [b, c, r[0], r[1], r[2]]),
                    &device,
                )
                .require_grad();
                let q = Tensor::<3>::from_data(TensorData::new(pts.clone(), [b, n, 3]), &device);
                let out =
                    if general { trilinear_general(f.clone(), q) } else { trilinear(f.clone(), q) };
                let w = Tensor::<3>::from_data(
                    TensorData::new(
                        (0..b * c * n).map(|i| (i % 7) as f32 - 3.0).collect(),
                        [b, c, n],
                    ),
                    &device,
                );
                let grads = out.clone().mul(w).sum().backward();
                let g = f
                    .grad(&grads)
                    .unwrap()
                    .into_data()
                    .convert::<f32>()
                    .try_to_vec::<f32>()
                    .unwrap();
                (out.into_data().convert::<f32>().try_to_vec::<f32>().unwrap(), g)
            };
            let (fast, general) = (run(false), run(true));
            for (x, y) in fast.0.iter().zip(&general.0).chain(fast.1.iter().zip(&general.1)) {
                assert!((x - y).abs() <= 1e-6 * (1.0 + y.abs()), "{r:?}: {x} vs {y}");
            }
            assert!(general.1.iter().any(|g| g.abs() > 0.1), "gradients are not trivial");
        }
    }

    #[test]
    fn derived_points_keep_their_gradient() {
        let device = Device::flex().autodiff();
        let f = Tensor::<5>::from_data(
            TensorData::new((0..27).map(|i| i as f32).collect(), [1, 1, 3, 3, 3]),
            &device,
        );
        let p = Tensor::<3>::from_data(TensorData::new(vec![0.1f32, 0.2, 0.3], [1, 1, 3]), &device)
            .require_grad();
        let grads = trilinear(f, p.clone().add_scalar(0.0)).sum().backward();
        let g: Vec<f32> =
            p.grad(&grads).unwrap().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
        // f = 9x + 3y + z in index units; index = (p + 1) · 1 per axis.
        for (a, want) in [9.0f32, 3.0, 1.0].iter().enumerate() {
            assert!((g[a] - want).abs() < 1e-4, "axis {a}: {} vs {want}", g[a]);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let device = Device::flex().autodiff();
        let r = [4usize, 5, 3];
        let vals: Vec<f32> =
            (0..r[0] * r[1] * r[2]).map(|i| ((i * 37 % 11) as f32 * 0.3).sin()).collect();
        let feat = Tensor::<5>::from_data(
            TensorData::new(vals.clone(), [1, 1, r[0], r[1], r[2]]),
            &device,
        )
        .require_grad();
        let p0 = vec![0.13f32, -0.41, 0.27];
        let pts =
            Tensor::<3>::from_data(TensorData::new(p0.clone(), [1, 1, 3]), &device).require_grad();
        let out = trilinear(feat.clone(), pts.clone()).sum();
        let grads = out.backward();
        let gp: Vec<f32> = pts.grad(&grads).unwrap().to_data().try_to_vec::<f32>().unwrap();
        let gf: Vec<f32> = feat.grad(&grads).unwrap().to_data().try_to_vec::<f32>().unwrap();
        // Finite differences on a plain device.
        let plain = Device::flex();
        let eval = |p: &[f32], v: &[f32]| -> f32 {
            let f = Tensor::<5>::from_data(
                TensorData::new(v.to_vec(), [1, 1, r[0], r[1], r[2]]),
                &plain,
            );
            let q = Tensor::<3>::from_data(TensorData::new(p.to_vec(), [1, 1, 3]), &plain);
            trilinear(f, q).into_scalar::<f32>()
        };
        let h = 1e-3f32;
        for a in 0..3 {
            let mut pp = p0.clone();
            let mut pm = p0.clone();
            pp[a] += h;
            pm[a] -= h;
            let fd = (eval(&pp, &vals) - eval(&pm, &vals)) / (2.0 * h);
            assert!((fd - gp[a]).abs() < 2e-3 * (1.0 + fd.abs()), "axis {a}: fd {fd} vs {}", gp[a]);
        }
        for k in [0usize, 7, 20, 33, 59] {
            let mut vp = vals.clone();
            let mut vm = vals.clone();
            vp[k] += h;
            vm[k] -= h;
            let fd = (eval(&p0, &vp) - eval(&p0, &vm)) / (2.0 * h);
            assert!((fd - gf[k]).abs() < 2e-3, "feature {k}: fd {fd} vs {}", gf[k]);
        }
    }
}
