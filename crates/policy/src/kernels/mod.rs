//! Hand-written CPU kernels for the `flex` backend, each behind the op it implements.
//!
//! - [`phaselora_op`] (the PhaseLoRA update `(c ⊙ x A)[B0; B_P; B_E; B_PE]` as one Burn
//!   backend-extension op with a hand-written backward) over [`phaselora_kernel`];
//! - [`router_op`] (the router's history projection, conditioning, dropout, GRU input projection
//!   and recurrence as one op) over [`gru_kernel`];
//! - host helpers: `host_gemm` (matrix products through the `gemm` crate), `simd` (AVX-512 /
//!   AVX2 / baseline dispatch), `flex_io` (host copies of flex tensors).
//!
//! On other devices (`cuda`, `wgpu`) the ops return `None` and the callers run the composed Burn
//! ops, which are the reference the kernels are tested against. Nothing here depends on the
//! model, adapters or router types.

pub(crate) mod flex_io;
pub mod gru_kernel;
pub(crate) mod host_gemm;
pub mod phaselora_kernel;
pub mod phaselora_op;
pub mod router_op;
pub(crate) mod simd;
