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
//! - `wake_near_robot`: after every physics step, every dynamic body that has a broad-phase
//!   pair with a robot collider (bounding boxes within the prediction distance) is woken with
//!   a fresh sleep timer, so nothing the hand or arm is about to touch, pushes or holds is a
//!   frozen sleeping body, whatever Rapier's own wake rules do. (Rapier wakes a sleeping body
//!   when a contact with an awake one begins, and a body touching the never-sleeping robot
//!   shares its island and cannot sleep; this rule relies on neither.)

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
    /// Wakes (strongly: sleep timer reset) every non-robot dynamic body that has a
    /// broad-phase pair with a robot collider (`[physics] wake_near_robot`; run after every
    /// physics step, so between steps no body near the robot is asleep).
    pub(crate) fn wake_robot_neighbourhood(&mut self) {
        let mut near: Vec<RigidBodyHandle> = Vec::new();
        for link in &self.robot.loaded.links {
            for &c in &link.colliders {
                for pair in self.phys.narrow_phase.contact_pairs_with(c) {
                    let other = if pair.collider1 == c {
                        pair.collider2
                    } else {
                        pair.collider1
                    };
                    let Some(parent) = self.phys.colliders.get(other).and_then(|o| o.parent())
                    else {
                        continue;
                    };
                    // (Robot colliders never pair with each other: collision groups.)
                    if self.phys.bodies.get(parent).is_some_and(|b| b.is_dynamic())
                        && !near.contains(&parent)
                    {
                        near.push(parent);
                    }
                }
            }
        }
        for h in near {
            self.phys.wake_up(h, true);
        }
    }
}
