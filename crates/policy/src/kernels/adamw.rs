//! AdamW's host passes over one parameter ([`crate::train::optim::AdamW`] runs them per
//! parameter, in parallel): the L2 gradient plus the squared norm, then the update. Each body is
//! compiled for AVX-512, AVX2 and the baseline ([`super::simd`]); no FMA contraction happens in
//! any version, so all give identical results, and the partial sums run in fixed-size independent
//! `f64` lanes so the result does not depend on the instruction set or the thread count.

use super::simd::{Isa, simd_dispatch};

/// Independent partial sums per block: a fixed summation order (so results do not depend on the
/// thread count) that still vectorises.
const LANES: usize = 16;

/// `(Σ c θ², Σ (g + c θ)²)` of one parameter, adding the L2 gradient `c θ` (`c = 2λ`, or 0) to
/// `g` in place.
#[inline(always)]
fn l2_and_norm_body(g: &mut [f32], v: &[f32], c: f32) -> (f64, f64) {
    let (mut l2, mut sq) = ([0.0f64; LANES], [0.0f64; LANES]);
    let done = g.len() / LANES * LANES;
    let (gh, gt) = g.split_at_mut(done);
    let (vh, vt) = v.split_at(done);
    for (g, v) in gh.chunks_exact_mut(LANES).zip(vh.chunks_exact(LANES)) {
        for (((g, &v), l), s) in g.iter_mut().zip(v).zip(&mut l2).zip(&mut sq) {
            let wv = c * v;
            *l += (wv * v) as f64;
            *g += wv;
            *s += (*g as f64) * (*g as f64);
        }
    }
    for (((g, &v), l), s) in gt.iter_mut().zip(vt).zip(&mut l2).zip(&mut sq) {
        let wv = c * v;
        *l += (wv * v) as f64;
        *g += wv;
        *s += (*g as f64) * (*g as f64);
    }
    (l2.iter().sum(), sq.iter().sum())
}

simd_dispatch!(l2_and_norm_body, l2_and_norm_avx512, l2_and_norm_avx2, (g: &mut [f32], v: &[f32], c: f32) -> (f64, f64));

/// `Σ g²` of one parameter in the lanes and order of [`l2_and_norm_body`], so that for a
/// parameter without an L2 term (`c = 0`, where that pass leaves `g` as it is) both give the
/// same bits, without needing `g` mutable.
#[inline(always)]
fn sq_norm_body(g: &[f32]) -> f64 {
    let mut sq = [0.0f64; LANES];
    let done = g.len() / LANES * LANES;
    let (gh, gt) = g.split_at(done);
    for g in gh.chunks_exact(LANES) {
        for (&g, s) in g.iter().zip(&mut sq) {
            *s += (g as f64) * (g as f64);
        }
    }
    for (&g, s) in gt.iter().zip(&mut sq) {
        *s += (g as f64) * (g as f64);
    }
    sq.iter().sum()
}

simd_dispatch!(sq_norm_body, sq_norm_avx512, sq_norm_avx2, (g: &[f32]) -> f64);

/// Per-step constants of the AdamW update.
pub(crate) struct UpdateConsts {
    pub(crate) clip: f32,
    pub(crate) b1: f32,
    pub(crate) b2: f32,
    /// `1 / (1 − β1^t)`.
    pub(crate) inv_c1: f32,
    /// `1 / (1 − β2^t)`.
    pub(crate) inv_c2: f32,
    pub(crate) eps: f32,
    pub(crate) lr: f32,
    /// `1 − lr · wd`.
    pub(crate) decay: f32,
}

/// `m ← β1 m + (1 − β1) g`, `v ← β2 v + (1 − β2) g²`,
/// `x ← x (1 − lr wd) − lr m̂ / (√v̂ + ε)` over one parameter (`g` scaled by `clip` first).
#[inline(always)]
fn adamw_body(x: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: &UpdateConsts) {
    for (((x, &g), m), v) in x.iter_mut().zip(g).zip(m).zip(v) {
        let g = g * k.clip;
        *m = *m * k.b1 + g * (1.0 - k.b1);
        *v = *v * k.b2 + (g * g) * (1.0 - k.b2);
        let upd = (*m * k.inv_c1) / ((*v * k.inv_c2).sqrt() + k.eps) * k.lr;
        *x = *x * k.decay - upd;
    }
}

simd_dispatch!(adamw_body, adamw_avx512, adamw_avx2, (x: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: &UpdateConsts));

/// Pass 1 over one parameter with the given instruction set: adds `c θ` to `g` in place and
/// returns `(Σ c θ², Σ (g + c θ)²)`.
pub(crate) fn l2_and_norm(isa: Isa, g: &mut [f32], v: &[f32], c: f32) -> (f64, f64) {
    match isa {
        // SAFETY: `isa` comes from `simd::isa()`, so the CPU has the feature.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { l2_and_norm_avx512(g, v, c) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { l2_and_norm_avx2(g, v, c) },
        Isa::Base => l2_and_norm_body(g, v, c),
    }
}

/// Pass 1 over a parameter without an L2 term: `Σ g²`, bitwise the second value of
/// [`l2_and_norm`] with `c = 0`.
pub(crate) fn sq_norm(isa: Isa, g: &[f32]) -> f64 {
    match isa {
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { sq_norm_avx512(g) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { sq_norm_avx2(g) },
        Isa::Base => sq_norm_body(g),
    }
}

/// Pass 2 over one parameter with the given instruction set: the AdamW update in place.
pub(crate) fn adamw_update(
    isa: Isa,
    x: &mut [f32],
    g: &[f32],
    m: &mut [f32],
    v: &mut [f32],
    k: &UpdateConsts,
) {
    match isa {
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe { adamw_avx512(x, g, m, v, k) },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { adamw_avx2(x, g, m, v, k) },
        Isa::Base => adamw_body(x, g, m, v, k),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::simd::isa;

    /// The read-only norm gives the bits of the L2 pass with `c = 0`, on every instruction set
    /// this CPU has, for lengths around the lane width.
    #[test]
    fn sq_norm_matches_the_l2_pass_without_a_penalty() {
        let mut isas = vec![Isa::Base];
        if !matches!(isa(), Isa::Base) {
            isas.push(isa());
        }
        for n in [0, 1, 15, 16, 17, 100, 1000] {
            let g: Vec<f32> = (0..n)
                .map(|i| {
                    ((i * 37 % 101) as f32 - 50.0) * 1e-3 * if i % 3 == 0 { -1.0 } else { 1.0 }
                })
                .collect();
            let v: Vec<f32> = (0..n).map(|i| (i as f32).sin()).collect();
            for &k in &isas {
                let mut g2 = g.clone();
                let (l2, sq) = l2_and_norm(k, &mut g2, &v, 0.0);
                assert_eq!(l2, 0.0);
                assert_eq!(sq_norm(k, &g).to_bits(), sq.to_bits(), "n = {n}");
            }
        }
    }
}
