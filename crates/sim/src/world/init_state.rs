//! LIBERO's fixed initial states (the exported JSON vendored in `assets/libero/init_states/`,
//! fields in its README), and how they are applied to a world. Our frames are LIBERO's, so
//! poses and joint positions are used as they are.

use super::World;
use crate::error::SimError;
use rapier3d::prelude::*;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A pose as exported: position (m) and quaternion (w, x, y, z).
#[derive(Debug, Clone, Deserialize)]
pub struct StatePose {
    /// Position (m).
    pub pos: [f64; 3],
    /// Orientation (w, x, y, z).
    pub quat_wxyz: [f64; 4],
}

impl StatePose {
    /// As a Rapier pose.
    pub fn to_pose(&self) -> Pose {
        let [w, x, y, z] = self.quat_wxyz.map(|v| v as f32);
        Pose::from_parts(
            Vector::new(self.pos[0] as f32, self.pos[1] as f32, self.pos[2] as f32),
            Rotation::from_xyzw(x, y, z, w).normalize(),
        )
    }
}

/// One fixed initial state.
#[derive(Debug, Clone, Deserialize)]
pub struct InitState {
    /// Arm joints (rad).
    pub robot_joints: Vec<f64>,
    /// Finger joints (m).
    pub gripper_joints: Vec<f64>,
    /// Object root-body poses (world).
    pub objects: BTreeMap<String, StatePose>,
    /// Fixture root-body poses (world).
    pub fixtures: BTreeMap<String, StatePose>,
    /// Articulated joints, keyed `<fixture>_<joint>`.
    pub fixture_joints: BTreeMap<String, f64>,
    /// LIBERO's goal check at this state.
    #[serde(default)]
    pub success: bool,
}

/// A task's file of initial states.
#[derive(Debug, Clone, Deserialize)]
pub struct InitStates {
    /// The states (LIBERO: 50).
    pub init_states: Vec<InitState>,
}

impl InitStates {
    /// Reads an exported init-state file.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::InitState {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| SimError::InitState {
            path: path.to_owned(),
            reason: format!("line {}: {e}", e.line()),
        })
    }
}

impl World {
    /// Puts the world into a fixed initial state: object, fixture and joint poses, the arm and
    /// fingers; velocities zero; the controller then holds the new pose (the nullspace posture
    /// stays the scene's initial joints, as robosuite's stays `init_qpos`). Errors name what the
    /// state lacks or what it names that the scene does not have.
    pub fn apply_init_state(&mut self, s: &InitState, source: &Path) -> Result<(), SimError> {
        let err = |reason: String| SimError::InitState {
            path: source.to_owned(),
            reason,
        };
        for o in &self.objects {
            let p = s
                .objects
                .get(&o.name)
                .ok_or_else(|| err(format!("no pose for object {:?}", o.name)))?;
            if let Some(b) = self.phys.bodies.get_mut(o.body) {
                b.set_position(p.to_pose(), true);
                b.set_linvel(Vector::ZERO, true);
                b.set_angvel(Vector::ZERO, true);
            }
        }
        for f in &self.fixtures {
            let Some(p) = s.fixtures.get(&f.name) else {
                continue;
            };
            // Only imported fixtures have LIBERO poses; move the housing and let the
            // multibody carry the parts.
            if let Some(b) = self.phys.bodies.get_mut(f.housing) {
                b.set_position(p.to_pose(), true);
            }
            for part in &f.parts {
                let key = format!("{}_{}", f.name, part.joint);
                let q = s.fixture_joints.get(&key).copied().unwrap_or(0.0);
                part.set_position(
                    &mut self.phys.bodies,
                    &mut self.phys.multibody_joints,
                    q as f32,
                );
            }
        }
        let arm: Vec<String> = self
            .robot
            .arm
            .iter()
            .map(|&i| self.robot.loaded.joints[i].name.clone())
            .collect();
        if s.robot_joints.len() != arm.len() {
            return Err(err(format!(
                "{} robot joints, the robot has {} arm joints",
                s.robot_joints.len(),
                arm.len()
            )));
        }
        let mut q: Vec<(String, f64)> = arm
            .into_iter()
            .zip(s.robot_joints.iter().copied())
            .collect();
        if let (Some(&lead), Some(&g)) = (self.robot.fingers.first(), s.gripper_joints.first()) {
            q.push((self.robot.loaded.joints[lead].name.clone(), g));
            self.gripper.set_from_opening(g as f32);
            let target = self.gripper.target();
            self.set_finger_target(target);
        }
        self.robot.loaded.set_joint_positions_by_name(
            &mut self.phys.bodies,
            &mut self.phys.multibody_joints,
            &q,
        );
        // Contacts for the new poses (predicates read them before the first step).
        self.phys.detect_collisions(&(), &());
        self.osc.reset();
        self.time = 0.0;
        Ok(())
    }
}
