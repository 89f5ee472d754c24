//! Grasping and resting contact: a 4 cm cube is lifted 10 cm and held for 5 s without slipping;
//! objects at rest on the table stay put and never sink through it.

mod common;
use common::*;
use phaselora_gym::Env;

#[test]
fn cube_is_lifted_and_held_without_slip() {
    lift_and_hold("tests/data/grasp_cube.toml");
}

#[test]
fn panda_lifts_and_holds_the_cube_without_slip() {
    lift_and_hold("tests/data/panda_grasp_cube.toml");
}

#[test]
fn panda_lifts_and_holds_the_cube_under_imported_scene_physics() {
    lift_and_hold("tests/data/panda_grasp_cube_libero_physics.toml");
}

/// Grasps the 4 cm cube of `scene` from above, lifts it 10 cm and holds it for 5 s.
fn lift_and_hold(scene: &str) {
    let (mut env, mut obs) = env(scene, 0);
    let cube0 = obs.object("cube").unwrap().position;
    let grasp = [cube0[0], cube0[1], cube0[2] + 0.036];
    let above = [grasp[0], grasp[1], grasp[2] + 0.08];
    // Open and move above the cube, then descend.
    for (goal, steps) in [(above, 40), (grasp, 40)] {
        for _ in 0..steps {
            obs = env.step(&towards(&obs, goal, -1.0)).unwrap().obs;
        }
    }
    assert!(
        dist(obs.grasp_site_position, grasp) < 0.004,
        "{scene}: did not reach the grasp pose: {:?}",
        obs.grasp_site_position
    );
    for _ in 0..15 {
        obs = env.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]).unwrap().obs;
    }
    let closed = obs.finger_positions[0];
    eprintln!("{scene}: fingers closed on the cube at {closed:.4} m");
    assert!(
        closed > 0.015 && closed < 0.022,
        "{scene}: fingers should stop on the 4 cm cube, opening {closed}"
    );
    // Lift 10 cm.
    let lift = [
        obs.grasp_site_position[0],
        obs.grasp_site_position[1],
        obs.grasp_site_position[2] + 0.10,
    ];
    for _ in 0..40 {
        obs = env.step(&towards(&obs, lift, 1.0)).unwrap().obs;
    }
    let rel = |o: &phaselora_sim::Observation| {
        let c = o.object("cube").unwrap().position;
        [
            c[0] - o.grasp_site_position[0],
            c[1] - o.grasp_site_position[1],
            c[2] - o.grasp_site_position[2],
        ]
    };
    let rel_start = rel(&obs);
    // Hold for 5 s.
    // Hold for 5 s at the lift pose. (Zero actions would let the load pull the site down:
    // robosuite's delta semantics re-anchor the goal at the current pose every step.)
    for _ in 0..100 {
        obs = env.step(&towards(&obs, lift, 1.0)).unwrap().obs;
    }
    let cube1 = obs.object("cube").unwrap().position;
    let rise = cube1[2] - cube0[2];
    let slip = dist(rel(&obs), rel_start);
    eprintln!(
        "{scene}: cube rise {:.1} mm, slip {:.2} mm",
        rise * 1e3,
        slip * 1e3
    );
    assert!(rise >= 0.09, "{scene}: cube rose only {:.1} mm", rise * 1e3);
    assert!(
        slip <= 0.005,
        "{scene}: cube slipped {:.2} mm relative to the fingers",
        slip * 1e3
    );
}

#[test]
fn resting_objects_stay_put_and_above_the_table() {
    let (mut env, obs0) = env("scenes/libero_spatial_0.toml", 1);
    let top = env.scene().spec.table.top_height;
    let mut lowest = f32::INFINITY;
    let mut obs = obs0.clone();
    for _ in 0..200 {
        obs = env.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap().obs;
        for o in &obs.objects {
            lowest = lowest.min(o.position[2]);
        }
    }
    for (a, b) in obs0.objects.iter().zip(&obs.objects) {
        let d = dist(a.position, b.position);
        assert!(d <= 1e-3, "{} drifted {:.3} mm in 10 s", a.name, d * 1e3);
    }
    assert!(
        lowest >= top - 1e-3,
        "an object sank to z = {lowest} below the table top {top}"
    );
}
