//! Controllers that turn 7-D policy actions into joint torques and finger targets, with
//! robosuite 1.4.1's OSC_POSE semantics.

mod gripper;
mod osc;

pub use gripper::GripperController;
pub use osc::{OscConfig, OscPose};
