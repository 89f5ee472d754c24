//! Glue for the workbench's binaries: recording scripted demonstrations from the simulator,
//! converting simulator observations into policy observations, feeding rollouts to the Rerun
//! recorder, per-step rollout records and their update-direction analysis (`analyze`). This is
//! the one place where the simulator, the renderer, the policy and the recorder meet; none of
//! them depends on another through here.

pub mod analysis;
pub mod collect_suite;
pub mod demo;
pub mod diagnostics;
pub mod eval;
pub mod interrupt;
pub mod libero_scenes;
pub mod recording;
pub mod records;
pub mod replay;
