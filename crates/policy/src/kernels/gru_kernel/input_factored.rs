//! The backward pass of the router's GRU input side for a dropout mask of two values `{0, σ}`
//! (inverted dropout) or none, factored through the history projection.
//!
//! The forward pass ([`super::input::forward`]) is `gx_r = (m_r ⊙ u_r) W_i + b_i` with
//! `u_r = f_r P + bc_s` (`bc_s = b_p + c_s`). With `m = σ (1 − d)` (`d` marks the dropped
//! entries, ~10 % in training) this is `σ (f_r Q + e_s − Σ_{j dropped} u_rj W_i[j, :]) + b_i`
//! with `Q = P W_i` (`[F, 3h]`) and `e = bc W_i` (`[b, 3h]`), so the gradients need no
//! `[rows, 3h] × [3h, h]` or `[h, rows] × [rows, 3h]` product (`rows = b · t`, 960 at the
//! `small` training shapes): `∂Q = fᵀ dy`, `∂e_s = Σ_{r ∈ s} dy_r`, one `W_i` row update and one
//! dot product per dropped entry, and small products with `P`, `bc` and `W_i` (`dy = σ dgx`).
//! About a fifth of the dense backward's multiply-adds. Same maths as the dense backward, not
//! the same rounding (differences ~1e-6 relative, tested against it).

use super::input::{InputDims, InputGrads, InputParams, rm, tr};
use crate::kernels::host_gemm::matmul;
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

/// The factored tape for `mask` (`[rows, h]`, `None`: no dropout) if it takes only the values 0
/// and one σ and drops at most half of the entries, read in one pass with the pre-mask inputs
/// `u: [rows, h]`; `None` otherwise (the dense backward then runs).
pub(crate) fn capture(
    mask: Option<&[f32]>,
    u: &[f32],
    prm: &InputParams,
    rows: usize,
    h: usize,
) -> Option<Factored> {
    let bc = || -> Vec<f32> {
        prm.c
            .chunks_exact(h)
            .flat_map(|c| c.iter().zip(prm.b_p).map(|(c, b)| c + b))
            .collect()
    };
    let Some(m) = mask else {
        return Some(Factored {
            scale: 1.0,
            start: vec![0; rows + 1],
            cols: Vec::new(),
            u: Vec::new(),
            bc: bc(),
        });
    };
    let scale = m.iter().copied().find(|&v| v != 0.0).unwrap_or(1.0);
    let mut start = Vec::with_capacity(rows + 1);
    let (mut cols, mut ud) = (Vec::new(), Vec::new());
    start.push(0u32);
    for (mr, ur) in m.chunks_exact(h).zip(u.chunks_exact(h)) {
        // Eight entries at a time: a bit mask of the dropped ones (no branch per entry).
        for (q, (mc, uc)) in mr.chunks(8).zip(ur.chunks(8)).enumerate() {
            let (mut zeros, mut bad) = (0u32, false);
            for (k, &v) in mc.iter().enumerate() {
                zeros |= ((v == 0.0) as u32) << k;
                bad |= v != 0.0 && v != scale;
            }
            if bad {
                return None;
            }
            while zeros != 0 {
                let k = zeros.trailing_zeros() as usize;
                cols.push((q * 8 + k) as u32);
                ud.push(uc[k]);
                zeros &= zeros - 1;
            }
        }
        start.push(cols.len() as u32);
    }
    (cols.len() * 2 <= rows * h).then(|| Factored {
        scale,
        start,
        cols,
        u: ud,
        bc: bc(),
    })
}

impl Factored {
    /// `(σ, dropped entries)` (for tests).
    #[cfg(test)]
    pub(crate) fn summary(&self) -> (f32, usize) {
        (self.scale, self.cols.len())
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

simd_dispatch!(axpy_body, axpy_avx512, axpy_avx2, (out: &mut [f32], a: f32, w: &[f32]));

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
