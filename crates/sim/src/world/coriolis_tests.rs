//! The controller's Coriolis/centrifugal torques against Rapier's own multibody dynamics: with
//! gravity, damping and joint friction off and the arm spinning, applying `C(q, q') q'` as joint
//! torques must cancel the joint accelerations the motion causes by itself.

use super::World;
use crate::scene::Scene;
use phaselora_urdf::RobotDescription;
use rand::SeedableRng;
use std::sync::Arc;

/// Joint accelerations (rad/s^2) over one 0.1 ms step from `qdot`, with `compensate * C q'`
/// applied as joint torques.
fn arm_accelerations(scene: &str, qdot: &[f32], compensate: f64) -> (Vec<f64>, f64) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Arc::new(Scene::load(root.join(scene)).unwrap());
    let desc = RobotDescription::from_file(&scene.urdf_path).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut w = World::new(scene, &desc, &mut rng).unwrap();
    w.phys.gravity = rapier3d::math::Vector::ZERO;
    let dt = 1e-4;
    w.phys.integration_parameters.dt = dt;
    let dofs = w.robot.arm_dofs.clone();
    {
        let mb = w
            .phys
            .multibody_joints
            .get_multibody_mut(w.robot.multibody)
            .unwrap();
        mb.damping_mut().fill(0.0);
        mb.frictions_mut().fill(0.0);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for (&d, &q) in dofs.iter().zip(qdot) {
            v[d] = q;
        }
    }
    let d = w.dynamics();
    let c_norm = d.coriolis.norm();
    let tau = &d.coriolis * compensate;
    w.robot
        .apply_arm_torques(&mut w.phys.multibody_joints, tau.as_slice());
    w.phys.step();
    let mb = w.robot.multibody(&w.phys.multibody_joints);
    let v = mb.generalized_velocity();
    let acc = dofs
        .iter()
        .zip(qdot)
        .map(|(&d, &q0)| (v[d] - q0) as f64 / dt as f64)
        .collect();
    (acc, c_norm)
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[test]
fn coriolis_torques_cancel_velocity_product_accelerations() {
    for (scene, qdot) in [
        (
            "scenes/panda_cube.toml",
            vec![0.8f32, -0.6, 0.7, 0.9, -0.8, 1.0, -0.9],
        ),
        (
            "scenes/piper_red_cube.toml",
            vec![1.0, -0.8, 0.9, 1.2, -1.0, 1.5],
        ),
    ] {
        let (free, c_norm) = arm_accelerations(scene, &qdot, 0.0);
        let (compensated, _) = arm_accelerations(scene, &qdot, 1.0);
        let (half, _) = arm_accelerations(scene, &qdot, 0.5);
        let ratio = norm(&compensated) / norm(&free);
        eprintln!(
            "{scene}: |C q'| = {c_norm:.4} N m, |q''| free {:.4}, compensated {:.5} rad/s^2 (ratio {ratio:.4})",
            norm(&free),
            norm(&compensated)
        );
        assert!(
            norm(&free) > 0.05,
            "{scene}: the motion must accelerate the joints"
        );
        assert!(
            ratio < 0.01,
            "{scene}: C q' leaves {ratio:.3} of the acceleration"
        );
        // Half the torque leaves half the acceleration: the response is the linear one.
        let half_ratio = norm(&half) / norm(&free);
        assert!(
            (half_ratio - 0.5).abs() < 0.02,
            "{scene}: half compensation leaves {half_ratio:.3}"
        );
    }
}
