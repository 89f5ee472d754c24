//! Closed-loop inference: adapter merging into the frozen weights, the batch-1 host router, and
//! [`policy::Policy`] (`load` / `reset` / `infer`).

pub mod host_router;
pub mod merge;
pub mod policy;
