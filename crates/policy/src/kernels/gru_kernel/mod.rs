//! Host-side GRU recurrence with a hand-written backward pass (BPTT), on plain `f32` slices.
//!
//! Used by [`crate::kernels::router_op`] on the CPU backend, where it replaces ~17 autodiff-tracked tensor
//! ops per time step with one fused loop plus one `gemm` call. Same maths as the composed
//! [`crate::router::Gru`] (PyTorch gate convention, `h0 = 0`); the input side
//! (`gx = x W_i + b_i` with the history projection and dropout folded in) is in [`input`]:
//!
//! `gh = h W_h + b_h`, `r = σ(gx_r + gh_r)`, `z = σ(gx_z + gh_z)`, `n = tanh(gx_n + r ⊙ gh_n)`,
//! `h' = n + z ⊙ (h − n)`.
//!
//! Layouts (row-major): `gx: [b, t, 3h]`, `w_h: [h, 3h]` (Burn's `y = x W` layout), `b_h: [3h]`.

use crate::kernels::host_gemm::{View, matmul};
use crate::kernels::simd::{Isa, isa, simd_dispatch};

pub mod input;
mod input_factored;

/// Samples per independent work item. Fixed (not derived from the thread count), so results are
/// bitwise the same on any number of threads.
pub const CHUNK: usize = 16;

/// `e^x` for `x` clamped to `[-87, 88]`: Cephes' `expf` polynomial (relative error < 3e-7) written
/// without branches or library calls so that the gate loops vectorise.
#[inline(always)]
pub fn exp_approx(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const C1: f32 = 0.693_359_4;
    const C2: f32 = -2.121_944_4e-4;
    const ROUND: f32 = 12_582_912.0; // 1.5 · 2^23: adding and subtracting rounds to an integer
    let x = x.clamp(-87.0, 88.0);
    let n = (x * LOG2E + ROUND) - ROUND;
    let f = x - n * C1 - n * C2;
    let mut p = 1.987_569_1e-4f32;
    p = p * f + 1.398_199_9e-3;
    p = p * f + 8.333_452e-3;
    p = p * f + 4.166_579_6e-2;
    p = p * f + 1.666_666_5e-1;
    p = p * f + 0.5;
    let y = p * f * f + f + 1.0;
    y * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp_approx(-x))
}

#[inline(always)]
fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp_approx(2.0 * x) + 1.0)
}

/// Gate activations of one sample and step. `gx`, `gh`: `[3h]` rows; `b_h: [3h]`; updates `hs`
/// in place and writes the tape rows.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gates_body(
    h: usize,
    gx: &[f32],
    gh: &[f32],
    b_h: &[f32],
    hs: &mut [f32],
    r_out: &mut [f32],
    z_out: &mut [f32],
    n_out: &mut [f32],
    ghn_out: &mut [f32],
) {
    let (gx, gh, b_h) = (&gx[..3 * h], &gh[..3 * h], &b_h[..3 * h]);
    let (hs, r_out, z_out, n_out, ghn_out) = (
        &mut hs[..h],
        &mut r_out[..h],
        &mut z_out[..h],
        &mut n_out[..h],
        &mut ghn_out[..h],
    );
    for j in 0..h {
        r_out[j] = sigmoid(gx[j] + (gh[j] + b_h[j]));
        z_out[j] = sigmoid(gx[h + j] + (gh[h + j] + b_h[h + j]));
        ghn_out[j] = gh[2 * h + j] + b_h[2 * h + j];
    }
    for j in 0..h {
        let n = tanh(gx[2 * h + j] + r_out[j] * ghn_out[j]);
        n_out[j] = n;
        hs[j] = n + z_out[j] * (hs[j] - n);
    }
}

/// Backward of [`gates_body`] for one sample and step: writes `dgx` and `dgh` rows (`[3h]`) and
/// the direct part of `∂L/∂h_prev` (`dh_prev = dh ⊙ z`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gates_backward_body(
    h: usize,
    dh: &[f32],
    hp: &[f32],
    r: &[f32],
    z: &[f32],
    n: &[f32],
    ghn: &[f32],
    dgx: &mut [f32],
    dgh: &mut [f32],
    dh_prev: &mut [f32],
) {
    let (dh, hp, r, z, n, ghn) = (&dh[..h], &hp[..h], &r[..h], &z[..h], &n[..h], &ghn[..h]);
    let (dgx, dgh, dh_prev) = (&mut dgx[..3 * h], &mut dgh[..3 * h], &mut dh_prev[..h]);
    for j in 0..h {
        let dn_pre = dh[j] * (1.0 - z[j]) * (1.0 - n[j] * n[j]);
        let dz_pre = dh[j] * (hp[j] - n[j]) * z[j] * (1.0 - z[j]);
        let dr_pre = dn_pre * ghn[j] * r[j] * (1.0 - r[j]);
        dgx[j] = dr_pre;
        dgx[h + j] = dz_pre;
        dgx[2 * h + j] = dn_pre;
        dgh[j] = dr_pre;
        dgh[h + j] = dz_pre;
        dgh[2 * h + j] = dn_pre * r[j];
        dh_prev[j] = dh[j] * z[j];
    }
}

simd_dispatch!(gates_body, gates_avx512, gates_avx2, (h: usize, gx: &[f32], gh: &[f32], b_h: &[f32], hs: &mut [f32], r_out: &mut [f32], z_out: &mut [f32], n_out: &mut [f32], ghn_out: &mut [f32]));
simd_dispatch!(gates_backward_body, gates_backward_avx512, gates_backward_avx2, (h: usize, dh: &[f32], hp: &[f32], r: &[f32], z: &[f32], n: &[f32], ghn: &[f32], dgx: &mut [f32], dgh: &mut [f32], dh_prev: &mut [f32]));

/// Shapes of one fused GRU call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GruDims {
    /// Batch.
    pub batch: usize,
    /// Time steps.
    pub steps: usize,
    /// Hidden size (`3 * hidden` gate columns).
    pub hidden: usize,
}

impl GruDims {
    fn gates(&self) -> usize {
        3 * self.hidden
    }
}

/// Activations of one batch chunk saved by the forward pass, each `[t, chunk, h]`.
#[derive(Clone, Debug, Default)]
struct ChunkTape {
    h_prev: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    /// `W_hn h + b_hn` (the hidden part of the candidate gate, before `r ⊙`).
    ghn: Vec<f32>,
}

/// Activations saved by the forward pass for the backward pass (one entry per batch chunk).
#[derive(Clone, Debug, Default)]
pub struct GruTape {
    chunks: Vec<ChunkTape>,
}

/// The recurrence of `bc` samples whose `gx` rows are `gx: [bc, t, 3h]`.
fn forward_chunk(
    bc: usize,
    t: usize,
    h: usize,
    gx: &[f32],
    w_h: &[f32],
    b_h: &[f32],
    isa: Isa,
) -> (Vec<f32>, ChunkTape) {
    let g = 3 * h;
    let n = t * bc * h;
    let mut tp = ChunkTape {
        h_prev: vec![0.0; n],
        r: vec![0.0; n],
        z: vec![0.0; n],
        n: vec![0.0; n],
        ghn: vec![0.0; n],
    };
    let mut hs = vec![0.0f32; bc * h];
    let mut gh = vec![0.0f32; bc * g];
    let w = View {
        data: w_h,
        rs: g,
        cs: 1,
    };
    for k in 0..t {
        tp.h_prev[k * bc * h..(k + 1) * bc * h].copy_from_slice(&hs);
        let hv = View {
            data: &hs,
            rs: h,
            cs: 1,
        };
        if bc == 1 {
            // One sample (closed-loop inference): a vector-matrix product, which `gemm` does
            // not block well.
            crate::kernels::simd::row_times_matrix(isa, &hs, w_h, &mut gh);
        } else {
            matmul(bc, g, h, &mut gh, false, hv, w);
        }
        for bi in 0..bc {
            let gxr = &gx[(bi * t + k) * g..(bi * t + k + 1) * g];
            let ghr = &gh[bi * g..(bi + 1) * g];
            let o = (k * bc + bi) * h..(k * bc + bi + 1) * h;
            let hsr = &mut hs[bi * h..(bi + 1) * h];
            let (r, z, nn, ghn) = (
                &mut tp.r[o.clone()],
                &mut tp.z[o.clone()],
                &mut tp.n[o.clone()],
                &mut tp.ghn[o],
            );
            match isa {
                // SAFETY: the CPU has the feature (checked by `isa()`).
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => unsafe { gates_avx512(h, gxr, ghr, b_h, hsr, r, z, nn, ghn) },
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => unsafe { gates_avx2(h, gxr, ghr, b_h, hsr, r, z, nn, ghn) },
                Isa::Base => gates_body(h, gxr, ghr, b_h, hsr, r, z, nn, ghn),
            }
        }
    }
    (hs, tp)
}

/// Runs the recurrence; returns the last hidden state `[b, h]` and, if `tape`, the activations.
/// Batch chunks of [`CHUNK`] samples run in parallel (one after the other on a thread marked by
/// `kernels::set_serial_kernels`; same results).
pub fn forward(
    d: GruDims,
    gx: &[f32],
    w_h: &[f32],
    b_h: &[f32],
    tape: bool,
) -> (Vec<f32>, Option<GruTape>) {
    use rayon::prelude::*;
    let (b, t, h, g) = (d.batch, d.steps, d.hidden, d.gates());
    assert_eq!(gx.len(), b * t * g, "gru forward: gx shape");
    assert_eq!(w_h.len(), h * g, "gru forward: w_h shape");
    assert_eq!(b_h.len(), g, "gru forward: b_h shape");
    if b == 0 || t * g == 0 {
        return (vec![0.0; b * h], tape.then(GruTape::default));
    }
    let isa = isa();
    let run = |c: &[f32]| forward_chunk(c.len() / (t * g), t, h, c, w_h, b_h, isa);
    let parts: Vec<(Vec<f32>, ChunkTape)> = if crate::kernels::serial_kernels() {
        gx.chunks(CHUNK * t * g).map(run).collect()
    } else {
        gx.par_chunks(CHUNK * t * g).map(run).collect()
    };
    let mut hs = Vec::with_capacity(b * h);
    let mut chunks = Vec::with_capacity(parts.len());
    for (hc, tc) in parts {
        hs.extend_from_slice(&hc);
        chunks.push(tc);
    }
    (hs, tape.then_some(GruTape { chunks }))
}

/// Gradients of one fused GRU call.
#[derive(Clone, Debug)]
pub struct GruGrads {
    /// `∂L/∂gx`, `[b, t, 3h]`.
    pub gx: Vec<f32>,
    /// `∂L/∂W_h`, `[h, 3h]`.
    pub w_h: Vec<f32>,
    /// `∂L/∂b_h`, `[3h]`.
    pub b_h: Vec<f32>,
}

/// BPTT of one chunk: fills `dgx: [bc, t, 3h]`, returns this chunk's `(∂W_h, ∂b_h)`.
#[allow(clippy::too_many_arguments)]
fn backward_chunk(
    bc: usize,
    t: usize,
    h: usize,
    tp: &ChunkTape,
    w_h: &[f32],
    dh_last: &[f32],
    dgx: &mut [f32],
    isa: Isa,
) -> (Vec<f32>, Vec<f32>) {
    let g = 3 * h;
    let mut dgh = vec![0.0f32; t * bc * g];
    let mut dh = dh_last.to_vec();
    let mut dh_prev = vec![0.0f32; bc * h];
    // W_hᵀ as a view: element (i = gate column, j = hidden row) is w_h[j * g + i], and as a
    // row-major copy `[3h, h]` for the in-place kernel.
    let wt = View {
        data: w_h,
        rs: 1,
        cs: g,
    };
    let mut w_ht = vec![0.0f32; g * h];
    for (j, row) in w_h.chunks_exact(g).enumerate() {
        for (i, &v) in row.iter().enumerate() {
            w_ht[i * h + j] = v;
        }
    }
    let mut prod = vec![0.0f32; bc * h];
    for k in (0..t).rev() {
        for bi in 0..bc {
            let o = (k * bc + bi) * h..(k * bc + bi + 1) * h;
            let dgxr = &mut dgx[(bi * t + k) * g..(bi * t + k + 1) * g];
            let dghr = &mut dgh[(k * bc + bi) * g..(k * bc + bi + 1) * g];
            let dhr = &dh[bi * h..(bi + 1) * h];
            let dhp = &mut dh_prev[bi * h..(bi + 1) * h];
            let (hp, r, z, n, ghn) = (
                &tp.h_prev[o.clone()],
                &tp.r[o.clone()],
                &tp.z[o.clone()],
                &tp.n[o.clone()],
                &tp.ghn[o],
            );
            match isa {
                // SAFETY: the CPU has the feature (checked by `isa()`).
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => unsafe {
                    gates_backward_avx512(h, dhr, hp, r, z, n, ghn, dgxr, dghr, dhp)
                },
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => unsafe {
                    gates_backward_avx2(h, dhr, hp, r, z, n, ghn, dgxr, dghr, dhp)
                },
                Isa::Base => gates_backward_body(h, dhr, hp, r, z, n, ghn, dgxr, dghr, dhp),
            }
        }
        let dg = View {
            data: &dgh[k * bc * g..(k + 1) * bc * g],
            rs: g,
            cs: 1,
        };
        if crate::kernels::simd::small_gemm(
            isa,
            bc,
            h,
            g,
            &dgh[k * bc * g..(k + 1) * bc * g],
            &w_ht,
            &mut prod,
        ) {
            dh_prev.iter_mut().zip(&prod).for_each(|(a, v)| *a += v);
        } else {
            matmul(bc, h, g, &mut dh_prev, true, dg, wt);
        }
        std::mem::swap(&mut dh, &mut dh_prev);
    }
    // ∂W_h = Σ_k h_prevᵀ dgh = H_prevᵀ [h, t·bc] · dGH [t·bc, 3h].
    let mut dw = vec![0.0f32; h * g];
    matmul(
        h,
        g,
        t * bc,
        &mut dw,
        false,
        View {
            data: &tp.h_prev,
            rs: 1,
            cs: h,
        },
        View {
            data: &dgh,
            rs: g,
            cs: 1,
        },
    );
    let mut db = vec![0.0f32; g];
    for row in dgh.chunks_exact(g) {
        for (a, v) in db.iter_mut().zip(row) {
            *a += v;
        }
    }
    (dw, db)
}

/// Backpropagation through time from `∂L/∂h_T` (`dh_last: [b, h]`). Chunks run in parallel (in
/// turn on a thread marked by `kernels::set_serial_kernels`); their weight gradients are summed
/// in chunk order.
pub fn backward(d: GruDims, tape: &GruTape, w_h: &[f32], dh_last: &[f32]) -> GruGrads {
    use rayon::prelude::*;
    let (b, t, h, g) = (d.batch, d.steps, d.hidden, d.gates());
    assert_eq!(dh_last.len(), b * h, "gru backward: dh shape");
    let mut dgx = vec![0.0f32; b * t * g];
    if b == 0 || t * g == 0 {
        return GruGrads {
            gx: dgx,
            w_h: vec![0.0; h * g],
            b_h: vec![0.0; g],
        };
    }
    assert_eq!(
        tape.chunks.len(),
        b.div_ceil(CHUNK),
        "gru backward: tape shape"
    );
    let isa = isa();
    let run = |((dgx_c, dh_c), tp): ((&mut [f32], &[f32]), &ChunkTape)| {
        backward_chunk(dh_c.len() / h, t, h, tp, w_h, dh_c, dgx_c, isa)
    };
    let parts: Vec<(Vec<f32>, Vec<f32>)> = if crate::kernels::serial_kernels() {
        dgx.chunks_mut(CHUNK * t * g)
            .zip(dh_last.chunks(CHUNK * h))
            .zip(tape.chunks.iter())
            .map(run)
            .collect()
    } else {
        dgx.par_chunks_mut(CHUNK * t * g)
            .zip(dh_last.par_chunks(CHUNK * h))
            .zip(tape.chunks.par_iter())
            .map(run)
            .collect()
    };
    let mut parts = parts.into_iter();
    let (mut dw, mut db) = parts.next().expect("at least one chunk");
    for (w, bb) in parts {
        dw.iter_mut().zip(&w).for_each(|(a, v)| *a += v);
        db.iter_mut().zip(&bb).for_each(|(a, v)| *a += v);
    }
    GruGrads {
        gx: dgx,
        w_h: dw,
        b_h: db,
    }
}

#[cfg(test)]
mod input_tests;
#[cfg(test)]
mod tests;
