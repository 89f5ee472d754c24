//! Host `f32` kernels of the PhaseLoRA update `ΔW_t x` for a batch (forward and backward), used
//! by the fused op in [`crate::kernels::phaselora_op`].
//!
//! For rows `x: [n, d_in]` (sample `s = row / tokens`), shared `A: [d_in, r]`, factors
//! `B_0..B_{k-1}: [r, d_out]` (`B0, B_P, B_E, B_PE`, the present ones) and per-sample
//! coefficients `c: [batch, k]` (`c[s, 0] = 1` in the model): `h = x A` and, per sample,
//! `B_t(s) = Σ_j c[s, j] B_j`, `out[row] = h[row] B_t(s)`. This is the stacked product
//! `[h, c_1 h, ..] [B_0; B_1; ..]` of the composed ops regrouped: per sample the `[tokens, r] ×
//! [r, d_out]` product with the combined factor instead of an inner size of `k r` for every row
//! (about a third of the multiply-adds at the model's shapes: 10 tokens per sample, `k = 4`).
//!
//! `h = x A` and the backward's `dA = xᵀ dh`, `dx = dh Aᵀ` are `gemm` calls; the per-sample
//! products are small register-blocked loops ([`small_gemm`]). Every output element of those is
//! one fused multiply-add chain from zero in the order of the inner index, the order of `gemm`'s
//! microkernel, so with `B_1.. = 0` (then `B_t = B_0` exactly) the output is bit for bit the
//! LoRA product `(x A) B_0` (tested at the model's shapes in `adapters/tests.rs`). The loops use
//! `f32::mul_add` (one rounding) in every instruction-set version, so all give the same bits.

use crate::kernels::host_gemm::{View, matmul};
use crate::kernels::simd::{Isa, isa, simd_dispatch};

/// Shapes of one fused PhaseLoRA delta.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeltaDims {
    /// Samples (rows of `c`).
    pub batch: usize,
    /// Tokens per sample (rows of `x` per sample).
    pub tokens: usize,
    /// Input width.
    pub d_in: usize,
    /// Rank `r`.
    pub rank: usize,
    /// Factors `k` (`B0` included).
    pub terms: usize,
    /// Output width.
    pub d_out: usize,
}

impl DeltaDims {
    fn rows(&self) -> usize {
        self.batch * self.tokens
    }
    fn factor_len(&self) -> usize {
        self.rank * self.d_out
    }
}

/// Activations the backward pass needs.
#[derive(Clone, Debug)]
pub struct DeltaTape {
    /// `h = x A`, `[n, r]`.
    pub h: Vec<f32>,
    /// The stacked kernel's scaled activations `[n, k r]` ([`KernelMode::Stacked`] only).
    stacked_hk: Option<Vec<f32>>,
}

/// Which formulation the fused op runs (results agree within rounding; all are deterministic and
/// equal LoRA bit for bit with zero descriptor factors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelMode {
    /// Per-sample `B_t(s)` (default).
    PerSample,
    /// The earlier stacked product of inner size `k r` ([`stacked`]).
    Stacked,
}

static MODE: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Sets the formulation of every later fused PhaseLoRA call in this process (the benchmarks'
/// in-process A/B; [`KernelMode::PerSample`] by default).
pub fn set_mode(mode: KernelMode) {
    let v = match mode {
        KernelMode::PerSample => 0,
        KernelMode::Stacked => 1,
    };
    MODE.store(v, std::sync::atomic::Ordering::Relaxed);
}

/// The formulation set by [`set_mode`].
pub fn mode() -> KernelMode {
    match MODE.load(std::sync::atomic::Ordering::Relaxed) {
        1 => KernelMode::Stacked,
        _ => KernelMode::PerSample,
    }
}

mod stacked;

/// Gradients of one fused delta (each `None` when not requested).
#[derive(Clone, Debug, Default)]
pub struct DeltaGrads {
    /// `∂/∂x`, `[n, d_in]`.
    pub x: Option<Vec<f32>>,
    /// `∂/∂A`, `[d_in, r]`.
    pub a: Option<Vec<f32>>,
    /// `∂/∂B_j`, `[k r, d_out]` (the factors stacked in order).
    pub b: Option<Vec<f32>>,
    /// `∂/∂c`, `[batch, k]`.
    pub c: Option<Vec<f32>>,
}

/// The inputs of one fused delta (row-major host slices).
#[derive(Clone, Copy, Debug)]
pub struct DeltaInputs<'a> {
    /// `x: [n, d_in]`.
    pub x: &'a [f32],
    /// `A: [d_in, r]`.
    pub a: &'a [f32],
    /// The `k` factors `B_j: [r, d_out]`, in order.
    pub b: &'a [&'a [f32]],
    /// `c: [batch, k]`.
    pub c: &'a [f32],
}

/// Which gradients [`backward`] computes: `[x, A, B, c]`.
pub type Needed = [bool; 4];

fn row_major(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: cols,
        cs: 1,
    }
}

fn transposed(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: 1,
        cs: cols,
    }
}

/// `c[i, 0..NR] = Σ_p a[i, p] b[p, 0..NR]` for `MR` rows, one FMA chain from zero per element in
/// `p` order. `a[i, p] = a[i * a_rs + p * a_cs]`; `b` and `c` are row-major with leading
/// dimensions `ldb`, `ldc`; all three start at the tile's origin.
#[inline(always)]
fn tile<const MR: usize, const NR: usize>(
    (k, a, a_rs, a_cs, b, ldb): (usize, &[f32], usize, usize, &[f32], usize),
    c: &mut [f32],
    ldc: usize,
) {
    let mut acc = [[0.0f32; NR]; MR];
    for p in 0..k {
        let brow: &[f32; NR] = b[p * ldb..][..NR].try_into().expect("NR elements");
        for (i, acc_i) in acc.iter_mut().enumerate() {
            let ai = a[i * a_rs + p * a_cs];
            for (o, &bv) in acc_i.iter_mut().zip(brow) {
                *o = ai.mul_add(bv, *o);
            }
        }
    }
    for (i, acc_i) in acc.iter().enumerate() {
        c[i * ldc..][..NR].copy_from_slice(acc_i);
    }
}

/// `c[m × n] = a[m × k] b[k × n]` (`c`, `b` row-major with leading dimensions `ldc`, `ldb`),
/// register-blocked; each element is one FMA chain from zero over `p = 0..k` in order, whatever
/// the blocking.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn small_gemm_body(
    m: usize,
    n: usize,
    k: usize,
    a: &[f32],
    a_rs: usize,
    a_cs: usize,
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    let mut i = 0;
    while i < m {
        let mr = match m - i {
            4.. => 4,
            2..4 => 2,
            _ => 1,
        };
        let mut j = 0;
        while j < n {
            let (ab, bb, cb) = (&a[i * a_rs..], &b[j..], &mut c[i * ldc + j..]);
            let nr = match n - j {
                32.. => 32,
                16..32 => 16,
                _ => 1,
            };
            let args = (k, ab, a_rs, a_cs, bb, ldb);
            match (mr, nr) {
                (4, 32) => tile::<4, 32>(args, cb, ldc),
                (4, 16) => tile::<4, 16>(args, cb, ldc),
                (4, _) => tile::<4, 1>(args, cb, ldc),
                (2, 32) => tile::<2, 32>(args, cb, ldc),
                (2, 16) => tile::<2, 16>(args, cb, ldc),
                (2, _) => tile::<2, 1>(args, cb, ldc),
                (_, 32) => tile::<1, 32>(args, cb, ldc),
                (_, 16) => tile::<1, 16>(args, cb, ldc),
                _ => tile::<1, 1>(args, cb, ldc),
            }
            j += nr;
        }
        i += mr;
    }
}

/// `bt = Σ_j c[j] b[j]` element-wise, one FMA chain from zero in `j` order (so `bt = b[0]`
/// exactly when `c[0] = 1` and the other factors are zero).
#[inline(always)]
fn combine_body(c: &[f32], b: &[&[f32]], bt: &mut [f32]) {
    bt.fill(0.0);
    for (&cj, bj) in c.iter().zip(b) {
        for (o, &v) in bt.iter_mut().zip(bj.iter()) {
            *o = cj.mul_add(v, *o);
        }
    }
}

/// `Σ_i u[i] v[i]` over 64 lanes (fixed order: lanes, then a fixed tree, then the tail).
#[inline(always)]
fn dot_body(u: &[f32], v: &[f32]) -> f32 {
    let mut acc = [0.0f32; 64];
    let (cu, cv) = (u.chunks_exact(64), v.chunks_exact(64));
    let tail: f32 = cu
        .remainder()
        .iter()
        .zip(cv.remainder())
        .fold(0.0, |t, (&p, &q)| p.mul_add(q, t));
    for (x, y) in cu.zip(cv) {
        for ((o, &p), &q) in acc.iter_mut().zip(x).zip(y) {
            *o = p.mul_add(q, *o);
        }
    }
    let mut w = 32;
    while w > 0 {
        for l in 0..w {
            acc[l] += acc[l + w];
        }
        w /= 2;
    }
    acc[0] + tail
}

simd_dispatch!(small_gemm_body, small_gemm_avx512, small_gemm_avx2, (m: usize, n: usize, k: usize, a: &[f32], a_rs: usize, a_cs: usize, b: &[f32], ldb: usize, c: &mut [f32], ldc: usize));
simd_dispatch!(combine_body, combine_avx512, combine_avx2, (c: &[f32], b: &[&[f32]], bt: &mut [f32]));
simd_dispatch!(dot_body, dot_avx512, dot_avx2, (u: &[f32], v: &[f32]) -> f32);

/// [`small_gemm_body`] compiled for `isa`.
#[allow(clippy::too_many_arguments)]
fn small_gemm(
    isa: Isa,
    (m, n, k): (usize, usize, usize),
    a: &[f32],
    (a_rs, a_cs): (usize, usize),
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
) {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { small_gemm_avx512(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { small_gemm_avx2(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc) },
        Isa::Base => small_gemm_body(m, n, k, a, a_rs, a_cs, b, ldb, c, ldc),
    }
}

fn combine(isa: Isa, c: &[f32], b: &[&[f32]], bt: &mut [f32]) {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { combine_avx512(c, b, bt) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { combine_avx2(c, b, bt) },
        Isa::Base => combine_body(c, b, bt),
    }
}

fn dot(isa: Isa, u: &[f32], v: &[f32]) -> f32 {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { dot_avx512(u, v) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { dot_avx2(u, v) },
        Isa::Base => dot_body(u, v),
    }
}

fn check_inputs(d: DeltaDims, inp: &DeltaInputs) {
    assert_eq!(inp.x.len(), d.rows() * d.d_in, "phaselora delta: x");
    assert_eq!(inp.a.len(), d.d_in * d.rank, "phaselora delta: A");
    assert_eq!(inp.b.len(), d.terms, "phaselora delta: one factor per term");
    for b in inp.b {
        assert_eq!(b.len(), d.factor_len(), "phaselora delta: B");
    }
    assert_eq!(inp.c.len(), d.batch * d.terms, "phaselora delta: c");
}

/// `out = (c ⊙ x A) B`, `[n, d_out]`, and the tape when `tape`.
pub fn forward(d: DeltaDims, inp: DeltaInputs, tape: bool) -> (Vec<f32>, Option<DeltaTape>) {
    check_inputs(d, &inp);
    if mode() == KernelMode::Stacked {
        let b = inp.b.concat();
        let si = stacked::StackedInputs {
            x: inp.x,
            a: inp.a,
            b: &b,
            c: inp.c,
        };
        let (out, t) = stacked::forward(d, si, tape);
        return (
            out,
            t.map(|t| DeltaTape {
                h: t.h,
                stacked_hk: Some(t.hk),
            }),
        );
    }
    let (n, r, k, t) = (d.rows(), d.rank, d.terms, d.tokens);
    let mut h = vec![0.0f32; n * r];
    matmul(
        n,
        r,
        d.d_in,
        &mut h,
        false,
        row_major(inp.x, d.d_in),
        row_major(inp.a, r),
    );
    let isa = isa();
    let mut out = vec![0.0f32; n * d.d_out];
    let mut bt = vec![0.0f32; d.factor_len()];
    for (s, (hs, os)) in h
        .chunks_exact(t * r)
        .zip(out.chunks_exact_mut(t * d.d_out))
        .enumerate()
    {
        combine(isa, &inp.c[s * k..(s + 1) * k], inp.b, &mut bt);
        small_gemm(isa, (t, d.d_out, r), hs, (r, 1), &bt, d.d_out, os, d.d_out);
    }
    (
        out,
        tape.then_some(DeltaTape {
            h,
            stacked_hk: None,
        }),
    )
}

/// Gradients of `Σ dout ⊙ out` (only those in `need`).
pub fn backward(
    d: DeltaDims,
    tape: &DeltaTape,
    inp: DeltaInputs,
    dout: &[f32],
    need: Needed,
) -> DeltaGrads {
    check_inputs(d, &inp);
    if let Some(hk) = &tape.stacked_hk {
        let b = inp.b.concat();
        let si = stacked::StackedInputs {
            x: inp.x,
            a: inp.a,
            b: &b,
            c: inp.c,
        };
        return stacked::backward(d, (&tape.h, hk), si, dout, need);
    }
    let (n, r, k, t, m) = (d.rows(), d.rank, d.terms, d.tokens, d.factor_len());
    assert_eq!(dout.len(), n * d.d_out, "phaselora delta: dout");
    let isa = isa();
    let mut g = DeltaGrads::default();
    if need[2] || need[3] {
        // Per sample: G_s = h_sᵀ dout_s ([r, d_out]) and dc[s, j] = <G_s, B_j>.
        let mut gs = vec![0.0f32; d.batch * m];
        let mut dc = vec![0.0f32; d.batch * k];
        let rows = tape
            .h
            .chunks_exact(t * r)
            .zip(dout.chunks_exact(t * d.d_out));
        for ((hs, ds), (gs, dcs)) in rows.zip(gs.chunks_exact_mut(m).zip(dc.chunks_exact_mut(k))) {
            small_gemm(isa, (r, d.d_out, t), hs, (1, r), ds, d.d_out, gs, d.d_out);
            if need[3] {
                for (o, bj) in dcs.iter_mut().zip(inp.b) {
                    *o = dot(isa, gs, bj);
                }
            }
        }
        if need[3] {
            g.c = Some(dc);
        }
        if need[2] {
            // dB_j = Σ_s c[s, j] G_s: [k, r d_out] = cᵀ [batch, r d_out].
            let mut db = vec![0.0f32; k * m];
            small_gemm(isa, (k, m, d.batch), inp.c, (1, k), &gs, m, &mut db, m);
            g.b = Some(db);
        }
    }
    if need[0] || need[1] {
        // dh_s = dout_s B_t(s)ᵀ, with B_t(s)ᵀ = Σ_j c[s, j] B_jᵀ combined from the factors
        // transposed once, `[d_out, r]`.
        let bts: Vec<Vec<f32>> = inp
            .b
            .iter()
            .map(|bj| {
                let mut tr = vec![0.0f32; m];
                for (q, row) in bj.chunks_exact(d.d_out).enumerate() {
                    for (o, &v) in row.iter().enumerate() {
                        tr[o * r + q] = v;
                    }
                }
                tr
            })
            .collect();
        let bts: Vec<&[f32]> = bts.iter().map(Vec::as_slice).collect();
        let mut dh = vec![0.0f32; n * r];
        let mut btt = vec![0.0f32; m];
        for (s, (ds, dhs)) in dout
            .chunks_exact(t * d.d_out)
            .zip(dh.chunks_exact_mut(t * r))
            .enumerate()
        {
            combine(isa, &inp.c[s * k..(s + 1) * k], &bts, &mut btt);
            small_gemm(isa, (t, r, d.d_out), ds, (d.d_out, 1), &btt, r, dhs, r);
        }
        if need[1] {
            // dA = xᵀ dh
            let mut da = vec![0.0f32; d.d_in * r];
            matmul(
                d.d_in,
                r,
                n,
                &mut da,
                false,
                transposed(inp.x, d.d_in),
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
                transposed(inp.a, r),
            );
            g.x = Some(dx);
        }
    }
    g
}

#[cfg(test)]
mod tests;
