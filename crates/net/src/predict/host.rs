//! The decoders on the host: point features sampled from the channel-last pyramid, the first
//! layers of all heads as one matrix product (the coarse levels folded in), the other layers.
//!
//! The point feature is ordered (level, displacement, channel) here, not the network's
//! (level, channel · 7 + displacement): the first layers' rows are permuted to match, so each
//! sampled corner adds a contiguous channel vector.

use crate::grid::{Corners, Volume};
use crate::model::{Epilogue, HostLinear, Isa, Packed, displacement_offsets, gemm};

/// Row block of the kernels that every buffer is padded to (the largest `MR`).
const ROWS: usize = 12;

/// Which heads to run.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Heads {
    /// Distance, parts, correspondence, orientation.
    All,
    /// The distance head only.
    Distance,
}

/// A decoder layer after the first.
enum Layer {
    Dense {
        w: Packed,
        b: Vec<f32>,
    },
    /// Grouped 1×1 convolution: per group a `gin × gout` matrix.
    Grouped {
        gin: usize,
        gout: usize,
        w: Vec<Packed>,
        b: Vec<f32>,
    },
}

/// The layers of one head after the first; its first layer is columns `col..col + width`.
struct Head {
    col: usize,
    width: usize,
    rest: Vec<Layer>,
}

/// All decoders, packed for the host kernels.
pub(crate) struct Decoders {
    isa: Isa,
    offsets: [[f32; 3]; 7],
    /// Each level's first column in the point feature (the feature size last).
    columns: Vec<usize>,
    /// The first layers side by side (distance first), and the distance head's alone.
    w1_all: Packed,
    w1_dist: Packed,
    b1: Vec<f32>,
    /// Per level, the first layers folded: row `c`, column `d · width_all + j`.
    fold: Vec<Packed>,
    heads: Vec<Head>,
}

impl Decoders {
    /// Packs the decoders (distance, parts, correspondence, orientation) for pyramid levels of
    /// `channels`, samples displaced by `±displacement` along each axis.
    pub(crate) fn new(
        decoders: [Vec<HostLinear>; 4],
        channels: &[usize],
        displacement: f32,
        isa: Isa,
    ) -> Decoders {
        let mut columns = vec![0];
        for c in channels {
            columns.push(columns[columns.len() - 1] + 7 * c);
        }
        let f = columns[channels.len()];
        // Network column of feature row `kk` (level, displacement, channel order).
        let level_of = |kk: usize| columns.iter().rposition(|&c| c <= kk).unwrap_or(0);
        let original = |kk: usize| {
            let l = level_of(kk);
            let r = kk - columns[l];
            columns[l] + (r % channels[l]) * 7 + r / channels[l]
        };
        let mut first_w: Vec<&[f32]> = Vec::new(); // rows of the side-by-side first layer
        let mut b1 = Vec::new();
        let mut heads = Vec::new();
        for layers in &decoders {
            let first = &layers[0];
            assert!(first.cin == f && first.groups == 1, "decoder input does not fit the encoder");
            heads.push(Head { col: b1.len(), width: first.cout, rest: Vec::new() });
            first_w.extend(first.weight.chunks_exact(f));
            b1.extend(&first.bias);
        }
        let n = b1.len();
        let w1_all = Packed::new(f, n, isa, |kk, j| first_w[j][original(kk)]);
        let w1_dist = Packed::new(f, heads[0].width, isa, |kk, j| first_w[j][original(kk)]);
        let fold = channels
            .iter()
            .zip(&columns)
            .map(|(&c, &col)| {
                Packed::new(c, 7 * n, isa, |ci, dj| first_w[dj % n][col + ci * 7 + dj / n])
            })
            .collect();
        for (head, layers) in heads.iter_mut().zip(decoders) {
            head.rest = layers.into_iter().skip(1).map(|l| Layer::new(l, isa)).collect();
            assert!(!head.rest.is_empty(), "decoders have more than one layer");
        }
        let offsets = displacement_offsets(displacement);
        Decoders { isa, offsets, columns, w1_all, w1_dist, b1, fold, heads }
    }

    /// Folds pyramid level `l` into the first layers: per grid point (border included, where
    /// features are zero) and displacement `d`, `Σ_c W[j][c·7 + d] · f[c]`.
    pub(crate) fn fold(&self, l: usize, level: &Volume) -> Volume {
        use rayon::prelude::*;
        let w = &self.fold[l];
        let mut out = Volume::zeros(level.dims, w.n);
        let voxels = out.padded_len() / w.n;
        let c = level.channels;
        const BLOCK: usize = 4 * ROWS;
        out.data[..voxels * w.n].par_chunks_mut(BLOCK * w.n).enumerate().for_each(|(i, dst)| {
            let rows = dst.len() / w.n;
            gemm(
                &level.data[i * BLOCK * c..],
                c,
                &[(0, c)],
                rows,
                w,
                dst,
                w.n,
                Epilogue::default(),
            );
        });
        out
    }

    /// Runs `heads` at grid-coordinate points: per head (distance, parts, correspondence,
    /// orientation) its outputs `[n][out]`, empty for heads not run. `levels` are the finer
    /// pyramid levels (sampled), `folded` the coarser ones (from [`Decoders::fold`]).
    pub(crate) fn run(
        &self,
        levels: &[Volume],
        folded: &[Volume],
        pts: &[[f32; 3]],
        heads: Heads,
    ) -> [Vec<f32>; 4] {
        let fits = levels.len() + folded.len() + 1 == self.columns.len()
            && levels
                .iter()
                .enumerate()
                .all(|(l, v)| 7 * v.channels == self.columns[l + 1] - self.columns[l])
            && folded.iter().all(|v| v.channels == 7 * self.w1_all.n);
        assert!(fits, "an Encoding made by another Predictor");
        let n = pts.len();
        let rows = n.div_ceil(ROWS) * ROWS;
        let k = self.columns[levels.len()];
        let mut feats = vec![0f32; rows * k];
        let mut corners = Vec::with_capacity(n * 7 * folded.len());
        sample(
            self.isa,
            levels,
            folded,
            &self.columns,
            &self.offsets,
            pts,
            &mut feats,
            &mut corners,
        );
        let (w1, width) = match heads {
            Heads::All => (&self.w1_all, self.w1_all.n),
            Heads::Distance => (&self.w1_dist, self.w1_dist.n),
        };
        let mut x = vec![0f32; rows * width];
        add_folded(
            self.isa,
            &mut x[..n * width],
            &self.b1[..width],
            &corners,
            folded,
            self.w1_all.n,
        );
        let ep = Epilogue { accumulate: true, relu: true, ..Epilogue::default() };
        gemm(&feats, k, &[(0, k)], n, w1, &mut x, width, ep);
        let mut out: [Vec<f32>; 4] = Default::default();
        let run = if heads == Heads::All { 4 } else { 1 };
        for (o, head) in out.iter_mut().zip(&self.heads).take(run) {
            let last = head.rest.len() - 1;
            let mut y = head.rest[0].forward(&x[head.col..], width, n, rows, last > 0);
            for (li, layer) in head.rest.iter().enumerate().skip(1) {
                let cin = layer.cin();
                y = layer.forward(&y, cin, n, rows, li < last);
            }
            y.truncate(n * head.rest[last].cout());
            *o = y;
        }
        out
    }
}

impl Layer {
    fn new(l: HostLinear, isa: Isa) -> Layer {
        let (gin, gout) = (l.cin / l.groups, l.cout / l.groups);
        let pack =
            |g: usize| Packed::new(gin, gout, isa, |kk, j| l.weight[(g * gout + j) * gin + kk]);
        if l.groups == 1 {
            Layer::Dense { w: pack(0), b: l.bias }
        } else {
            Layer::Grouped { gin, gout, w: (0..l.groups).map(pack).collect(), b: l.bias }
        }
    }

    fn cin(&self) -> usize {
        match self {
            Layer::Dense { w, .. } => w.k,
            Layer::Grouped { gin, w, .. } => gin * w.len(),
        }
    }

    fn cout(&self) -> usize {
        self.bias().len()
    }

    fn bias(&self) -> &[f32] {
        match self {
            Layer::Dense { b, .. } | Layer::Grouped { b, .. } => b,
        }
    }

    /// Rows `i < n` of `x` (row stride `a_row`) → `[rows][cout]` (rows past `n` zero).
    fn forward(&self, x: &[f32], a_row: usize, n: usize, rows: usize, relu: bool) -> Vec<f32> {
        let cout = self.cout();
        let mut y = vec![0f32; rows * cout];
        match self {
            Layer::Dense { w, b } => {
                let ep = Epilogue { bias: Some(b), relu, ..Epilogue::default() };
                gemm(x, a_row, &[(0, w.k)], n, w, &mut y, cout, ep);
            }
            Layer::Grouped { gin, gout, w, b } => {
                for (g, wg) in w.iter().enumerate() {
                    let ep = Epilogue { bias: Some(&b[g * gout..]), relu, ..Epilogue::default() };
                    gemm(x, a_row, &[(g * gin, *gin)], n, wg, &mut y[g * gout..], cout, ep);
                }
            }
        }
        y
    }
}

/// Samples the direct levels into `feats` (`[n][k]`, order level, displacement, channel) and
/// collects the folded levels' corners (`[n][7][folded]`).
#[allow(clippy::too_many_arguments)]
fn sample(
    isa: Isa,
    direct: &[Volume],
    folded: &[Volume],
    columns: &[usize],
    offsets: &[[f32; 3]; 7],
    pts: &[[f32; 3]],
    feats: &mut [f32],
    corners: &mut Vec<Corners>,
) {
    let args = (direct, folded, columns, offsets, pts, feats, corners);
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { sample_avx512(args) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { sample_avx2(args) },
        _ => sample_generic::<false>(args),
    }
}

type SampleArgs<'a> = (
    &'a [Volume],
    &'a [Volume],
    &'a [usize],
    &'a [[f32; 3]; 7],
    &'a [[f32; 3]],
    &'a mut [f32],
    &'a mut Vec<Corners>,
);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn sample_avx512(args: SampleArgs) {
    sample_generic::<true>(args)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sample_avx2(args: SampleArgs) {
    sample_generic::<true>(args)
}

#[inline(always)]
fn sample_generic<const FMA: bool>(args: SampleArgs) {
    let (direct, folded, columns, offsets, pts, feats, corners) = args;
    let k = columns[direct.len()];
    let corner_offsets: Vec<[usize; 8]> = direct.iter().map(|l| l.corner_offsets()).collect();
    for (p, row) in pts.iter().zip(feats.chunks_exact_mut(k)) {
        for (d, o) in offsets.iter().enumerate() {
            let q = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
            let mut last: Option<([usize; 3], Corners)> = None;
            for (l, level) in direct.iter().enumerate() {
                // Levels of equal size (the input and stage 0) share their corners.
                let cs = match last {
                    Some((dims, cs)) if dims == level.dims => cs,
                    _ => level.corners(q),
                };
                last = Some((level.dims, cs));
                let c = level.channels;
                let start = columns[l] + d * c;
                level.accumulate::<FMA>(&cs, &corner_offsets[l], &mut row[start..start + c]);
            }
            corners.extend(folded.iter().map(|level| level.corners(q)));
        }
    }
}

/// Fills the first-layer rows `x` (`[n][bias.len()]`) with the bias plus the folded levels'
/// trilinear samples (`corners`, `[n][7][folded]`; displacement `d` is columns
/// `d · stride..` of the folded data).
fn add_folded(
    isa: Isa,
    x: &mut [f32],
    bias: &[f32],
    corners: &[Corners],
    folded: &[Volume],
    stride: usize,
) {
    let args = (x, bias, corners, folded, stride);
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { add_folded_avx512(args) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { add_folded_avx2(args) },
        _ => add_folded_generic::<false>(args),
    }
}

type FoldArgs<'a> = (&'a mut [f32], &'a [f32], &'a [Corners], &'a [Volume], usize);

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn add_folded_avx512(args: FoldArgs) {
    add_folded_generic::<true>(args)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_folded_avx2(args: FoldArgs) {
    add_folded_generic::<true>(args)
}

#[inline(always)]
fn add_folded_generic<const FMA: bool>(args: FoldArgs) {
    let (x, bias, corners, folded, stride) = args;
    let width = bias.len();
    let nf = folded.len();
    let offsets: Vec<[usize; 8]> = folded.iter().map(|v| v.corner_offsets()).collect();
    // Per point, the (offset into the folded data, weight) of every corner sample, by level.
    let mut terms: Vec<Vec<(usize, f32)>> = (0..nf).map(|_| Vec::with_capacity(7 * 8)).collect();
    if nf == 0 {
        x.chunks_exact_mut(width).for_each(|row| row.copy_from_slice(bias));
        return;
    }
    for (row, cs) in x.chunks_exact_mut(width).zip(corners.chunks_exact(7 * nf)) {
        row.copy_from_slice(bias);
        terms.iter_mut().for_each(Vec::clear);
        for (t, c) in cs.iter().enumerate() {
            let (d, l) = (t / nf, t % nf);
            let ch = folded[l].channels;
            for (o, w) in offsets[l].iter().zip(c.w) {
                if w != 0.0 {
                    terms[l].push(((c.base + o) * ch + d * stride, w));
                }
            }
        }
        // Column blocks accumulated in registers over all terms.
        let mut c0 = 0;
        while c0 + 64 <= width {
            add_block::<64, FMA>(&mut row[c0..c0 + 64], c0, &terms, folded);
            c0 += 64;
        }
        while c0 + 16 <= width {
            add_block::<16, FMA>(&mut row[c0..c0 + 16], c0, &terms, folded);
            c0 += 16;
        }
        for (j, r) in row.iter_mut().enumerate().skip(c0) {
            for (vol, ts) in folded.iter().zip(&terms) {
                *r += ts.iter().map(|&(off, w)| w * vol.data[off + j]).sum::<f32>();
            }
        }
    }
}

#[inline(always)]
fn add_block<const W: usize, const FMA: bool>(
    dst: &mut [f32],
    c0: usize,
    terms: &[Vec<(usize, f32)>],
    folded: &[Volume],
) {
    let mut acc = [0f32; W];
    for (vol, ts) in folded.iter().zip(terms) {
        for &(off, w) in ts {
            let src: &[f32; W] = vol.data[off + c0..off + c0 + W].try_into().expect("W floats");
            for (a, v) in acc.iter_mut().zip(src) {
                *a = if FMA { w.mul_add(*v, *a) } else { *a + w * v };
            }
        }
    }
    for (d, a) in dst.iter_mut().zip(acc) {
        *d += a;
    }
}
