//! Operational-space pose controller, robosuite 1.4.1 `OSC_POSE` with `control_delta = true`
//! (`robosuite/controllers/osc.py`; facts in `shared/reference/libero.md` section 6).
//!
//! - `set_goal` (first substep of a control step): the action's first 6 entries, already clipped
//!   to [-1, 1], are scaled to 0.05 m / 0.5 rad per unit; goal position = current site position +
//!   delta (world frame); goal orientation = R(axis-angle) * current orientation, kept unchanged
//!   when all three rotation entries are zero.
//! - `torques` (every substep): `F = kp (p* - p) - kd v`, `T = kp e_ori - kd w` with
//!   `e_ori = 0.5 sum_i r_i x r*_i` (columns of the rotation matrices), uncoupled wrench
//!   `[Lambda_pos F; Lambda_ori T]`, `tau = J^T wrench + g(q) + C(q, q') q'` (robosuite's
//!   `qfrc_bias`), clipped to the torque limits. Arms with more than 6 joints (the Panda) add
//!   robosuite's nullspace posture torque `N^T M (10 (q0 - q) - 2 sqrt(10) qdot)` toward the
//!   joint angles at reset; the 6-joint Piper has no nullspace.

use crate::robot::ArmDynamics;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Gains and scaling of the controller (robosuite's `osc_pose.json` defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct OscConfig {
    /// Stiffness (same for position and orientation), robosuite `kp = 150`.
    pub kp: f64,
    /// Damping ratio; `kd = 2 sqrt(kp) * damping_ratio`.
    pub damping_ratio: f64,
    /// Metres per unit of action.
    pub pos_scale: f64,
    /// Radians per unit of action.
    pub rot_scale: f64,
    /// robosuite's `uncouple_pos_ori`: separate position and orientation task inertias
    /// (`[Lambda_pos F; Lambda_ori T]`, robosuite's default) instead of the full
    /// `Lambda [F; T]`.
    pub uncouple_pos_ori: bool,
}

impl Default for OscConfig {
    fn default() -> Self {
        Self {
            kp: 150.0,
            damping_ratio: 1.0,
            pos_scale: 0.05,
            rot_scale: 0.5,
            uncouple_pos_ori: true,
        }
    }
}

/// Controller state: the current goal pose.
#[derive(Debug, Clone)]
pub struct OscPose {
    config: OscConfig,
    /// Nullspace posture (joint angles at reset), used only by arms with more than 6 joints.
    posture: Option<DVector<f64>>,
    goal_pos: Option<Vector3<f64>>,
    goal_rot: Option<Matrix3<f64>>,
}

/// Inverse of a symmetric positive semi-definite 3 x 3 matrix, damped near singularities
/// (robosuite uses a pseudo-inverse; the damping keeps the wrench bounded in the same cases).
fn inv_psd3(m: &Matrix3<f64>) -> Matrix3<f64> {
    let scale = m.trace().abs().max(1e-12);
    m.try_inverse()
        .filter(|inv| {
            inv.iter().all(|v| v.is_finite()) && m.determinant().abs() > 1e-12 * scale.powi(3)
        })
        .unwrap_or_else(|| {
            (m + Matrix3::identity() * (1e-6 * scale))
                .try_inverse()
                .unwrap_or_else(Matrix3::zeros)
        })
}

impl OscPose {
    /// A controller with no goal yet (it holds the current pose until `set_goal`).
    pub fn new(config: OscConfig) -> Self {
        Self {
            config,
            posture: None,
            goal_pos: None,
            goal_rot: None,
        }
    }

    /// Forgets the goal (at reset).
    pub fn reset(&mut self) {
        self.goal_pos = None;
        self.goal_rot = None;
    }

    /// The current goal, if any.
    pub fn goal(&self) -> Option<(Vector3<f64>, Matrix3<f64>)> {
        Some((self.goal_pos?, self.goal_rot?))
    }

    /// Sets the goal from a clipped delta action `[dx, dy, dz, drx, dry, drz]`.
    pub fn set_goal(&mut self, delta: &[f32; 6], dyn_: &ArmDynamics) {
        let d = |i: usize| delta[i] as f64;
        let dpos = Vector3::new(d(0), d(1), d(2)) * self.config.pos_scale;
        self.goal_pos = Some(dyn_.site_pos + dpos);
        let drot = Vector3::new(d(3), d(4), d(5)) * self.config.rot_scale;
        if drot != Vector3::zeros() {
            let r = Rotation3::from_scaled_axis(drot);
            self.goal_rot = Some(r.matrix() * dyn_.site_rot);
        } else if self.goal_rot.is_none() {
            self.goal_rot = Some(dyn_.site_rot);
        }
    }

    /// Holds the given pose exactly and takes the current joint angles as the nullspace
    /// posture (robosuite: the joint configuration at reset). Used to start episodes.
    pub fn hold(&mut self, dyn_: &ArmDynamics) {
        self.goal_pos = Some(dyn_.site_pos);
        self.goal_rot = Some(dyn_.site_rot);
        self.posture = Some(dyn_.q.clone());
    }

    /// Joint torques for this substep, clipped to `limits`; returns the torques and whether any
    /// was clipped.
    pub fn torques(&mut self, dyn_: &ArmDynamics, limits: &[f32]) -> (DVector<f64>, bool) {
        let goal_pos = *self.goal_pos.get_or_insert(dyn_.site_pos);
        let goal_rot = *self.goal_rot.get_or_insert(dyn_.site_rot);
        let kp = self.config.kp;
        let kd = 2.0 * kp.sqrt() * self.config.damping_ratio;
        let force = (goal_pos - dyn_.site_pos) * kp - dyn_.site_linvel * kd;
        let mut e_ori = Vector3::zeros();
        for i in 0..3 {
            e_ori += dyn_.site_rot.column(i).cross(&goal_rot.column(i));
        }
        let torque = e_ori * (0.5 * kp) - dyn_.site_angvel * kd;

        let n = dyn_.mass.nrows();
        let minv = dyn_
            .mass
            .clone()
            .cholesky()
            .map(|c| c.inverse())
            .unwrap_or_else(|| DMatrix::identity(n, n));
        let jp = dyn_.jacobian.rows(0, 3).into_owned();
        let jr = dyn_.jacobian.rows(3, 3).into_owned();
        let to3 = |m: DMatrix<f64>| Matrix3::from_fn(|r, c| m[(r, c)]);
        let lambda_pos = inv_psd3(&to3(&jp * &minv * jp.transpose()));
        let lambda_ori = inv_psd3(&to3(&jr * &minv * jr.transpose()));
        let wrench = if self.config.uncouple_pos_ori {
            let f = lambda_pos * force;
            let t = lambda_ori * torque;
            DVector::from_column_slice(&[f.x, f.y, f.z, t.x, t.y, t.z])
        } else {
            let jmj = &dyn_.jacobian * &minv * dyn_.jacobian.transpose();
            let lambda = jmj.clone().try_inverse().unwrap_or_else(|| {
                (jmj + DMatrix::identity(6, 6) * 1e-6)
                    .try_inverse()
                    .unwrap_or_else(|| DMatrix::zeros(6, 6))
            });
            lambda
                * DVector::from_column_slice(&[
                    force.x, force.y, force.z, torque.x, torque.y, torque.z,
                ])
        };
        let mut tau = dyn_.jacobian.transpose() * wrench + &dyn_.gravity + &dyn_.coriolis;
        if n > 6
            && let Some(q0) = &self.posture
        {
            // robosuite's nullspace posture task: N^T M (kp (q0 - q) - kd qdot), N = I - Jbar J,
            // Jbar = M^-1 J^T Lambda (dynamically consistent: it adds no task-space force).
            let (kp_null, kd_null) = (10.0, 2.0 * 10f64.sqrt());
            let jmj = &dyn_.jacobian * &minv * dyn_.jacobian.transpose();
            if let Some(lambda) = jmj.try_inverse() {
                let jbar = &minv * dyn_.jacobian.transpose() * lambda;
                let nullspace = DMatrix::identity(n, n) - jbar * &dyn_.jacobian;
                let posture = (q0 - &dyn_.q) * kp_null - &dyn_.qdot * kd_null;
                tau += nullspace.transpose() * (&dyn_.mass * posture);
            }
        }
        if tau.iter().any(|v| !v.is_finite()) {
            // Never feed NaN to the physics: fall back to gravity compensation alone.
            tau = dyn_.gravity.map(|g| if g.is_finite() { g } else { 0.0 });
        }
        let mut clipped = false;
        for (v, &lim) in tau.iter_mut().zip(limits) {
            let lim = lim as f64;
            if v.abs() > lim {
                *v = v.clamp(-lim, lim);
                clipped = true;
            }
        }
        (tau, clipped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damped_inverse_of_singular_matrix_is_finite() {
        let m = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
        let inv = inv_psd3(&m);
        assert!(inv.iter().all(|v| v.is_finite()));
        assert!((inv[(0, 0)] - 1.0).abs() < 1e-3);
        let inv = inv_psd3(&Matrix3::identity());
        assert_eq!(inv, Matrix3::identity());
    }

    fn at(pos: Vector3<f64>, rot: Matrix3<f64>) -> ArmDynamics {
        ArmDynamics {
            site_pos: pos,
            site_rot: rot,
            site_linvel: Vector3::zeros(),
            site_angvel: Vector3::zeros(),
            jacobian: DMatrix::identity(6, 6),
            mass: DMatrix::identity(6, 6),
            gravity: DVector::zeros(6),
            coriolis: DVector::zeros(6),
            q: DVector::zeros(6),
            qdot: DVector::zeros(6),
        }
    }

    #[test]
    fn nullspace_posture_adds_no_task_space_acceleration() {
        // A 7-joint arm with a generic Jacobian and mass matrix.
        let n = 7;
        let jac = DMatrix::from_fn(6, n, |r, c| {
            ((r * 7 + c * 3) % 11) as f64 / 11.0 - 0.4 + if r == c { 1.0 } else { 0.0 }
        });
        let a = DMatrix::from_fn(n, n, |r, c| ((r * 5 + c * 2) % 7) as f64 / 7.0);
        let mass = &a * a.transpose() + DMatrix::identity(n, n);
        let base = ArmDynamics {
            site_pos: Vector3::zeros(),
            site_rot: Matrix3::identity(),
            site_linvel: Vector3::zeros(),
            site_angvel: Vector3::zeros(),
            jacobian: jac.clone(),
            mass: mass.clone(),
            gravity: DVector::zeros(n),
            coriolis: DVector::zeros(n),
            q: DVector::zeros(n),
            qdot: DVector::zeros(n),
        };
        let mut osc = OscPose::new(OscConfig::default());
        osc.hold(&base);
        let moved = ArmDynamics {
            q: DVector::from_element(n, 0.3),
            ..base
        };
        let (tau, _) = osc.torques(&moved, &[1e6; 7]);
        assert!(tau.norm() > 1e-3, "the posture task must act when q != q0");
        // Task-space acceleration J M^-1 tau of the nullspace torque is zero.
        let acc = &jac * mass.try_inverse().unwrap() * &tau;
        assert!(
            acc.norm() < 1e-9 * tau.norm().max(1.0),
            "task acceleration {acc}"
        );
    }

    #[test]
    fn goals_follow_robosuite_delta_semantics() {
        let mut osc = OscPose::new(OscConfig::default());
        let r0 = Matrix3::identity();
        osc.set_goal(
            &[1.0, -0.5, 0.0, 0.0, 0.0, 0.0],
            &at(Vector3::new(0.1, 0.2, 0.3), r0),
        );
        let (p, r) = osc.goal().unwrap();
        assert!((p - Vector3::new(0.15, 0.175, 0.3)).norm() < 1e-12);
        assert_eq!(r, r0);
        // A rotation about z by 0.5 rad/unit, left-multiplied in the world frame.
        osc.set_goal(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.2], &at(p, r0));
        let (_, r1) = osc.goal().unwrap();
        let expect = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.1);
        assert!((r1 - expect.matrix()).norm() < 1e-7);
        // A zero rotation keeps the previous goal orientation, not the current one.
        let drifted = Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3);
        osc.set_goal(&[0.0; 6], &at(p, *drifted.matrix()));
        assert_eq!(osc.goal().unwrap().1, r1);
    }

    #[test]
    fn torques_are_clipped_and_reported() {
        let mut osc = OscPose::new(OscConfig::default());
        let d = at(Vector3::zeros(), Matrix3::identity());
        osc.set_goal(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &d);
        let (tau, clipped) = osc.torques(&d, &[0.5; 6]);
        assert!(clipped);
        assert!((tau[0] - 0.5).abs() < 1e-12, "{tau}");
        let (tau, clipped) = osc.torques(&d, &[100.0; 6]);
        assert!(!clipped);
        assert!(
            (tau[0] - 150.0 * 0.05).abs() < 1e-9,
            "F = kp * 0.05 m with unit inertia: {tau}"
        );
    }
}
