//! Read-outs and interventions on a world: teleporting objects, pushing articulations,
//! drawable shapes, frame poses, the state hash and controller diagnostics.

use super::World;
use crate::visual::{VisualShape, collider_color};
use rapier3d::prelude::*;

/// Counts of the simulation's current work (for profiling tools; [`World::contact_stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ContactStats {
    /// Dynamic bodies (objects, fixture parts and robot links).
    pub dynamic: usize,
    /// Dynamic bodies asleep.
    pub asleep: usize,
    /// Contact pairs in the narrow phase (AABBs overlapping within the prediction distance).
    pub pairs: usize,
    /// Pairs with at least one active contact.
    pub touching: usize,
    /// Solver contacts over all manifolds.
    pub solver_contacts: usize,
}

impl World {
    /// Body and contact counts after the last step.
    pub fn contact_stats(&self) -> ContactStats {
        let (mut dynamic, mut asleep) = (0, 0);
        for (_, b) in self.phys.bodies.iter().filter(|(_, b)| b.is_dynamic()) {
            dynamic += 1;
            asleep += usize::from(b.is_sleeping());
        }
        let np = &self.phys.narrow_phase;
        ContactStats {
            dynamic,
            asleep,
            pairs: np.contact_pairs().count(),
            touching: np
                .contact_pairs()
                .filter(|p| p.has_any_active_contact())
                .count(),
            solver_contacts: np
                .contact_pairs()
                .flat_map(|p| p.manifolds())
                .map(|m| m.data.solver_contacts.len())
                .sum(),
        }
    }

    /// The robot's touching contacts after the last step (for traces): the robot link's name,
    /// what it touches (an object's or fixture's scene name, `table`, `robot` or `?`) and the
    /// deepest penetration (m, positive = overlap), one entry per touching pair.
    pub fn robot_contacts(&self) -> Vec<(String, String, f32)> {
        let link_of = |c: ColliderHandle| {
            self.robot
                .loaded
                .links
                .iter()
                .find(|l| l.colliders.contains(&c))
                .map(|l| l.name.clone())
        };
        let name_of = |c: ColliderHandle| {
            if c == self.table {
                return "table".to_string();
            }
            if let Some(o) = self.objects.iter().find(|o| o.colliders.contains(&c)) {
                return o.name.clone();
            }
            if let Some(f) = self.fixtures.iter().find(|f| f.colliders.contains(&c)) {
                return f.name.clone();
            }
            if link_of(c).is_some() {
                return "robot".to_string();
            }
            "?".to_string()
        };
        let mut out = Vec::new();
        for p in self.phys.narrow_phase.contact_pairs() {
            if !p.has_any_active_contact() {
                continue;
            }
            let depth = p
                .manifolds()
                .iter()
                .flat_map(|m| m.points.iter())
                .map(|pt| -pt.dist)
                .fold(f32::NEG_INFINITY, f32::max);
            for (a, b) in [(p.collider1, p.collider2), (p.collider2, p.collider1)] {
                if let Some(l) = link_of(a) {
                    out.push((l, name_of(b), depth));
                    break;
                }
            }
        }
        out
    }

    /// Teleports an object (pose of its bottom centre, world frame) and zeroes its velocity,
    /// as LIBERO's `set_init_state` does. Returns false for an unknown name.
    pub fn set_object_pose(&mut self, name: &str, pose: Pose) -> bool {
        let Some(o) = self.objects.iter().find(|o| o.name == name) else {
            return false;
        };
        let Some(b) = self.phys.bodies.get_mut(o.body) else {
            return false;
        };
        b.set_position(pose, true);
        b.set_linvel(Vector::ZERO, true);
        b.set_angvel(Vector::ZERO, true);
        true
    }

    /// Pushes an articulated fixture's moving part for `substeps` physics steps (the arm keeps
    /// its goal): a force (N) along the drawer's opening direction, or a torque (N m) about the
    /// knob's axis. Returns false when the fixture has no articulation.
    pub fn push_articulation(&mut self, fixture: &str, effort: f32, substeps: usize) -> bool {
        let Some(f) = self.fixtures.iter().find(|f| f.name == fixture) else {
            return false;
        };
        let Some(a) = f.articulation.clone() else {
            return false;
        };
        let axis = self.phys.bodies[f.housing].rotation() * a.axis;
        let (force, torque) = if a.revolute {
            (Vector::ZERO, axis * effort)
        } else {
            (axis * effort, Vector::ZERO)
        };
        self.external_wrench = Some((a.body, force, torque));
        self.hold(substeps);
        self.external_wrench = None;
        true
    }

    /// Every collider as a drawable shape, in a stable order.
    pub fn visual_shapes(&self) -> Vec<VisualShape<'_>> {
        self.phys
            .colliders
            .iter()
            .map(|(h, c)| VisualShape {
                shape: c.shape(),
                pose: *c.position(),
                color: collider_color(c),
                id: h.into_raw_parts().0,
                body: c.parent().map(|b| b.into_raw_parts().0),
                local: c.position_wrt_parent().copied().unwrap_or_default(),
            })
            .collect()
    }

    /// World pose of a named robot frame (e.g. `camera_mount`, `grasp_site`).
    pub fn robot_frame_pose(&self, name: &str) -> Option<Pose> {
        let f = self.robot.loaded.frame(name)?;
        Some(*self.phys.bodies[f.body].position() * f.local)
    }

    /// The wrist camera's world pose (the robot profile's `frames.wrist_camera`: `camera_mount`
    /// on the Piper, `eye_in_hand` on the Panda), if the robot has that frame.
    pub fn camera_mount_pose(&self) -> Option<Pose> {
        self.robot_frame_pose(&self.scene.spec.robot.profile.frames.wrist_camera)
    }

    /// A 64-bit hash of the complete dynamic state (every body's pose and velocity bits and the
    /// controllers' state): equal hashes mean bitwise-equal simulations.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv::default();
        for (_, b) in self.phys.bodies.iter() {
            let p = b.position();
            for v in [
                p.translation.x,
                p.translation.y,
                p.translation.z,
                p.rotation.x,
                p.rotation.y,
                p.rotation.z,
                p.rotation.w,
            ] {
                h.write(v.to_bits() as u64);
            }
            for v in [
                b.linvel().x,
                b.linvel().y,
                b.linvel().z,
                b.angvel().x,
                b.angvel().y,
                b.angvel().z,
            ] {
                h.write(v.to_bits() as u64);
            }
        }
        h.write(self.gripper.command().to_bits() as u64);
        h.write(self.time.to_bits());
        h.0
    }
}

#[derive(Debug)]
struct Fnv(u64);
impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
}
impl Fnv {
    fn write(&mut self, v: u64) {
        for b in v.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

impl World {
    /// The controller's joint-space mass matrix next to Rapier's own augmented mass matrix
    /// (inverted from its LU factors), arm joints only, for consistency checks.
    pub fn mass_matrix_check(&self) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let d = self.dynamics();
        let mb = self.robot.multibody(&self.phys.multibody_joints);
        let n = mb.ndofs();
        let mut inv = nalgebra::DMatrix::<f32>::identity(n, n);
        mb.inv_augmented_mass().solve_mut(&mut inv);
        let full = inv
            .try_inverse()
            .unwrap_or_else(|| nalgebra::DMatrix::zeros(n, n));
        let dofs = &self.robot.arm_dofs;
        let rapier = nalgebra::DMatrix::from_fn(dofs.len(), dofs.len(), |r, c| {
            full[(dofs[r], dofs[c])] as f64
        });
        (d.mass, rapier)
    }
}
