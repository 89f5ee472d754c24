//! OSC_POSE tracking, on the Piper and on the Panda: a held goal is reached within 2 mm / 1 deg
//! within 1 s of simulated time, and zero actions hold the grasp site within 1 mm over 10 s
//! (gravity compensation works).

mod common;
use common::*;
use phaselora_gym::Env;
use phaselora_sim::world::{PHYSICS_DT, SUBSTEPS};

fn angle_between(a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>) -> f64 {
    let r = a.transpose() * b;
    ((r.trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn held_goal_is_reached_within_one_second() {
    // Several goals: translations along each axis and a combined rotation.
    let actions: [[f32; 7]; 4] = [
        [0.6, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
        [0.0, -0.6, 0.4, 0.0, 0.0, 0.0, -1.0],
        [0.0, 0.0, -0.8, 0.0, 0.0, 0.0, -1.0],
        [0.2, 0.2, 0.0, 0.2, -0.2, 0.3, -1.0],
    ];
    for (scene, action) in [
        "scenes/piper_red_cube.toml",
        "scenes/panda_cube.toml",
        "tests/data/panda_grasp_cube_libero_physics.toml",
    ]
    .into_iter()
    .flat_map(|s| actions.map(|a| (s, a)))
    {
        let (mut env, _) = env(scene, 0);
        env.step(&action).expect("step"); // sets the goal, then 50 ms of tracking
        let world = env.world_mut().unwrap();
        let (goal_pos, goal_rot) = world.osc().goal().expect("goal set");
        let remaining = (1.0 / PHYSICS_DT as f64).round() as usize - SUBSTEPS;
        world.hold(remaining);
        let site = world.robot().site_pose(world.bodies());
        let p = site.translation;
        let err_mm = ((p.x as f64 - goal_pos.x).powi(2)
            + (p.y as f64 - goal_pos.y).powi(2)
            + (p.z as f64 - goal_pos.z).powi(2))
        .sqrt()
            * 1e3;
        let m = site.rotation;
        let cols = [
            m * rapier3d::math::Vector::X,
            m * rapier3d::math::Vector::Y,
            m * rapier3d::math::Vector::Z,
        ];
        let rot = nalgebra::Matrix3::from_fn(|r, c| cols[c][r] as f64);
        let err_deg = angle_between(&rot, &goal_rot);
        eprintln!(
            "{scene} action {action:?}: after 1 s, {err_mm:.3} mm and {err_deg:.3} deg from the goal"
        );
        assert!(
            err_mm <= 2.0,
            "{scene} action {action:?}: position error {err_mm:.3} mm after 1 s"
        );
        assert!(
            err_deg <= 1.0,
            "{scene} action {action:?}: orientation error {err_deg:.3} deg after 1 s"
        );
    }
}

#[test]
fn zero_action_holds_the_grasp_site_for_ten_seconds() {
    for scene in [
        "scenes/piper_red_cube.toml",
        "scenes/libero_spatial_0.toml",
        "scenes/panda_cube.toml",
        "tests/data/panda_grasp_cube_libero_physics.toml",
    ] {
        let (mut env, obs) = env(scene, 3);
        let start = obs.grasp_site_position;
        let mut worst = 0.0f32;
        for _ in 0..200 {
            let s = env
                .step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])
                .expect("step");
            worst = worst.max(dist(s.obs.grasp_site_position, start));
        }
        eprintln!(
            "{scene}: worst drift over 10 s of zero actions {:.4} mm",
            worst * 1e3
        );
        assert!(
            worst <= 1e-3,
            "{scene}: grasp site drifted {:.4} mm in 10 s",
            worst * 1e3
        );
    }
}

#[test]
fn controller_mass_matrix_matches_rapier() {
    // The OSC builds M = sum J_i^T M_i J_i from link Jacobians; Rapier integrates with its own
    // augmented mass matrix. They must agree (the augmented one adds only dt-scaled damping).
    for (scene, seed) in ["scenes/libero_spatial_0.toml", "scenes/panda_cube.toml"]
        .into_iter()
        .flat_map(|s| (0..3).map(move |seed| (s, seed)))
    {
        let (mut env, _) = env(scene, seed);
        env.step(&[0.3, -0.2, 0.1, 0.1, 0.0, -0.1, 1.0]).unwrap();
        let (mine, rapier) = env.world().unwrap().mass_matrix_check();
        let rel = (&mine - &rapier).norm() / rapier.norm();
        assert!(
            rel < 0.01,
            "{scene}: relative difference {rel:.4}\nmine {mine}\nrapier {rapier}"
        );
    }
}
