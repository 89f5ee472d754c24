//! URDF -> Rapier: one rigid body per group of fixed-joint-connected links, one reduced-coordinate
//! multibody for the whole tree.
//!
//! `options` holds [`BuildOptions`], `loaded` the result types ([`LoadedRobot`] and its parts) and
//! their runtime helpers, `mass` the merging of link inertials into body mass properties,
//! `shapes` the pose/axis conversions and colliders, `range` the f32 range check.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, UnitQuaternion};
use rapier3d::dynamics::{
    GenericJointBuilder, JointAxesMask, JointAxis, MultibodyDofCoupling, MultibodyJointHandle,
    MultibodyJointSet, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
};
use rapier3d::geometry::{ColliderHandle, ColliderSet};
use rapier3d::math::{Pose, Real, Vector};

use crate::error::UrdfError;
use crate::model::{JointKind, RobotDescription};

pub mod hull_simplify;
mod loaded;
mod mass;
mod options;
mod range;
pub mod robot_hull;
mod shapes;

pub use loaded::{Frame, LoadedJoint, LoadedLink, LoadedRobot};
use mass::MassSum;
pub use options::BuildOptions;
use shapes::{collider_for, iso_to_pose, x_to_axis};

impl RobotDescription {
    /// Builds the robot into rapier's sets as a reduced-coordinate multibody.
    ///
    /// * Links joined by fixed joints share their parent's rigid body: their colliders attach to
    ///   it at the fixed offset and their inertials add up. Every link stays addressable as a
    ///   [`Frame`] in [`LoadedRobot::frames`].
    /// * The root link's body is Fixed at `base_pose`; every other body is dynamic, with the
    ///   URDF inertials as its only mass (colliders have density 0).
    /// * Revolute/continuous/prismatic joints become multibody joints at the URDF origin and
    ///   axis, with position limits (when both are finite), per-dof damping
    ///   (`damping_scale` x URDF damping), armature (`options.joint_armature`, else
    ///   `options.armature`) and dry friction
    ///   (`joint_friction_scale` x URDF friction). Each mimic joint becomes a dof coupling
    ///   `q = multiplier * q_leader + offset`. Self-contacts are disabled.
    /// * Joints start at `options.initial_positions` (others at 0), velocities zero.
    pub fn build_multibody(
        &self,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
        base_pose: Pose,
        options: &BuildOptions,
    ) -> Result<LoadedRobot, UrdfError> {
        for name in options.initial_positions.keys() {
            match self.joint(name) {
                Some(j) if j.kind.is_movable() && j.mimic.is_none() => {}
                _ => {
                    return Err(UrdfError::UnknownJoint {
                        joint: name.clone(),
                    });
                }
            }
        }
        for name in options.joint_armature.keys() {
            if !self.joint(name).is_some_and(|j| j.kind.is_movable()) {
                return Err(UrdfError::UnknownJoint {
                    joint: name.clone(),
                });
            }
        }
        self.check_f32_range()?;
        let links = self.links();
        let joints = self.joints();
        // Group links into bodies (tree order: a link's parent comes before it).
        let mut body_of: Vec<usize> = Vec::with_capacity(links.len());
        let mut local_of: Vec<Isometry3<f64>> = Vec::with_capacity(links.len());
        let mut body_root_link: Vec<usize> = Vec::new();
        let index_of = |name: &str| links.iter().position(|l| l.name == name);
        for (i, _) in links.iter().enumerate() {
            if i == 0 {
                body_of.push(0);
                local_of.push(Isometry3::identity());
                body_root_link.push(0);
                continue;
            }
            let joint = &joints[i - 1];
            let parent = index_of(&joint.parent).unwrap_or(0);
            if joint.kind == JointKind::Fixed {
                body_of.push(body_of[parent]);
                local_of.push(local_of[parent] * joint.origin);
            } else {
                body_of.push(body_root_link.len());
                local_of.push(Isometry3::identity());
                body_root_link.push(i);
            }
        }
        // Mass properties per body.
        let mut sums: Vec<MassSum> = (0..body_root_link.len()).map(|_| MassSum::new()).collect();
        for (i, link) in links.iter().enumerate() {
            if let Some(inertial) = &link.inertial {
                let frame = local_of[i] * inertial.origin;
                let r = frame.rotation.to_rotation_matrix().into_inner();
                sums[body_of[i]].add(
                    inertial.mass,
                    frame.translation.vector,
                    r * inertial.inertia * r.transpose(),
                );
            }
        }
        // Initial configuration and link poses.
        let q0 = self.resolve_joint_positions(&options.initial_positions);
        let fk = self.forward_kinematics(&q0);
        let base = {
            let t = base_pose.translation;
            let r = base_pose.rotation;
            Isometry3::from_parts(
                nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64),
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    r.w as f64, r.x as f64, r.y as f64, r.z as f64,
                )),
            )
        };
        // Rigid bodies.
        let mut handles: Vec<RigidBodyHandle> = Vec::with_capacity(body_root_link.len());
        for (b, &li) in body_root_link.iter().enumerate() {
            let mprops = sums[b].to_rapier(options.min_mass as f64, options.min_inertia as f64);
            let builder = if b == 0 {
                RigidBodyBuilder::fixed().pose(base_pose)
            } else {
                let pose = base * fk[&links[li].name];
                RigidBodyBuilder::dynamic().pose(iso_to_pose(&pose))
            };
            let rb = builder
                .additional_mass_properties(mprops)
                .can_sleep(options.can_sleep)
                .build();
            handles.push(bodies.insert(rb));
        }
        // Colliders.
        let mut link_colliders: Vec<Vec<ColliderHandle>> = vec![Vec::new(); links.len()];
        for (i, link) in links.iter().enumerate() {
            for col in &link.collisions {
                let (builder, shape_offset) = collider_for(&link.name, &col.geometry)?;
                let pose = local_of[i] * col.origin * shape_offset;
                let collider = builder
                    .position(iso_to_pose(&pose))
                    .density(0.0)
                    .friction(options.friction)
                    .collision_groups(options.collision_groups)
                    .solver_groups(options.solver_groups)
                    .build();
                link_colliders[i].push(colliders.insert_with_parent(
                    collider,
                    handles[body_of[i]],
                    bodies,
                ));
            }
        }
        // Mass properties are otherwise only refreshed at the next step; the multibody's
        // Jacobians and mass matrix (read by controllers right after building) need them now.
        for &h in &handles {
            if let Some(rb) = bodies.get_mut(h) {
                rb.recompute_mass_properties_from_colliders(colliders);
            }
        }
        // Multibody joints.
        let mut root: Option<MultibodyJointHandle> = None;
        for (i, link) in links.iter().enumerate().skip(1) {
            let joint = &joints[i - 1];
            if !joint.kind.is_movable() {
                continue;
            }
            let parent = index_of(&joint.parent).unwrap_or(0);
            let align = x_to_axis(&joint.axis);
            let align_iso = Isometry3::from_parts(nalgebra::Translation3::identity(), align);
            let frame1 = local_of[parent] * joint.origin * align_iso;
            let (mask, axis) = match joint.kind {
                JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
                _ => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
            };
            let mut builder = GenericJointBuilder::new(mask)
                .local_frame1(iso_to_pose(&frame1))
                .local_frame2(iso_to_pose(&align_iso))
                .contacts_enabled(false);
            if joint.kind != JointKind::Continuous
                && joint.limits.lower.is_finite()
                && joint.limits.upper.is_finite()
            {
                builder = builder.limits(
                    axis,
                    [joint.limits.lower as Real, joint.limits.upper as Real],
                );
            }
            let handle = multibody_joints
                .insert(
                    handles[body_of[parent]],
                    handles[body_of[i]],
                    builder.build(),
                    true,
                )
                .ok_or_else(|| UrdfError::Build {
                    joint: joint.name.clone(),
                    reason: format!("cannot attach link '{}'", link.name),
                })?;
            root.get_or_insert(handle);
        }
        // Ids, dofs and per-dof parameters.
        let mut loaded_joints = Vec::new();
        let mut link_ids = vec![0usize; handles.len()];
        if let Some(root_handle) = root {
            let Some((mb, _)) = multibody_joints.get_mut(root_handle) else {
                return Err(UrdfError::Build {
                    joint: String::new(),
                    reason: "multibody vanished after insertion".into(),
                });
            };
            // Collapses the (provisionally free) root onto the Fixed base body, so that the
            // assembly ids below index the final generalized coordinates.
            mb.forward_kinematics(bodies, true);
            mb.set_self_contacts_enabled(false);
            for (b, h) in handles.iter().enumerate() {
                link_ids[b] = mb
                    .links()
                    .find(|l| l.rigid_body_handle() == *h)
                    .map_or(0, |l| l.link_id());
            }
            for (i, _) in links.iter().enumerate().skip(1) {
                let joint = &joints[i - 1];
                if !joint.kind.is_movable() {
                    continue;
                }
                let link_id = link_ids[body_of[i]];
                let parent = index_of(&joint.parent).unwrap_or(0);
                let dof_index = mb.link(link_id).map_or(0, |l| l.assembly_id());
                mb.damping_mut()[dof_index] = joint.damping as Real * options.damping_scale;
                mb.armature_mut()[dof_index] = options
                    .joint_armature
                    .get(&joint.name)
                    .copied()
                    .unwrap_or(options.armature);
                mb.frictions_mut()[dof_index] =
                    joint.friction as Real * options.joint_friction_scale;
                let a = joint.axis.into_inner();
                loaded_joints.push(LoadedJoint {
                    name: joint.name.clone(),
                    kind: joint.kind,
                    multibody_link_id: link_id,
                    dof_index,
                    body: handles[body_of[i]],
                    parent_body: handles[body_of[parent]],
                    lower: joint.limits.lower,
                    upper: joint.limits.upper,
                    effort: joint.limits.effort,
                    velocity: joint.limits.velocity,
                    axis_local: Vector::new(a.x as Real, a.y as Real, a.z as Real),
                    mimic_of: joint.mimic.as_ref().map(|m| m.leader.clone()),
                    mimic_multiplier: joint.mimic.as_ref().map_or(1.0, |m| m.multiplier),
                    mimic_offset: joint.mimic.as_ref().map_or(0.0, |m| m.offset),
                    coord_axis: if joint.kind == JointKind::Prismatic {
                        0
                    } else {
                        3
                    },
                });
            }
            for j in &loaded_joints {
                let Some(leader_name) = &j.mimic_of else {
                    continue;
                };
                let Some(leader) = loaded_joints.iter().find(|l| &l.name == leader_name) else {
                    continue;
                };
                mb.add_dof_coupling(MultibodyDofCoupling {
                    link1: leader.multibody_link_id,
                    dof1: 0,
                    axis1: leader.coord_axis,
                    link2: j.multibody_link_id,
                    dof2: 0,
                    axis2: j.coord_axis,
                    coeff: j.mimic_multiplier as Real,
                    offset: j.mimic_offset as Real,
                });
            }
        }
        let mut frames = BTreeMap::new();
        let loaded_links: Vec<LoadedLink> = links
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let local = iso_to_pose(&local_of[i]);
                frames.insert(
                    l.name.clone(),
                    Frame {
                        body: handles[body_of[i]],
                        local,
                    },
                );
                LoadedLink {
                    name: l.name.clone(),
                    body: handles[body_of[i]],
                    multibody_link_id: link_ids[body_of[i]],
                    local,
                    colliders: std::mem::take(&mut link_colliders[i]),
                }
            })
            .collect();
        let robot = LoadedRobot {
            root_body: handles[0],
            root,
            links: loaded_links,
            joints: loaded_joints,
            frames,
        };
        robot.set_joint_positions_by_name(bodies, multibody_joints, &q0);
        Ok(robot)
    }
}
