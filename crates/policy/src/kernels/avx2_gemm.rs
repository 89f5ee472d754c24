//! `c = a b` for small row-major products on AVX2 + FMA, in register blocks of up to 6 rows ×
//! 16 columns (12 of the 16 `ymm` registers as accumulators), reading `b` in place.
//!
//! Used (through [`super::simd`]'s `small_gemm`) for the router GRU backward's per-step
//! `dgh W_hᵀ`, `[16, 384] × [384, 128]` at batch chunks of 16 samples: `gemm` packs `b` on every
//! call, and the generic 8 × 32 block of [`super::simd`] needs 32 accumulators, twice what AVX2
//! has. (For the forward's `[16, 128] × [128, 384]` it measured the same as `gemm`, which the
//! forward keeps; `probe_gru_step_products` below.) Every output is the fused
//! multiply-add chain `((0 + a₀b₀) + a₁b₁) + …` in `k` order, the same arithmetic as the generic
//! block, so both give bitwise-identical results.

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::{
    __m256, _mm256_broadcast_ss, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_setzero_ps,
    _mm256_storeu_ps,
};

/// Columns of one register block.
pub(crate) const NR: usize = 16;

/// One `R × 16` block of `c` at rows `i..i + R`, columns `j..j + 16`.
///
/// # Safety
/// The CPU has AVX2 and FMA; `a` holds rows `i..i + R` of `[m, k]`, `b` columns `j..j + 16` of
/// `[k, n]` and `c` rows `i..i + R` of `[m, n]` (checked by the caller).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn block<const R: usize>(
    k: usize,
    n: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
    i: usize,
    j: usize,
) {
    // SAFETY: in bounds by the caller's contract; unaligned loads and stores.
    unsafe {
        let mut acc: [[__m256; 2]; R] = [[_mm256_setzero_ps(); 2]; R];
        for kk in 0..k {
            let bp = b.add(kk * n + j);
            let b0 = _mm256_loadu_ps(bp);
            let b1 = _mm256_loadu_ps(bp.add(8));
            for (r, acc_r) in acc.iter_mut().enumerate() {
                let av = _mm256_broadcast_ss(&*a.add((i + r) * k + kk));
                acc_r[0] = _mm256_fmadd_ps(av, b0, acc_r[0]);
                acc_r[1] = _mm256_fmadd_ps(av, b1, acc_r[1]);
            }
        }
        for (r, acc_r) in acc.iter().enumerate() {
            let cp = c.add((i + r) * n + j);
            _mm256_storeu_ps(cp, acc_r[0]);
            _mm256_storeu_ps(cp.add(8), acc_r[1]);
        }
    }
}

/// `c[m×n] = a[m×k] b[k×n]`, all row-major, `n` a multiple of [`NR`]; column panels outside,
/// row blocks of 6 (then 4, 2, 1) inside, so that a `k × 16` panel of `b` stays in L1.
///
/// # Safety
/// The CPU has AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
pub(crate) unsafe fn matmul(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(
        n.is_multiple_of(NR),
        "avx2 gemm: n must be a multiple of 16"
    );
    assert!(
        a.len() >= m * k && b.len() >= k * n && c.len() >= m * n,
        "avx2 gemm: operand sizes"
    );
    let (ap, bp, cp) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
    for j in (0..n).step_by(NR) {
        let mut i = 0;
        // SAFETY: rows i..i+R < m, columns j..j+16 ≤ n, within the lengths checked above.
        unsafe {
            while i + 6 <= m {
                block::<6>(k, n, ap, bp, cp, i, j);
                i += 6;
            }
            if i + 4 <= m {
                block::<4>(k, n, ap, bp, cp, i, j);
                i += 4;
            }
            if i + 2 <= m {
                block::<2>(k, n, ap, bp, cp, i, j);
                i += 2;
            }
            if i < m {
                block::<1>(k, n, ap, bp, cp, i, j);
            }
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    /// Every row-block size (m = 1..=17) against a naive FMA chain, bitwise.
    #[test]
    fn matches_the_fma_chain_bitwise() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return;
        }
        let (n, k) = (48, 37);
        for m in 1..=17 {
            let a: Vec<f32> = (0..m * k)
                .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
                .collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 53) % 97) as f32 / 48.0 - 1.0)
                .collect();
            let mut c = vec![f32::NAN; m * n];
            // SAFETY: the features were checked above.
            unsafe { super::matmul(m, n, k, &a, &b, &mut c) };
            for i in 0..m {
                for j in 0..n {
                    let r = (0..k).fold(0.0f32, |s, q| a[i * k + q].mul_add(b[q * n + j], s));
                    assert_eq!(c[i * n + j].to_bits(), r.to_bits(), "m {m} ({i},{j})");
                }
            }
        }
    }
}

/// Timing probe (ignored): the GRU's per-step products at chunk sizes 16 and 32, this kernel
/// against `gemm` (`cargo test --release --workspace --lib avx2_gemm -- --ignored --nocapture`).
#[cfg(all(test, target_arch = "x86_64"))]
#[test]
#[ignore]
fn probe_gru_step_products() {
    use crate::kernels::host_gemm::{View, matmul as gemm};
    if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"))
    {
        return;
    }
    for (m, n, k) in [
        (16, 384, 128),
        (32, 384, 128),
        (16, 128, 384),
        (32, 128, 384),
    ] {
        let a: Vec<f32> = (0..m * k).map(|i| (i % 13) as f32 * 0.1).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 7) as f32 * 0.1).collect();
        let mut c = vec![0.0f32; m * n];
        let reps = 3000;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            // SAFETY: checked above.
            unsafe { matmul(m, n, k, &a, &b, &mut c) };
        }
        let mine = t.elapsed().as_secs_f64() / reps as f64;
        let t = std::time::Instant::now();
        for _ in 0..reps {
            gemm(
                m,
                n,
                k,
                &mut c,
                false,
                View {
                    data: &a,
                    rs: k,
                    cs: 1,
                },
                View {
                    data: &b,
                    rs: n,
                    cs: 1,
                },
            );
        }
        let theirs = t.elapsed().as_secs_f64() / reps as f64;
        let gmac = (m * n * k) as f64 * 1e-9;
        println!(
            "[{m}x{k}]x[{k}x{n}]: avx2 block {:.1} us ({:.1} GMAC/s), gemm {:.1} us ({:.1} GMAC/s)",
            mine * 1e6,
            gmac / mine,
            theirs * 1e6,
            gmac / theirs
        );
    }
}
