//! MJCF reader tests: geoms, masses, joints, sites, defaults; located errors.

use super::*;

const GOOD: &str = r#"<mujoco model="t"><compiler angle="radian"/>
<asset><material name="red" rgba="1 0 0 1"/></asset>
<default><default class="col"><geom group="0" density="100"/></default></default>
<worldbody><body><body name="object">
  <geom type="mesh" mesh="nothing" contype="0" conaffinity="0" group="1" material="red"/>
  <geom class="col" type="box" size="0.1 0.2 0.3" pos="0 0 0.3"/>
  <geom type="cylinder" size="0.05 0.1" mass="2" euler="1.5707963 0 0"/>
  <body name="door" pos="0.1 0 0"><joint name="hinge" type="hinge" axis="0 0 1" range="-1 0" damping="0.5"/>
<site name="region" type="box" size="0.1 0.1 0.1"/><geom type="capsule" size="0.01 0.05"/></body>
</body></body></worldbody></mujoco>"#;

#[test]
fn reads_collision_geoms_masses_joints_sites() {
    let m = parse(GOOD, Path::new("t.xml")).unwrap();
    let o = &m.object;
    assert_eq!(o.geoms.len(), 2, "the visual mesh is dropped");
    assert!((o.geoms[0].mass - 100.0 * 0.2 * 0.4 * 0.6).abs() < 1e-9);
    assert_eq!(o.geoms[1].mass, 2.0);
    assert!((o.geoms[1].quat[1] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    assert_eq!(o.visual_rgba, Some([1.0, 0.0, 0.0, 1.0]));
    let door = &o.children[0];
    assert_eq!(door.joints[0].range, Some([-1.0, 0.0]));
    assert_eq!(door.sites[0].name, "region");
    // Default density 1000 for geoms without one.
    let cap = GeomShape::Capsule(0.01, 0.05).volume() * MUJOCO_DEFAULT_DENSITY;
    assert!((door.geoms[0].mass - cap).abs() < 1e-12);
}

#[test]
fn unsupported_constructs_are_located() {
    let cases = [
        (
            GOOD.replace("type=\"capsule\"", "type=\"ellipsoid\""),
            9,
            "<geom>",
        ),
        (
            GOOD.replace("size=\"0.1 0.2 0.3\"", "size=\"0.1 x 0.3\""),
            6,
            "<geom>",
        ),
        (
            GOOD.replace("type=\"hinge\"", "type=\"ball\""),
            8,
            "<joint>",
        ),
        (
            GOOD.replace("name=\"object\"", "name=\"thing\""),
            4,
            "<body name=\"object\">",
        ),
        (GOOD.replace("<site name", "<camera name"), 9, "<camera>"),
    ];
    for (text, line, element) in cases {
        match parse(&text, Path::new("bad.xml")) {
            Err(ImportError::Unsupported {
                line: l,
                element: e,
                ..
            }) => {
                assert_eq!((l, e.as_str()), (line, element))
            }
            other => panic!("{element}: {other:?}"),
        }
    }
}
