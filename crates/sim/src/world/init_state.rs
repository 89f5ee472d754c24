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

/// Deepest penetration (m) below which a sunk object is left alone.
const LIFT_TOLERANCE: f32 = 2e-4;

impl World {
    /// Raises every free object out of the fixed bodies (table, fixture housings) it was
    /// placed into, straight up. LIBERO's sampler places objects by an un-rotated bottom-site
    /// offset, so some of its fixed states sink tall objects (ketchup, milk, salad dressing)
    /// 3-4 cm into their support; MuJoCo's soft contacts push them up during the first wait
    /// steps, while Rapier's depenetration would also push them sideways (measured: 15 mm).
    /// Returns the largest lift applied (m).
    pub fn lift_out_of_supports(&mut self) -> f32 {
        use rapier3d::parry::query::contact;
        let mut largest = 0.0f32;
        for o in self.objects.clone() {
            for _ in 0..4 {
                let mut lift = 0.0f32;
                for &c in self.phys.bodies[o.body].colliders() {
                    let a = &self.phys.colliders[c];
                    let aabb = a.compute_aabb();
                    for (_, b) in self.phys.colliders.iter() {
                        let Some(pb) = b.parent() else { continue };
                        if self.phys.bodies[pb].is_dynamic() || !aabb.intersects(&b.compute_aabb())
                        {
                            continue;
                        }
                        if let Ok(Some(k)) =
                            contact(a.position(), a.shape(), b.position(), b.shape(), 0.0)
                            && k.dist < -LIFT_TOLERANCE
                            && k.normal1.z < -0.5
                        {
                            lift = lift.max(-k.dist / -k.normal1.z);
                        }
                    }
                }
                if lift <= 0.0 {
                    break;
                }
                largest = largest.max(lift);
                self.translate_object(o.body, Vector::new(0.0, 0.0, lift));
            }
        }
        largest
    }

    /// Lowers every free object straight down until it touches what is below it (the table,
    /// fixtures, their parts, or objects already lowered), lowest objects first. LIBERO spawns
    /// objects up to 16 cm above their support and lets MuJoCo drop them during its 10 wait
    /// steps; MuJoCo's soft contacts absorb those impacts, Rapier's make light compound objects
    /// bounce and tip over (measured: a mug tipped 64 deg in libero_10[9]), so the drop is done
    /// kinematically. Returns the largest drop (m).
    pub fn drop_onto_supports(&mut self) -> f32 {
        use rapier3d::parry::query::{ShapeCastOptions, cast_shapes};
        // Shapes already touching or overlapping (LIBERO's states have a few sub-millimetre
        // overlaps) do not block a drop whose motion separates them.
        let options = ShapeCastOptions {
            max_time_of_impact: 0.3,
            target_distance: 0.0,
            stop_at_penetration: false,
            compute_impact_geometry_on_penetration: false,
        };
        let robot: Vec<RigidBodyHandle> = self.robot.loaded.links.iter().map(|l| l.body).collect();
        let mut dropped = vec![0.0f32; self.objects.len()];
        // Passes until nothing moves: an object resting on another follows it down.
        for _ in 0..8 {
            let mut order: Vec<(f32, usize)> = self
                .objects
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    let z = self.phys.bodies[o.body]
                        .colliders()
                        .iter()
                        .map(|&c| self.phys.colliders[c].compute_aabb().mins.z)
                        .fold(f32::INFINITY, f32::min);
                    (z, i)
                })
                .collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut moved = false;
            for (_, i) in order {
                let body = self.objects[i].body;
                let mut toi = f32::INFINITY;
                for &c in self.phys.bodies[body].colliders() {
                    let a = &self.phys.colliders[c];
                    let mut reach = a.compute_aabb();
                    reach.mins.z -= options.max_time_of_impact;
                    for (_, b) in self.phys.colliders.iter() {
                        let Some(pb) = b.parent() else { continue };
                        if pb == body || robot.contains(&pb) || !reach.intersects(&b.compute_aabb())
                        {
                            continue;
                        }
                        if let Ok(Some(hit)) = cast_shapes(
                            a.position(),
                            -Vector::Z,
                            a.shape(),
                            b.position(),
                            Vector::ZERO,
                            b.shape(),
                            options,
                        ) {
                            toi = toi.min(hit.time_of_impact);
                        }
                    }
                }
                if toi.is_finite() && toi > 1e-4 {
                    dropped[i] += toi;
                    moved = true;
                    self.translate_object(body, Vector::new(0.0, 0.0, -toi));
                }
            }
            if !moved {
                break;
            }
        }
        dropped.into_iter().fold(0.0, f32::max)
    }

    /// Puts every collider at its body's current pose (Rapier does this at the next step;
    /// the geometric queries of a state change need it now).
    fn sync_colliders(&mut self) {
        let handles: Vec<ColliderHandle> = self.phys.colliders.iter().map(|(h, _)| h).collect();
        for h in handles {
            let Some(parent) = self.phys.colliders[h].parent() else {
                continue;
            };
            let pose = *self.phys.bodies[parent].position();
            if let Some(col) = self.phys.colliders.get_mut(h)
                && let Some(rel) = col.position_wrt_parent().copied()
            {
                col.set_position(pose * rel);
            }
        }
    }

    /// Moves a free object's body and its colliders (so that later queries see the move).
    fn translate_object(&mut self, body: RigidBodyHandle, d: Vector) {
        if let Some(b) = self.phys.bodies.get_mut(body) {
            let mut p = *b.position();
            p.translation += d;
            b.set_position(p, true);
        }
        let pose = *self.phys.bodies[body].position();
        for &c in self.phys.bodies[body].colliders().to_vec().iter() {
            if let Some(col) = self.phys.colliders.get_mut(c)
                && let Some(rel) = col.position_wrt_parent().copied()
            {
                col.set_position(pose * rel);
            }
        }
    }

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
        self.sync_colliders();
        self.lift_out_of_supports();
        self.drop_onto_supports();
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
        self.osc.reset();
        self.time = 0.0;
        Ok(())
    }
}
