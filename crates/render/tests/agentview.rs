//! The agentview camera sees the scene's objects where they are, in their colours, with hidden
//! surfaces removed.

mod common;

use common::{env, image, pixel, project, renderer, top_of};
use phaselora_gym::Env;
use phaselora_sim::{Scene, TabletopEnv};
use std::sync::Arc;

fn describe(p: [u8; 3]) -> String {
    format!("rgb({}, {}, {})", p[0], p[1], p[2])
}

#[test]
fn known_objects_have_their_colours_at_their_pixels() {
    let Some(r) = renderer() else { return };
    let env = env("libero_spatial_0.toml", 0);
    let images = r
        .render_batch(&[env.world().unwrap()])
        .unwrap()
        .pop()
        .unwrap();
    let agentview = image(&images, "agentview");
    assert_eq!((agentview.width, agentview.height), (128, 128));

    // The plate is white-ish: every channel bright.
    let (c, row) = project(&env, "agentview", top_of(&env, "plate_1", 0.019));
    let p = pixel(agentview, c, row);
    assert!(
        p.iter().all(|&v| v > 170),
        "plate at ({c}, {row}) is {}",
        describe(p)
    );

    // The cookie box is red: red well above green and blue.
    let (c, row) = project(&env, "agentview", top_of(&env, "cookies_1", 0.019));
    let p = pixel(agentview, c, row);
    assert!(
        p[0] > 120 && p[0] as f32 > 2.0 * p[1] as f32 && p[0] as f32 > 2.0 * p[2] as f32,
        "cookie box at ({c}, {row}) is {}",
        describe(p)
    );

    // "black bowl": the inside of the bowl is black.
    let (c, row) = project(&env, "agentview", top_of(&env, "akita_black_bowl_1", 0.008));
    let p = pixel(agentview, c, row);
    assert!(
        p.iter().all(|&v| v < 40),
        "black bowl at ({c}, {row}) is {}",
        describe(p)
    );
}

#[test]
fn red_cube_and_yellow_plate_look_that_way() {
    let Some(r) = renderer() else { return };
    let env = env("piper_red_cube.toml", 0);
    let images = r
        .render_cameras(env.world().unwrap(), &env.scene().spec.cameras)
        .unwrap();
    let agentview = image(&images, "agentview");
    let (c, row) = project(&env, "agentview", top_of(&env, "red_cube", 0.04));
    let p = pixel(agentview, c, row);
    assert!(
        p[0] > 150 && p[1] < 60 && p[2] < 60,
        "red cube is {}",
        describe(p)
    );
    let (c, row) = project(&env, "agentview", top_of(&env, "yellow_plate", 0.015));
    let p = pixel(agentview, c, row);
    assert!(
        p[0] > 150 && p[1] > 120 && p[2] < 70,
        "yellow plate is {}",
        describe(p)
    );
}

/// The red-cube scene with a tall blue box between the agentview camera and the cube (or,
/// with `wall_y` far aside, out of the way). The cube is declared first, so it is drawn after
/// the wall: without a depth test it would paint over it.
fn occlusion_scene(wall_y: f32) -> TabletopEnv {
    let path = common::scene_path("occlusion_test.toml");
    let text = format!(
        r#"
name = "occlusion_test"
instruction = "look"
max_episode_steps = 10

[robot]
urdf = "../assets/robots/piper/piper.urdf"
base_position = [-0.30, 0.0, 0.75]
initial_joints = [0.0, 1.338, -0.9107, 0.0, 1.0563, 0.0]

[table]
size = [0.8, 1.0, 0.04]
top_height = 0.75

[[objects]]
name = "red_cube"
shape = {{ type = "box", size = [0.04, 0.04, 0.04] }}
mass = 0.05
color = [0.85, 0.08, 0.08]

[[objects]]
name = "blue_wall"
shape = {{ type = "box", size = [0.04, 0.24, 0.32] }}
mass = 2.0
color = [0.10, 0.20, 0.90]

[[regions]]
name = "cube"
rect = [-0.001, 0.199, 0.001, 0.201]

[[regions]]
name = "wall"
rect = [0.199, {lo}, 0.201, {hi}]

[[init]]
object = "red_cube"
region = "cube"

[[init]]
object = "blue_wall"
region = "wall"

[[goal]]
predicate = "on"
args = ["red_cube", "blue_wall"]

[[cameras]]
name = "agentview"
position = [0.45, 0.0, 1.25]
look_at = [-0.10, 0.0, 0.75]
"#,
        lo = wall_y - 0.001,
        hi = wall_y + 0.001
    );
    let scene = Scene::from_str(&text, &path).expect("occlusion scene is valid");
    let mut env = TabletopEnv::new(Arc::new(scene)).expect("robot loads");
    env.reset(Some(0), None).expect("reset");
    env
}

#[test]
fn an_occluded_object_is_hidden() {
    let Some(r) = renderer() else { return };
    for (wall_y, hidden) in [(0.11, true), (-0.35, false)] {
        let env = occlusion_scene(wall_y);
        let images = r
            .render_batch(&[env.world().unwrap()])
            .unwrap()
            .pop()
            .unwrap();
        let (c, row) = project(&env, "agentview", top_of(&env, "red_cube", 0.03));
        let p = pixel(image(&images, "agentview"), c, row);
        let red = p[0] > 150 && p[1] < 60 && p[2] < 60;
        let blue = p[2] > 150 && p[0] < 60;
        if hidden {
            assert!(
                blue && !red,
                "cube behind the wall must be hidden, got {}",
                describe(p)
            );
        } else {
            assert!(
                red,
                "cube without the wall must be seen, got {}",
                describe(p)
            );
        }
    }
}
