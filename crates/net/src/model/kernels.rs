//! Host matrix kernels: a register-blocked matrix product (with convolution-style segments and a
//! fused epilogue), compiled for AVX-512, AVX2 + FMA or portable code, picked at run time.

/// Instruction set of the host kernels, detected once at run time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// Portable code (no FMA).
    Plain,
    /// AVX2 + FMA, 16 vector registers of 8 floats.
    Avx2,
    /// AVX-512, 32 vector registers of 16 floats.
    Avx512,
}

impl Isa {
    /// The best instruction set this CPU supports.
    pub(crate) fn detect() -> Isa {
        static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *ISA.get_or_init(|| {
            #[cfg(target_arch = "x86_64")]
            {
                if is_x86_feature_detected!("fma") && is_x86_feature_detected!("avx2") {
                    if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl") {
                        return Isa::Avx512;
                    }
                    return Isa::Avx2;
                }
            }
            Isa::Plain
        })
    }

    /// Columns per register block for a matrix with `n` columns.
    fn nr(self, n: usize) -> usize {
        match self {
            Isa::Avx512 if n > 16 => 32,
            _ if n > 8 => 16,
            _ => 8,
        }
    }
}

/// A `k × n` matrix (row `kk`: input index, column `j`: output) packed for the kernels in column
/// blocks of `nr`: block `jb` holds `[k][nr]` contiguously, zero-padded past `n`.
pub(crate) struct Packed {
    pub(crate) k: usize,
    pub(crate) n: usize,
    nr: usize,
    isa: Isa,
    data: Vec<f32>,
}

impl Packed {
    /// Packs `w(kk, j)` for `kk < k`, `j < n`.
    pub(crate) fn new(k: usize, n: usize, isa: Isa, w: impl Fn(usize, usize) -> f32) -> Packed {
        let nr = isa.nr(n);
        let nb = n.div_ceil(nr);
        let mut data = vec![0f32; nb * k * nr];
        for jb in 0..nb {
            for kk in 0..k {
                for j in 0..nr.min(n - jb * nr) {
                    data[(jb * k + kk) * nr + j] = w(kk, jb * nr + j);
                }
            }
        }
        Packed { k, n, nr, isa, data }
    }
}

/// What a [`gemm`] does with each accumulated value `v` of column `j` before storing it:
/// `v (+ c, if accumulate) + bias[j]`, then ReLU, then `· scale[j] + shift[j]`.
#[derive(Clone, Copy, Default)]
pub(crate) struct Epilogue<'a> {
    pub(crate) accumulate: bool,
    pub(crate) bias: Option<&'a [f32]>,
    pub(crate) relu: bool,
    pub(crate) affine: Option<(&'a [f32], &'a [f32])>,
}

/// `c[i·ldc + j] = epilogue(Σ_s Σ_{k<len_s} a[i·a_row + off_s + k] · B[kk][j])` for rows `i < m`,
/// where `kk` counts through the segments `(off_s, len_s)` (a plain matrix product is one
/// segment; a convolution has one per kernel tap) and uses the first `Σ len_s` rows of `b`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    a: &[f32],
    a_row: usize,
    segs: &[(usize, usize)],
    m: usize,
    b: &Packed,
    c: &mut [f32],
    ldc: usize,
    ep: Epilogue,
) {
    if m == 0 || b.n == 0 {
        return;
    }
    let k: usize = segs.iter().map(|s| s.1).sum();
    let seg_end = segs.iter().map(|s| s.0 + s.1).max().unwrap_or(0);
    assert!(k <= b.k, "gemm: {k} inputs for a matrix of {}", b.k);
    assert!((m - 1) * a_row + seg_end <= a.len(), "gemm: rows past the end of the input");
    assert!((m - 1) * ldc + b.n <= c.len(), "gemm: rows past the end of the output");
    assert!(ep.bias.is_none_or(|v| v.len() >= b.n));
    assert!(ep.affine.is_none_or(|(s, t)| s.len() >= b.n && t.len() >= b.n));
    let job = Job { a, a_row, segs, m, seg_end, b, c, ldc, ep };
    match b.isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { gemm_avx512(job) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { gemm_avx2(job) },
        _ => gemm_generic::<false, false>(job),
    }
}

struct Job<'a, 'b> {
    a: &'a [f32],
    a_row: usize,
    segs: &'a [(usize, usize)],
    m: usize,
    seg_end: usize,
    b: &'a Packed,
    c: &'b mut [f32],
    ldc: usize,
    ep: Epilogue<'a>,
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn gemm_avx512(job: Job) {
    gemm_generic::<true, true>(job)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemm_avx2(job: Job) {
    gemm_generic::<true, false>(job)
}

#[inline(always)]
fn gemm_generic<const FMA: bool, const WIDE: bool>(job: Job) {
    match (job.b.nr, WIDE) {
        (8, _) => gemm_blocks::<12, 8, FMA>(job),
        (16, false) => gemm_blocks::<6, 16, FMA>(job),
        (16, true) => gemm_blocks::<12, 16, FMA>(job),
        _ => gemm_blocks::<12, 32, FMA>(job),
    }
}

#[inline(always)]
fn gemm_blocks<const MR: usize, const NR: usize, const FMA: bool>(job: Job) {
    let Job { a, a_row, segs, m, seg_end, b, c, ldc, ep } = job;
    debug_assert_eq!(b.nr, NR);
    let nb = b.n.div_ceil(NR);
    // Whole register blocks may read rows past `m` when the input has the slack for them.
    let full_ok = (m.div_ceil(MR) * MR - 1) * a_row + seg_end <= a.len();
    let mut i0 = 0;
    while i0 < m {
        let rows = (m - i0).min(MR);
        for jb in 0..nb {
            let w = (b.n - jb * NR).min(NR);
            let bp = b.data[jb * b.k * NR..].as_ptr();
            let mut acc = [[0f32; NR]; MR];
            // SAFETY: `gemm` checked that rows `< m` (and `full_ok` that whole blocks) lie in
            // `a`, and each block of `b` holds `b.k >= Σ len` rows of `NR` floats.
            unsafe {
                if rows == MR || full_ok {
                    micro::<MR, NR, FMA>(a.as_ptr().add(i0 * a_row), a_row, segs, bp, &mut acc);
                } else {
                    for (i, acc_i) in acc.iter_mut().enumerate().take(rows) {
                        let mut one = [[0f32; NR]; 1];
                        micro::<1, NR, FMA>(
                            a.as_ptr().add((i0 + i) * a_row),
                            a_row,
                            segs,
                            bp,
                            &mut one,
                        );
                        *acc_i = one[0];
                    }
                }
            }
            for (i, acc_i) in acc.iter().enumerate().take(rows) {
                let dst = &mut c[(i0 + i) * ldc + jb * NR..(i0 + i) * ldc + jb * NR + w];
                for (j, d) in dst.iter_mut().enumerate() {
                    let col = jb * NR + j;
                    let mut v = acc_i[j];
                    if ep.accumulate {
                        v += *d;
                    }
                    if let Some(bias) = ep.bias {
                        v += bias[col];
                    }
                    if ep.relu {
                        v = v.max(0.0);
                    }
                    if let Some((scale, shift)) = ep.affine {
                        v = v * scale[col] + shift[col];
                    }
                    *d = v;
                }
            }
        }
        i0 += MR;
    }
}

#[inline(always)]
fn fmadd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

/// The register-blocked inner product: `acc[i][j] += Σ a[i·a_row + off + k] · b[kk·NR + j]`.
///
/// # Safety
/// Every `a` read and `Σ len · NR` floats of `b` must be in bounds.
#[inline(always)]
unsafe fn micro<const MR: usize, const NR: usize, const FMA: bool>(
    a: *const f32,
    a_row: usize,
    segs: &[(usize, usize)],
    b: *const f32,
    acc: &mut [[f32; NR]; MR],
) {
    // A local copy, indexed only by constants after unrolling, lives in registers (the caller's
    // array is indexed dynamically and would be stored back on every step).
    let mut r = *acc;
    let mut bp = b;
    for &(off, len) in segs {
        let ap = unsafe { a.add(off) };
        for k in 0..len {
            let bv: [f32; NR] = unsafe { std::ptr::read_unaligned(bp as *const [f32; NR]) };
            for (i, r_i) in r.iter_mut().enumerate() {
                let av = unsafe { *ap.add(i * a_row + k) };
                for j in 0..NR {
                    r_i[j] = fmadd::<FMA>(av, bv[j], r_i[j]);
                }
            }
            bp = unsafe { bp.add(NR) };
        }
    }
    *acc = r;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn isas() -> Vec<Isa> {
        let mut v = vec![Isa::Plain];
        if Isa::detect() != Isa::Plain {
            v.push(Isa::Avx2);
        }
        if Isa::detect() == Isa::Avx512 {
            v.push(Isa::Avx512);
        }
        v
    }

    #[test]
    fn gemm_matches_naive_product_on_every_isa() {
        // Two segments (as a convolution's taps), row counts and widths off the block sizes,
        // each epilogue step, and inputs with and without slack past the last row.
        let (a_row, segs) = (7usize, [(0usize, 5usize), (9, 4)]);
        for isa in isas() {
            for (m, n) in [(1usize, 3usize), (13, 8), (29, 16), (7, 37), (25, 70)] {
                let k = 9;
                let w = |kk: usize, j: usize| ((kk * 31 + j * 17) % 23) as f32 / 11.0 - 1.0;
                let b = Packed::new(k + 2, n, isa, |kk, j| if kk < k { w(kk, j) } else { 99.0 });
                let a: Vec<f32> =
                    (0..(m - 1) * a_row + 13).map(|i| ((i * 7) % 19) as f32 / 9.0 - 1.0).collect();
                let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.1 - 1.0).collect();
                let scale: Vec<f32> = (0..n).map(|j| 0.5 + j as f32 * 0.01).collect();
                let shift: Vec<f32> = (0..n).map(|j| -(j as f32) * 0.02).collect();
                let ldc = n + 3;
                let old: Vec<f32> = (0..m * ldc).map(|i| (i % 5) as f32 - 2.0).collect();
                for accumulate in [false, true] {
                    let ep = Epilogue {
                        accumulate,
                        bias: Some(&bias),
                        relu: true,
                        affine: Some((&scale, &shift)),
                    };
                    let mut c = old.clone();
                    gemm(&a, a_row, &segs, m, &b, &mut c, ldc, ep);
                    for i in 0..m {
                        for j in 0..ldc {
                            let got = c[i * ldc + j];
                            if j >= n {
                                assert_eq!(got, old[i * ldc + j], "column past n is untouched");
                                continue;
                            }
                            let mut kk = 0;
                            let mut v = 0f32;
                            for &(off, len) in &segs {
                                for t in 0..len {
                                    v += a[i * a_row + off + t] * w(kk, j);
                                    kk += 1;
                                }
                            }
                            if accumulate {
                                v += old[i * ldc + j];
                            }
                            let want = (v + bias[j]).max(0.0) * scale[j] + shift[j];
                            assert!(
                                (got - want).abs() < 1e-5,
                                "{isa:?} m{m} n{n} ({i},{j}): {got} vs {want}"
                            );
                        }
                    }
                }
            }
        }
    }
}
