//! What a recording is fed: the sink, the options, and plain per-step / per-query data (the
//! binaries convert simulator and policy types into these).

use std::path::PathBuf;

/// Where the recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An `.rrd` file.
    File(PathBuf),
    /// A viewer spawned from the `rerun` binary on PATH.
    Spawn,
    /// A running viewer's gRPC URL (`rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// What d_t is for this policy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum DirectionInfo {
    /// A descriptor-conditioned adapter: the adapted layers' names, in order.
    Layers {
        /// Adapter kind (`phaselora`, `scalar_gate`...).
        adapter: String,
        /// Layer names.
        layers: Vec<String>,
    },
    /// A static adapter (or none): ΔW does not depend on the query, so d_t = 0.
    Static {
        /// Adapter kind, or `none`.
        adapter: String,
    },
    /// No learned policy (the scripted expert): nothing policy-related is logged.
    NoPolicy,
}

/// Options of a recording.
#[derive(Debug, Clone)]
pub struct RecordingOptions {
    /// Rerun application id.
    pub application_id: String,
    /// Recording name shown in the viewer.
    pub recording_name: String,
    /// Camera names (for the blueprint).
    pub cameras: Vec<String>,
    /// What d_t is.
    pub direction: DirectionInfo,
}

/// A rigid pose: translation and unit quaternion `[x, y, z, w]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation (m).
    pub translation: [f32; 3],
    /// Rotation quaternion `[x, y, z, w]`.
    pub rotation: [f32; 4],
}

/// One collider as a triangle mesh in its local frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshData {
    /// Its entity path below `world/`, naming what it belongs to (`robot/link3/0`,
    /// `objects/bowl/0`, `fixtures/cabinet/2`, `table/0`); unique within a scene.
    pub name: String,
    /// Vertices.
    pub vertices: Vec<[f32; 3]>,
    /// Counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Linear RGB colour in [0, 1].
    pub color: [f32; 3],
}

/// What one control step logs.
#[derive(Debug, Clone, Default)]
pub struct StepData<'a> {
    /// Camera images `(name, width, height, RGB8 bytes)`.
    pub images: Vec<(&'a str, u32, u32, &'a [u8])>,
    /// World pose of every shape given to [`Recorder::log_scene`], same order.
    pub poses: &'a [Pose],
    /// The executed action.
    pub action: [f32; 7],
    /// End-effector pose after the step.
    pub ee: Option<Pose>,
    /// The simulator's internal gripper command.
    pub gripper_internal: f32,
    /// Finger opening (m).
    pub gripper_opening: f32,
    /// Event labels of the step (`grasp:bowl`, `gripper_close`...).
    pub events: &'a [String],
    /// Held object after the step.
    pub held: Option<&'a str>,
    /// The scripted expert's phase, if any.
    pub phase: Option<&'a str>,
}

/// What one policy query logs.
#[derive(Debug, Clone, Copy, Default)]
pub struct QueryData<'a> {
    /// P̂.
    pub p_hat: Option<f32>,
    /// Ê.
    pub e_hat: Option<f32>,
    /// d_t per adapted layer against the previous query of the episode (`None` at its first).
    pub d_t: Option<&'a [f32]>,
}
