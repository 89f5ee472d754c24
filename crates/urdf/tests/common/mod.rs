//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use phaselora_urdf::{ParseOptions, RobotDescription};

/// A tiny deterministic RNG (SplitMix64), so the tests need no extra dependency.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi].
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

pub fn twin() -> RobotDescription {
    RobotDescription::from_file(phaselora_urdf::piper_urdf_path()).expect("twin URDF loads")
}

/// The official arm URDF (no gripper), kinematics only (its meshes are not shipped).
pub fn reference_arm() -> RobotDescription {
    RobotDescription::from_file_with(
        data_dir().join("agx_arm_urdf/piper_description.urdf"),
        &ParseOptions::kinematics_only(),
    )
    .expect("reference URDF parses")
}

/// The official arm URDF with the xacro's gripper links and joints spliced in (the xacro only
/// adds elements and includes the arm file).
pub fn reference_with_gripper() -> RobotDescription {
    let dir = data_dir().join("agx_arm_urdf");
    let arm = std::fs::read_to_string(dir.join("piper_description.urdf")).unwrap();
    let xacro = std::fs::read_to_string(dir.join("piper_with_gripper_description.xacro")).unwrap();
    let body_start = xacro.find("<link ").unwrap();
    let body_end = xacro.rfind("</robot>").unwrap();
    let gripper = &xacro[body_start..body_end];
    let arm_end = arm.rfind("</robot>").unwrap();
    let combined = format!("{}{}</robot>", &arm[..arm_end], gripper);
    RobotDescription::from_str_with(&combined, &dir, &ParseOptions::kinematics_only())
        .expect("reference URDF with gripper parses")
}

/// Random joint configuration of the arm joints (names from `joints`) within the twin's limits.
pub fn random_arm_q(rng: &mut Rng, robot: &RobotDescription) -> Vec<(String, f64)> {
    robot
        .joints()
        .iter()
        .filter(|j| j.kind.is_movable() && j.mimic.is_none())
        .map(|j| (j.name.clone(), rng.uniform(j.limits.lower, j.limits.upper)))
        .collect()
}

/// A Rapier pose as an f64 nalgebra isometry, to compare with forward kinematics.
pub fn to_iso(p: &rapier3d::math::Pose) -> nalgebra::Isometry3<f64> {
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(
            p.translation.x as f64,
            p.translation.y as f64,
            p.translation.z as f64,
        ),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            p.rotation.w as f64,
            p.rotation.x as f64,
            p.rotation.y as f64,
            p.rotation.z as f64,
        )),
    )
}
