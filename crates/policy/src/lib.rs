//! PhaseLoRA policy library: a small π0.5-like flow-matching VLA in Burn, with PhaseLoRA, its
//! router and weak targets, every baseline and ablation of the paper, the episode dataset format,
//! training, checkpoints and update-direction utilities.
//!
//! This crate must not depend on the simulator (or on any environment crate): producers write
//! episodes through [`dataset::EpisodeWriter`], and closed-loop users call
//! [`policy::Policy::infer`]. The device (and with it the backend) is chosen at run time; the
//! pure-Rust `flex` CPU backend is always available, `cuda` / `wgpu` behind crate features.

#![warn(missing_docs)]

pub mod adapters;
pub mod checkpoint;
pub mod dataset;
pub mod device;
pub mod error;
pub(crate) mod flex_io;
pub mod flow;
pub mod fsutil;
pub mod gru_kernel;
pub(crate) mod host_gemm;
pub mod host_router;
pub mod loss;
pub mod merge;
pub mod model;
pub mod model_io;
pub mod optim;
pub mod params;
pub mod phaselora_kernel;
pub mod phaselora_op;
pub mod policy;
pub mod rng;
pub mod router;
pub mod router_op;
pub(crate) mod simd;
pub mod threads;
pub mod tokenizer;
pub mod train;
pub mod update_direction;
pub mod weak_targets;

pub use adapters::AdapterKind;
pub use error::{PolicyError, Result};
pub use model::PolicyConfig;
