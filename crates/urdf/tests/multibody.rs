//! `build_multibody` on the Piper twin: poses, dof layout, mass properties, mimic coupling.

mod common;

use std::collections::BTreeMap;

use common::{Rng, random_arm_q, to_iso, twin};
use phaselora_urdf::{BuildOptions, LoadedRobot, RobotDescription, UrdfError};
use rapier3d::prelude::*;

fn base_pose() -> Pose {
    Pose::from_parts(
        Vector::new(0.3, -0.2, 0.75),
        Rotation::from_axis_angle(Vector::Z, 0.7),
    )
}

fn build(
    robot: &RobotDescription,
    world: &mut PhysicsWorld,
    options: &BuildOptions,
) -> LoadedRobot {
    robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            base_pose(),
            options,
        )
        .expect("build")
}

#[test]
fn dof_layout_and_frames() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    let loaded = build(&robot, &mut world, &BuildOptions::default());
    let names: Vec<&str> = loaded.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "joint1",
            "joint2",
            "joint3",
            "joint4",
            "joint5",
            "joint6",
            "gripper_joint1",
            "gripper_joint2"
        ]
    );
    for (i, j) in loaded.joints.iter().enumerate() {
        assert_eq!(j.dof_index, i, "{}", j.name);
        assert_eq!(j.multibody_link_id, i + 1, "{}", j.name);
    }
    let mb = loaded.multibody(&world.multibody_joints).unwrap();
    assert_eq!(mb.ndofs(), 8);
    assert!(!mb.self_contacts_enabled());
    assert_eq!(mb.couplings().len(), 1);
    assert_eq!(
        loaded.joint("gripper_joint2").unwrap().mimic_of.as_deref(),
        Some("gripper_joint1")
    );
    // 9 bodies: base, link1..link6 (carrying gripper_base, grasp_site, camera_mount), 2 fingers.
    assert_eq!(world.bodies.len(), 9);
    let link6 = loaded.link("link6").unwrap().body;
    for merged in ["gripper_base", "grasp_site", "camera_mount"] {
        assert_eq!(loaded.frame(merged).unwrap().body, link6, "{merged}");
    }
    let grasp = loaded.frame("grasp_site").unwrap().local;
    assert!((grasp.translation - Vector::new(0.0, 0.0, 0.1058)).length() < 1e-6);
    // Per-dof parameters from the URDF and the options.
    assert!((mb.armature()[0] - 0.005).abs() < 1e-9);
    assert!((mb.damping()[1] - 0.1).abs() < 1e-7);
    assert!((mb.frictions()[2] - 0.1).abs() < 1e-7);
}

#[test]
fn masses_come_from_the_urdf_only() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    let loaded = build(&robot, &mut world, &BuildOptions::default());
    let mass = |link: &str| world.bodies[loaded.link(link).unwrap().body].mass();
    assert!((mass("link2") - 1.16).abs() < 1e-5);
    // link6 carries the gripper body (fixed joint): 0.007 + 0.45 kg.
    assert!((mass("link6") - 0.457).abs() < 1e-5);
    assert!((mass("gripper_link1") - 0.025).abs() < 1e-6);
    let total: f32 = world
        .bodies
        .iter()
        .filter(|(_, b)| b.is_dynamic())
        .map(|(_, b)| b.mass())
        .sum();
    assert!((total - 3.64).abs() < 1e-4, "moving mass {total}");
    for (_, c) in world.colliders.iter() {
        assert_eq!(c.density(), 0.0);
    }
}

#[test]
fn body_poses_match_forward_kinematics_for_random_configurations() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    let loaded = build(&robot, &mut world, &BuildOptions::default());
    let base = to_iso(&base_pose());
    let mut rng = Rng::new(42);
    let (mut max_pos, mut max_ang) = (0.0f64, 0.0f64);
    for _ in 0..300 {
        let q = random_arm_q(&mut rng, &robot);
        loaded.set_joint_positions_by_name(&mut world.bodies, &mut world.multibody_joints, &q);
        let fk = robot.forward_kinematics(&q);
        for (name, frame) in &loaded.frames {
            let sim = to_iso(&frame.world_pose(&world.bodies).unwrap());
            let expected = base * fk[name];
            max_pos = max_pos.max((sim.translation.vector - expected.translation.vector).norm());
            max_ang = max_ang.max(sim.rotation.angle_to(&expected.rotation));
        }
        // Read back, mimic included.
        let back = loaded.joint_positions(&world.multibody_joints);
        for (j, v) in loaded.joints.iter().zip(&back) {
            let want = robot.resolve_joint_positions(&q)[&j.name];
            assert!((*v as f64 - want).abs() < 1e-5, "{}: {v} vs {want}", j.name);
        }
        assert!(
            loaded
                .joint_velocities(&world.multibody_joints)
                .iter()
                .all(|v| *v == 0.0)
        );
    }
    println!(
        "multibody vs FK: max {:.3e} m, {:.3e} rad",
        max_pos, max_ang
    );
    assert!(max_pos < 1e-4, "{max_pos} m");
    assert!(max_ang < 1e-3, "{max_ang} rad");
}

#[test]
fn set_joint_positions_by_vector_matches_by_name() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    let loaded = build(&robot, &mut world, &BuildOptions::default());
    let q = [0.3, 1.2, -0.8, 0.2, -0.5, 1.0, 0.02, 0.0];
    loaded.set_joint_positions(&mut world.bodies, &mut world.multibody_joints, &q);
    let back = loaded.joint_positions(&world.multibody_joints);
    for k in 0..7 {
        assert!((back[k] - q[k]).abs() < 1e-6);
    }
    assert!(
        (back[7] + 0.02).abs() < 1e-6,
        "mimic entry follows its leader"
    );
}

#[test]
fn initial_positions_are_applied_and_checked() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    let mut options = BuildOptions {
        initial_positions: BTreeMap::from([
            ("joint2".to_string(), 1.57),
            ("joint3".to_string(), -1.3485),
            ("gripper_joint1".to_string(), 0.03),
        ]),
        ..Default::default()
    };
    let loaded = build(&robot, &mut world, &options);
    let q = loaded.joint_positions(&world.multibody_joints);
    assert!((q[1] - 1.57).abs() < 1e-6 && (q[2] + 1.3485).abs() < 1e-6);
    assert!((q[6] - 0.03).abs() < 1e-6 && (q[7] + 0.03).abs() < 1e-6);
    let flange = to_iso(
        &loaded
            .frame("link6")
            .unwrap()
            .world_pose(&world.bodies)
            .unwrap(),
    );
    let expected =
        to_iso(&base_pose()) * robot.forward_kinematics(&options.initial_positions)["link6"];
    assert!((flange.translation.vector - expected.translation.vector).norm() < 1e-5);

    options
        .initial_positions
        .insert("gripper_joint2".into(), 0.0);
    let mut world = PhysicsWorld::new();
    let err = robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            base_pose(),
            &options,
        )
        .unwrap_err();
    assert!(matches!(err, UrdfError::UnknownJoint { ref joint } if joint == "gripper_joint2"));
}

#[test]
fn mimic_coupling_holds_while_the_finger_is_driven() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 500.0;
    let options = BuildOptions {
        initial_positions: BTreeMap::from([
            ("joint2".to_string(), 1.57),
            ("joint3".to_string(), -1.3485),
        ]),
        ..Default::default()
    };
    let loaded = build(&robot, &mut world, &options);
    let hold = loaded.joint_positions(&world.multibody_joints);
    {
        let mb = loaded.multibody_mut(&mut world.multibody_joints).unwrap();
        for (j, target) in loaded.joints.iter().zip(&hold) {
            let (axis, target, kp, kd) = match j.name.as_str() {
                "gripper_joint1" => (JointAxis::LinX, 0.03, 400.0, 20.0),
                "gripper_joint2" => continue,
                _ => (JointAxis::AngX, *target, 2000.0, 50.0),
            };
            let link = mb.link_mut(j.multibody_link_id).unwrap();
            link.joint.data.set_motor_position(axis, target, kp, kd);
        }
    }
    let i1 = loaded.joint_index("gripper_joint1").unwrap();
    let i2 = loaded.joint_index("gripper_joint2").unwrap();
    let mut max_violation = 0.0f32;
    for _ in 0..1000 {
        world.step();
        let q = loaded.joint_positions(&world.multibody_joints);
        max_violation = max_violation.max((q[i2] + q[i1]).abs());
    }
    let q = loaded.joint_positions(&world.multibody_joints);
    println!(
        "finger q1 {:.5}, q2 {:.5}, max |q2 + q1| {max_violation:.2e}",
        q[i1], q[i2]
    );
    assert!((q[i1] - 0.03).abs() < 2e-3, "finger reached {}", q[i1]);
    assert!(max_violation < 1e-3, "coupling violated by {max_violation}");
    // The pads moved apart symmetrically about the grasp site.
    let p1 = loaded
        .frame("gripper_link1")
        .unwrap()
        .world_pose(&world.bodies)
        .unwrap();
    let p2 = loaded
        .frame("gripper_link2")
        .unwrap()
        .world_pose(&world.bodies)
        .unwrap();
    let site = loaded
        .frame("grasp_site")
        .unwrap()
        .world_pose(&world.bodies)
        .unwrap();
    let mid = (p1.translation + p2.translation) * 0.5;
    let off_axis = (site.inverse() * Pose::from_translation(mid)).translation;
    assert!(off_axis.y.abs() < 1e-3, "{off_axis:?}");
}

#[test]
fn limp_arm_falls_onto_its_limits_without_blowing_up() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 500.0;
    let options = BuildOptions {
        initial_positions: BTreeMap::from([
            ("joint2".to_string(), 1.57),
            ("joint3".to_string(), -1.3485),
            ("joint5".to_string(), 0.5),
        ]),
        ..Default::default()
    };
    let loaded = build(&robot, &mut world, &options);
    for _ in 0..1000 {
        world.step();
    }
    let q = loaded.joint_positions(&world.multibody_joints);
    let v = loaded.joint_velocities(&world.multibody_joints);
    for ((j, q), v) in loaded.joints.iter().zip(&q).zip(&v) {
        assert!(q.is_finite() && v.is_finite(), "{}: q {q} v {v}", j.name);
        let slack = 0.05;
        assert!(
            (*q as f64) >= j.lower - slack && (*q as f64) <= j.upper + slack,
            "{} at {q} outside [{}, {}]",
            j.name,
            j.lower,
            j.upper
        );
    }
    // The base never moves.
    let base = world.bodies[loaded.root_body].position();
    assert!((base.translation - base_pose().translation).length() < 1e-6);
}

#[test]
fn held_arm_stays_put_under_gravity() {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 500.0;
    let options = BuildOptions {
        initial_positions: BTreeMap::from([
            ("joint2".to_string(), 1.57),
            ("joint3".to_string(), -1.3485),
        ]),
        ..Default::default()
    };
    let loaded = build(&robot, &mut world, &options);
    let hold = loaded.joint_positions(&world.multibody_joints);
    let site0 = loaded
        .frame("grasp_site")
        .unwrap()
        .world_pose(&world.bodies)
        .unwrap();
    {
        let mb = loaded.multibody_mut(&mut world.multibody_joints).unwrap();
        for (j, target) in loaded.joints.iter().zip(&hold) {
            if j.mimic_of.is_some() {
                continue;
            }
            let axis = if j.kind == phaselora_urdf::JointKind::Prismatic {
                JointAxis::LinX
            } else {
                JointAxis::AngX
            };
            let link = mb.link_mut(j.multibody_link_id).unwrap();
            link.joint
                .data
                .set_motor_position(axis, *target, 50000.0, 100.0);
        }
    }
    for _ in 0..1000 {
        world.step();
    }
    let site = loaded
        .frame("grasp_site")
        .unwrap()
        .world_pose(&world.bodies)
        .unwrap();
    let drift = (site.translation - site0.translation).length();
    println!("grasp site drift with stiff joint motors over 2 s: {drift:.2e} m");
    assert!(drift.is_finite() && drift < 3e-3, "{drift} m");
}

/// Runs 1 s at 500 Hz from a bent pose, applying `scale` times the URDF gravity compensation as
/// joint efforts every step; returns the largest joint drift (rad or m).
fn gravity_hold_drift(scale: f64) -> f32 {
    let robot = twin();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, -9.81);
    world.integration_parameters.dt = 1.0 / 500.0;
    let q0 = BTreeMap::from([
        ("joint1".to_string(), 0.4),
        ("joint2".to_string(), 1.2),
        ("joint3".to_string(), -0.9),
        ("joint4".to_string(), 0.5),
        ("joint5".to_string(), 0.6),
        ("joint6".to_string(), -0.3),
        ("gripper_joint1".to_string(), 0.02),
    ]);
    let options = BuildOptions {
        initial_positions: q0,
        joint_friction_scale: 0.0,
        ..Default::default()
    };
    let loaded = build(&robot, &mut world, &options);
    let start = loaded.joint_positions(&world.multibody_joints);
    // Gravity in the root frame: the base is rotated about the world z only.
    let g_root = nalgebra::Vector3::new(0.0, 0.0, -9.81);
    for _ in 0..500 {
        loaded.reset_applied_forces(&mut world.bodies);
        if scale != 0.0 {
            let q: Vec<(String, f64)> = loaded
                .joints
                .iter()
                .zip(loaded.joint_positions(&world.multibody_joints))
                .map(|(j, v)| (j.name.clone(), v as f64))
                .collect();
            let tau = robot.gravity_compensation(&q, g_root);
            let tau: Vec<f32> = loaded
                .joints
                .iter()
                .map(|j| (scale * tau[&j.name]) as f32)
                .collect();
            loaded.apply_joint_efforts(&mut world.bodies, &tau);
        }
        world.step();
    }
    let end = loaded.joint_positions(&world.multibody_joints);
    start
        .iter()
        .zip(&end)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max)
}

#[test]
fn urdf_gravity_compensation_holds_the_simulated_arm() {
    let held = gravity_hold_drift(1.0);
    let under = gravity_hold_drift(0.95);
    let fallen = gravity_hold_drift(0.0);
    println!(
        "max joint drift over 1 s: {held:.2e} compensated, {under:.2e} at 95 %, {fallen:.2e} without"
    );
    assert!(
        fallen > 0.1,
        "without compensation the arm must fall ({fallen})"
    );
    assert!(under > 1e-2, "5 % under-compensation must show ({under})");
    assert!(held < 1e-4, "compensated drift {held}");
}
