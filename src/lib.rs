//! Glue for the workbench's binaries: recording scripted demonstrations from the simulator and
//! converting simulator observations into policy observations. This is the one place where the
//! simulator, the renderer and the policy meet; none of them depends on another through here.

pub mod collect_suite;
pub mod demo;
pub mod diagnostics;
pub mod eval;
pub mod libero_scenes;
pub mod replay;
