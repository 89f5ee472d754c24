//! Every malformed-URDF case returns a typed error that names the element; nothing panics.

mod common;

use std::path::Path;

use common::Rng;
use phaselora_urdf::{BuildOptions, RobotDescription, UrdfError};
use rapier3d::prelude::*;

const LINK: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

/// A robot from `links` (names) and raw joint XML.
fn robot(links: &[&str], joints: &str) -> String {
    let mut s = String::from("<robot name=\"t\">");
    for l in links {
        s += &format!("<link name=\"{l}\">{LINK}</link>");
    }
    s += joints;
    s += "</robot>";
    s
}

fn revolute(name: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn parse(xml: &str) -> Result<RobotDescription, UrdfError> {
    RobotDescription::from_str(xml, Path::new("/nonexistent-dir"))
}

fn err(xml: &str) -> UrdfError {
    match parse(xml) {
        Ok(_) => panic!("expected an error for:\n{xml}"),
        Err(e) => e,
    }
}

#[test]
fn missing_parent_link() {
    let e = err(&robot(&["a", "b"], &revolute("j1", "nope", "b")));
    assert!(
        matches!(&e, UrdfError::MissingLink { joint, role: "parent", link } if joint == "j1" && link == "nope"),
        "{e:?}"
    );
    assert!(e.to_string().contains("joint 'j1'"));
}

#[test]
fn missing_child_link() {
    let e = err(&robot(&["a"], &revolute("j1", "a", "ghost")));
    assert!(
        matches!(&e, UrdfError::MissingLink { joint, role: "child", link } if joint == "j1" && link == "ghost"),
        "{e:?}"
    );
}

#[test]
fn cycle_without_root() {
    let joints = revolute("j1", "a", "b") + &revolute("j2", "b", "a");
    let e = err(&robot(&["a", "b"], &joints));
    assert!(
        matches!(&e, UrdfError::Cycle { links } if links == &["a", "b"]),
        "{e:?}"
    );
}

#[test]
fn cycle_beside_a_root() {
    let joints = revolute("j0", "r", "x") + &revolute("j1", "a", "b") + &revolute("j2", "b", "a");
    let e = err(&robot(&["r", "x", "a", "b"], &joints));
    assert!(
        matches!(&e, UrdfError::Cycle { links } if links == &["a", "b"]),
        "{e:?}"
    );
}

#[test]
fn link_with_two_parents() {
    let joints = revolute("j1", "a", "c") + &revolute("j2", "b", "c") + &revolute("j3", "a", "b");
    let e = err(&robot(&["a", "b", "c"], &joints));
    assert!(
        matches!(&e, UrdfError::MultipleParents { link, joints } if link == "c" && joints.len() == 2),
        "{e:?}"
    );
}

#[test]
fn several_roots() {
    let e = err(&robot(&["a", "b"], ""));
    assert!(
        matches!(&e, UrdfError::MultipleRoots { roots } if roots == &["a", "b"]),
        "{e:?}"
    );
}

#[test]
fn unknown_joint_type_names_the_joint() {
    let j = r#"<joint name="elbow" type="ball"><parent link="a"/><child link="b"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::UnknownJointType { joint, kind } if joint == "elbow" && kind == "ball"),
        "{e:?}"
    );
    assert!(e.to_string().contains("joint 'elbow'"));
}

#[test]
fn unsupported_joint_type_names_the_joint() {
    let j = r#"<joint name="free" type="floating"><parent link="a"/><child link="b"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::UnsupportedJointType { joint, kind } if joint == "free" && kind == "floating"),
        "{e:?}"
    );
}

#[test]
fn non_finite_joint_origin() {
    let j = r#"<joint name="j1" type="fixed"><origin xyz="0 nan 0"/><parent link="a"/><child link="b"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::NonFinite { element, field, .. } if element == "joint 'j1'" && field == "origin.xyz"),
        "{e:?}"
    );
}

#[test]
fn non_finite_mass() {
    let xml = r#"<robot name="t"><link name="a"><inertial><mass value="inf"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#;
    let e = err(xml);
    assert!(
        matches!(&e, UrdfError::NonFinite { element, field, .. } if element == "link 'a'" && field == "inertial.mass.value"),
        "{e:?}"
    );
    assert!(e.to_string().contains("link 'a'"));
}

#[test]
fn unparsable_number() {
    let j = r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="one" effort="1" velocity="1"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::InvalidNumber { element, field, .. } if element == "joint 'j1'" && field == "limit.upper"),
        "{e:?}"
    );
}

#[test]
fn wrong_vector_length() {
    let xml = r#"<robot name="t"><link name="a"><collision><origin xyz="0 0"/>
        <geometry><sphere radius="0.1"/></geometry></collision></link></robot>"#;
    let e = err(xml);
    assert!(
        matches!(&e, UrdfError::InvalidNumber { element, field, .. } if element == "link 'a'" && field == "collision.origin.xyz"),
        "{e:?}"
    );
}

#[test]
fn negative_mass() {
    let xml = r#"<robot name="t"><link name="a"><inertial><mass value="-1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#;
    let e = err(xml);
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "link 'a'" && field == "inertial.mass"),
        "{e:?}"
    );
}

#[test]
fn inertia_not_positive_definite() {
    let xml = r#"<robot name="t"><link name="a"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="-1"/></inertial></link></robot>"#;
    let e = err(xml);
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "link 'a'" && field == "inertial.inertia"),
        "{e:?}"
    );
}

#[test]
fn inertia_violating_triangle_inequality() {
    let xml = r#"<robot name="t"><link name="a"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link></robot>"#;
    assert!(matches!(err(xml), UrdfError::InvalidValue { .. }));
}

#[test]
fn limits_reversed() {
    let j = r#"<joint name="j1" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
        <limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "joint 'j1'" && field == "limit"),
        "{e:?}"
    );
}

#[test]
fn zero_axis() {
    let j = r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "joint 'j1'" && field == "axis.xyz"),
        "{e:?}"
    );
}

#[test]
fn negative_geometry_size() {
    let xml = r#"<robot name="t"><link name="a"><collision><geometry><box size="0.1 -0.1 0.1"/></geometry>
        </collision></link></robot>"#;
    let e = err(xml);
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "link 'a'" && field == "collision[0].geometry.box.size"),
        "{e:?}"
    );
}

#[test]
fn negative_damping() {
    let j = r#"<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <dynamics damping="-0.1"/></joint>"#;
    let e = err(&robot(&["a", "b"], j));
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "joint 'j1'" && field == "dynamics.damping"),
        "{e:?}"
    );
}

#[test]
fn missing_mesh_file_names_link_and_path() {
    let xml = r#"<robot name="t"><link name="hand"><collision><geometry><mesh filename="meshes/hand.stl"/>
        </geometry></collision></link></robot>"#;
    let e = err(xml);
    match &e {
        UrdfError::MissingMesh { link, path } => {
            assert_eq!(link, "hand");
            assert_eq!(path, Path::new("/nonexistent-dir/meshes/hand.stl"));
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("link 'hand'"));
}

#[test]
fn mimic_of_unknown_joint() {
    let j = revolute("j1", "a", "b")
        + r#"<joint name="j2" type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="nobody"/></joint>"#;
    let e = err(&robot(&["a", "b", "c"], &j));
    assert!(
        matches!(&e, UrdfError::InvalidMimic { joint, leader, .. } if joint == "j2" && leader == "nobody"),
        "{e:?}"
    );
}

#[test]
fn mimic_of_a_fixed_joint() {
    let j = r#"<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="revolute"><parent link="a"/><child link="c"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1"/></joint>"#;
    let e = err(&robot(&["a", "b", "c"], j));
    assert!(
        matches!(&e, UrdfError::InvalidMimic { joint, .. } if joint == "j2"),
        "{e:?}"
    );
}

#[test]
fn duplicate_names() {
    let e = err(&robot(&["a", "a"], ""));
    assert!(
        matches!(&e, UrdfError::DuplicateLink { link } if link == "a"),
        "{e:?}"
    );
    let joints = revolute("j", "a", "b") + &revolute("j", "a", "c");
    let e = err(&robot(&["a", "b", "c"], &joints));
    assert!(
        matches!(&e, UrdfError::DuplicateJoint { joint } if joint == "j"),
        "{e:?}"
    );
}

#[test]
fn empty_and_broken_documents() {
    assert!(matches!(err(r#"<robot name="t"/>"#), UrdfError::NoLinks));
    assert!(matches!(
        err("<robot name=\"t\"><link name=\"a\">"),
        UrdfError::Xml { .. }
    ));
    assert!(matches!(err("not xml at all"), UrdfError::Xml { .. }));
    assert!(matches!(err(""), UrdfError::Xml { .. }));
}

#[test]
fn unreadable_file() {
    let e = RobotDescription::from_file("/nonexistent-dir/robot.urdf").unwrap_err();
    assert!(matches!(e, UrdfError::Io { .. }));
}

#[test]
fn corrupt_mesh_is_reported_at_build_time() {
    let dir = std::env::temp_dir().join(format!("phaselora-urdf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.stl"), b"definitely not an stl").unwrap();
    let xml = r#"<robot name="t"><link name="a"><collision><geometry><mesh filename="bad.stl"/>
        </geometry></collision></link></robot>"#;
    let robot = RobotDescription::from_str(xml, &dir).unwrap();
    let mut world = PhysicsWorld::new();
    let e = robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            Pose::IDENTITY,
            &BuildOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(&e, UrdfError::BadMesh { link, .. } if link == "a"),
        "{e:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Mutated and truncated copies of the Piper twin: every one parses or fails, none panics.
#[test]
fn mutations_never_panic() {
    let text = std::fs::read_to_string(phaselora_urdf::piper_urdf_path()).unwrap();
    let bytes = text.as_bytes();
    let junk: [&str; 14] = [
        "<",
        ">",
        "\"",
        "nan",
        "-1",
        "inf",
        "x",
        "/>",
        "</link>",
        " ",
        "1e400",
        "1e39",
        "0",
        "type=\"ball\"",
    ];
    let mut rng = Rng::new(99);
    let mut outcomes = [0usize; 2];
    for i in 0..1500 {
        let mut s: Vec<u8> = bytes.to_vec();
        if i % 3 == 0 {
            s.truncate((rng.next_u64() as usize) % bytes.len());
        } else {
            for _ in 0..1 + rng.next_u64() % 3 {
                let at = (rng.next_u64() as usize) % s.len();
                let len = ((rng.next_u64() % 8) as usize).min(s.len() - at);
                let j = junk[(rng.next_u64() as usize) % junk.len()].as_bytes();
                s.splice(at..at + len, j.iter().copied());
            }
        }
        let xml = String::from_utf8_lossy(&s).into_owned();
        let result = std::panic::catch_unwind(|| {
            let dir = phaselora_urdf::piper_urdf_path();
            let parsed = RobotDescription::from_str(&xml, dir.parent().unwrap());
            if let Ok(robot) = &parsed {
                let mut world = PhysicsWorld::new();
                let _ = robot.build_multibody(
                    &mut world.bodies,
                    &mut world.colliders,
                    &mut world.multibody_joints,
                    Pose::IDENTITY,
                    &BuildOptions::default(),
                );
                let _ = robot.forward_kinematics(&[("joint1", 0.5)]);
            }
            parsed.is_ok()
        });
        match result {
            Ok(ok) => outcomes[ok as usize] += 1,
            Err(_) => panic!("panicked on mutation {i}:\n{xml}"),
        }
    }
    println!(
        "mutations: {} rejected, {} accepted",
        outcomes[0], outcomes[1]
    );
    assert!(outcomes[0] > 0);
}

#[test]
fn values_too_large_for_f32_are_rejected_at_build_time() {
    let xml = r#"<robot name="t"><link name="a"/><link name="b"><inertial><mass value="1e20"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
        <joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint></robot>"#;
    let robot = parse(xml).unwrap();
    let mut world = PhysicsWorld::new();
    let e = robot
        .build_multibody(
            &mut world.bodies,
            &mut world.colliders,
            &mut world.multibody_joints,
            Pose::IDENTITY,
            &BuildOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(&e, UrdfError::InvalidValue { element, field, .. } if element == "link 'b'" && field == "inertial.mass"),
        "{e:?}"
    );
}
