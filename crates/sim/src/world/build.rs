//! Scene -> Rapier bodies: table, fixtures (static and articulated), objects and the robot.

use super::shapes::{Part, parts};
use super::{Articulation, FixtureBody, ObjectBody};
use crate::scene::{FixtureKind, FixtureSpec, ObjectSpec, TableSpec};
use crate::visual::pack_color;
use rapier3d::prelude::*;

/// Collision group of the robot's colliders.
pub(crate) const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of everything else (imported articulated fixtures: [`fixture_groups`]).
pub(crate) const WORLD_GROUP: Group = Group::GROUP_2;

pub(crate) fn world_groups() -> InteractionGroups {
    InteractionGroups::new(WORLD_GROUP, Group::ALL, InteractionTestMode::And)
}

/// Collision groups of the housing and moving parts of the `k`-th imported articulated fixture:
/// a group of their own (instead of [`WORLD_GROUP`]) that they do not collide with; everything
/// else (world colliders accept all groups, the robot all but its own) still collides with them. A part's
/// contacts with its own housing and with the fixture's other parts are disabled anyway (the
/// multibody's self contacts are off, the joint's contacts too); with the groups, Rapier's
/// broad phase never creates those pairs (a cabinet: ~570 pairs that the narrow phase would
/// visit and drop on every step). Contacts with everything else are unchanged. Groups 3-32
/// are used in turn; fixtures 30 apart share a group (their parts would not collide with each
/// other; no LIBERO scene has more than 4 articulated fixtures).
pub(crate) fn fixture_groups(k: usize) -> InteractionGroups {
    let own = Group::from_bits_truncate(1 << (2 + k % 30));
    InteractionGroups::new(own, Group::ALL ^ own, InteractionTestMode::And)
}

/// The table as a fixed box whose top face is at `top_height`; returns its collider.
pub(crate) fn table(world: &mut PhysicsWorld, t: &TableSpec) -> ColliderHandle {
    let body = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(
            0.0,
            0.0,
            t.top_height - 0.5 * t.size[2],
        )));
    let c = ColliderBuilder::cuboid(0.5 * t.size[0], 0.5 * t.size[1], 0.5 * t.size[2])
        .friction(t.friction)
        .collision_groups(world_groups())
        .user_data(pack_color(t.color));
    world
        .colliders
        .insert_with_parent(c, body, &mut world.bodies)
}

/// Friction of imported (MJCF) fixture geoms: LIBERO's assets all use `friction="0.95 ..."`.
pub(crate) const IMPORTED_FRICTION: f32 = 0.95;

#[allow(clippy::too_many_arguments)]
pub(crate) fn attach_parts(
    world: &mut PhysicsWorld,
    body: RigidBodyHandle,
    parts: Vec<Part>,
    mass: f32,
    friction: f32,
    color: [f32; 3],
    groups: InteractionGroups,
) -> Vec<ColliderHandle> {
    let total: f32 = parts
        .iter()
        .map(|p| p.volume)
        .sum::<f32>()
        .max(f32::MIN_POSITIVE);
    parts
        .into_iter()
        .map(|p| {
            let c = p
                .builder
                .mass(mass * p.volume / total)
                .friction(friction)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(groups)
                .user_data(pack_color(color));
            world
                .colliders
                .insert_with_parent(c, body, &mut world.bodies)
        })
        .collect()
}

/// A free object, body origin at its bottom centre.
pub(crate) fn object(world: &mut PhysicsWorld, spec: &ObjectSpec, pose: Pose) -> ObjectBody {
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .pose(pose)
            .linear_damping(0.0)
            .angular_damping(spec.angular_damping)
            .ccd_enabled(false),
    );
    let colliders = attach_parts(
        world,
        body,
        parts(&spec.shape, &spec.geoms),
        spec.mass,
        spec.friction,
        spec.color,
        world_groups(),
    );
    ObjectBody {
        name: spec.name.clone(),
        body,
        colliders,
    }
}

/// Adds a one-joint multibody rooted at the fixed housing, without contacts between the
/// housing and its moving part (they touch by design: a drawer in its slot, a knob on its base).
pub(crate) fn insert_articulation(
    world: &mut PhysicsWorld,
    housing: RigidBodyHandle,
    body: RigidBodyHandle,
    joint: impl Into<GenericJoint>,
) {
    if let Some(handle) = world
        .multibody_joints
        .insert(housing, body, joint.into(), true)
        && let Some((mb, _)) = world.multibody_joints.get_mut(handle)
    {
        mb.set_self_contacts_enabled(false);
    }
}

/// A fixture: its housing boxes on a fixed body, plus the moving part of an articulation on a
/// one-joint multibody rooted at the housing. `articulated_index` numbers the imported
/// articulated fixtures of the scene (their collision groups, [`fixture_groups`]).
pub(crate) fn fixture(
    world: &mut PhysicsWorld,
    spec: &FixtureSpec,
    table_top: f32,
    articulated_index: usize,
) -> FixtureBody {
    let frame = Pose::from_parts(
        Vector::new(
            spec.position[0],
            spec.position[1],
            table_top + spec.position[2],
        ),
        Rotation::from_axis_angle(Vector::Z, spec.yaw),
    );
    let housing = world.bodies.insert(RigidBodyBuilder::fixed().pose(frame));
    let groups = match spec.kind {
        FixtureKind::Articulated { .. } => fixture_groups(articulated_index),
        _ => world_groups(),
    };
    let mut colliders = Vec::new();
    let mut housing_part = |builder: ColliderBuilder, friction: f32| {
        let c = builder
            .friction(friction)
            .collision_groups(groups)
            .user_data(pack_color(spec.color));
        world
            .colliders
            .insert_with_parent(c, housing, &mut world.bodies)
    };
    for part in spec.geoms.iter().filter_map(super::shapes::geom_part) {
        colliders.push(housing_part(part.builder, IMPORTED_FRICTION));
    }
    for b in &spec.boxes {
        let c = ColliderBuilder::cuboid(0.5 * b.size[0], 0.5 * b.size[1], 0.5 * b.size[2])
            .translation(Vector::from(b.center));
        colliders.push(housing_part(c, 0.8));
    }
    let mut parts = Vec::new();
    let articulation = match &spec.kind {
        FixtureKind::Static => None,
        FixtureKind::Articulated { .. } => {
            for p in &spec.parts {
                let (body, cs) =
                    super::articulated::part(world, housing, frame, p, spec.color, groups);
                colliders.extend(cs);
                parts.push(body);
            }
            None
        }
        FixtureKind::Drawer {
            drawer_size: s,
            drawer_offset,
            travel,
            mass,
            damping,
            ..
        } => {
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(frame * Pose::from_translation(Vector::from(*drawer_offset))),
            );
            // An open-top tray: bottom, front (handle side, local -x), back and two sides.
            let w = 0.01f32;
            let boxes = [
                ([0.0, 0.0, -0.5 * s[2] + 0.5 * w], [s[0], s[1], w]),
                ([-0.5 * s[0] + 0.5 * w, 0.0, 0.0], [w, s[1], s[2]]),
                ([0.5 * s[0] - 0.5 * w, 0.0, 0.0], [w, s[1], s[2]]),
                ([0.0, -0.5 * s[1] + 0.5 * w, 0.0], [s[0], w, s[2]]),
                ([0.0, 0.5 * s[1] - 0.5 * w, 0.0], [s[0], w, s[2]]),
            ];
            let parts = boxes
                .iter()
                .map(|(c, z)| Part {
                    builder: ColliderBuilder::cuboid(0.5 * z[0], 0.5 * z[1], 0.5 * z[2])
                        .translation(Vector::from(*c)),
                    volume: z[0] * z[1] * z[2],
                })
                .collect();
            let shade = spec.color.map(|c| c * 0.8);
            colliders.extend(attach_parts(
                world,
                body,
                parts,
                *mass,
                0.8,
                shade,
                world_groups(),
            ));
            // The drawer slides out of the front face, along the fixture's local -x.
            let joint = PrismaticJointBuilder::new(-Vector::X)
                .local_anchor1(Vector::from(*drawer_offset))
                .local_anchor2(Vector::ZERO)
                .limits([0.0, *travel])
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, *damping);
            insert_articulation(world, housing, body, joint);
            Some(Articulation {
                body,
                axis: -Vector::X,
                revolute: false,
            })
        }
        FixtureKind::Knob {
            radius,
            height,
            offset,
            range,
            ..
        } => {
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(frame * Pose::from_translation(Vector::from(*offset))),
            );
            let part = Part {
                builder: ColliderBuilder::cylinder(0.5 * height, *radius)
                    .rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
                    .translation(Vector::new(0.0, 0.0, 0.5 * height)),
                volume: 1.0,
            };
            let shade = spec.color.map(|c| c * 0.5);
            colliders.extend(attach_parts(
                world,
                body,
                vec![part],
                0.05,
                0.9,
                shade,
                world_groups(),
            ));
            let joint = RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(Vector::from(*offset))
                .local_anchor2(Vector::ZERO)
                .limits(*range)
                .motor_model(MotorModel::ForceBased)
                .motor_velocity(0.0, 0.01);
            insert_articulation(world, housing, body, joint);
            Some(Articulation {
                body,
                axis: Vector::Z,
                revolute: true,
            })
        }
    };
    FixtureBody {
        name: spec.name.clone(),
        housing,
        colliders,
        articulation,
        parts,
    }
}
