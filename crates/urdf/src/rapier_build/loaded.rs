//! The built robot ([`LoadedRobot`], [`LoadedLink`], [`LoadedJoint`], [`Frame`]) and its joint
//! state and effort helpers.

use std::collections::BTreeMap;

use rapier3d::dynamics::{
    Multibody, MultibodyJointHandle, MultibodyJointSet, RigidBodyHandle, RigidBodySet,
};
use rapier3d::geometry::ColliderHandle;
use rapier3d::math::{Pose, Real, Vector};

use crate::fk::JointValues;
use crate::model::JointKind;
#[cfg(doc)] // only named in doc links
use crate::model::RobotDescription;

/// A named frame attached to a rigid body: its pose is `body_pose * local`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The body carrying the frame.
    pub body: RigidBodyHandle,
    /// The frame's pose in the body frame.
    pub local: Pose,
}

impl Frame {
    /// The frame's current pose in the world (`None` if the body was removed).
    pub fn world_pose(&self, bodies: &RigidBodySet) -> Option<Pose> {
        bodies.get(self.body).map(|rb| *rb.position() * self.local)
    }
}

/// A URDF link in the built robot.
#[derive(Clone, Debug)]
pub struct LoadedLink {
    /// The URDF link name.
    pub name: String,
    /// The rigid body carrying it (shared with its parent when attached by a fixed joint).
    pub body: RigidBodyHandle,
    /// The multibody link id of `body` (0 for the root).
    pub multibody_link_id: usize,
    /// The link frame in the body frame (identity unless merged by a fixed joint).
    pub local: Pose,
    /// Colliders made from this link's `<collision>` elements, in file order.
    pub colliders: Vec<ColliderHandle>,
}

/// A movable URDF joint in the built robot.
#[derive(Clone, Debug)]
pub struct LoadedJoint {
    /// The URDF joint name.
    pub name: String,
    /// Revolute, Continuous or Prismatic.
    pub kind: JointKind,
    /// The multibody link id of the joint's child body.
    pub multibody_link_id: usize,
    /// Index of this joint's dof in the multibody's generalized coordinate/velocity vectors
    /// (`Multibody::generalized_velocity`, `damping`, `body_jacobian` columns...).
    pub dof_index: usize,
    /// The child body.
    pub body: RigidBodyHandle,
    /// The parent body (the body carrying the joint's parent link).
    pub parent_body: RigidBodyHandle,
    /// Lower position limit (rad or m; -inf for continuous).
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Effort limit from the URDF (N·m or N).
    pub effort: f64,
    /// Velocity limit from the URDF (rad/s or m/s).
    pub velocity: f64,
    /// Unit motion axis in the child body frame (= the child link frame).
    pub axis_local: Vector,
    /// The joint this one mimics, if any (`q = mimic_multiplier * q_leader + mimic_offset`).
    pub mimic_of: Option<String>,
    /// Mimic gain (1 when not a mimic joint).
    pub mimic_multiplier: f64,
    /// Mimic offset (0 when not a mimic joint).
    pub mimic_offset: f64,
    /// Spatial coordinate index inside the link's joint (`3` = AngX for rotations, `0` = LinX).
    pub coord_axis: usize,
}

/// The result of [`RobotDescription::build_multibody`]: handles and conventions of the robot.
#[derive(Clone, Debug)]
pub struct LoadedRobot {
    /// The root link's body (Fixed, at the base pose).
    pub root_body: RigidBodyHandle,
    /// A handle identifying the multibody (the first movable joint's); `None` when the robot
    /// has no movable joint.
    pub root: Option<MultibodyJointHandle>,
    /// Every URDF link, in tree order.
    pub links: Vec<LoadedLink>,
    /// Every movable joint (mimic ones included), in tree order; this is the order of
    /// [`Self::joint_positions`].
    pub joints: Vec<LoadedJoint>,
    /// Every link frame by name (merged links included).
    pub frames: BTreeMap<String, Frame>,
}

impl LoadedRobot {
    /// A movable joint by name.
    pub fn joint(&self, name: &str) -> Option<&LoadedJoint> {
        self.joints.iter().find(|j| j.name == name)
    }

    /// The index of a movable joint in [`Self::joints`] (and in [`Self::joint_positions`]).
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// A link by name.
    pub fn link(&self, name: &str) -> Option<&LoadedLink> {
        self.links.iter().find(|l| l.name == name)
    }

    /// A link frame by name.
    pub fn frame(&self, name: &str) -> Option<&Frame> {
        self.frames.get(name)
    }

    /// The independently actuated joints (non-mimic), in tree order.
    pub fn actuated_joints(&self) -> impl Iterator<Item = &LoadedJoint> {
        self.joints.iter().filter(|j| j.mimic_of.is_none())
    }

    /// The multibody of this robot (`None` without movable joints or once removed).
    pub fn multibody<'a>(&self, multibody_joints: &'a MultibodyJointSet) -> Option<&'a Multibody> {
        multibody_joints.get(self.root?).map(|(mb, _)| mb)
    }

    /// The multibody of this robot, mutably.
    pub fn multibody_mut<'a>(
        &self,
        multibody_joints: &'a mut MultibodyJointSet,
    ) -> Option<&'a mut Multibody> {
        multibody_joints.get_mut(self.root?).map(|(mb, _)| mb)
    }

    /// Positions of [`Self::joints`] (rad or m), in that order.
    pub fn joint_positions(&self, multibody_joints: &MultibodyJointSet) -> Vec<Real> {
        let Some(mb) = self.multibody(multibody_joints) else {
            return Vec::new();
        };
        self.joints
            .iter()
            .map(|j| {
                mb.link(j.multibody_link_id)
                    .map_or(0.0, |l| l.joint().coords()[j.coord_axis])
            })
            .collect()
    }

    /// Velocities of [`Self::joints`] (rad/s or m/s), in that order.
    pub fn joint_velocities(&self, multibody_joints: &MultibodyJointSet) -> Vec<Real> {
        let Some(mb) = self.multibody(multibody_joints) else {
            return Vec::new();
        };
        let v = mb.generalized_velocity();
        self.joints
            .iter()
            .map(|j| v.get(j.dof_index).copied().unwrap_or(0.0))
            .collect()
    }

    /// Sets the positions of [`Self::joints`] (same order as [`Self::joint_positions`]; missing
    /// trailing entries keep their value, mimic entries are recomputed from their leader),
    /// zeroes all joint velocities, and moves the rigid bodies by forward kinematics.
    pub fn set_joint_positions(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &[Real],
    ) {
        let current = self.joint_positions(multibody_joints);
        let mut target: Vec<f64> = current.iter().map(|&x| x as f64).collect();
        for (t, &v) in target.iter_mut().zip(q) {
            *t = v as f64;
        }
        let named: Vec<(&str, f64)> = self
            .joints
            .iter()
            .zip(&target)
            .map(|(j, &v)| (j.name.as_str(), v))
            .collect();
        self.set_joint_positions_by_name(bodies, multibody_joints, &named);
    }

    /// Adds joint efforts `tau` (N·m / N, same order as [`Self::joints`]; missing trailing
    /// entries are zero) as equal and opposite wrenches on each joint's child and parent bodies:
    /// a torque `tau * axis` for rotations, a force `tau * axis` at the child frame origin for
    /// translations. The wrench pair has no net effect on the rest of the tree, so the multibody
    /// sees exactly the generalized force `tau` on that dof.
    ///
    /// rapier keeps user forces until they are reset: call [`Self::reset_applied_forces`] before
    /// adding new efforts each (sub)step.
    pub fn apply_joint_efforts(&self, bodies: &mut RigidBodySet, tau: &[Real]) {
        for (j, &t) in self.joints.iter().zip(tau) {
            if t == 0.0 || !t.is_finite() {
                continue;
            }
            let Some(child) = bodies.get(j.body) else {
                continue;
            };
            let pose = *child.position();
            let axis = pose.rotation * j.axis_local * t;
            match j.kind {
                JointKind::Prismatic => {
                    let at = pose.translation;
                    if let Some(rb) = bodies.get_mut(j.body) {
                        rb.add_force_at_point(axis, at, true);
                    }
                    if let Some(rb) = bodies.get_mut(j.parent_body) {
                        rb.add_force_at_point(-axis, at, true);
                    }
                }
                _ => {
                    if let Some(rb) = bodies.get_mut(j.body) {
                        rb.add_torque(axis, true);
                    }
                    if let Some(rb) = bodies.get_mut(j.parent_body) {
                        rb.add_torque(-axis, true);
                    }
                }
            }
        }
    }

    /// Resets the user forces and torques of every body of the robot.
    pub fn reset_applied_forces(&self, bodies: &mut RigidBodySet) {
        let mut seen: Vec<RigidBodyHandle> = Vec::new();
        for link in &self.links {
            if seen.contains(&link.body) {
                continue;
            }
            seen.push(link.body);
            if let Some(rb) = bodies.get_mut(link.body) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
    }

    /// Sets joint positions by name (joints not named keep their value; mimic joints follow their
    /// leader), zeroes all joint velocities, and moves the rigid bodies by forward kinematics.
    pub fn set_joint_positions_by_name<Q: JointValues + ?Sized>(
        &self,
        bodies: &mut RigidBodySet,
        multibody_joints: &mut MultibodyJointSet,
        q: &Q,
    ) {
        let current = self.joint_positions(multibody_joints);
        let Some(mb) = self.multibody_mut(multibody_joints) else {
            return;
        };
        let mut target: Vec<f64> = self
            .joints
            .iter()
            .zip(&current)
            .map(|(j, &c)| q.joint_value(&j.name).unwrap_or(c as f64))
            .collect();
        for (k, j) in self.joints.iter().enumerate() {
            if let Some(leader) = &j.mimic_of
                && let Some(li) = self.joints.iter().position(|l| &l.name == leader)
            {
                target[k] = j.mimic_multiplier * target[li] + j.mimic_offset;
            }
        }
        let mut disp = vec![0.0; mb.ndofs()];
        for ((j, &t), &c) in self.joints.iter().zip(&target).zip(&current) {
            if let Some(d) = disp.get_mut(j.dof_index) {
                *d = t as Real - c;
            }
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        for link in &self.links {
            if let Some(rb) = bodies.get_mut(link.body)
                && rb.is_dynamic()
            {
                rb.set_linvel(Vector::ZERO, false);
                rb.set_angvel(Vector::ZERO, false);
            }
        }
    }
}
