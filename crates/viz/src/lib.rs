//! Rerun recordings of rollouts: both camera images, the 3D scene (every collider as a mesh with
//! its pose), the 7-D action, end-effector pose, gripper command and opening, the router
//! descriptors P̂ and Ê, PhaseLoRA's per-layer update-direction distance d_t (one series per
//! adapted layer, their median, and the layers x queries heatmap), and manipulation events as
//! state lanes and text log entries, laid out by an embedded blueprint like the paper's Fig. 3.
//! [`read_rrd`] reads a recording back (decoder + ChunkStore) for tests and tools.
//!
//! Depends only on `rerun` (SDK feature, no viewer) and plain data: it must not depend on the
//! simulator, the renderer or the policy (the binaries convert their types into [`StepData`],
//! [`QueryData`] and [`MeshData`]).

mod blueprint;
mod data;
mod error;
pub mod paths;
mod readback;
mod recorder;

pub use blueprint::fig3_blueprint;
pub use data::{DirectionInfo, MeshData, Pose, QueryData, RecordingOptions, Sink, StepData};
pub use error::VizError;
pub use readback::{EntityRows, RrdSummary, read_rrd};
pub use recorder::Recorder;
/// Re-export of the SDK, for tools that log extra entities.
pub use rerun;
