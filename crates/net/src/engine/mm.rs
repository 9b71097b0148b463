//! A safe strided matrix product over the `gemm` crate (the engine's GEMM for everything but the
//! convolutions' forward pass, which uses the crate's own segment kernels).

/// A matrix view: `data[off + r·rs + c·cs]` for `r < rows`, `c < cols`.
#[derive(Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub(crate) data: &'a [f32],
    pub(crate) off: usize,
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    pub(crate) rs: usize,
    pub(crate) cs: usize,
}

impl<'a> Mat<'a> {
    /// A row-major `rows × cols` matrix with row stride `ld` starting at `off`.
    pub(crate) fn rm(data: &'a [f32], off: usize, rows: usize, cols: usize, ld: usize) -> Self {
        Mat { data, off, rows, cols, rs: ld, cs: 1 }
    }

    /// The transpose (no copy).
    pub(crate) fn t(self) -> Self {
        Mat { rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs, ..self }
    }

    fn check(&self) {
        if self.rows > 0 && self.cols > 0 {
            let last = self.off + (self.rows - 1) * self.rs + (self.cols - 1) * self.cs;
            assert!(last < self.data.len(), "matrix view past the end of its buffer");
        }
    }
}

/// `dst[off + r·ld + c] = (accumulate ? dst : 0) + Σ_k a[r][k] · b[k][c]` for the `a.rows ×
/// b.cols` block; `threads > 1` lets the product split its output over rayon's pool (each
/// output is still summed in one fixed order, so results do not depend on the thread count).
pub(crate) fn matmul(
    dst: &mut [f32],
    off: usize,
    ld: usize,
    accumulate: bool,
    a: Mat,
    b: Mat,
    threads: usize,
) {
    assert_eq!(a.cols, b.rows, "matmul: inner dimensions differ");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    if m == 0 || n == 0 {
        return;
    }
    a.check();
    b.check();
    assert!(off + (m - 1) * ld + n <= dst.len(), "matmul: output past the end of its buffer");
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                dst[off + r * ld..off + r * ld + n].fill(0.0);
            }
        }
        return;
    }
    let par = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    // SAFETY: the views and the output block were bounds-checked above; `dst` is borrowed
    // mutably and does not alias `a` or `b` (shared borrows).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr().add(off),
            1,
            ld as isize,
            accumulate,
            a.data.as_ptr().add(a.off),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr().add(b.off),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            par,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_matches_naive_with_strides_and_accumulation() {
        let (m, k, n) = (7usize, 5usize, 9usize);
        let a: Vec<f32> = (0..m * k * 2).map(|i| ((i * 7) % 13) as f32 - 6.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5) % 11) as f32 * 0.5 - 2.0).collect();
        // `a` read transposed from a column-major buffer with row stride 2 in its columns.
        let av = Mat { data: &a, off: 1, rows: m, cols: k, rs: 2, cs: 2 * m };
        let bv = Mat::rm(&b, 0, k, n, n);
        for threads in [1, 3] {
            for accumulate in [false, true] {
                let ld = n + 2;
                let mut c = vec![1.0f32; m * ld];
                matmul(&mut c, 0, ld, accumulate, av, bv, threads);
                for r in 0..m {
                    for j in 0..ld {
                        let want = if j >= n {
                            1.0
                        } else {
                            let s: f32 =
                                (0..k).map(|q| a[1 + r * 2 + q * 2 * m] * b[q * n + j]).sum();
                            s + if accumulate { 1.0 } else { 0.0 }
                        };
                        assert!((c[r * ld + j] - want).abs() < 1e-4, "{r},{j}");
                    }
                }
            }
        }
    }
}
