//! The physical world of one scene: Rapier bodies for the table, fixtures, objects and the
//! robot (the Piper or the Panda, from its URDF and simulation profile), stepped at 500 Hz under
//! the OSC_POSE controller at 20 Hz.

mod articulated;
mod build;
#[cfg(test)]
mod coriolis_tests;
mod init_state;
mod physics;
mod placement;
mod shapes;
mod tools;

pub use articulated::PartBody;
pub(crate) use build::ROBOT_GROUP;
pub use init_state::{InitState, InitStates, StatePose};
pub(crate) use shapes::rotation_wxyz;
pub use tools::ContactStats;

use crate::controller::{GripperController, OscConfig, OscPose};
use crate::error::SimError;
use crate::robot::Robot;
use crate::scene::Scene;
use phaselora_urdf::{BuildOptions, RobotDescription};
use rand::Rng;
use rapier3d::prelude::*;
use std::sync::Arc;

/// Physics step (s): MuJoCo's / robosuite's 2 ms.
pub const PHYSICS_DT: f32 = 0.002;
/// Rapier solver substeps per physics step (Rapier's default is 4; 2 keeps grasps stable at
/// 2 ms steps and halves the multibody cost, see crates/sim/README.md).
pub const SOLVER_ITERATIONS: usize = 2;
/// Physics substeps per control step (20 Hz control).
pub const SUBSTEPS: usize = 25;
/// Physics steps run at reset so objects settle before the first observation.
pub const SETTLE_SUBSTEPS: usize = 50;

/// A free object in the world.
#[derive(Debug, Clone)]
pub struct ObjectBody {
    /// Scene name.
    pub name: String,
    /// Its body.
    pub body: RigidBodyHandle,
    /// Its colliders.
    pub colliders: Vec<ColliderHandle>,
}

/// The moving part of an articulated fixture.
#[derive(Debug, Clone)]
pub struct Articulation {
    /// Moving body.
    pub body: RigidBodyHandle,
    /// Slide or hinge axis in the fixture frame.
    pub axis: Vector,
    /// Hinge (true) or slide (false).
    pub revolute: bool,
}

/// A fixture in the world.
#[derive(Debug, Clone)]
pub struct FixtureBody {
    /// Scene name.
    pub name: String,
    /// Fixed housing body (the fixture frame).
    pub housing: RigidBodyHandle,
    /// All colliders, housing and moving part.
    pub colliders: Vec<ColliderHandle>,
    /// The articulation, if any (hand-written drawer and knob kinds).
    pub articulation: Option<Articulation>,
    /// Moving parts of an imported (`articulated`) fixture.
    pub parts: Vec<PartBody>,
}

/// What happened during one control step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepReport {
    /// Some joint torque hit its limit during the step.
    pub torque_clipped: bool,
}

/// One scene's physical state plus its controllers.
pub struct World {
    pub(crate) phys: PhysicsWorld,
    pub(crate) scene: Arc<Scene>,
    pub(crate) robot: Robot,
    pub(crate) objects: Vec<ObjectBody>,
    pub(crate) fixtures: Vec<FixtureBody>,
    pub(crate) table: ColliderHandle,
    pub(crate) osc: OscPose,
    pub(crate) gripper: GripperController,
    pub(crate) finger_target: f32,
    pub(crate) time: f64,
    /// A wrench applied to one body on every substep (tools and tests).
    pub(crate) external_wrench: Option<(RigidBodyHandle, Vector, Vector)>,
    /// The body `external_wrench` was last applied to (its force is cleared next substep).
    pub(crate) wrench_applied: Option<RigidBodyHandle>,
    /// Every robot collider with its shape's local bounding box (`wake_robot_neighbourhood`).
    pub(crate) robot_boxes: Vec<(ColliderHandle, Aabb)>,
}

impl World {
    /// Builds the world of `scene` with the objects placed from `rng`, lets objects settle and
    /// the controller take hold of the initial pose.
    pub fn new<R: Rng>(
        scene: Arc<Scene>,
        description: &RobotDescription,
        rng: &mut R,
    ) -> Result<Self, SimError> {
        Self::build(scene, description, rng, SETTLE_SUBSTEPS)
    }

    /// [`World::new`] with `settle` physics steps at the end (none when a fixed initial state
    /// is applied next: LIBERO's `set_init_state` does not step).
    pub(crate) fn build<R: Rng>(
        scene: Arc<Scene>,
        description: &RobotDescription,
        rng: &mut R,
        settle: usize,
    ) -> Result<Self, SimError> {
        let spec = &scene.spec;
        let mut phys = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -9.81),
            ..Default::default()
        };
        phys.integration_parameters.dt = PHYSICS_DT;
        phys.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
        let table = build::table(&mut phys, &spec.table);
        let mut articulated = 0;
        let fixtures = spec
            .fixtures
            .iter()
            .map(|f| {
                let k = articulated;
                if matches!(f.kind, crate::scene::FixtureKind::Articulated { .. }) {
                    articulated += 1;
                }
                build::fixture(&mut phys, f, spec.table.top_height, k)
            })
            .collect();
        let poses = placement::sample(spec, rng)?;
        let objects = spec
            .objects
            .iter()
            .zip(poses)
            .map(|(o, p)| build::object(&mut phys, o, p))
            .collect();
        physics::apply(&mut phys, &spec.physics);

        let r = &spec.robot;
        let base = Pose::from_parts(
            Vector::from(r.base_position),
            Rotation::from_axis_angle(Vector::Z, r.base_yaw),
        );
        let actuated = description.actuated_joints();
        let arm_names: Vec<&str> = actuated
            .iter()
            .copied()
            .filter(|n| {
                description
                    .joint(n)
                    .map(|j| j.kind != phaselora_urdf::JointKind::Prismatic)
                    .unwrap_or(false)
            })
            .collect();
        if arm_names.len() != r.initial_joints.len() {
            return Err(SimError::Robot {
                path: scene.urdf_path.clone(),
                reason: format!(
                    "scene {} gives {} initial joint values, the robot has {} arm joints ({})",
                    scene.path.display(),
                    r.initial_joints.len(),
                    arm_names.len(),
                    arm_names.join(", ")
                ),
            });
        }
        // The leader finger's travel: open = its upper limit, closed = its lower limit.
        let finger = actuated
            .iter()
            .filter_map(|n| description.joint(n))
            .find(|j| j.kind == phaselora_urdf::JointKind::Prismatic)
            .ok_or_else(|| SimError::Robot {
                path: scene.urdf_path.clone(),
                reason: "no actuated prismatic finger joint".into(),
            })?;
        let gripper = GripperController::new(
            finger.limits.upper as f32,
            finger.limits.lower as f32,
            r.initial_gripper,
        );
        let finger_target = gripper.target();
        let mut initial: Vec<(String, f32)> = arm_names
            .iter()
            .zip(&r.initial_joints)
            .map(|(n, q)| (n.to_string(), *q))
            .collect();
        for n in actuated.iter().filter(|n| !arm_names.contains(n)) {
            initial.push((n.to_string(), finger_target));
        }
        let options = BuildOptions {
            // The robot collides with everything but itself: the world group and the groups
            // of imported articulated fixtures (`build::fixture_groups`).
            collision_groups: InteractionGroups::new(
                ROBOT_GROUP,
                Group::ALL ^ ROBOT_GROUP,
                InteractionTestMode::And,
            ),
            initial_positions: initial.into_iter().map(|(n, q)| (n, q as f64)).collect(),
            armature: r.profile.joints.default_armature,
            joint_armature: r.profile.joints.armature.clone(),
            joint_friction_scale: r.profile.joints.friction_scale,
            ..BuildOptions::default()
        };
        let loaded = description
            .build_multibody(
                &mut phys.bodies,
                &mut phys.colliders,
                &mut phys.multibody_joints,
                base,
                &options,
            )
            .map_err(|source| SimError::Urdf {
                path: scene.urdf_path.clone(),
                source,
            })?;
        for link in &loaded.links {
            for &c in phys.bodies[link.body].colliders() {
                if let Some(col) = phys.colliders.get_mut(c)
                    && col.user_data == 0
                {
                    col.user_data = crate::visual::pack_color(robot_color(&link.name));
                }
            }
        }
        let robot = Robot::new(loaded, &phys.multibody_joints, &scene.urdf_path)?;
        let robot_boxes = robot
            .loaded
            .links
            .iter()
            .flat_map(|l| l.colliders.iter())
            .filter_map(|&c| Some((c, phys.colliders.get(c)?.shape().compute_local_aabb())))
            .collect();
        let osc = OscPose::new(OscConfig {
            uncouple_pos_ori: spec.robot.osc_uncoupled(),
            ..OscConfig::default()
        });
        let mut world = Self {
            phys,
            scene,
            robot,
            objects,
            fixtures,
            table,
            osc,
            gripper,
            finger_target,
            time: 0.0,
            external_wrench: None,
            wrench_applied: None,
            robot_boxes,
        };
        world.set_finger_target(finger_target);
        let dyn_ = world.dynamics();
        world.osc.hold(&dyn_);
        for _ in 0..settle {
            world.substep(None);
        }
        world.time = 0.0;
        Ok(world)
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Free objects.
    pub fn objects(&self) -> &[ObjectBody] {
        &self.objects
    }
    /// Fixtures.
    pub fn fixtures(&self) -> &[FixtureBody] {
        &self.fixtures
    }
    /// Rigid bodies (read-only).
    pub fn bodies(&self) -> &RigidBodySet {
        &self.phys.bodies
    }
    /// Colliders (read-only).
    pub fn colliders(&self) -> &ColliderSet {
        &self.phys.colliders
    }
    /// Multibody joints (read-only).
    pub fn multibody_joints(&self) -> &MultibodyJointSet {
        &self.phys.multibody_joints
    }
    /// Narrow phase (contacts), read-only.
    pub fn narrow_phase(&self) -> &NarrowPhase {
        &self.phys.narrow_phase
    }
    /// The table's collider.
    pub fn table_collider(&self) -> ColliderHandle {
        self.table
    }
    /// Simulated time since reset (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// The OSC controller.
    pub fn osc(&self) -> &OscPose {
        &self.osc
    }
    /// Internal gripper command in [-1, 1].
    pub fn gripper_command(&self) -> f32 {
        self.gripper.command()
    }
    /// Leader finger target (m) at gripper command `c` (-1 open, +1 closed).
    pub fn gripper_opening_at(&self, c: f32) -> f32 {
        self.gripper.target_at(c)
    }

    pub(crate) fn dynamics(&self) -> crate::robot::ArmDynamics {
        self.robot.dynamics(
            &self.phys.bodies,
            &self.phys.multibody_joints,
            self.phys.gravity,
        )
    }

    pub(crate) fn set_finger_target(&mut self, target: f32) {
        self.finger_target = target;
        for &fi in &self.robot.fingers {
            let joint = &self.robot.loaded.joints[fi];
            let link_body = self
                .robot
                .loaded
                .links
                .iter()
                .find(|l| l.multibody_link_id == joint.multibody_link_id)
                .map(|l| l.body);
            let Some(body) = link_body else { continue };
            let Some(link) = self.phys.multibody_joints.rigid_body_link(body).copied() else {
                continue;
            };
            let Some(mb) = self.phys.multibody_joints.get_multibody_mut(link.multibody) else {
                continue;
            };
            let Some(l) = mb.link_mut(link.id) else {
                continue;
            };
            // Mimic fingers move the other way: their joint coordinate is -opening.
            let sign = if joint.mimic_of.is_some() { -1.0 } else { 1.0 };
            l.joint
                .data
                .set_motor_model(JointAxis::LinX, MotorModel::ForceBased)
                .set_motor_position(
                    JointAxis::LinX,
                    sign * target,
                    self.scene.spec.robot.profile.gripper.stiffness,
                    self.scene.spec.robot.profile.gripper.damping,
                )
                .set_motor_max_force(JointAxis::LinX, joint.effort as f32);
        }
    }

    /// One physics substep; `gripper_action` advances the rate-limited gripper.
    fn substep(&mut self, gripper_action: Option<f32>) -> bool {
        if let Some(g) = gripper_action {
            let t = self.gripper.substep(g);
            if t != self.finger_target {
                self.set_finger_target(t);
            }
        }
        let dyn_ = self.dynamics();
        let (tau, clipped) = self.osc.torques(&dyn_, &self.robot.effort);
        // Only a body that carries a wrench is touched: any `get_mut` marks a body modified,
        // which makes Rapier rebuild its solver contact graph at the next step.
        if let Some(body) = self.wrench_applied.take()
            && let Some(b) = self.phys.bodies.get_mut(body)
        {
            b.reset_forces(false);
            b.reset_torques(false);
        }
        if let Some((body, force, torque)) = self.external_wrench
            && let Some(b) = self.phys.bodies.get_mut(body)
        {
            b.add_force(force, true);
            b.add_torque(torque, true);
            self.wrench_applied = Some(body);
        }
        self.robot
            .apply_arm_torques(&mut self.phys.multibody_joints, tau.as_slice());
        self.phys.step();
        if self.scene.spec.physics.wake_near_robot {
            self.wake_robot_neighbourhood();
        }
        self.time += PHYSICS_DT as f64;
        clipped
    }

    /// One 20 Hz control step with a 7-D action already validated and clipped to [-1, 1]:
    /// sets the OSC goal on the first substep and runs 25 substeps.
    pub fn control_step(&mut self, action: &[f32; 7]) -> StepReport {
        let dyn_ = self.dynamics();
        let delta = [
            action[0], action[1], action[2], action[3], action[4], action[5],
        ];
        self.osc.set_goal(&delta, &dyn_);
        let mut report = StepReport::default();
        for _ in 0..SUBSTEPS {
            report.torque_clipped |= self.substep(Some(action[6]));
        }
        report
    }

    /// Runs `n` substeps holding the current goal (for tests and settling).
    pub fn hold(&mut self, n: usize) {
        for _ in 0..n {
            self.substep(None);
        }
    }
}

/// Colours for robot links: light grey arm, dark grey gripper, black finger pads.
fn robot_color(link: &str) -> [f32; 3] {
    if link.contains("finger") || link.contains("gripper_link") {
        [0.08, 0.08, 0.08]
    } else if link.contains("gripper") || link.contains("link6") {
        [0.25, 0.25, 0.27]
    } else {
        [0.82, 0.82, 0.84]
    }
}
