//! The evaluation world: LIBERO-style tabletop scenes simulated with Rapier, a robot arm loaded
//! from its URDF twin and simulation profile (the AgileX Piper or LIBERO's Franka Panda, see
//! [`scene::RobotProfile`]), robosuite's OSC_POSE delta controller, LIBERO's goal
//! predicates, and a Gymnasium-style env ([`TabletopEnv`]) over all of it.
//!
//! Depends on the gym trait crate and the URDF loader; must not depend on any renderer, policy
//! or learning code (renderers read the world through [`visual`] and plug in through
//! [`CameraRenderer`]).
//!
//! Determinism: Rapier is built with `enhanced-determinism`, every env owns its own ChaCha8
//! generator, and nothing reads the clock or thread count, so the same scene, seed and actions
//! give bitwise-identical states on any machine thread count ([`World::state_hash`]).
#![warn(missing_docs)]

pub mod controller;
mod env;
pub mod error;
pub mod events;
pub mod expert;
pub mod obs;
mod predicates;
pub mod robot;
pub mod scene;
pub mod scripted;
pub mod visual;
pub mod world;

pub use env::{CameraRenderer, DEFAULT_SEED, TabletopEnv, make, observe_state};
pub use error::{SceneError, SimError};
pub use obs::{ObjectPose, Observation, RgbImage};
/// Re-export of the physics engine, for renderers and tools reading [`World`].
pub use phaselora_urdf;
pub use rapier3d;
pub use scene::Scene;
pub use world::World;
