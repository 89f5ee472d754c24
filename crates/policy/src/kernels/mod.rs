//! Hand-written CPU kernels for the `flex` backend, each behind the op it implements.
//!
//! - [`phaselora_op`] (the PhaseLoRA update `(c ⊙ x A)[B0; B_P; B_E; B_PE]` as one Burn
//!   backend-extension op with a hand-written backward) over [`phaselora_kernel`];
//! - [`router_op`] (the router's history projection, conditioning, dropout, GRU input projection
//!   and recurrence as one op) over [`gru_kernel`], and [`router_overlap`] (that op run on a
//!   helper thread beside the prefix transformer, forward and backward);
//! - `adamw`: the per-parameter host passes (L2 gradient + norm, update) behind
//!   [`crate::train::optim::AdamW`];
//! - [`geglu_op`] (the MLPs' `gelu_tanh(g) · u` as one op with a hand-written backward);
//! - host helpers: `host_gemm` (matrix products through the `gemm` crate), `simd` (AVX-512 /
//!   AVX2 / baseline dispatch), `flex_io` (host copies of flex tensors).
//!
//! On other devices (`cuda`, `wgpu`) the ops return `None` and the callers run the composed Burn
//! ops, which are the reference the kernels are tested against. Nothing here depends on the
//! model, adapters or router types. [`with_composed_ops`] runs the composed path on the CPU too,
//! so that the path the GPUs take is tested against the fused one (whole model, forward and
//! backward).

pub(crate) mod adamw;
pub(crate) mod avx2_gemm;
pub(crate) mod flex_io;
pub mod geglu_op;
pub mod gru_kernel;
pub(crate) mod host_gemm;
pub mod phaselora_kernel;
pub mod phaselora_op;
pub mod router_op;
pub mod router_overlap;
pub(crate) mod simd;

use burn::tensor::Device;
use std::cell::Cell;

thread_local! {
    static COMPOSED_ONLY: Cell<bool> = const { Cell::new(false) };
    static FUSED_CALLS: Cell<u64> = const { Cell::new(0) };
    static SERIAL: Cell<bool> = const { Cell::new(false) };
}

/// Marks this thread as running the host kernels serially (no rayon parallelism in
/// `host_gemm` and the GRU's batch chunks): for a helper thread that runs a kernel beside the
/// main thread's work instead of sharing the rayon pool with it. Results do not change (the
/// chunk split and summation order are fixed; `gemm` splits only the output).
pub(crate) fn set_serial_kernels(on: bool) {
    SERIAL.with(|c| c.set(on));
}

/// Whether [`set_serial_kernels`] is on for this thread.
pub(crate) fn serial_kernels() -> bool {
    SERIAL.with(|c| c.get())
}

/// How many fused ops this thread has recorded so far (lets tests check which path ran).
pub fn fused_op_calls() -> u64 {
    FUSED_CALLS.with(|c| c.get())
}

/// Runs `f` with the fused ops switched off on this thread: every op then records the composed
/// Burn ops, as on `cuda` / `wgpu`. Used by the tests that compare both paths on the CPU; the
/// previous setting is restored afterwards, also when `f` panics.
pub fn with_composed_ops<R>(f: impl FnOnce() -> R) -> R {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            COMPOSED_ONLY.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(COMPOSED_ONLY.with(|c| c.replace(true)));
    f()
}

/// [`fused_enabled`] without counting a call.
pub(crate) fn fused_available(device: &Device) -> bool {
    crate::util::device::is_flex(device) && !COMPOSED_ONLY.with(|c| c.get())
}

/// Whether the fused ops run for tensors on `device`: the flex backend, unless
/// [`with_composed_ops`] is active on this thread.
/// Counts a fused call when it returns `true`.
pub(crate) fn fused_enabled(device: &Device) -> bool {
    let on = fused_available(device);
    if on {
        FUSED_CALLS.with(|c| c.set(c.get() + 1));
    }
    on
}
