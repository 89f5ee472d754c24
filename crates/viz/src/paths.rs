//! Entity paths and timeline names of a rollout recording. Stable: viewer layouts and the
//! read-back tests are built on them.

/// Control-step timeline.
pub const STEP: &str = "step";
/// Policy-query timeline.
pub const QUERY: &str = "query";
/// 7-D action, one series per entry.
pub const ACTION: &str = "action";
/// End-effector (grasp site) frame in the 3D scene.
pub const EE: &str = "world/ee";
/// End-effector position, three series.
pub const EE_POSITION: &str = "ee/position";
/// Commanded gripper action.
pub const GRIPPER_COMMAND: &str = "gripper/command";
/// The simulator's rate-limited internal gripper command.
pub const GRIPPER_INTERNAL: &str = "gripper/internal";
/// Finger opening (m).
pub const GRIPPER_OPENING: &str = "gripper/opening";
/// Router descriptor P̂.
pub const P_HAT: &str = "descriptors/p_hat";
/// Router descriptor Ê.
pub const E_HAT: &str = "descriptors/e_hat";
/// Across-layer median of d_t.
pub const DT_MEDIAN: &str = "dt/median";
/// Layers x queries d_t of the current episode.
pub const DT_HEATMAP: &str = "heatmap/d_t";
/// Text log of events and episode starts.
pub const EVENT_LOG: &str = "events/log";
/// Text document explaining what d_t means for this policy.
pub const NOTE: &str = "policy/note";

/// Camera image.
pub fn camera(name: &str) -> String {
    format!("camera/{name}")
}
/// d_t of one adapted layer (`layer_02.q` -> `dt/layers/layer_02_q`).
pub fn dt_layer(layer: &str) -> String {
    let clean: String = layer
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("dt/layers/{clean}")
}
/// Event markers of one kind in the d_t plot.
pub fn dt_event(kind: &str) -> String {
    format!("dt/events/{kind}")
}
/// A state lane (`gripper`, `held`, `phase`).
pub fn lane(name: &str) -> String {
    format!("events/lanes/{name}")
}
/// One collider mesh of the 3D scene, by [`crate::MeshData::name`] (`robot/link3/0` ->
/// `world/robot/link3/0`).
pub fn shape(name: &str) -> String {
    format!("world/{name}")
}
