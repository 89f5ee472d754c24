//! LIBERO's exported fixed initial states (`shared/reference/libero_init_states/*.json`, one
//! file per task; fields in its README) and their conversion into ours.
//!
//! Our frames are LIBERO's: the world frame of its MuJoCo model, object frames = the objects'
//! root bodies (the `object` body of each asset), fixture frames = their root bodies, joint
//! coordinates = MuJoCo's qpos of the same hinge/slide joints. The conversion into our frames
//! is therefore the identity, and the vendored files (`assets/libero/init_states/`) are read
//! as exported, by the importer and by the simulator.

use crate::error::ImportError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A pose as exported (`pos`, `quat_wxyz`).
#[derive(Debug, Clone, Deserialize)]
pub struct ExportedPose {
    /// Position (m).
    pub pos: [f64; 3],
    /// Orientation (w, x, y, z).
    pub quat_wxyz: [f64; 4],
}

/// One exported state.
#[derive(Debug, Clone, Deserialize)]
pub struct ExportedState {
    /// The Panda's 7 joints (rad).
    pub robot_joints: Vec<f64>,
    /// The two finger joints (m).
    pub gripper_joints: Vec<f64>,
    /// Object root-body poses.
    pub objects: BTreeMap<String, ExportedPose>,
    /// Fixture root-body poses.
    pub fixtures: BTreeMap<String, ExportedPose>,
    /// Articulated joints, `<instance>_<joint>`.
    pub fixture_joints: BTreeMap<String, f64>,
    /// LIBERO's goal check at this state.
    pub success: bool,
}

/// One exported task file.
#[derive(Debug, Clone, Deserialize)]
pub struct ExportedTask {
    /// Suite.
    pub suite: String,
    /// Task id in the suite.
    pub task_id: usize,
    /// File stem of the BDDL file.
    pub name: String,
    /// The instruction openpi sends.
    pub language: String,
    /// BDDL path relative to `bddl_files/`.
    pub bddl_file: String,
    /// `robot0_base` pose.
    pub robot_base_pose: ExportedPose,
    /// The 50 states.
    pub init_states: Vec<ExportedState>,
}

/// Reads an exported task file.
pub fn load_exported(path: &Path) -> Result<ExportedTask, ImportError> {
    let text = crate::error::read(path)?;
    serde_json::from_str(&text).map_err(|e| ImportError::Syntax {
        path: path.to_owned(),
        line: e.line(),
        element: "init-state JSON".into(),
        reason: e.to_string(),
    })
}
