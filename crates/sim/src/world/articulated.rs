//! Moving parts of imported (`articulated`) fixtures: one body per MJCF hinge or slide joint,
//! attached to the fixed housing as a multibody link whose joint coordinate is MuJoCo's qpos
//! (same axis, anchor, range and damping).

use super::World;
use super::build::{IMPORTED_FRICTION, attach_parts, insert_articulation};
use super::shapes::{geom_part, rotation_wxyz};
use crate::scene::{JointType, PartSpec};
use rapier3d::prelude::*;

/// A moving part in the world.
#[derive(Debug, Clone)]
pub struct PartBody {
    /// Joint name in the asset (`top_level`).
    pub joint: String,
    /// Its body.
    pub body: RigidBodyHandle,
    /// Hinge (true) or slide.
    pub hinge: bool,
    /// Joint axis in the part's body frame.
    pub axis: Vector,
}

impl PartBody {
    /// Index of the joint coordinate in Rapier's spatial joint coordinates.
    fn coord(&self) -> usize {
        if self.hinge { 3 } else { 0 }
    }

    /// Joint position (m or rad), MuJoCo's qpos convention.
    pub fn position(&self, joints: &MultibodyJointSet) -> Option<f32> {
        let link = joints.rigid_body_link(self.body)?;
        let mb = joints.get_multibody(link.multibody)?;
        Some(mb.link(link.id)?.joint().coords()[self.coord()])
    }

    /// Sets the joint position, zeroes its velocity and moves the body.
    pub fn set_position(&self, bodies: &mut RigidBodySet, joints: &mut MultibodyJointSet, q: f32) {
        let Some(current) = self.position(joints) else {
            return;
        };
        let Some(link) = joints.rigid_body_link(self.body).copied() else {
            return;
        };
        let Some(mb) = joints.get_multibody_mut(link.multibody) else {
            return;
        };
        let Some(dof) = mb.link(link.id).map(|l| l.assembly_id()) else {
            return;
        };
        let mut disp = vec![0.0; mb.ndofs()];
        disp[dof] = q - current;
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut()[dof] = 0.0;
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
    }
}

/// Builds one moving part on `housing` (whose world pose is `frame`) at its initial position.
pub(crate) fn part(
    world: &mut PhysicsWorld,
    housing: RigidBodyHandle,
    frame: Pose,
    p: &PartSpec,
    color: [f32; 3],
    groups: InteractionGroups,
) -> (PartBody, Vec<ColliderHandle>) {
    let part_frame = Pose::from_parts(Vector::from(p.frame_position), rotation_wxyz(p.frame_quat));
    let body = world
        .bodies
        .insert(RigidBodyBuilder::dynamic().pose(frame * part_frame));
    let parts = p.geoms.iter().filter_map(geom_part).collect();
    let shade = color.map(|c| c * 0.8);
    let colliders = attach_parts(world, body, parts, p.mass, IMPORTED_FRICTION, shade, groups);
    // Joint frames: X along the MJCF axis, origin at its anchor; frame 1 in the housing.
    let axis = Vector::from(p.axis).normalize_or(Vector::Z);
    let align = Rotation::from_rotation_arc(Vector::X, axis);
    let frame2 = Pose::from_parts(Vector::from(p.anchor), align);
    let frame1 = part_frame * frame2;
    let (mask, joint_axis) = match p.kind {
        JointType::Slide => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
        JointType::Hinge => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
    };
    let joint = GenericJointBuilder::new(mask)
        .local_frame1(frame1)
        .local_frame2(frame2)
        .limits(joint_axis, p.range)
        .contacts_enabled(false)
        .build();
    insert_articulation(world, housing, body, joint);
    if let Some(link) = world.multibody_joints.rigid_body_link(body).copied()
        && let Some(mb) = world.multibody_joints.get_multibody_mut(link.multibody)
        && let Some(dof) = mb.link(link.id).map(|l| l.assembly_id())
    {
        mb.damping_mut()[dof] = p.damping;
    }
    let part = PartBody {
        joint: p.joint.clone(),
        body,
        hinge: p.kind == JointType::Hinge,
        axis,
    };
    part.set_position(&mut world.bodies, &mut world.multibody_joints, p.initial);
    (part, colliders)
}

impl World {
    fn part(&self, fixture: &str, joint: &str) -> Option<&PartBody> {
        self.fixtures
            .iter()
            .find(|f| f.name == fixture)?
            .parts
            .iter()
            .find(|p| p.joint == joint)
    }

    /// Joint position of an imported fixture's part (MuJoCo's qpos: m or rad).
    pub fn part_position(&self, fixture: &str, joint: &str) -> Option<f32> {
        self.part(fixture, joint)?
            .position(&self.phys.multibody_joints)
    }

    /// Sets a part's joint position (velocity zero). Returns false for an unknown part.
    pub fn set_part_position(&mut self, fixture: &str, joint: &str, q: f32) -> bool {
        let Some(p) = self.part(fixture, joint).cloned() else {
            return false;
        };
        p.set_position(&mut self.phys.bodies, &mut self.phys.multibody_joints, q);
        true
    }

    /// Pushes a part along (slide: force, N) or about (hinge: torque, N m) its joint axis, in
    /// the direction of increasing joint position, for `substeps` physics steps. Returns false
    /// for an unknown part.
    pub fn push_part(&mut self, fixture: &str, joint: &str, effort: f32, substeps: usize) -> bool {
        let Some(p) = self.part(fixture, joint).cloned() else {
            return false;
        };
        for _ in 0..substeps {
            let axis = self.phys.bodies[p.body].rotation() * p.axis;
            self.external_wrench = Some(if p.hinge {
                (p.body, Vector::ZERO, axis * effort)
            } else {
                (p.body, axis * effort, Vector::ZERO)
            });
            self.hold(1);
        }
        self.external_wrench = None;
        true
    }
}
