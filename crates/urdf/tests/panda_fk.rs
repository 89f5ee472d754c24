//! Forward kinematics of the Panda twin (`assets/robots/panda/panda.urdf`) against MuJoCo's
//! `mj_forward` on robosuite 1.4.1's model (`tests/data/robosuite_panda/fk_golden.json`): every
//! body and the grip site at all 25 configurations within 0.5 mm and 0.05 deg, both for the f64
//! forward kinematics and for the Rapier multibody the loader builds.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use phaselora_urdf::{BuildOptions, RobotDescription};
use rapier3d::prelude::*;
use serde_json::Value;

const POS_TOL_MM: f64 = 0.5;
const ANG_TOL_DEG: f64 = 0.05;

/// MuJoCo name -> twin link name.
fn twin_link(mujoco: &str) -> String {
    match mujoco {
        "gripper0_grip_site" => "grasp_site".to_string(),
        m => m.strip_prefix("robot0_").unwrap_or(m).to_string(),
    }
}

fn pose(v: &Value) -> Isometry3<f64> {
    let p: Vec<f64> = serde_json::from_value(v["pos"].clone()).unwrap();
    let q: Vec<f64> = serde_json::from_value(v["quat_wxyz"].clone()).unwrap();
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
    )
}

struct Case {
    q: Vec<(String, f64)>,
    /// (twin link, MuJoCo pose in the base frame)
    frames: Vec<(String, Isometry3<f64>)>,
}

fn golden() -> Vec<Case> {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robosuite_panda/fk_golden.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let names: Vec<String> = serde_json::from_value(doc["joint_names"].clone()).unwrap();
    doc["configs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let q: Vec<f64> = serde_json::from_value(c["q"].clone()).unwrap();
            let mut frames: Vec<(String, Isometry3<f64>)> = c["bodies"]
                .as_object()
                .unwrap()
                .iter()
                .map(|(k, v)| (twin_link(k), pose(v)))
                .collect();
            frames.push(("grasp_site".into(), pose(&c["grip_site"])));
            Case {
                q: names.iter().map(|n| twin_link(n)).zip(q).collect(),
                frames,
            }
        })
        .collect()
}

fn errors(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let pos_mm = (a.translation.vector - b.translation.vector).norm() * 1e3;
    let ang_deg = a.rotation.angle_to(&b.rotation).to_degrees();
    (pos_mm, ang_deg)
}

fn twin() -> RobotDescription {
    RobotDescription::from_file(phaselora_urdf::panda_urdf_path()).expect("Panda URDF loads")
}

#[test]
fn every_body_and_the_grip_site_match_mujoco_at_25_configurations() {
    let panda = twin();
    let cases = golden();
    assert_eq!(cases.len(), 25);
    let (mut max_pos, mut max_ang, mut checked) = (0.0f64, 0.0f64, 0);
    for (i, case) in cases.iter().enumerate() {
        let fk = panda.forward_kinematics(&case.q);
        assert_eq!(
            case.frames.len(),
            10,
            "config {i}: 8 links, right_hand, grip site"
        );
        for (link, expect) in &case.frames {
            let got = fk.get(link).unwrap_or_else(|| panic!("no link {link}"));
            let (p, r) = errors(got, expect);
            assert!(
                p <= POS_TOL_MM && r <= ANG_TOL_DEG,
                "config {i} {link}: {p:.4} mm, {r:.4} deg"
            );
            max_pos = max_pos.max(p);
            max_ang = max_ang.max(r);
            checked += 1;
        }
    }
    println!("Panda FK vs MuJoCo over {checked} frames: max {max_pos:.2e} mm, {max_ang:.2e} deg");
}

#[test]
fn built_multibody_matches_mujoco_at_25_configurations() {
    let panda = twin();
    let mut max = (0.0f64, 0.0f64);
    for (i, case) in golden().iter().enumerate() {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = MultibodyJointSet::new();
        let options = BuildOptions {
            initial_positions: case.q.iter().cloned().collect::<BTreeMap<_, _>>(),
            ..BuildOptions::default()
        };
        let robot = panda
            .build_multibody(
                &mut bodies,
                &mut colliders,
                &mut joints,
                Pose::IDENTITY,
                &options,
            )
            .expect("Panda builds");
        for (link, expect) in &case.frames {
            let p = robot.frame(link).unwrap().world_pose(&bodies).unwrap();
            let got = Isometry3::from_parts(
                Translation3::new(
                    p.translation.x as f64,
                    p.translation.y as f64,
                    p.translation.z as f64,
                ),
                UnitQuaternion::from_quaternion(Quaternion::new(
                    p.rotation.w as f64,
                    p.rotation.x as f64,
                    p.rotation.y as f64,
                    p.rotation.z as f64,
                )),
            );
            let (pe, re) = errors(&got, expect);
            assert!(
                pe <= POS_TOL_MM && re <= ANG_TOL_DEG,
                "config {i} {link}: built pose off by {pe:.4} mm, {re:.4} deg"
            );
            max = (max.0.max(pe), max.1.max(re));
        }
    }
    println!(
        "built Panda vs MuJoCo: max {:.2e} mm, {:.2e} deg",
        max.0, max.1
    );
}

#[test]
fn panda_description_has_the_mujoco_joint_data() {
    let panda = twin();
    assert_eq!(
        panda.actuated_joints(),
        [
            "joint1",
            "joint2",
            "joint3",
            "joint4",
            "joint5",
            "joint6",
            "joint7",
            "finger_joint1"
        ]
    );
    let damping: Vec<f64> = (1..=7)
        .map(|i| panda.joint(&format!("joint{i}")).unwrap().damping)
        .collect();
    assert_eq!(damping, [0.1, 0.1, 0.1, 0.1, 0.1, 0.01, 0.01]);
    let effort: Vec<f64> = (1..=7)
        .map(|i| panda.joint(&format!("joint{i}")).unwrap().limits.effort)
        .collect();
    assert_eq!(effort, [80.0, 80.0, 80.0, 80.0, 80.0, 12.0, 12.0]);
    let f2 = panda.joint("finger_joint2").unwrap();
    let m = f2.mimic.as_ref().unwrap();
    assert_eq!((m.leader.as_str(), m.multiplier), ("finger_joint1", -1.0));
    assert_eq!((f2.limits.lower, f2.limits.upper), (-0.04, 0.0));
    assert!(panda.link("eye_in_hand").is_some());
}

#[test]
fn eye_in_hand_frame_matches_libero_camera_at_reset() {
    // `robot0_eye_in_hand` as MuJoCo places it after `env.reset()` of LIBERO's tabletop
    // problems (shared/reference/libero_init_states/cameras.json; world frame, MuJoCo camera
    // axes: looks along -z, +y up): the robot at LIBERO's init_qpos, base at (-0.66, 0, 0.912).
    let panda = twin();
    let init_qpos = [
        0.0,
        -1.61037389e-01,
        0.0,
        -2.44459747,
        0.0,
        2.22675220,
        std::f64::consts::FRAC_PI_4,
    ];
    let q: Vec<(String, f64)> = (1..=7)
        .map(|i| format!("joint{i}"))
        .zip(init_qpos)
        .collect();
    let base = Isometry3::translation(-0.66, 0.0, 0.912);
    let cam = base * panda.forward_kinematics(&q)["eye_in_hand"];
    let expect = Isometry3::from_parts(
        Translation3::new(-0.153038, 2.5e-05, 1.267284),
        UnitQuaternion::from_quaternion(Quaternion::new(0.706996, -0.020077, 0.020087, -0.706647)),
    );
    let (p, r) = errors(&cam, &expect);
    println!("eye_in_hand vs LIBERO cameras.json: {p:.4} mm, {r:.4} deg");
    assert!(p <= 0.5 && r <= 0.05, "{p:.4} mm, {r:.4} deg");
}
