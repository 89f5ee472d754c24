//! A scene's `[physics]` settings (`scene::PhysicsSpec`) applied to the Rapier world. A scene
//! without the table (every hand-written scene) never has a setting changed here and
//! simulates bit for bit as before; the LIBERO importer writes the table into every imported
//! scene. See crates/sim/README.md, "Simulation cost".
//!
//! - `solver_iterations`, `prediction_distance`: Rapier's integration parameters.
//! - `contact_recycle_distance`: Rapier's contact-recycling drift bound (0: off).
//! - `sleep_after`: the sleep delay of objects and fixture parts (LIBERO's fixed initial
//!   states rest from the first step, and a resting compound object costs ~10x more awake than
//!   asleep through its boxes' contact pairs).
//! - `wake_near_robot`: after every physics step, every dynamic body with a collider whose
//!   bounding box comes within the prediction distance of a robot collider's is woken with a
//!   fresh sleep timer, so nothing the hand or arm is about to touch, pushes or holds is a
//!   frozen sleeping body, whatever Rapier's own wake rules do. (Rapier wakes a sleeping body
//!   when a contact with an awake one begins, and a body touching the never-sleeping robot
//!   shares its island and cannot sleep; this rule relies on neither.) The candidates are the
//!   robot colliders' broad-phase pairs, but a pair alone is not "near": Rapier 0.36 fattens
//!   every broad-phase leaf by 4 cm (`BroadPhaseBvh::CHANGE_DETECTION_FACTOR`) and drops a
//!   pair only once one of its leaves leaves its fattened box, so pairs reach up to ~8 cm and
//!   outlive the approach that made them (until 2026-12-24 the rule woke on any pair, and a
//!   wine bottle the arm had passed 20 cm away stayed awake for the rest of the episode, its
//!   233 pairs with the resting bowl in the narrow phase at every step).

use super::World;
use crate::scene::PhysicsSpec;
use rapier3d::prelude::*;

/// Applies `spec` to a world whose objects and fixtures are built and whose robot is not yet
/// (its links never sleep).
pub(crate) fn apply(phys: &mut PhysicsWorld, spec: &PhysicsSpec) {
    if let Some(n) = spec.solver_iterations {
        phys.integration_parameters.num_solver_iterations = n;
    }
    if let Some(d) = spec.prediction_distance {
        // length_unit is 1 (metres).
        phys.integration_parameters.normalized_prediction_distance = d;
    }
    if let Some(d) = spec.contact_recycle_distance {
        phys.integration_parameters.contact_recycling = d > 0.0;
        phys.integration_parameters
            .normalized_contact_recycle_distance = d;
    }
    if let Some(t) = spec.sleep_after {
        for (_, b) in phys.bodies.iter_mut() {
            if b.is_dynamic() {
                b.activation_mut().time_until_sleep = t;
            }
        }
    }
}

impl World {
    /// Wakes (strongly: sleep timer reset) every non-robot dynamic body one of whose
    /// colliders has a broad-phase pair with a robot collider and a bounding box within the
    /// prediction distance of that collider's (`[physics] wake_near_robot`; run after every
    /// physics step, so between steps no body near the robot is asleep). The robot collider's
    /// box is its local bounding box moved to its pose (cached at build: a hull's exact world
    /// box costs a pass over its points), which contains the exact one: every body that the
    /// exact test finds near is woken, a few more at most.
    pub(crate) fn wake_robot_neighbourhood(&mut self) {
        let margin = self.phys.integration_parameters.prediction_distance() / 2.0;
        let mut near: Vec<RigidBodyHandle> = Vec::new();
        for &(c, local) in &self.robot_boxes {
            let mut robot_box: Option<Aabb> = None;
            for pair in self.phys.narrow_phase.contact_pairs_with(c) {
                let other = if pair.collider1 == c {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let Some(co) = self.phys.colliders.get(other) else {
                    continue;
                };
                let Some(parent) = co.parent() else {
                    continue;
                };
                // (Robot colliders never pair with each other: collision groups.)
                if near.contains(&parent)
                    || !self.phys.bodies.get(parent).is_some_and(|b| b.is_dynamic())
                {
                    continue;
                }
                let robot = *robot_box.get_or_insert_with(|| {
                    let rc = &self.phys.colliders[c];
                    local
                        .transform_by(rc.position())
                        .loosened(rc.contact_skin() + margin)
                });
                if robot.intersects(&co.compute_collision_aabb(margin)) {
                    near.push(parent);
                }
            }
        }
        for h in near {
            self.phys.wake_up(h, true);
        }
    }
}
