//! Closed-loop inference: adapter merging into the frozen weights, the batch-1 host router, and
//! [`policy::Policy`] (`load` / `reset` / `infer`), and batched inference over several episodes
//! ([`batch`]).

pub mod batch;
pub mod host_router;
pub mod merge;
pub mod policy;
