//! [`BuildOptions`]: how [`RobotDescription::build_multibody`] builds a robot.

use std::collections::BTreeMap;

use rapier3d::geometry::InteractionGroups;
use rapier3d::math::Real;

#[cfg(doc)] // only named in doc links
use crate::model::RobotDescription;

/// Options for [`RobotDescription::build_multibody`].
#[derive(Clone, Debug)]
pub struct BuildOptions {
    /// Armature (reflected rotor inertia, kg·m² or kg) added to every joint dof not named in
    /// `joint_armature`. Default 0.005, MuJoCo Menagerie's Piper value.
    pub armature: Real,
    /// Armature of individual movable joints by name (MuJoCo's per-joint `armature`; URDF has
    /// no tag for it). An unknown or fixed joint is an error.
    pub joint_armature: BTreeMap<String, Real>,
    /// Factor on the URDF `<dynamics damping>` of every joint. Default 1.
    pub damping_scale: Real,
    /// Factor on the URDF `<dynamics friction>` (dry friction) of every joint. Default 1.
    pub joint_friction_scale: Real,
    /// Collision groups of every robot collider. Default: rapier's default (group 1, filter all).
    pub collision_groups: InteractionGroups,
    /// Solver groups of every robot collider. Default: rapier's default.
    pub solver_groups: InteractionGroups,
    /// Contact friction coefficient of every robot collider. Default 1.
    pub friction: Real,
    /// Initial positions of actuated joints by name (rad or m); others start at 0, mimic joints
    /// follow their leader. An unknown name is an error.
    pub initial_positions: BTreeMap<String, f64>,
    /// Mass floor for a dynamic body whose links carry no mass (kg). Default 1e-3.
    pub min_mass: Real,
    /// Floor on the principal moments of inertia of a dynamic body (kg·m²). Default 1e-7.
    pub min_inertia: Real,
    /// Whether bodies may sleep. Default `false` (a robot under control should never sleep).
    pub can_sleep: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            armature: 0.005,
            joint_armature: BTreeMap::new(),
            damping_scale: 1.0,
            joint_friction_scale: 1.0,
            collision_groups: InteractionGroups::default(),
            solver_groups: InteractionGroups::default(),
            friction: 1.0,
            initial_positions: BTreeMap::new(),
            min_mass: 1e-3,
            min_inertia: 1e-7,
            can_sleep: false,
        }
    }
}
