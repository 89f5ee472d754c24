//! The loader on a hand-written URDF exercising every supported joint kind and geometry.

mod common;

use std::path::PathBuf;

use common::{Rng, to_iso};
use phaselora_urdf::{BuildOptions, Geometry, JointKind, RobotDescription};
use rapier3d::prelude::*;

/// A binary STL of the unit cube [0, 1]^3 (12 triangles).
fn cube_stl() -> Vec<u8> {
    let c = |i: usize| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32];
    let faces = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&12u32.to_le_bytes());
    for f in faces {
        for tri in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            b.extend_from_slice(&[0u8; 12]);
            for v in tri {
                for x in c(v) {
                    b.extend_from_slice(&x.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0, 0]);
        }
    }
    b
}

fn inertial(m: f64, com: &str) -> String {
    format!(
        r#"<inertial><origin xyz="{com}" rpy="0.1 0.2 0.3"/><mass value="{m}"/>
        <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.003" iyz="0" izz="0.004"/></inertial>"#
    )
}

/// `tag` keeps the temporary folders of concurrently running tests apart.
fn test_robot(tag: &str) -> (RobotDescription, TempDir) {
    let dir = std::env::temp_dir().join(format!(
        "phaselora-urdf-generic-{}-{tag}",
        std::process::id()
    ));
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("meshes/cube.stl"), cube_stl()).unwrap();
    let xml = format!(
        r#"<robot name="generic">
        <link name="base"><collision><geometry><cylinder radius="0.1" length="0.2"/></geometry></collision></link>
        <joint name="spin" type="continuous"><origin xyz="0 0 0.2"/><parent link="base"/><child link="arm"/>
          <axis xyz="0 1 1"/><dynamics damping="0.3" friction="0.05"/></joint>
        <link name="arm">{}<collision><origin xyz="0.1 0 0" rpy="0 1.5707963 0"/>
          <geometry><capsule radius="0.03" length="0.2"/></geometry></collision></link>
        <joint name="bracket_joint" type="fixed"><origin xyz="0.2 0 0" rpy="0.3 0 0"/><parent link="arm"/><child link="bracket"/></joint>
        <link name="bracket">{}<collision><geometry><mesh filename="package://whatever/meshes/cube.stl" scale="0.05 0.05 0.05"/></geometry></collision></link>
        <joint name="slide" type="prismatic"><origin xyz="0 0.05 0" rpy="0 0 0.5"/><parent link="bracket"/><child link="slider"/>
          <axis xyz="-1 0 0"/><limit lower="-0.1" upper="0.2" effort="5" velocity="1"/></joint>
        <link name="slider">{}<collision><geometry><sphere radius="0.02"/></geometry></collision>
          <collision><origin xyz="0 0 0.03"/><geometry><box size="0.02 0.03 0.04"/></geometry></collision></link>
        <joint name="tip_joint" type="revolute"><origin xyz="0 0 0.05" rpy="1 0 0"/><parent link="slider"/><child link="tip"/>
          <axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
        <link name="tip">{}</link>
        </robot>"#,
        inertial(0.5, "0.1 0 0"),
        inertial(0.2, "0.01 0.02 0.03"),
        inertial(0.1, "0 0 0.01"),
        inertial(0.05, "0 0 0"),
    );
    let robot = RobotDescription::from_str(&xml, &dir).unwrap();
    (robot, TempDir(dir))
}

/// Removes the test's temporary folder when dropped.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn description_accessors() {
    let (robot, dir) = test_robot("description_");
    let kinds: Vec<JointKind> = robot.joints().iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Continuous,
            JointKind::Fixed,
            JointKind::Prismatic,
            JointKind::Revolute
        ]
    );
    assert_eq!(robot.actuated_joints(), ["spin", "slide", "tip_joint"]);
    assert_eq!(robot.root_link().name, "base");
    let spin = robot.joint("spin").unwrap();
    assert!((spin.axis.norm() - 1.0).abs() < 1e-12 && spin.damping == 0.3);
    assert!(spin.limits.lower == f64::NEG_INFINITY && spin.limits.upper == f64::INFINITY);
    match &robot.link("bracket").unwrap().collisions[0].geometry {
        Geometry::Mesh { path, .. } => assert_eq!(path, &dir.0.join("meshes/cube.stl")),
        other => panic!("{other:?}"),
    }
    assert_eq!(robot.parent_joint("slider").unwrap().name, "slide");
    assert!((robot.total_mass() - 0.85).abs() < 1e-12);
}

#[test]
fn multibody_matches_fk_with_fixed_merging_and_odd_axes() {
    let (robot, _dir) = test_robot("multibody_ma");
    let mut world = PhysicsWorld::new();
    let base = Pose::from_parts(
        Vector::new(1.0, 2.0, 0.5),
        Rotation::from_axis_angle(Vector::X, 0.4),
    );
    let loaded = robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            base,
            &BuildOptions::default(),
        )
        .unwrap();
    // base, arm(+bracket), slider, tip.
    assert_eq!(world.bodies.len(), 4);
    assert_eq!(world.colliders.len(), 5);
    assert_eq!(
        loaded.frame("bracket").unwrap().body,
        loaded.frame("arm").unwrap().body
    );
    // arm + bracket inertials sum (0.5 + 0.2 kg).
    let arm_body = &world.bodies[loaded.link("arm").unwrap().body];
    assert!((arm_body.mass() - 0.7).abs() < 1e-6);
    let mb = loaded.multibody(&world.multibody_joints).unwrap();
    assert_eq!(mb.ndofs(), 3);
    assert!((mb.damping()[0] - 0.3).abs() < 1e-7 && (mb.frictions()[0] - 0.05).abs() < 1e-7);

    let mut rng = Rng::new(3);
    for _ in 0..200 {
        let q = [
            ("spin", rng.uniform(-6.0, 6.0)),
            ("slide", rng.uniform(-0.1, 0.2)),
            ("tip_joint", rng.uniform(-2.0, 2.0)),
        ];
        loaded.set_joint_positions_by_name(&mut world.bodies, &mut world.multibody_joints, &q);
        let fk = robot.forward_kinematics(&q);
        for (name, frame) in &loaded.frames {
            let sim = to_iso(&frame.world_pose(&world.bodies).unwrap());
            let expected = to_iso(&base) * fk[name];
            let dp = (sim.translation.vector - expected.translation.vector).norm();
            let dr = sim.rotation.angle_to(&expected.rotation);
            assert!(dp < 1e-4 && dr < 1e-3, "{name}: {dp} m {dr} rad at {q:?}");
        }
    }
}

#[test]
fn robot_without_movable_joints_builds_a_fixed_body() {
    let xml = r#"<robot name="t"><link name="a"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
        <joint name="f" type="fixed"><origin xyz="0 0 1"/><parent link="a"/><child link="b"/></joint>
        <link name="b"><collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>"#;
    let robot = RobotDescription::from_str(xml, std::path::Path::new(".")).unwrap();
    let mut world = PhysicsWorld::new();
    let loaded = robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            Pose::IDENTITY,
            &BuildOptions::default(),
        )
        .unwrap();
    assert!(loaded.root.is_none() && loaded.joints.is_empty());
    assert!(loaded.joint_positions(&world.multibody_joints).is_empty());
    assert_eq!(world.bodies.len(), 1);
    assert_eq!(world.colliders.len(), 2);
    world.step();
}

#[test]
fn joint_values_accept_maps_and_slices() {
    let (robot, _dir) = test_robot("joint_values");
    let from_slice = robot.forward_kinematics(&[("slide", 0.1), ("tip_joint", 0.5)]);
    let owned = vec![("slide".to_string(), 0.1), ("tip_joint".to_string(), 0.5)];
    let from_vec = robot.forward_kinematics(&owned);
    let map: std::collections::HashMap<&str, f64> = [("slide", 0.1), ("tip_joint", 0.5)].into();
    let from_map = robot.forward_kinematics(&map);
    let btree: std::collections::BTreeMap<String, f64> =
        [("slide".to_string(), 0.1), ("tip_joint".to_string(), 0.5)].into();
    let from_btree = robot.forward_kinematics(&btree);
    assert_eq!(from_slice, from_vec);
    assert_eq!(from_slice, from_map);
    assert_eq!(from_slice, from_btree);
    assert_eq!(from_slice.len(), robot.links().len());
}
