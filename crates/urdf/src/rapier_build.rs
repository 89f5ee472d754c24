//! URDF -> Rapier: one rigid body per group of fixed-joint-connected links, one reduced-coordinate
//! multibody for the whole tree.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rapier3d::dynamics::{
    GenericJointBuilder, JointAxesMask, JointAxis, MassProperties, Multibody, MultibodyDofCoupling,
    MultibodyJointHandle, MultibodyJointSet, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
};
use rapier3d::geometry::{ColliderBuilder, ColliderHandle, ColliderSet, InteractionGroups};
use rapier3d::math::{Pose, Real, Rotation, Vector};

use crate::error::UrdfError;
use crate::fk::JointValues;
use crate::mesh::read_stl_vertices;
use crate::model::{Geometry, JointKind, RobotDescription};

/// Options for [`RobotDescription::build_multibody`].
#[derive(Clone, Debug)]
pub struct BuildOptions {
    /// Armature (reflected rotor inertia, kg·m² or kg) added to every joint dof. Default 0.005,
    /// MuJoCo Menagerie's Piper value.
    pub armature: Real,
    /// Factor on the URDF `<dynamics damping>` of every joint. Default 1.
    pub damping_scale: Real,
    /// Factor on the URDF `<dynamics friction>` (dry friction) of every joint. Default 1.
    pub joint_friction_scale: Real,
    /// Collision groups of every robot collider. Default: rapier's default (group 1, filter all).
    pub collision_groups: InteractionGroups,
    /// Solver groups of every robot collider. Default: rapier's default.
    pub solver_groups: InteractionGroups,
    /// Contact friction coefficient of every robot collider. Default 1.
    pub friction: Real,
    /// Initial positions of actuated joints by name (rad or m); others start at 0, mimic joints
    /// follow their leader. An unknown name is an error.
    pub initial_positions: BTreeMap<String, f64>,
    /// Mass floor for a dynamic body whose links carry no mass (kg). Default 1e-3.
    pub min_mass: Real,
    /// Floor on the principal moments of inertia of a dynamic body (kg·m²). Default 1e-7.
    pub min_inertia: Real,
    /// Whether bodies may sleep. Default `false` (a robot under control should never sleep).
    pub can_sleep: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            armature: 0.005,
            damping_scale: 1.0,
            joint_friction_scale: 1.0,
            collision_groups: InteractionGroups::default(),
            solver_groups: InteractionGroups::default(),
            friction: 1.0,
            initial_positions: BTreeMap::new(),
            min_mass: 1e-3,
            min_inertia: 1e-7,
            can_sleep: false,
        }
    }
}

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
    coord_axis: usize,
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

fn iso_to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as Real, t.y as Real, t.z as Real),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
    )
}

/// A rotation taking +x to `axis` (the free axis of rapier's revolute/prismatic joints is x).
fn x_to_axis(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = -x: any half turn about an axis orthogonal to x.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Body-level mass properties: links merged into one body summed about their common COM.
struct MassSum {
    mass: f64,
    first_moment: Vector3<f64>,
    // Second moment about the body origin: sum of (I_i + m_i (|c|^2 E - c c^T)).
    inertia_origin: Matrix3<f64>,
}

impl MassSum {
    fn new() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            inertia_origin: Matrix3::zeros(),
        }
    }

    fn add(&mut self, mass: f64, com: Vector3<f64>, inertia_com: Matrix3<f64>) {
        self.mass += mass;
        self.first_moment += com * mass;
        self.inertia_origin +=
            inertia_com + (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * mass;
    }

    fn to_rapier(&self, min_mass: f64, min_inertia: f64) -> MassProperties {
        let (mass, com, inertia) = if self.mass > 0.0 {
            let com = self.first_moment / self.mass;
            let shift =
                (Matrix3::identity() * com.norm_squared() - com * com.transpose()) * self.mass;
            (self.mass, com, self.inertia_origin - shift)
        } else {
            (0.0, Vector3::zeros(), Matrix3::zeros())
        };
        let mass = mass.max(min_mass);
        let eig = inertia.symmetric_eigen();
        let mut frame = eig.eigenvectors;
        if frame.determinant() < 0.0 {
            frame.column_mut(2).neg_mut();
        }
        let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(frame));
        let q = rot.quaternion();
        let principal = eig.eigenvalues.map(|e| e.max(min_inertia));
        MassProperties::with_principal_inertia_frame(
            Vector::new(com.x as Real, com.y as Real, com.z as Real),
            mass as Real,
            Vector::new(
                principal[0] as Real,
                principal[1] as Real,
                principal[2] as Real,
            ),
            Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
        )
    }
}

fn collider_for(
    link: &str,
    geometry: &Geometry,
) -> Result<(ColliderBuilder, Isometry3<f64>), UrdfError> {
    // rapier's cylinders are along y; URDF's cylinders and capsules are along z.
    let y_to_z = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    Ok(match geometry {
        Geometry::Box { size } => (
            ColliderBuilder::cuboid(
                (size.x / 2.0) as Real,
                (size.y / 2.0) as Real,
                (size.z / 2.0) as Real,
            ),
            Isometry3::identity(),
        ),
        Geometry::Cylinder { radius, length } => (
            ColliderBuilder::cylinder((length / 2.0) as Real, *radius as Real),
            y_to_z,
        ),
        Geometry::Capsule { radius, length } => (
            ColliderBuilder::capsule_z((length / 2.0) as Real, *radius as Real),
            Isometry3::identity(),
        ),
        Geometry::Sphere { radius } => (
            ColliderBuilder::ball(*radius as Real),
            Isometry3::identity(),
        ),
        Geometry::Mesh { path, scale, .. } => {
            let bytes = std::fs::read(path).map_err(|_| UrdfError::MissingMesh {
                link: link.to_string(),
                path: path.clone(),
            })?;
            let bad = |reason: String| UrdfError::BadMesh {
                link: link.to_string(),
                path: path.clone(),
                reason,
            };
            let vertices = read_stl_vertices(&bytes).map_err(|e| bad(e.0))?;
            let points: Vec<Vector> = vertices
                .iter()
                .filter(|p| p.iter().all(|c| c.is_finite()))
                .map(|p| {
                    Vector::new(
                        p[0] * scale.x as Real,
                        p[1] * scale.y as Real,
                        p[2] * scale.z as Real,
                    )
                })
                .collect();
            if points.len() < 4 {
                return Err(bad(format!("only {} usable vertices", points.len())));
            }
            // parry's hull computation is not guaranteed panic-free on degenerate point clouds;
            // a panic here becomes an error like any other bad mesh.
            let hull = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                ColliderBuilder::convex_hull(&points)
            }))
            .map_err(|_| bad("convex hull computation failed".to_string()))?;
            let builder = hull.ok_or_else(|| bad("degenerate convex hull".to_string()))?;
            (builder, Isometry3::identity())
        }
    })
}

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
    ///   (`damping_scale` x URDF damping), armature (`options.armature`) and dry friction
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
                mb.armature_mut()[dof_index] = options.armature;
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

/// Largest magnitude accepted for a simulated quantity: rapier works in f32, and values this
/// large (m, kg, kg·m²) are certainly unit mistakes.
const MAX_MAGNITUDE: f64 = 1e9;

impl RobotDescription {
    fn check_f32_range(&self) -> Result<(), UrdfError> {
        let check = |element: String, field: &str, values: &[f64]| {
            if values.iter().all(|v| v.abs() <= MAX_MAGNITUDE) {
                Ok(())
            } else {
                Err(UrdfError::InvalidValue {
                    element,
                    field: field.to_string(),
                    reason: format!("magnitude above {MAX_MAGNITUDE:e}, too large to simulate"),
                })
            }
        };
        for link in self.links() {
            let element = || format!("link '{}'", link.name);
            if let Some(i) = &link.inertial {
                check(element(), "inertial.mass", &[i.mass])?;
                check(
                    element(),
                    "inertial.origin.xyz",
                    i.origin.translation.vector.as_slice(),
                )?;
                check(element(), "inertial.inertia", i.inertia.as_slice())?;
            }
            for (k, c) in link.collisions.iter().enumerate() {
                let field = format!("collision[{k}]");
                check(element(), &field, c.origin.translation.vector.as_slice())?;
                let dims: Vec<f64> = match &c.geometry {
                    Geometry::Box { size } => size.as_slice().to_vec(),
                    Geometry::Cylinder { radius, length }
                    | Geometry::Capsule { radius, length } => {
                        vec![*radius, *length]
                    }
                    Geometry::Sphere { radius } => vec![*radius],
                    Geometry::Mesh { scale, .. } => scale.as_slice().to_vec(),
                };
                check(element(), &field, &dims)?;
            }
        }
        for joint in self.joints() {
            let element = format!("joint '{}'", joint.name);
            check(
                element,
                "origin.xyz",
                joint.origin.translation.vector.as_slice(),
            )?;
        }
        Ok(())
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merged_mass_uses_the_parallel_axis_theorem() {
        // Two 1 kg points at x = +-1: COM at 0, I = diag(0, 2, 2).
        let mut sum = MassSum::new();
        sum.add(1.0, Vector3::new(1.0, 0.0, 0.0), Matrix3::zeros());
        sum.add(1.0, Vector3::new(-1.0, 0.0, 0.0), Matrix3::zeros());
        let mp = sum.to_rapier(1e-3, 1e-7);
        assert!((mp.mass() - 2.0).abs() < 1e-6);
        assert!(mp.local_com.length() < 1e-6);
        let i = mp.reconstruct_inertia_matrix();
        assert!((i.x_axis.x - 1e-7).abs() < 1e-6, "floored, not zero");
        assert!((i.y_axis.y - 2.0).abs() < 1e-5 && (i.z_axis.z - 2.0).abs() < 1e-5);
    }

    #[test]
    fn x_to_axis_maps_x_onto_any_axis() {
        for axis in [
            Vector3::x(),
            -Vector3::x(),
            Vector3::z(),
            Vector3::new(0.0, -1.0, 1.0),
        ] {
            let axis = axis.normalize();
            let r = x_to_axis(&axis);
            assert!((r * Vector3::x() - axis).norm() < 1e-12, "{axis:?}");
        }
    }
}
