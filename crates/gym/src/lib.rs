//! Gymnasium-style environment interface: the [`Env`] trait, [`Space`]s, composable
//! [`wrappers`] and a deterministic parallel [`VecEnv`].
//!
//! This crate is the contract between environments and learners. It must not depend on any
//! physics engine, renderer or learning library: simulators implement [`Env`], policies and
//! training code consume it.
//!
//! Semantics follow Gymnasium 1.x exactly where Gymnasium defines them:
//! - `reset(seed, options) -> (obs, info)`; a `Some(seed)` re-seeds the environment's random
//!   number generator, `None` keeps using the generator from the previous reset (so a sequence of
//!   `reset(Some(s)), reset(None), reset(None)` is reproducible).
//! - `step(action) -> Step { obs, reward, terminated, truncated, info }`; `terminated` means the
//!   task itself reached a terminal state (success or failure, as the MDP defines it);
//!   `truncated` means an outside limit (a time limit, leaving the valid state space) ended the
//!   episode. Both may be true at once. After either, the caller must `reset` before stepping
//!   again (a [`VecEnv`] does this itself, see [`AutoresetMode`]).
#![warn(missing_docs)]

mod env;
mod info;
mod space;
mod vec_env;
pub mod wrappers;

pub use env::{Env, Step};
pub use info::{Info, InfoValue};
pub use space::{BoxSpace, Space, SpaceError};
pub use vec_env::{AutoresetMode, VecEnv, VecEnvError, VecMaskedResult, VecStep};
