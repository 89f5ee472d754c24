//! A scripted pick-and-place expert: reads the goal `On(A, B)` of a scene and drives the
//! grasp site through approach, descend, close, lift, carry, lower, release, retreat with
//! proportional OSC_POSE delta actions. Used by the `rollout` binary and as a demonstration
//! source for datasets; it is not a learned policy.
//!
//! The expert is **Markovian**: its action is a function of the current observation only (site
//! pose, finger opening, the gripper's rate-limited command, arm joint velocities, object poses).
//! There is no integral term, no timer and no remembered phase, so a learned policy that sees
//! the same scene can in principle reproduce it, and after a disturbance (a blocked descent, a
//! slipped grasp) the script picks up from wherever the scene is. The phase is re-derived every
//! step with dead bands (hysteresis comes from the observed gripper command, not from memory):
//!
//! - holding the object (gripper closed, fingers stopped on something, the object between them)
//!   -> lift straight up, carry above the destination, lower, release;
//! - gripper closing at the grasp point -> keep closing until the command saturates;
//! - otherwise (open) -> go up if low and off to the side, move above the grasp point, descend,
//!   close when there; once the object rests on the destination, open and retreat.
//!
//! Orientation has real feedback: `drx, dry` turn the site's downward axis back to vertical,
//! `drz` squares the fingers with a box's faces while approaching.

use crate::obs::Observation;
use crate::scene::{ClosingAxis, SceneFile, ShapeSpec};

/// Phases of the script (re-derived from every observation; see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Move above the object with the gripper open.
    Approach,
    /// Go down to the grasp height.
    Descend,
    /// Close the gripper.
    Close,
    /// Lift the object.
    Lift,
    /// Carry above the destination.
    Carry,
    /// Lower onto the destination.
    Lower,
    /// Open the gripper.
    Release,
    /// Move up and away.
    Retreat,
}

/// The expert: constants of the scene's goal, and the phase of the last action (a report, not
/// an input: [`act`](Self::act) does not read it).
#[derive(Debug, Clone)]
pub struct PickPlace {
    object: String,
    target: String,
    grasp_offset: [f32; 3],
    grasp_height: f32,
    place_height: f32,
    phase: Phase,
    /// Symmetry period of the object's footprint about z (rad) for aligning the fingers with
    /// its faces; `None` for round objects.
    yaw_period: Option<f32>,
    /// The site's approach axis `(column, sign)` and its world direction at the first
    /// observation: the tilt the rotation feedback holds. Every episode starts from the
    /// scene's fixed initial joints, so this is a constant of the scene, not episode memory.
    reference_axis: Option<((usize, f32), [f32; 3])>,
    /// The site axis the fingers close along (robot profile).
    closing_axis: ClosingAxis,
}

/// Yaw about world z of the frame whose closing axis (site +x or +y) is the one of the site
/// quaternion `[x, y, z, w]`.
pub(crate) fn closing_axis_yaw(q: [f32; 4], axis: ClosingAxis) -> f32 {
    let [x, y, z, w] = q;
    match axis {
        ClosingAxis::X => {
            // First column of the rotation matrix.
            let xx = 1.0 - 2.0 * (y * y + z * z);
            let xy = 2.0 * (x * y + z * w);
            xy.atan2(xx)
        }
        ClosingAxis::Y => {
            // Second column of the rotation matrix.
            let yx = 2.0 * (x * y - z * w);
            let yy = 1.0 - 2.0 * (x * x + z * z);
            (-yx).atan2(yy)
        }
    }
}

fn object_yaw(q: [f32; 4]) -> f32 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// Columns of the rotation matrix of a quaternion `[x, y, z, w]`.
pub(crate) fn rotation_columns(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + z * w),
            2.0 * (x * z - y * w),
        ],
        [
            2.0 * (x * y - z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + x * w),
        ],
        [
            2.0 * (x * z + y * w),
            2.0 * (y * z - x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The site axis pointing most downwards in orientation `q`: `(column index, sign)`.
pub(crate) fn downward_axis(q: [f32; 4]) -> (usize, f32) {
    let cols = rotation_columns(q);
    let mut best = (2, 1.0, f32::INFINITY);
    for (i, c) in cols.iter().enumerate() {
        for sign in [1.0f32, -1.0] {
            if sign * c[2] < best.2 {
                best = (i, sign, sign * c[2]);
            }
        }
    }
    (best.0, best.1)
}

/// World-frame rotation (axis × sin angle, x and y only) that turns the site's approach axis
/// (column `axis.0`, sign `axis.1`) in orientation `q` onto the direction `reference`.
pub(crate) fn tilt_error(q: [f32; 4], axis: (usize, f32), reference: [f32; 3]) -> [f32; 2] {
    let c = rotation_columns(q)[axis.0];
    let a = [axis.1 * c[0], axis.1 * c[1], axis.1 * c[2]];
    // a × r, x and y components.
    [
        a[1] * reference[2] - a[2] * reference[1],
        a[2] * reference[0] - a[0] * reference[2],
    ]
}

/// `a` wrapped into `(-period / 2, period / 2]`.
pub(crate) fn wrap(a: f32, period: f32) -> f32 {
    a - period * (a / period).round()
}

const CLEARANCE: f32 = 0.08;
const GAIN: f32 = 1.0 / 0.05; // metres -> action units (0.05 m per unit)
/// Radians per rotation action unit.
const ROT_UNIT: f32 = 0.5;
/// Position tolerance of "reached" (m).
const TOLERANCE: f32 = 0.006;
/// Horizontal error below which the site may descend onto the grasp point (m).
const XY_DESCEND: f32 = 0.008;
/// Horizontal error above which a low site first goes back up (m).
const XY_REAPPROACH: f32 = 0.02;
/// Distance from the grasp point within which a closing gripper keeps closing (m).
const CLOSE_RADIUS: f32 = 0.02;
/// Distance from the grasp point that counts as reached once the arm has settled (m): with no
/// integral term the soft OSC stops a few millimetres short.
const SETTLED_REACH: f32 = 0.012;
/// Horizontal distance from the place point within which a held object is lowered (m).
const LOWER_XY: f32 = 0.025;
/// Distance between the site and the grasp point of a held object (m): larger means it slipped.
const HOLD_RADIUS: f32 = 0.03;
/// Finger opening below which a closed gripper holds nothing (m).
const EMPTY_OPENING: f32 = 0.0015;
/// Arm joint speed below which the arm counts as settled (rad/s).
const SETTLED: f32 = 0.05;
/// Lowering tolerance in z (m): a payload makes the soft OSC sag, so the site settles a little
/// above the goal; with no integral term, "settled close enough" ends the descent.
const LOWER_Z_TOLERANCE: f32 = 0.02;

fn norm(v: [f32; 3]) -> f32 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl PickPlace {
    /// A script for the scene's first `on` goal, or `None` when there is none (or when the
    /// object is an imported compound, which this script does not know how to grasp).
    pub fn for_scene(scene: &SceneFile) -> Option<Self> {
        let goal = scene.goal.iter().find(|g| g.predicate == "on")?;
        let object = scene.objects.iter().find(|o| o.name == goal.args[0])?;
        let depth = scene.robot.profile.expert.grasp_depth;
        let (grasp_offset, grasp_height) = match object.shape {
            ShapeSpec::Compound {} => return None,
            // Grasp a bowl by its wall: fingers close along world y, so straddle the wall at -y.
            ShapeSpec::Bowl {
                radius,
                height,
                wall,
                ..
            } => ([0.0, -(radius - 0.5 * wall), 0.0], 0.7 * height),
            ShapeSpec::Box { size } => ([0.0; 3], size[2] - depth),
            ShapeSpec::Cylinder { height, .. } => ([0.0; 3], height - depth),
            ShapeSpec::Sphere { radius } => ([0.0; 3], radius),
        };
        let place_height = scene
            .objects
            .iter()
            .find(|o| o.name == goal.args[1])
            .map(|o| match o.shape {
                ShapeSpec::Box { size } => size[2],
                ShapeSpec::Cylinder { height, .. } | ShapeSpec::Bowl { height, .. } => height,
                ShapeSpec::Sphere { radius } => 2.0 * radius,
                ShapeSpec::Compound {} => 0.0,
            })
            .unwrap_or(0.0);
        Some(Self {
            object: object.name.clone(),
            target: goal.args[1].clone(),
            grasp_offset,
            grasp_height,
            place_height,
            phase: Phase::Approach,
            reference_axis: None,
            closing_axis: scene.robot.profile.expert.closing_axis,
            yaw_period: match object.shape {
                ShapeSpec::Box { size } if (size[0] - size[1]).abs() < 1e-3 => {
                    Some(std::f32::consts::FRAC_PI_2)
                }
                ShapeSpec::Box { .. } => Some(std::f32::consts::PI),
                _ => None,
            },
        })
        .map(|mut p: Self| {
            p.grasp_height = p
                .grasp_height
                .max(scene.robot.profile.expert.min_grasp_height);
            p
        })
    }

    /// Phase of the last action.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The phase for an observation (a pure function of it) and the site goal and gripper
    /// command of that phase.
    pub fn decide(&self, obs: &Observation) -> Option<(Phase, [f32; 3], f32)> {
        let site = obs.grasp_site_position;
        let obj = obs.object(&self.object)?.position;
        let dest = obs.object(&self.target).map(|o| o.position).unwrap_or(obj);
        let grasp = [
            obj[0] + self.grasp_offset[0],
            obj[1] + self.grasp_offset[1],
            obj[2] + self.grasp_height,
        ];
        let place = [
            dest[0] + self.grasp_offset[0],
            dest[1] + self.grasp_offset[1],
            dest[2] + self.place_height + self.grasp_height + 0.01,
        ];
        let above = |p: [f32; 3]| [p[0], p[1], p[2] + CLEARANCE];
        let opening = obs.finger_positions.first().copied().unwrap_or(0.0).abs();
        let to_grasp = norm(sub(grasp, site));
        let xy = |a: [f32; 3], b: [f32; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let settled = obs
            .joint_velocities
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs()))
            < SETTLED;
        // The object is over the destination, its bottom less than 2 cm above the top: from
        // here a release drops it on.
        let obj_placed = xy(obj, dest) < 0.025
            && obj[2] - (dest[2] + self.place_height) < 0.02
            && self.target != self.object;
        // The command leaves -1 only when a close was commanded (it moves 0.25 per step).
        let closing = obs.gripper_command > -0.99 && !obj_placed;
        let closed = obs.gripper_command >= 0.999;
        let held = closed && opening > EMPTY_OPENING && to_grasp < HOLD_RADIUS;
        Some(if held {
            let carry_z = place[2] + CLEARANCE;
            let xy_p = xy(site, place);
            let low = site[2] < carry_z - 0.02;
            if obj_placed
                || norm(sub(place, site)) < TOLERANCE
                || (xy_p < LOWER_XY && site[2] - place[2] < LOWER_Z_TOLERANCE && settled)
            {
                (Phase::Release, site, -1.0)
            } else if xy_p < XY_DESCEND || (xy_p < LOWER_XY && (low || settled)) {
                (Phase::Lower, place, 1.0)
            } else if low {
                (Phase::Lift, [site[0], site[1], carry_z], 1.0)
            } else {
                (Phase::Carry, above(place), 1.0)
            }
        } else if closing && !closed && to_grasp < CLOSE_RADIUS {
            (Phase::Close, grasp, 1.0)
        } else if obj_placed && obs.gripper_command > -0.99 {
            (Phase::Release, site, -1.0)
        } else if obj_placed {
            (Phase::Retreat, above(place), -1.0)
        } else if closing {
            // An empty or slipped grasp: open again where we are (and start over).
            (Phase::Release, site, -1.0)
        } else {
            let err_xy = xy(grasp, site);
            if to_grasp < TOLERANCE || (settled && to_grasp < SETTLED_REACH && err_xy < XY_DESCEND)
            {
                (Phase::Close, grasp, 1.0)
            } else if err_xy < XY_DESCEND && self.aligned(obs) {
                (Phase::Descend, grasp, -1.0)
            } else if err_xy > XY_REAPPROACH || site[2] >= grasp[2] + CLEARANCE - 0.01 {
                (Phase::Approach, above(grasp), -1.0)
            } else {
                // Low and a little off: correct x/y at this height.
                (Phase::Approach, [grasp[0], grasp[1], site[2]], -1.0)
            }
        })
    }

    /// Yaw error of the fingers against the object's faces (0 for round objects).
    fn yaw_error(&self, obs: &Observation) -> f32 {
        match (self.yaw_period, obs.object(&self.object)) {
            (Some(period), Some(o)) => wrap(
                object_yaw(o.quaternion)
                    - closing_axis_yaw(obs.grasp_site_quaternion, self.closing_axis),
                period,
            ),
            _ => 0.0,
        }
    }

    fn aligned(&self, obs: &Observation) -> bool {
        self.yaw_error(obs).abs() < 0.03
    }

    /// Next action for an observation (a function of `obs` alone).
    pub fn act(&mut self, obs: &Observation) -> [f32; 7] {
        let Some((phase, goal, gripper)) = self.decide(obs) else {
            return [0.0; 7];
        };
        self.phase = phase;
        let site = obs.grasp_site_position;
        let drz = match phase {
            Phase::Approach | Phase::Descend => self.yaw_error(obs),
            _ => 0.0,
        };
        let q = obs.grasp_site_quaternion;
        let (axis, reference) = *self.reference_axis.get_or_insert_with(|| {
            let axis = downward_axis(q);
            let c = rotation_columns(q)[axis.0];
            (axis, [axis.1 * c[0], axis.1 * c[1], axis.1 * c[2]])
        });
        let [tx, ty] = tilt_error(q, axis, reference);
        let err = sub(goal, site);
        let c = |v: f32| (v * GAIN).clamp(-1.0, 1.0);
        let r = |v: f32| (v / ROT_UNIT).clamp(-1.0, 1.0);
        [
            c(err[0]),
            c(err[1]),
            c(err[2]),
            r(tx),
            r(ty),
            r(drz),
            gripper,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_error_is_zero_at_the_reference_and_turns_back_to_it() {
        // Identity: the z column points up, so its negative is the downward axis.
        let id = [0.0, 0.0, 0.0, 1.0];
        let axis = downward_axis(id);
        assert_eq!(axis, (2, -1.0));
        let down = [0.0, 0.0, -1.0];
        let e = tilt_error(id, axis, down);
        assert!(e[0].abs() < 1e-6 && e[1].abs() < 1e-6, "{e:?}");
        // Rotated by a small angle about world x: the error rotates back.
        let a = 0.1f32;
        let q = [(a / 2.0).sin(), 0.0, 0.0, (a / 2.0).cos()];
        let e = tilt_error(q, axis, down);
        assert!((e[0] + a.sin()).abs() < 1e-4 && e[1].abs() < 1e-6, "{e:?}");
    }
}
