//! Host `f32` matrix products through the `gemm` crate (the kernels the flex backend uses, with
//! run-time SIMD dispatch), for the fused router GRU and the per-chunk inference merge.

use gemm::Parallelism;

/// Multiply-adds above which a product is split over threads (the flex backend's threshold).
const PARALLEL_MACS: usize = 192 * 192 * 192;

/// Row-major matrix views for [`matmul`]: element `(i, j)` of a view is at
/// `i * row_stride + j * col_stride`.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    pub(crate) data: &'a [f32],
    pub(crate) rs: usize,
    pub(crate) cs: usize,
}

/// `c[m×n] (row-major) = (accumulate ? c : 0) + a[m×k] b[k×n]`.
pub(crate) fn matmul(
    m: usize,
    n: usize,
    k: usize,
    c: &mut [f32],
    accumulate: bool,
    a: View,
    b: View,
) {
    assert!(c.len() >= m * n, "matmul: output too small");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    let last = |v: &View, rows: usize, cols: usize| (rows - 1) * v.rs + (cols - 1) * v.cs;
    assert!(last(&a, m, k) < a.data.len(), "matmul: lhs out of bounds");
    assert!(last(&b, k, n) < b.data.len(), "matmul: rhs out of bounds");
    let par = if m * n * k >= PARALLEL_MACS && !super::serial_kernels() {
        Parallelism::Rayon(0)
    } else {
        Parallelism::None
    };
    // SAFETY: every index the kernel touches is inside the slices (checked above: the largest
    // offset of each view is in bounds and strides are non-negative), `c` is exclusively borrowed
    // and does not alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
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
