//! The wrist camera rides on the gripper: above an object, it sees it between the open fingers.

mod common;

use common::{env, image, pixel, renderer};
use phaselora_gym::Env;
use phaselora_sim::RgbImage;
use phaselora_sim::scripted::{Phase, PickPlace};

fn is_red(p: [u8; 3]) -> bool {
    p[0] > 120 && (p[0] as u32) > 3 * p[1] as u32 && (p[0] as u32) > 3 * p[2] as u32
}

/// Finger pads and gripper are near black (the table and the cube are not).
fn is_finger(p: [u8; 3]) -> bool {
    p.iter().all(|&v| v < 45)
}

fn pixels(image: &RgbImage) -> impl Iterator<Item = (u32, u32, [u8; 3])> + '_ {
    (0..image.height).flat_map(move |r| (0..image.width).map(move |c| (c, r, pixel(image, c, r))))
}

#[test]
fn wrist_camera_sees_the_cube_between_open_fingers_above_it() {
    wrist_view_above_the_cube("piper_red_cube.toml");
}

#[test]
fn panda_eye_in_hand_sees_the_cube_between_open_fingers_above_it() {
    wrist_view_above_the_cube("panda_cube.toml");
}

/// Runs the expert of `scene` until it is above the cube and checks the wrist image.
fn wrist_view_above_the_cube(scene: &str) {
    let Some(r) = renderer() else { return };
    let mut env = env(scene, 0);
    let mut expert = PickPlace::for_scene(&env.scene().spec).expect("the scene has an On goal");
    let mut obs = phaselora_sim::observe_state(env.world().unwrap());
    let mut steps = 0;
    while expert.phase() != Phase::Descend {
        let action = expert.act(&obs);
        obs = env.step(&action).expect("step").obs;
        steps += 1;
        assert!(steps < 200, "the expert never got above the cube");
    }
    assert!(
        obs.finger_positions.iter().all(|&f| f.abs() > 0.02),
        "fingers open: {:?}",
        obs.finger_positions
    );
    let images = r
        .render_cameras(env.world().unwrap(), &env.scene().spec.cameras)
        .unwrap();
    let wrist = image(&images, "wrist");

    let red: Vec<(u32, u32)> = pixels(wrist)
        .filter(|&(_, _, p)| is_red(p))
        .map(|(c, r, _)| (c, r))
        .collect();
    assert!(
        red.len() > 40,
        "the cube fills part of the view, got {} red pixels",
        red.len()
    );
    let (c_min, c_max) = (
        red.iter().map(|p| p.0).min().unwrap(),
        red.iter().map(|p| p.0).max().unwrap(),
    );
    let mean_col = red.iter().map(|p| p.0 as f32).sum::<f32>() / red.len() as f32;
    assert!(
        (32.0..96.0).contains(&mean_col),
        "the cube is near the middle of the view, at column {mean_col}"
    );
    // Some row through the cube has finger pixels on both sides of it.
    let between = (0..wrist.height).any(|row| {
        let in_row = |f: &dyn Fn(u32) -> bool| {
            (0..wrist.width).any(|c| f(c) && is_finger(pixel(wrist, c, row)))
        };
        red.iter().any(|p| p.1 == row) && in_row(&|c| c < c_min) && in_row(&|c| c > c_max)
    });
    assert!(
        between,
        "no image row shows a finger left and right of the cube"
    );
}
