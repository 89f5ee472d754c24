//! A scripted pick-and-place expert: reads the goal `On(A, B)` of a scene and drives the
//! grasp site through approach, descend, close, lift, carry, lower, release, retreat with
//! proportional OSC_POSE delta actions. Used by the `rollout` binary and as a demonstration
//! source for datasets; it is not a learned policy.

use crate::obs::Observation;
use crate::scene::{ClosingAxis, SceneFile, ShapeSpec};

/// Phases of the script, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Move above the object with the gripper open.
    Approach,
    /// Go down to the grasp height.
    Descend,
    /// Close the gripper and wait.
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

/// The expert's state.
#[derive(Debug, Clone)]
pub struct PickPlace {
    object: String,
    target: String,
    grasp_offset: [f32; 3],
    grasp_height: f32,
    place_height: f32,
    phase: Phase,
    timer: u32,
    /// Site position when the gripper closed: the lift goes straight up from here.
    lift_from: Option<[f32; 3]>,
    /// Symmetry period of the object's footprint about z (rad) for aligning the fingers with
    /// its faces; `None` for round objects.
    yaw_period: Option<f32>,
    /// Integral of the position error in this phase (m * steps): a payload makes the soft OSC
    /// sag, and the integral term removes that steady-state error.
    integral: [f32; 3],
    /// The site axis the fingers close along (robot profile).
    closing_axis: ClosingAxis,
}

/// Integral gain per control step.
const KI: f32 = 0.15;
/// Anti-windup bound on the integral (m).
const INTEGRAL_LIMIT: f32 = 0.03;

/// Yaw about world z of the frame whose closing axis (site +x or +y) is the one of the site
/// quaternion `[x, y, z, w]`.
fn closing_axis_yaw(q: [f32; 4], axis: ClosingAxis) -> f32 {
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

/// `a` wrapped into `(-period / 2, period / 2]`.
fn wrap(a: f32, period: f32) -> f32 {
    a - period * (a / period).round()
}

const CLEARANCE: f32 = 0.08;
const GAIN: f32 = 1.0 / 0.05; // metres -> action units (0.05 m per unit)
const TOLERANCE: f32 = 0.006;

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
            timer: 0,
            lift_from: None,
            integral: [0.0; 3],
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

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Next action for an observation.
    pub fn act(&mut self, obs: &Observation) -> [f32; 7] {
        let site = obs.grasp_site_position;
        let Some(obj_pose) = obs.object(&self.object) else {
            return [0.0; 7];
        };
        let obj = obj_pose.position;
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
        let above = |p: [f32; 3], dz: f32| [p[0], p[1], p[2] + dz];
        let (goal, gripper) = match self.phase {
            Phase::Approach => (above(grasp, CLEARANCE), -1.0),
            Phase::Descend => (grasp, -1.0),
            Phase::Close => (site, 1.0),
            Phase::Lift => (above(*self.lift_from.get_or_insert(site), CLEARANCE), 1.0),
            Phase::Carry => (above(place, CLEARANCE), 1.0),
            Phase::Lower => (place, 1.0),
            Phase::Release => (site, -1.0),
            Phase::Retreat => (above(place, CLEARANCE), -1.0),
        };
        // Turn the fingers square to the object's faces while approaching (0.5 rad per unit).
        let drz = match (self.phase, self.yaw_period) {
            (Phase::Approach | Phase::Descend, Some(period)) => wrap(
                object_yaw(obj_pose.quaternion)
                    - closing_axis_yaw(obs.grasp_site_quaternion, self.closing_axis),
                period,
            ),
            _ => 0.0,
        };
        let err = [goal[0] - site[0], goal[1] - site[1], goal[2] - site[2]];
        let dist = (err[0] * err[0] + err[1] * err[1] + err[2] * err[2]).sqrt();
        self.timer += 1;
        let reached = dist < TOLERANCE;
        let next = match self.phase {
            Phase::Approach if reached && drz.abs() < 0.03 => Some(Phase::Descend),
            Phase::Descend if reached => Some(Phase::Close),
            Phase::Close if self.timer >= 12 => Some(Phase::Lift),
            Phase::Lift if reached || (self.timer > 40 && dist < 3.0 * TOLERANCE) => {
                Some(Phase::Carry)
            }
            Phase::Carry if reached => Some(Phase::Lower),
            Phase::Lower if reached || self.timer > 40 => Some(Phase::Release),
            Phase::Release if self.timer >= 10 => Some(Phase::Retreat),
            _ => None,
        };
        if let Some(p) = next {
            self.phase = p;
            self.timer = 0;
            self.integral = [0.0; 3];
        }
        for (i, e) in self.integral.iter_mut().zip(err) {
            *i = (*i + KI * e).clamp(-INTEGRAL_LIMIT, INTEGRAL_LIMIT);
        }
        let err = [
            err[0] + self.integral[0],
            err[1] + self.integral[1],
            err[2] + self.integral[2],
        ];
        let c = |v: f32| (v * GAIN).clamp(-1.0, 1.0);
        [
            c(err[0]),
            c(err[1]),
            c(err[2]),
            0.0,
            0.0,
            (drz / 0.5).clamp(-1.0, 1.0),
            gripper,
        ]
    }
}
