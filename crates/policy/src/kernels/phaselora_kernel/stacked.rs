//! The stacked formulation of the fused PhaseLoRA kernels (the one used before 2026-12-22):
//! `hk = [h, c_1 h, ..]` for every row, then one product of inner size `k r` with the stacked
//! factors `[B_0; B_1; ..]`. About three times the multiply-adds of the per-sample formulation in
//! the parent module at the model's shapes; kept as the in-process A/B reference of the
//! benchmarks (`bench_policy`'s `<adapter>:stacked_kernel`, [`super::set_mode`]). Same values as
//! the per-sample kernels within rounding, and the same LoRA equality.

use super::{DeltaDims, DeltaGrads, Needed, row_major, transposed};
use crate::kernels::host_gemm::matmul;
use crate::kernels::simd::{Isa, isa, simd_dispatch};

/// Activations of the stacked backward pass.
#[derive(Clone, Debug)]
pub struct StackedTape {
    /// `h = x A`, `[n, r]`.
    pub h: Vec<f32>,
    /// Coefficient-scaled copies of `h`, `[n, k r]`.
    pub hk: Vec<f32>,
}

/// Inputs with the factors stacked, `b: [k r, d_out]`.
#[derive(Clone, Copy, Debug)]
pub struct StackedInputs<'a> {
    /// `x: [n, d_in]`.
    pub x: &'a [f32],
    /// `A: [d_in, r]`.
    pub a: &'a [f32],
    /// `B: [k r, d_out]`.
    pub b: &'a [f32],
    /// `c: [batch, k]`.
    pub c: &'a [f32],
}

/// `hk[row, j r + q] = c[s, j] h[row, q]`.
#[inline(always)]
fn scale_rows_body(d: DeltaDims, h: &[f32], c: &[f32], hk: &mut [f32]) {
    let (r, k, kr) = (d.rank, d.terms, (d.terms * d.rank));
    for (row, (hr, hkr)) in h.chunks_exact(r).zip(hk.chunks_exact_mut(kr)).enumerate() {
        let cs = &c[(row / d.tokens) * k..][..k];
        for (&cj, out) in cs.iter().zip(hkr.chunks_exact_mut(r)) {
            for (o, &v) in out.iter_mut().zip(hr) {
                *o = cj * v;
            }
        }
    }
}

/// `dh[row, q] = Σ_j c[s, j] dhk[row, j r + q]`.
#[inline(always)]
fn unscale_rows_body(d: DeltaDims, dhk: &[f32], c: &[f32], dh: &mut [f32]) {
    let (r, k, kr) = (d.rank, d.terms, (d.terms * d.rank));
    for (row, (dhr, dr)) in dh.chunks_exact_mut(r).zip(dhk.chunks_exact(kr)).enumerate() {
        let cs = &c[(row / d.tokens) * k..][..k];
        for (&cj, part) in cs.iter().zip(dr.chunks_exact(r)) {
            for (o, &v) in dhr.iter_mut().zip(part) {
                *o += cj * v;
            }
        }
    }
}

/// `dc[s, j] = Σ_{rows of s} Σ_q h[row, q] dhk[row, j r + q]`: per sample, the products are
/// accumulated element-wise over its rows (vectorises), then each `r`-block is summed.
#[inline(always)]
fn coefficient_grads_body(d: DeltaDims, h: &[f32], dhk: &[f32], dc: &mut [f32]) {
    let (r, k, kr, t) = (d.rank, d.terms, (d.terms * d.rank), d.tokens);
    let mut acc = vec![0.0f32; kr];
    for (s, dcs) in dc.chunks_exact_mut(k).enumerate() {
        acc.fill(0.0);
        for row in s * t..(s + 1) * t {
            let (hr, dr) = (&h[row * r..(row + 1) * r], &dhk[row * kr..(row + 1) * kr]);
            for (a, part) in acc.chunks_exact_mut(r).zip(dr.chunks_exact(r)) {
                for ((a, &p), &q) in a.iter_mut().zip(part).zip(hr) {
                    *a += p * q;
                }
            }
        }
        for (dcj, a) in dcs.iter_mut().zip(acc.chunks_exact(r)) {
            *dcj = a.iter().sum();
        }
    }
}

simd_dispatch!(scale_rows_body, scale_rows_avx512, scale_rows_avx2, (d: DeltaDims, h: &[f32], c: &[f32], hk: &mut [f32]));
simd_dispatch!(unscale_rows_body, unscale_rows_avx512, unscale_rows_avx2, (d: DeltaDims, dhk: &[f32], c: &[f32], dh: &mut [f32]));
simd_dispatch!(coefficient_grads_body, coefficient_grads_avx512, coefficient_grads_avx2, (d: DeltaDims, h: &[f32], dhk: &[f32], dc: &mut [f32]));

/// `out = (c ⊙ x A) B`, `[n, d_out]`, and the tape when `tape`.
pub(super) fn forward(
    d: DeltaDims,
    inp: StackedInputs,
    tape: bool,
) -> (Vec<f32>, Option<StackedTape>) {
    let StackedInputs { x, a, b, c } = inp;
    let (n, r, k, kr) = ((d.batch * d.tokens), d.rank, d.terms, (d.terms * d.rank));
    assert_eq!(x.len(), n * d.d_in, "phaselora delta: x");
    assert_eq!(a.len(), d.d_in * r, "phaselora delta: A");
    assert_eq!(b.len(), kr * d.d_out, "phaselora delta: B");
    assert_eq!(c.len(), d.batch * k, "phaselora delta: c");
    let mut h = vec![0.0f32; n * r];
    matmul(
        n,
        r,
        d.d_in,
        &mut h,
        false,
        row_major(x, d.d_in),
        row_major(a, r),
    );
    let mut hk = vec![0.0f32; n * kr];
    let isa = isa();
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { scale_rows_avx512(d, &h, c, &mut hk) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { scale_rows_avx2(d, &h, c, &mut hk) },
        Isa::Base => scale_rows_body(d, &h, c, &mut hk),
    };
    let mut out = vec![0.0f32; n * d.d_out];
    matmul(
        n,
        d.d_out,
        kr,
        &mut out,
        false,
        row_major(&hk, kr),
        row_major(b, d.d_out),
    );
    (out, tape.then_some(StackedTape { h, hk }))
}

/// Gradients of `Σ dout ⊙ out` (only those in `need`).
pub(super) fn backward(
    d: DeltaDims,
    (h, hk): (&[f32], &[f32]),
    inp: StackedInputs,
    dout: &[f32],
    need: Needed,
) -> DeltaGrads {
    let StackedInputs { x, a, b, c } = inp;
    let (n, r, k, kr) = ((d.batch * d.tokens), d.rank, d.terms, (d.terms * d.rank));
    assert_eq!(dout.len(), n * d.d_out, "phaselora delta: dout");
    let mut g = DeltaGrads::default();
    if need[2] {
        // dB = hkᵀ dout
        let mut db = vec![0.0f32; kr * d.d_out];
        matmul(
            kr,
            d.d_out,
            n,
            &mut db,
            false,
            transposed(hk, kr),
            row_major(dout, d.d_out),
        );
        g.b = Some(db);
    }
    if !(need[0] || need[1] || need[3]) {
        return g;
    }
    // dhk = dout Bᵀ
    let mut dhk = vec![0.0f32; n * kr];
    matmul(
        n,
        kr,
        d.d_out,
        &mut dhk,
        false,
        row_major(dout, d.d_out),
        transposed(b, d.d_out),
    );
    if need[3] {
        let mut dc = vec![0.0f32; d.batch * k];
        let isa = isa();
        match isa {
            // SAFETY: the CPU has the feature (checked by `isa()`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { coefficient_grads_avx512(d, h, &dhk, &mut dc) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { coefficient_grads_avx2(d, h, &dhk, &mut dc) },
            Isa::Base => coefficient_grads_body(d, h, &dhk, &mut dc),
        };
        g.c = Some(dc);
    }
    if need[0] || need[1] {
        let mut dh = vec![0.0f32; n * r];
        let isa = isa();
        match isa {
            // SAFETY: the CPU has the feature (checked by `isa()`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { unscale_rows_avx512(d, &dhk, c, &mut dh) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { unscale_rows_avx2(d, &dhk, c, &mut dh) },
            Isa::Base => unscale_rows_body(d, &dhk, c, &mut dh),
        };
        if need[1] {
            // dA = xᵀ dh
            let mut da = vec![0.0f32; d.d_in * r];
            matmul(
                d.d_in,
                r,
                n,
                &mut da,
                false,
                transposed(x, d.d_in),
                row_major(&dh, r),
            );
            g.a = Some(da);
        }
        if need[0] {
            // dx = dh Aᵀ
            let mut dx = vec![0.0f32; n * d.d_in];
            matmul(
                n,
                d.d_in,
                r,
                &mut dx,
                false,
                row_major(&dh, r),
                transposed(a, r),
            );
            g.x = Some(dx);
        }
    }
    g
}
