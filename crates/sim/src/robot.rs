//! The simulated arm: which joints are the arm and the fingers, where the grasp site is, and
//! the rigid-body quantities the operational-space controller needs (site Jacobian, joint-space
//! mass matrix, gravity and Coriolis torques), all read from the Rapier multibody.

use crate::error::SimError;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use phaselora_urdf::{JointKind, LoadedRobot};
use rapier3d::prelude::*;
use std::path::Path;

/// Name of the URDF frame the controller drives (between the finger pads).
pub const GRASP_SITE: &str = "grasp_site";
/// Name of the URDF frame the wrist camera rides on.
pub const CAMERA_MOUNT: &str = "camera_mount";
/// Stiffness (N m / rad) of the implicit joint springs that carry the arm torques
/// ([`Robot::apply_arm_torques`]).
pub(crate) const TORQUE_SPRING_K: f32 = 1e-3;

/// The arm inside a world.
#[derive(Debug, Clone)]
pub struct Robot {
    /// What the URDF loader built.
    pub loaded: LoadedRobot,
    /// Multibody that holds the arm.
    pub(crate) multibody: MultibodyIndex,
    /// Indices into `loaded.joints` of the arm joints (revolute, not mimic), in URDF order.
    pub(crate) arm: Vec<usize>,
    /// Indices into `loaded.joints` of the finger joints (prismatic): leader first.
    pub(crate) fingers: Vec<usize>,
    /// Generalized-coordinate index of every arm joint.
    pub(crate) arm_dofs: Vec<usize>,
    /// Torque limit per arm joint (N m).
    pub(crate) effort: Vec<f32>,
    /// Body of the link that carries the grasp site and its offset.
    pub(crate) site_body: RigidBodyHandle,
    pub(crate) site_local: Pose,
    /// Multibody link id of `site_body`.
    pub(crate) site_link: usize,
}

/// Quantities of one instant, in world coordinates, restricted to the arm's joints.
pub struct ArmDynamics {
    /// Grasp-site position (m).
    pub site_pos: Vector3<f64>,
    /// Grasp-site orientation (rotation matrix, columns = site axes in world).
    pub site_rot: Matrix3<f64>,
    /// Site linear velocity (m/s).
    pub site_linvel: Vector3<f64>,
    /// Site angular velocity (rad/s).
    pub site_angvel: Vector3<f64>,
    /// 6 x n Jacobian (rows: linear, angular) of the site w.r.t. the arm joints.
    pub jacobian: DMatrix<f64>,
    /// n x n joint-space mass matrix of the arm joints (armature included).
    pub mass: DMatrix<f64>,
    /// Torques that cancel gravity on every link (N m).
    pub gravity: DVector<f64>,
    /// Coriolis and centrifugal torques `C(q, q') q'` (N m): with `gravity`, MuJoCo's
    /// `qfrc_bias`, which robosuite's OSC adds to its command.
    pub coriolis: DVector<f64>,
    /// Arm joint positions (rad).
    pub q: DVector<f64>,
    /// Arm joint velocities (rad/s).
    pub qdot: DVector<f64>,
}

fn v3(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

/// Angular velocity, angular acceleration and centre-of-mass acceleration of `link` when the
/// joint accelerations are zero (the velocity-product terms `J' q'`), from its parent's (in
/// `kin`, by link id) and its own one-dof revolute or prismatic joint. World frame.
fn velocity_product_accelerations(
    mb: &Multibody,
    link: &MultibodyLink,
    bodies: &RigidBodySet,
    kin: &[(Vector3<f64>, Vector3<f64>, Vector3<f64>)],
    qd: nalgebra::DVectorView<'_, f32>,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let zero = Vector3::zeros();
    let rb = &bodies[link.rigid_body_handle()];
    let c = v3(rb.center_of_mass());
    let Some(parent) = link.parent_id().and_then(|p| mb.link(p)) else {
        return (zero, zero, zero);
    };
    let (wp, ap, accp) = kin[parent.link_id()];
    let cp = v3(bodies[parent.rigid_body_handle()].center_of_mass());
    // Acceleration of a point `x` fixed to the parent.
    let on_parent = |x: Vector3<f64>| {
        let r = x - cp;
        accp + ap.cross(&r) + wp.cross(&wp.cross(&r))
    };
    let data = &link.joint().data;
    if link.joint().ndofs() != 1 {
        return (wp, ap, on_parent(c));
    }
    let qdot = qd[link.assembly_id()] as f64;
    let j = mb.body_jacobian(link.link_id());
    let d = link.assembly_id();
    if data.locked_axes.contains(JointAxesMask::LIN_X) {
        // Revolute about `s` through the joint anchor `o`.
        let s = Vector3::new(j[(3, d)] as f64, j[(4, d)] as f64, j[(5, d)] as f64);
        let o = v3((*rb.position() * data.local_frame2).translation);
        let w = wp + s * qdot;
        let alpha = ap + wp.cross(&s) * qdot;
        let r = c - o;
        (
            w,
            alpha,
            on_parent(o) + alpha.cross(&r) + w.cross(&w.cross(&r)),
        )
    } else {
        // Prismatic along `s`: the sliding point also sees the Coriolis term 2 w_p x s q'.
        let s = Vector3::new(j[(0, d)] as f64, j[(1, d)] as f64, j[(2, d)] as f64);
        (wp, ap, on_parent(c) + wp.cross(&s) * (2.0 * qdot))
    }
}

impl Robot {
    /// Wraps a loaded robot; checks that it has revolute arm joints, prismatic fingers and a
    /// grasp site.
    pub(crate) fn new(
        loaded: LoadedRobot,
        joints: &MultibodyJointSet,
        urdf: &Path,
    ) -> Result<Self, SimError> {
        let err = |reason: String| SimError::Robot {
            path: urdf.to_owned(),
            reason,
        };
        let mut arm = Vec::new();
        let mut fingers = Vec::new();
        for (i, j) in loaded.joints.iter().enumerate() {
            match j.kind {
                JointKind::Revolute | JointKind::Continuous if j.mimic_of.is_none() => arm.push(i),
                JointKind::Prismatic => fingers.push(i),
                _ => {}
            }
        }
        fingers.sort_by_key(|&i| loaded.joints[i].mimic_of.is_some());
        if arm.len() < 6 {
            return Err(err(format!(
                "expected at least 6 revolute arm joints, found {}",
                arm.len()
            )));
        }
        if fingers.is_empty() {
            return Err(err("no prismatic finger joint".into()));
        }
        let site = loaded.frame(GRASP_SITE).ok_or_else(|| {
            err(format!(
                "no `{GRASP_SITE}` link (the point the controller drives)"
            ))
        })?;
        let first_body = loaded
            .links
            .first()
            .map(|l| l.body)
            .ok_or_else(|| err("no links".into()))?;
        let multibody = joints
            .rigid_body_link(first_body)
            .map(|l| l.multibody)
            .ok_or_else(|| err("robot is not a multibody".into()))?;
        let site_link = joints
            .rigid_body_link(site.body)
            .map(|l| l.id)
            .ok_or_else(|| err("grasp site body is not a multibody link".into()))?;
        Ok(Self {
            arm_dofs: arm.iter().map(|&i| loaded.joints[i].dof_index).collect(),
            effort: arm
                .iter()
                .map(|&i| loaded.joints[i].effort as f32)
                .collect(),
            site_body: site.body,
            site_local: site.local,
            site_link,
            arm,
            fingers,
            multibody,
            loaded,
        })
    }

    /// Number of arm joints.
    pub fn arm_dof(&self) -> usize {
        self.arm.len()
    }

    /// The multibody holding the arm.
    pub(crate) fn multibody<'a>(&self, joints: &'a MultibodyJointSet) -> &'a Multibody {
        joints
            .get_multibody(self.multibody)
            .expect("robot multibody exists for the world's lifetime")
    }

    /// Grasp-site pose in the world.
    pub fn site_pose(&self, bodies: &RigidBodySet) -> Pose {
        *bodies[self.site_body].position() * self.site_local
    }

    /// Arm joint positions (rad) and velocities (rad/s).
    pub(crate) fn arm_state(&self, joints: &MultibodyJointSet) -> (Vec<f32>, Vec<f32>) {
        let q = self.loaded.joint_positions(joints);
        let mb = self.multibody(joints);
        let v = mb.generalized_velocity();
        let qa = self.arm.iter().map(|&i| q[i]).collect();
        let va = self.arm_dofs.iter().map(|&d| v[d]).collect();
        (qa, va)
    }

    /// Finger joint positions (m): the leader's opening, the mimic finger's negative opening.
    pub(crate) fn finger_positions(&self, joints: &MultibodyJointSet) -> Vec<f32> {
        let q = self.loaded.joint_positions(joints);
        self.fingers.iter().map(|&i| q[i]).collect()
    }

    /// Largest finger joint speed (m/s): whether the fingers have stopped (on an object or
    /// at their limit).
    pub fn finger_speed(&self, joints: &MultibodyJointSet) -> f32 {
        let mb = self.multibody(joints);
        let v = mb.generalized_velocity();
        self.fingers
            .iter()
            .filter_map(|&i| v.get(self.loaded.joints[i].dof_index))
            .map(|x| x.abs())
            .fold(0.0, f32::max)
    }

    /// Site kinematics, the arm Jacobian, mass matrix and gravity torques.
    pub(crate) fn dynamics(
        &self,
        bodies: &RigidBodySet,
        joints: &MultibodyJointSet,
        gravity: Vector,
    ) -> ArmDynamics {
        let mb = self.multibody(joints);
        let n = self.arm.len();
        let g = v3(gravity);
        // Joint-space mass matrix M = sum_i J_i^T diag(m_i, I_i) J_i (Jacobians at each link's
        // centre of mass, world frame), plus the per-dof armature, and the gravity and
        // velocity-product torques, all restricted to the arm's dofs (the rows and columns of
        // the full-dof sums that the controller reads; a submatrix of a sum of products is the
        // sum of the products of the submatrices). Accumulated in place: this runs every physics
        // step.
        let dofs = &self.arm_dofs;
        let mut mass = DMatrix::<f64>::zeros(n, n);
        let mut gravity = DVector::<f64>::zeros(n);
        let mut coriolis = DVector::<f64>::zeros(n);
        let qd_full = mb.generalized_velocity();
        // Per link (by id, parents first): angular velocity, and the angular and centre-of-mass
        // accelerations the joint velocities cause at zero joint acceleration (J' q').
        let zero = Vector3::zeros();
        let mut kin = vec![(zero, zero, zero); mb.num_links()];
        // Per arm dof: the link's linear and angular Jacobian columns, and I_w times the latter.
        let mut lin = vec![zero; n];
        let mut ang = vec![zero; n];
        let mut iw_ang = vec![zero; n];
        for link in mb.links() {
            let rb = &bodies[link.rigid_body_handle()];
            if !rb.is_dynamic() {
                continue; // the fixed root: zero Jacobian, infinite inertia
            }
            let j = mb.body_jacobian(link.link_id());
            let (w, alpha, acc) = velocity_product_accelerations(mb, link, bodies, &kin, qd_full);
            kin[link.link_id()] = (w, alpha, acc);
            let m = rb.mass() as f64;
            let local = rb.mass_properties().local_mprops;
            let frame = rb.position().rotation * local.principal_inertia_local_frame;
            let pi = local.principal_inertia();
            let axes = [frame * Vector::X, frame * Vector::Y, frame * Vector::Z];
            let mut iw = Matrix3::<f64>::zeros();
            for (a, &i) in axes.iter().zip([pi.x, pi.y, pi.z].iter()) {
                let a = v3(*a);
                iw += a * a.transpose() * i as f64;
            }
            for (c, &d) in dofs.iter().enumerate() {
                lin[c] = Vector3::new(j[(0, d)] as f64, j[(1, d)] as f64, j[(2, d)] as f64);
                ang[c] = Vector3::new(j[(3, d)] as f64, j[(4, d)] as f64, j[(5, d)] as f64);
                iw_ang[c] = iw * ang[c];
            }
            let weight = g * m;
            let lin_force = acc * m;
            let torque = iw * alpha + w.cross(&(iw * w));
            for r in 0..n {
                for c in 0..n {
                    mass[(r, c)] += lin[r].dot(&lin[c]) * m + ang[r].dot(&iw_ang[c]);
                }
                gravity[r] -= lin[r].dot(&weight);
                coriolis[r] += lin[r].dot(&lin_force) + ang[r].dot(&torque);
            }
        }
        let armature = mb.armature();
        for (r, &d) in dofs.iter().enumerate() {
            mass[(r, r)] += armature[d] as f64;
        }

        let rb = &bodies[self.site_body];
        let site = *rb.position() * self.site_local;
        let site_pos = v3(site.translation);
        let com = v3(rb.center_of_mass());
        let r = site_pos - com;
        let j = mb.body_jacobian(self.site_link);
        let mut jacobian = DMatrix::<f64>::zeros(6, n);
        let sk = skew(&r);
        for (c, &d) in dofs.iter().enumerate() {
            let lin = Vector3::new(j[(0, d)] as f64, j[(1, d)] as f64, j[(2, d)] as f64);
            let ang = Vector3::new(j[(3, d)] as f64, j[(4, d)] as f64, j[(5, d)] as f64);
            // v_site = v_com + w x r = v_com - [r]x w
            let v = lin - sk * ang;
            for k in 0..3 {
                jacobian[(k, c)] = v[k];
                jacobian[(k + 3, c)] = ang[k];
            }
        }
        let angvel = v3(rb.angvel());
        let linvel = v3(rb.linvel()) + angvel.cross(&r);
        let m = site.rotation;
        let cols = [m * Vector::X, m * Vector::Y, m * Vector::Z];
        let site_rot = Matrix3::from_columns(&[v3(cols[0]), v3(cols[1]), v3(cols[2])]);
        let qs = self.loaded.joint_positions(joints);
        let v = mb.generalized_velocity();
        let q = DVector::from_iterator(n, self.arm.iter().map(|&i| qs[i] as f64));
        let qdot = DVector::from_iterator(n, dofs.iter().map(|&d| v[d] as f64));
        ArmDynamics {
            site_pos,
            site_rot,
            site_linvel: linvel,
            site_angvel: angvel,
            jacobian,
            mass,
            gravity,
            coriolis,
            q,
            qdot,
        }
    }

    /// Applies generalized torques to the arm joints through each joint's implicit multibody
    /// spring: stiffness [`TORQUE_SPRING_K`], rest `q + tau / k`, so the spring's generalized
    /// force `-k (q - rest)` is `tau` on the joint's own dof and zero on every other. Unlike
    /// link torques (`RigidBody::add_torque`), this touches no rigid body, so Rapier does not
    /// treat the links as modified by the user and keeps its solver contact graph from one step
    /// to the next. The spring's implicit terms are negligible at this stiffness: `k h q'`
    /// (h = the solver substep, 1 ms) is 1e-6 N m per rad/s, `k h^2` on the mass-matrix diagonal
    /// 1e-9 kg m^2, the change of `-k q` over a 2 ms step 1e-6 N m per mrad moved; the f32 rest
    /// keeps `tau` to ~1e-7 relative.
    pub(crate) fn apply_arm_torques(&self, joints: &mut MultibodyJointSet, tau: &[f64]) {
        let Some(mb) = joints.get_multibody_mut_internal(self.multibody) else {
            return;
        };
        for (k, &ji) in self.arm.iter().enumerate() {
            let joint = &self.loaded.joints[ji];
            let Some(link) = mb.link_mut(joint.multibody_link_id) else {
                continue;
            };
            let q = link.joint().coords()[joint.coord_axis];
            let rest = q + tau[k] as f32 / TORQUE_SPRING_K;
            link.joint
                .set_spring(joint.coord_axis, TORQUE_SPRING_K, rest);
        }
    }
}
