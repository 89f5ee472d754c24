//! The router's GRU input side for a dropout mask of two values `{0, σ}` (inverted dropout), with
//! the product `x W_i` factored through the history projection.
//!
//! With `u_r = f_r P + bc_s` (`bc_s = b_p + c_s`) and the mask `m = σ (1 − d)` (`d` marks the
//! dropped entries, ~10 % in training),
//! `gx_r = σ (f_r Q + e_s − Σ_{j dropped} u_rj W_i[j, :]) + b_i` with `Q = P W_i` (`[F, 3h]`) and
//! `e = bc W_i` (`[b, 3h]`): the dense `[rows, h] × [h, 3h]` product (`rows = b · t`, 960 × 128 ×
//! 384 at the `small` training shapes) becomes one of inner size `F = 23` plus one row of `W_i`
//! per dropped entry. The backward pass is factored the same way (no `[rows, h] × [h, 3h]` or
//! `[rows, 3h] × [3h, h]` product either): about a sixth of the dense side's multiply-adds. Same
//! maths as [`super::input`]'s dense path, not the same rounding (differences ~1e-6 relative,
//! tested against it).

use super::input::{InputDims, InputGrads, InputParams};
use crate::kernels::host_gemm::{View, matmul};
use crate::kernels::simd::{Isa, isa, simd_dispatch};

/// What the factored backward pass needs: the mask's structure and the pre-mask inputs `u` at the
/// dropped entries.
#[derive(Clone, Debug, Default)]
pub(crate) struct Factored {
    /// σ.
    scale: f32,
    /// Per row `r`, its dropped entries are `start[r]..start[r + 1]` of `cols` / `u`.
    start: Vec<u32>,
    /// Hidden index of each dropped entry.
    cols: Vec<u32>,
    /// `u_rj` of each dropped entry.
    u: Vec<f32>,
    /// `bc = b_p + c_s`, `[b, h]`.
    bc: Vec<f32>,
}

/// The structure of `mask` (`[rows, h]`, `None`: no dropout) if it takes only the values 0 and
/// one σ and drops at most half of the entries: `(σ, row starts, dropped columns)`.
pub(crate) fn structure(mask: Option<&[f32]>, rows: usize, h: usize) -> Option<Structure> {
    let Some(m) = mask else {
        return Some((1.0, vec![0; rows + 1], Vec::new()));
    };
    let scale = m.iter().copied().find(|&v| v != 0.0).unwrap_or(1.0);
    let mut start = Vec::with_capacity(rows + 1);
    let mut cols = Vec::new();
    start.push(0u32);
    for row in m.chunks_exact(h) {
        for (j, &v) in row.iter().enumerate() {
            if v == 0.0 {
                cols.push(j as u32);
            } else if v != scale {
                return None;
            }
        }
        start.push(cols.len() as u32);
    }
    (cols.len() * 2 <= rows * h).then_some((scale, start, cols))
}

/// `(σ, row starts, dropped columns)` of a two-valued mask.
pub(crate) type Structure = (f32, Vec<u32>, Vec<u32>);

fn rm(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: cols,
        cs: 1,
    }
}

fn tr(data: &[f32], cols: usize) -> View<'_> {
    View {
        data,
        rs: 1,
        cs: cols,
    }
}

/// `out += a · w` (a row update).
#[inline(always)]
fn axpy_body(out: &mut [f32], a: f32, w: &[f32]) {
    for (o, &v) in out.iter_mut().zip(w) {
        *o += a * v;
    }
}

/// `Σ a_i b_i` in 16 fixed lanes (vectorises; the order does not depend on the ISA).
#[inline(always)]
fn dot_body(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 16];
    let done = a.len() / 16 * 16;
    for (ca, cb) in a[..done].chunks_exact(16).zip(b[..done].chunks_exact(16)) {
        for ((s, &x), &y) in acc.iter_mut().zip(ca).zip(cb) {
            *s += x * y;
        }
    }
    let tail: f32 = a[done..].iter().zip(&b[done..]).map(|(x, y)| x * y).sum();
    acc.iter().sum::<f32>() + tail
}

/// `o = σ (o + e) + b` over a row.
#[inline(always)]
fn finish_row_body(out: &mut [f32], e: &[f32], scale: f32, b: &[f32]) {
    for ((o, &ev), &bv) in out.iter_mut().zip(e).zip(b) {
        *o = scale * (*o + ev) + bv;
    }
}

simd_dispatch!(axpy_body, axpy_avx512, axpy_avx2, (out: &mut [f32], a: f32, w: &[f32]));
simd_dispatch!(finish_row_body, finish_row_avx512, finish_row_avx2, (out: &mut [f32], e: &[f32], scale: f32, b: &[f32]));

fn finish_row(isa: Isa, out: &mut [f32], e: &[f32], scale: f32, b: &[f32]) {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { finish_row_avx512(out, e, scale, b) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { finish_row_avx2(out, e, scale, b) },
        Isa::Base => finish_row_body(out, e, scale, b),
    }
}
simd_dispatch!(dot_body, dot_avx512, dot_avx2, (a: &[f32], b: &[f32]) -> f32);

fn axpy(isa: Isa, out: &mut [f32], a: f32, w: &[f32]) {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { axpy_avx512(out, a, w) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { axpy_avx2(out, a, w) },
        Isa::Base => axpy_body(out, a, w),
    }
}

fn dot(isa: Isa, a: &[f32], b: &[f32]) -> f32 {
    match isa {
        // SAFETY: the CPU has the feature (checked by `isa()`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { dot_avx512(a, b) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { dot_avx2(a, b) },
        Isa::Base => dot_body(a, b),
    }
}

/// The factored forward pass: `gx: [rows, 3h]` and the tape.
pub(crate) fn forward(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    (scale, start, cols): Structure,
) -> (Vec<f32>, Factored) {
    let (n, fd, h, b) = (d.batch * d.steps, d.features, d.hidden, d.batch);
    let g = 3 * h;
    let isa = isa();
    let bc: Vec<f32> = prm
        .c
        .chunks_exact(h)
        .flat_map(|c| c.iter().zip(prm.b_p).map(|(c, b)| c + b))
        .collect();
    // Q = P W_i, e = bc W_i.
    let mut q = vec![0.0f32; fd * g];
    matmul(fd, g, h, &mut q, false, rm(prm.p, h), rm(prm.w_i, g));
    let mut e = vec![0.0f32; b * g];
    matmul(b, g, h, &mut e, false, rm(&bc, h), rm(prm.w_i, g));
    // Per sample (its `t` rows stay in cache): f_r Q, − Σ_dropped u_rj W_i[j, :], then
    // gx = σ (· + e_s) + b_i.
    let t = d.steps;
    let mut gx = vec![0.0f32; n * g];
    let mut ud = Vec::with_capacity(cols.len());
    for (s, block) in gx.chunks_exact_mut(t * g).enumerate() {
        let fb = &f[s * t * fd..(s + 1) * t * fd];
        if !crate::kernels::simd::small_gemm(isa, t, g, fd, fb, &q, block) {
            matmul(t, g, fd, block, false, rm(fb, fd), rm(&q, g));
        }
        let es = &e[s * g..(s + 1) * g];
        for (k, out) in block.chunks_exact_mut(g).enumerate() {
            let row = s * t + k;
            let fr = &fb[k * fd..(k + 1) * fd];
            for &j in &cols[start[row] as usize..start[row + 1] as usize] {
                let j = j as usize;
                let u = bc[s * h + j]
                    + fr.iter()
                        .enumerate()
                        .map(|(i, &fv)| fv * prm.p[i * h + j])
                        .sum::<f32>();
                ud.push(u);
                axpy(isa, out, -u, &prm.w_i[j * g..(j + 1) * g]);
            }
            finish_row(isa, out, es, scale, prm.b_i);
        }
    }
    (
        gx,
        Factored {
            scale,
            start,
            cols,
            u: ud,
            bc,
        },
    )
}

/// The factored backward pass from `dgx: [rows, 3h]`.
pub(crate) fn backward(
    d: InputDims,
    f: &[f32],
    prm: &InputParams,
    tape: &Factored,
    dgx: &[f32],
) -> InputGrads {
    let (n, fd, h, b) = (d.batch * d.steps, d.features, d.hidden, d.batch);
    let g = 3 * h;
    let isa = isa();
    // Everything but ∂b_i is linear in σ dgx: computed from dgx and scaled at the end.
    let mut db_i = vec![0.0f32; g];
    let mut de = vec![0.0f32; b * g];
    for (row, r) in dgx.chunks_exact(g).enumerate() {
        let s = row / d.steps;
        db_i.iter_mut().zip(r).for_each(|(a, v)| *a += v);
        de[s * g..(s + 1) * g]
            .iter_mut()
            .zip(r)
            .for_each(|(a, v)| *a += v);
    }
    // ∂Q = fᵀ dgx.
    let mut dq = vec![0.0f32; fd * g];
    matmul(fd, g, n, &mut dq, false, tr(f, fd), rm(dgx, g));
    // ∂W_i = Pᵀ ∂Q + bcᵀ ∂e − Σ_dropped u_rj dgx_r (row j).
    let mut dw = vec![0.0f32; h * g];
    matmul(h, g, fd, &mut dw, false, tr(prm.p, h), rm(&dq, g));
    matmul(h, g, b, &mut dw, true, tr(&tape.bc, h), rm(&de, g));
    // ∂P = ∂Q W_iᵀ + Σ_dropped f_rᵀ ∂u_rj, ∂bc = ∂e W_iᵀ + Σ_dropped ∂u_rj, with
    // ∂u_rj = −dgx_r · W_i[j, :].
    let mut dp = vec![0.0f32; fd * h];
    matmul(fd, h, g, &mut dp, false, rm(&dq, g), tr(prm.w_i, g));
    let mut dbc = vec![0.0f32; b * h];
    matmul(b, h, g, &mut dbc, false, rm(&de, g), tr(prm.w_i, g));
    let mut k = 0;
    for (row, r) in dgx.chunks_exact(g).enumerate() {
        let s = row / d.steps;
        let fr = &f[row * fd..(row + 1) * fd];
        for &j in &tape.cols[tape.start[row] as usize..tape.start[row + 1] as usize] {
            let j = j as usize;
            let wj = &prm.w_i[j * g..(j + 1) * g];
            axpy(isa, &mut dw[j * g..(j + 1) * g], -tape.u[k], r);
            let du = -dot(isa, r, wj);
            for (i, &fv) in fr.iter().enumerate() {
                dp[i * h + j] += fv * du;
            }
            dbc[s * h + j] += du;
            k += 1;
        }
    }
    let sc = tape.scale;
    for v in dw.iter_mut().chain(dp.iter_mut()).chain(dbc.iter_mut()) {
        *v *= sc;
    }
    let mut db_p = vec![0.0f32; h];
    for r in dbc.chunks_exact(h) {
        db_p.iter_mut().zip(r).for_each(|(a, v)| *a += v);
    }
    InputGrads {
        p: dp,
        b_p: db_p,
        c: dbc,
        w_i: dw,
        b_i: db_i,
    }
}
