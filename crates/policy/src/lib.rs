//! PhaseLoRA policy library: a small π0.5-like flow-matching VLA in Burn, with PhaseLoRA, its
//! router and weak targets, every baseline and ablation of the paper, the episode dataset format,
//! training, checkpoints and update-direction utilities.
//!
//! This crate must not depend on the simulator (or on any environment crate): producers write
//! episodes through [`dataset::EpisodeWriter`], and closed-loop users call
//! [`inference::policy::Policy::infer`]. The device (and with it the backend) is chosen at run
//! time; the pure-Rust `flex` CPU backend is always available, `cuda` / `wgpu` behind crate
//! features.
//!
//! Reading order (each folder depends only on the ones listed before it, plus `util` and
//! `error`):
//!
//! - [`adapters`]: the method. `AdaptedLinear`, LoRA, **PhaseLoRA**, the scalar gate and the
//!   baselines (DoRA, LoRA-MoE, LoRA-SP), rank matching;
//! - [`router`]: the descriptor router (P̂, Ê), its action history and the weak targets;
//! - [`model`]: the mini-VLA (config and presets, layers, `VlaModel`, flow matching);
//! - [`dataset`]: episode format, reader/writer, statistics, tokenizer, batching;
//! - [`train`]: losses, the training loop, AdamW;
//! - [`inference`]: checkpoint loading, adapter merging and closed-loop `Policy`;
//! - [`analysis`]: update directions `d_t` (eq. 13) and Table-1 parameter counts;
//! - [`checkpoint`]: safetensors checkpoints;
//! - [`kernels`]: hand-written CPU kernels (fused PhaseLoRA and router ops with their backward
//!   passes, GRU kernel, host gemm, SIMD dispatch, host AdamW passes). Each sits behind an op
//!   whose composed reference runs on the other devices, and is tested against it;
//! - [`util`]: device selection, seeded RNG, atomic files, thread pinning, path-addressed
//!   parameter access.

#![warn(missing_docs)]

pub mod adapters;
pub mod analysis;
pub mod checkpoint;
pub mod dataset;
pub mod error;
pub mod inference;
pub mod kernels;
pub mod model;
pub mod router;
pub mod train;
pub mod util;

pub use adapters::AdapterKind;
pub use error::{PolicyError, Result};
pub use model::PolicyConfig;
