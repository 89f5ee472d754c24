//! The scene file format (TOML), as plain serde data. See `scenes/README.md` for the prose docs.
//!
//! Units: metres, kilograms, radians; colours are linear RGB in `[0, 1]`. The world frame has
//! +z up, its origin at the centre of the table's footprint on the floor; region rectangles are
//! given relative to the table centre (as LIBERO's BDDL regions are).

use super::format_imported::*;
use serde::Deserialize;

/// A whole scene: robot, table, fixtures, objects, init regions, goal, cameras.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name (for logs).
    pub name: String,
    /// Suite label, e.g. "libero_spatial" or "piper_real".
    #[serde(default)]
    pub suite: String,
    /// The language instruction given to the policy.
    pub instruction: String,
    /// Episode limit in control steps (20 Hz); the env truncates at this step.
    pub max_episode_steps: u32,
    /// The robot.
    pub robot: RobotSpec,
    /// The table.
    pub table: TableSpec,
    /// Static or articulated fixtures.
    #[serde(default)]
    pub fixtures: Vec<FixtureSpec>,
    /// Free objects.
    #[serde(default)]
    pub objects: Vec<ObjectSpec>,
    /// Named placement regions (rectangles on the table).
    #[serde(default)]
    pub regions: Vec<RegionSpec>,
    /// Initial placement of every object.
    #[serde(default)]
    pub init: Vec<InitSpec>,
    /// Goal: the conjunction of these predicates.
    pub goal: Vec<PredicateSpec>,
    /// Cameras (rendered by the render crate when present).
    #[serde(default)]
    pub cameras: Vec<CameraSpec>,
    /// Sites of objects and fixtures used as regions (imported LIBERO scenes).
    #[serde(default)]
    pub sites: Vec<SiteSpec>,
    /// Source task name (imported scenes: the BDDL file stem).
    #[serde(default)]
    pub task: String,
    /// Fixed initial states (LIBERO's exported JSON), relative to the scene file's folder;
    /// selected with `reset(seed, {"init_state": k})`.
    #[serde(default)]
    pub init_states: Option<String>,
    /// Solver and sleep settings (absent: the defaults every hand-written scene uses).
    #[serde(default)]
    pub physics: super::PhysicsSpec,
}

/// Robot placement and initial configuration.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF path, relative to the scene file's folder.
    pub urdf: String,
    /// Base position in the world (m).
    pub base_position: [f32; 3],
    /// Base yaw about +z (rad).
    #[serde(default)]
    pub base_yaw: f32,
    /// Initial arm joint positions (rad), in the URDF's actuated-joint order (fingers excluded).
    pub initial_joints: Vec<f32>,
    /// Initial gripper command in [-1, 1] (-1 = open, as the action convention).
    #[serde(default = "default_gripper")]
    pub initial_gripper: f32,
    /// robosuite's OSC `uncouple_pos_ori` (its default: true). When absent, the robot
    /// profile's `osc.uncouple_pos_ori` applies: true for the Panda, false for the Piper (on
    /// the 6-dof Piper the uncoupled inertias leave a slow, lightly damped mode; measured:
    /// 2.7 mm overshoot 1 s after a 3 cm step, against 0.01 mm coupled).
    #[serde(default)]
    pub osc_uncouple_pos_ori: Option<bool>,
    /// The robot's simulation profile, read by [`crate::Scene::load`] from the
    /// `<urdf stem>.sim.toml` next to the URDF (defaults when there is none); not a scene key.
    #[serde(skip)]
    pub profile: super::RobotProfile,
}

impl RobotSpec {
    /// Whether the OSC uses robosuite's uncoupled position/orientation inertias: the scene's
    /// `osc_uncouple_pos_ori` if given, else the robot profile's.
    pub fn osc_uncoupled(&self) -> bool {
        self.osc_uncouple_pos_ori
            .unwrap_or(self.profile.osc.uncouple_pos_ori)
    }
}

fn default_gripper() -> f32 {
    -1.0
}

/// The table: a box whose top face is at `top_height`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Full size x, y, thickness (m).
    pub size: [f32; 3],
    /// Height of the top surface (m).
    pub top_height: f32,
    /// Coulomb friction coefficient.
    #[serde(default = "default_table_friction")]
    pub friction: f32,
    /// Colour.
    #[serde(default = "default_table_color")]
    pub color: [f32; 3],
}

fn default_table_friction() -> f32 {
    0.6
}
fn default_table_color() -> [f32; 3] {
    [0.55, 0.42, 0.30]
}

/// A primitive or compound collision/visual shape, in the owner's local frame. Cylinders, bowls
/// and plates have their axis along local +z, with local z = 0 at their bottom.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A box of full extents `size`, bottom face at z = 0.
    Box {
        /// Full extents (m).
        size: [f32; 3],
    },
    /// An upright cylinder.
    Cylinder {
        /// Radius (m).
        radius: f32,
        /// Height (m).
        height: f32,
    },
    /// A sphere resting on z = 0.
    Sphere {
        /// Radius (m).
        radius: f32,
    },
    /// The object's `geoms` (MuJoCo primitives in the object frame, which is then the
    /// object's LIBERO root-body frame rather than its bottom centre).
    Compound {},
    /// An open bowl: a disc bottom plus `segments` wall boxes on a circle (LIBERO's
    /// bowls are box compounds too).
    Bowl {
        /// Outer rim radius (m).
        radius: f32,
        /// Height (m).
        height: f32,
        /// Wall thickness (m).
        #[serde(default = "default_wall")]
        wall: f32,
        /// Wall boxes around the rim.
        #[serde(default = "default_segments")]
        segments: u32,
    },
}

fn default_wall() -> f32 {
    0.008
}
fn default_segments() -> u32 {
    12
}

/// A free rigid object.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Unique name used by init and goal entries.
    pub name: String,
    /// Words a user would say for it ("black bowl").
    #[serde(default)]
    pub label: String,
    /// Shape.
    pub shape: ShapeSpec,
    /// Mass (kg).
    pub mass: f32,
    /// Coulomb friction coefficient.
    #[serde(default = "default_object_friction")]
    pub friction: f32,
    /// Colour.
    pub color: [f32; 3],
    /// Geoms of a `compound` shape.
    #[serde(default)]
    pub geoms: Vec<GeomSpec>,
    /// World position where LIBERO spawns the object (imported scenes): seeded resets keep
    /// its height and orientation and sample x, y (and yaw) in the init region.
    #[serde(default)]
    pub spawn_position: Option<[f32; 3]>,
    /// Spawn orientation (w, x, y, z).
    #[serde(default)]
    pub spawn_quat: Option<[f32; 4]>,
    /// Angular velocity damping (1/s). Default 0.05. Rapier has no rolling resistance, so a
    /// ball rolls until it hits something; more damping stands in for it.
    #[serde(default = "default_angular_damping")]
    pub angular_damping: f32,
}

fn default_object_friction() -> f32 {
    0.95
}

fn default_angular_damping() -> f32 {
    0.05
}

/// Kind of a fixture.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum FixtureKind {
    /// A static body made of boxes.
    Static,
    /// A housing with one sliding drawer (prismatic joint along the fixture's local -x, i.e.
    /// out of its front face). `Open` iff the drawer slid out by more than `open_threshold`,
    /// `Close` iff by less than `close_threshold` (LIBERO: open < -0.14, close > 0.0 in its
    /// joint sign).
    Drawer {
        /// Drawer box full size (m).
        drawer_size: [f32; 3],
        /// Drawer centre in the fixture frame when closed (m).
        drawer_offset: [f32; 3],
        /// Travel (m).
        travel: f32,
        /// Opening beyond which `Open` holds (m).
        open_threshold: f32,
        /// Opening below which `Close` holds (m).
        close_threshold: f32,
        /// Drawer mass (kg).
        #[serde(default = "default_drawer_mass")]
        mass: f32,
        /// Joint damping (N s/m).
        #[serde(default = "default_drawer_damping")]
        damping: f32,
    },
    /// A knob turning about the fixture's local +z (LIBERO's stove): `TurnOn` iff angle >=
    /// `on_threshold`, `TurnOff` iff angle < `off_threshold`.
    Knob {
        /// Knob radius (m).
        radius: f32,
        /// Knob height (m).
        height: f32,
        /// Knob centre in the fixture frame (m).
        offset: [f32; 3],
        /// Joint range (rad).
        range: [f32; 2],
        /// Angle from which `TurnOn` holds (rad).
        on_threshold: f32,
        /// Angle below which `TurnOff` holds (rad).
        off_threshold: f32,
    },
    /// The fixture's `parts` (hinges and slides, LIBERO's MJCF joints), with LIBERO's
    /// predicate thresholds on their joint positions: `Open` / `TurnOn` hold if any joint of
    /// the site's part (or of the fixture) passes, `Close` / `TurnOff` if all do.
    Articulated {
        /// `Open` test.
        #[serde(default)]
        open: Option<ThresholdSpec>,
        /// `Close` test.
        #[serde(default)]
        close: Option<ThresholdSpec>,
        /// `TurnOn` test.
        #[serde(default)]
        turn_on: Option<ThresholdSpec>,
        /// `TurnOff` test.
        #[serde(default)]
        turn_off: Option<ThresholdSpec>,
    },
}

/// A fixture: static boxes, optionally with an articulation.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureSpec {
    /// Unique name.
    pub name: String,
    /// Position of the fixture frame (xy relative to the table centre; z = 0 on the table top).
    pub position: [f32; 3],
    /// Yaw (rad).
    #[serde(default)]
    pub yaw: f32,
    /// Housing boxes: (centre in the fixture frame, full size).
    #[serde(default)]
    pub boxes: Vec<FixtureBox>,
    /// Housing geoms (MuJoCo primitives in the fixture frame).
    #[serde(default)]
    pub geoms: Vec<GeomSpec>,
    /// Moving parts of an `articulated` fixture.
    #[serde(default)]
    pub parts: Vec<PartSpec>,
    /// What moves.
    pub kind: FixtureKind,
    /// Colour.
    pub color: [f32; 3],
}

/// One box of a fixture.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureBox {
    /// Centre (m) in the fixture frame.
    pub center: [f32; 3],
    /// Full size (m).
    pub size: [f32; 3],
}

/// A named rectangle on the table, relative to the table centre.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Unique name.
    pub name: String,
    /// `[x_min, y_min, x_max, y_max]` (m), LIBERO's BDDL convention.
    pub rect: [f32; 4],
    /// Yaw range sampled for objects placed here (rad).
    #[serde(default)]
    pub yaw: [f32; 2],
    /// World z of the region's site centre (LIBERO `TargetZone`); default: 2 cm above the
    /// table top.
    #[serde(default)]
    pub site_z: Option<f32>,
}

/// Where an object starts: in a region, on top of another object, or (neither given) at its
/// `spawn_position`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitSpec {
    /// The object.
    pub object: String,
    /// A region name (exclusive with `on`).
    #[serde(default)]
    pub region: Option<String>,
    /// Another object to stack on (exclusive with `region`).
    #[serde(default)]
    pub on: Option<String>,
}

/// One goal predicate, LIBERO style.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PredicateSpec {
    /// `on`, `in`, `open`, `close`, `turn_on`, `turn_off`.
    pub predicate: String,
    /// Arguments: object names, region names, fixture names.
    pub args: Vec<String>,
}

/// A camera. Either fixed in the world (`position` + `look_at`) or attached to a robot frame
/// (`frame` + `offset_position` + `offset_rpy`). Camera frames follow OpenGL: the camera looks
/// along its local -z with +y up; images are rows top to bottom.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Name, also the observation key (`agentview`, `wrist`).
    pub name: String,
    /// World position (fixed cameras).
    #[serde(default)]
    pub position: Option<[f32; 3]>,
    /// World point looked at (fixed cameras).
    #[serde(default)]
    pub look_at: Option<[f32; 3]>,
    /// Robot frame the camera rides on (attached cameras), e.g. `camera_mount`.
    #[serde(default)]
    pub frame: Option<String>,
    /// Offset in the frame (m).
    #[serde(default)]
    pub offset_position: [f32; 3],
    /// Offset rotation roll, pitch, yaw (rad, static XYZ) in the frame.
    #[serde(default)]
    pub offset_rpy: [f32; 3],
    /// Vertical field of view (degrees).
    #[serde(default = "default_fovy")]
    pub fovy_deg: f32,
    /// Image width (px).
    #[serde(default = "default_res")]
    pub width: u32,
    /// Image height (px).
    #[serde(default = "default_res")]
    pub height: u32,
}

fn default_fovy() -> f32 {
    45.0
}
fn default_res() -> u32 {
    128
}
fn default_drawer_mass() -> f32 {
    3.0
}
fn default_drawer_damping() -> f32 {
    50.0
}
