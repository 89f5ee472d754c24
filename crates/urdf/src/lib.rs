//! URDF robot descriptions for the PhaseLoRA workbench: parse and validate a URDF
//! ([`RobotDescription`]), compute forward kinematics and gravity compensation in f64, and build
//! the robot into Rapier as a reduced-coordinate multibody
//! ([`RobotDescription::build_multibody`] -> [`LoadedRobot`]).
//!
//! ```no_run
//! use phaselora_urdf::{BuildOptions, RobotDescription};
//! use rapier3d::prelude::*;
//!
//! let piper = RobotDescription::from_file(phaselora_urdf::piper_urdf_path())?;
//! let flange = piper.forward_kinematics(&[("joint2", 1.57), ("joint3", -1.3485)])["link6"];
//! let mut world = PhysicsWorld::new();
//! let robot = piper.build_multibody(
//!     &mut world.bodies,
//!     &mut world.colliders,
//!     &mut world.multibody_joints,
//!     Pose::IDENTITY,
//!     &BuildOptions::default(),
//! )?;
//! let grasp_site = robot.frame("grasp_site").unwrap().world_pose(&world.bodies);
//! let q = robot.joint_positions(&world.multibody_joints); // joint1..6, gripper_joint1, 2
//! # let _ = (flange, grasp_site, q);
//! # Ok::<(), phaselora_urdf::UrdfError>(())
//! ```
//!
//! Promises:
//! * every malformed input is a typed [`UrdfError`] naming the element and field; nothing panics
//!   on any input;
//! * link and joint orders are deterministic (depth-first tree order, file order among siblings);
//! * building is deterministic: the same description and options give the same handles, dof
//!   layout and initial state.
//!
//! This crate knows robots only. It must not depend on simulator, world, scene, controller or
//! environment code (`phaselora-sim`, `phaselora-gym`); those crates build on top of it.
//!
//! Conventions: SI units (m, rad, kg); URDF `rpy` is `Rz(yaw) Ry(pitch) Rx(roll)`; poses are
//! "child frame in parent frame". The AgileX Piper twin that ships with the workbench lives in
//! `assets/robots/piper/` (see its README for frames: `grasp_site`, `camera_mount`), the Franka
//! Panda twin (LIBERO's robot) in `assets/robots/panda/` (frames `grasp_site`, `eye_in_hand`).
#![warn(missing_docs)]

mod error;
mod fk;
pub mod mesh;
mod model;
mod prescan;
mod rapier_build;

pub use error::UrdfError;
pub use fk::JointValues;
pub use model::{
    Collision, Geometry, Inertial, Joint, JointKind, JointLimits, Link, Mimic, ParseOptions,
    RobotDescription,
};
pub use rapier_build::hull_simplify::{HULL_TOLERANCE, simplified_hull_points};
pub use rapier_build::robot_hull::{RobotHull, convex_polyhedron, typed_shape};
pub use rapier_build::{BuildOptions, Frame, LoadedJoint, LoadedLink, LoadedRobot};

/// Path of the Piper twin URDF inside this repository (for tools and tests run from the workspace).
pub const PIPER_URDF_RELATIVE_PATH: &str = "assets/robots/piper/piper.urdf";

/// Absolute path of the Piper twin URDF, resolved from this crate's manifest directory at build
/// time (`<workspace>/assets/robots/piper/piper.urdf`).
pub fn piper_urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(PIPER_URDF_RELATIVE_PATH)
}

/// Path of the Franka Panda twin URDF (robosuite 1.4.1's MountedPanda, LIBERO's robot) inside
/// this repository.
pub const PANDA_URDF_RELATIVE_PATH: &str = "assets/robots/panda/panda.urdf";

/// Absolute path of the Panda twin URDF (`<workspace>/assets/robots/panda/panda.urdf`).
pub fn panda_urdf_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(PANDA_URDF_RELATIVE_PATH)
}
