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
