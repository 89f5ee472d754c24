//! Run-time instruction-set dispatch for the host kernels: a function body compiled for AVX-512,
//! AVX2 and the baseline, picked once per call from what the CPU has.

/// Runs `$body(args)` compiled for the best instruction set this CPU has (AVX-512, AVX2 or the
/// baseline). No FMA contraction happens in any version, so all give identical results (the AVX2
/// version may use FMA instructions: `isa()` picks it only on CPUs with FMA, and bodies that call
/// `f32::mul_add` then get the instruction instead of a library call; the rounding is the same).
macro_rules! simd_dispatch {
    ($body:ident, $avx512:ident, $avx2:ident, ($($arg:ident: $ty:ty),*)) => {
        simd_dispatch!($body, $avx512, $avx2, ($($arg: $ty),*) -> ());
    };
    ($body:ident, $avx512:ident, $avx2:ident, ($($arg:ident: $ty:ty),*) -> $ret:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        #[allow(clippy::too_many_arguments)]
        fn $avx512($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
    };
}

pub(crate) use simd_dispatch;

/// The instruction sets the host kernels are compiled for.
#[derive(Clone, Copy)]
pub(crate) enum Isa {
    /// The target's baseline (SSE2 on x86-64).
    Base,
    /// AVX2.
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// AVX-512F.
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// The best instruction set of this CPU (detection is cached by the standard library).
pub(crate) fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("fma");
        if std::arch::is_x86_feature_detected!("avx512f") && fma {
            return Isa::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && fma {
            return Isa::Avx2;
        }
    }
    Isa::Base
}

/// `out = x W` for one row `x: [k]` and `W: [k, n]` (`n = out.len()`), four rows of `W` at a
/// time so that `out` is loaded and stored once per four rows.
#[inline(always)]
fn row_times_matrix_body(x: &[f32], w: &[f32], out: &mut [f32]) {
    let g = out.len();
    out.fill(0.0);
    let mut rows = x.chunks_exact(4).zip(w.chunks_exact(4 * g));
    for (xs, ws) in &mut rows {
        let (w0, rest) = ws.split_at(g);
        let (w1, rest) = rest.split_at(g);
        let (w2, w3) = rest.split_at(g);
        let (a, b, c, d) = (xs[0], xs[1], xs[2], xs[3]);
        for ((o, (p, q)), (r, s)) in out.iter_mut().zip(w0.iter().zip(w1)).zip(w2.iter().zip(w3)) {
            *o += (a * p + b * q) + (c * r + d * s);
        }
    }
    let done = x.len() / 4 * 4;
    for (i, &xi) in x.iter().enumerate().skip(done) {
        for (o, &wv) in out.iter_mut().zip(&w[i * g..(i + 1) * g]) {
            *o += xi * wv;
        }
    }
}

simd_dispatch!(row_times_matrix_body, row_times_matrix_avx512, row_times_matrix_avx2, (x: &[f32], w: &[f32], out: &mut [f32]));

/// `out = x W` (see `row_times_matrix_body`).
pub(crate) fn row_times_matrix(isa: Isa, x: &[f32], w: &[f32], out: &mut [f32]) {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { row_times_matrix_avx512(x, w, out) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { row_times_matrix_avx2(x, w, out) },
        Isa::Base => row_times_matrix_body(x, w, out),
    }
}

/// Rows and columns of one register block of [`small_gemm`].
const MR: usize = 8;
const NR: usize = 32;

/// `c = a b` for row-major `a: [m, k]`, `b: [k, n]`, `c: [m, n]` with `n` a multiple of 32, in
/// register blocks of 8 × 32 (16 AVX-512 accumulators; on AVX2 `small_gemm` runs the 6 × 16
/// blocks of [`super::avx2_gemm`] instead, which give the same bits) with fused multiply-adds,
/// reading `b` in place. For the GRU backward's per-step `[16, 384] × [384, 128]` product this beat `gemm` on
/// the transposed `W_h` view (which packs it on every step); for the forward's
/// `[16, 128] × [128, 384]` it did not, so the forward keeps `gemm`.
#[inline(always)]
fn small_gemm_body(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    let mut i = 0;
    while i + MR <= m {
        for j in (0..n).step_by(NR) {
            let mut acc = [[0.0f32; NR]; MR];
            for kk in 0..k {
                let brow: &[f32; NR] = b[kk * n + j..kk * n + j + NR]
                    .try_into()
                    .expect("panel width");
                for (r, acc_r) in acc.iter_mut().enumerate() {
                    let av = a[(i + r) * k + kk];
                    for (o, &bv) in acc_r.iter_mut().zip(brow) {
                        *o = av.mul_add(bv, *o);
                    }
                }
            }
            for (r, acc_r) in acc.iter().enumerate() {
                c[(i + r) * n + j..(i + r) * n + j + NR].copy_from_slice(acc_r);
            }
        }
        i += MR;
    }
    for row in i..m {
        let out = &mut c[row * n..(row + 1) * n];
        out.fill(0.0);
        for kk in 0..k {
            let av = a[row * k + kk];
            for (o, &bv) in out.iter_mut().zip(&b[kk * n..(kk + 1) * n]) {
                *o = av.mul_add(bv, *o);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn small_gemm_avx512(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    small_gemm_body(m, n, k, a, b, c)
}

/// [`small_gemm_body`] for CPUs with FMA (AVX-512 or AVX2); `false` (nothing written) when the
/// shape or the CPU does not fit, so that the caller uses `gemm`.
pub(crate) fn small_gemm(
    isa: Isa,
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) -> bool {
    if a.len() < m * k || b.len() < k * n || c.len() < m * n {
        return false;
    }
    match isa {
        // SAFETY: the CPU has the features (checked by `isa()`; AVX-512F and AVX2 CPUs have FMA,
        // which `isa()` also checks).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if n.is_multiple_of(NR) => unsafe { small_gemm_avx512(m, n, k, a, b, c) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if n.is_multiple_of(super::avx2_gemm::NR) => unsafe {
            super::avx2_gemm::matmul(m, n, k, a, b, c)
        },
        _ => return false,
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_gemm_matches_a_naive_product() {
        let (m, n, k) = (19, 64, 37);
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 53) % 97) as f32 / 48.0 - 1.0)
            .collect();
        let mut c = vec![f32::NAN; m * n];
        if !small_gemm(isa(), m, n, k, &a, &b, &mut c) {
            return; // no FMA on this CPU: callers use `gemm`
        }
        for i in 0..m {
            for j in 0..n {
                let r: f32 = (0..k).map(|q| a[i * k + q] * b[q * n + j]).sum();
                let got = c[i * n + j];
                assert!(
                    (got - r).abs() < 1e-4 * (1.0 + r.abs()),
                    "({i},{j}) {got} vs {r}"
                );
            }
        }
        assert!(
            !small_gemm(isa(), m, 63, k, &a, &b, &mut c),
            "width not a multiple of 16"
        );
    }
}
