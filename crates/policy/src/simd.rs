//! Run-time instruction-set dispatch for the host kernels: a function body compiled for AVX-512,
//! AVX2 and the baseline, picked once per call from what the CPU has.

/// Runs `$body(args)` compiled for the best instruction set this CPU has (AVX-512, AVX2 or the
/// baseline). No FMA contraction happens in any version, so all give identical results.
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
        #[target_feature(enable = "avx2")]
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
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Isa::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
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
