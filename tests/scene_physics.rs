//! The scene's `[physics]` table: hand-written scenes have none (Rapier's defaults, untouched),
//! imported LIBERO scenes carry the importer's speed settings; objects then sleep early, and
//! nothing the robot is near is ever asleep after the wake step; bad values are rejected.

use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::expert::GoalExpert;
use phaselora_sim::rapier3d::parry::bounding_volume::BoundingVolume;
use phaselora_sim::rapier3d::parry::shape::Shape;
use phaselora_sim::scene::PhysicsSpec;
use phaselora_sim::{Scene, TabletopEnv};
use std::path::Path;
use std::sync::Arc;

fn imported(suite: &str, id: usize) -> Arc<Scene> {
    let path = scene_path(Path::new("scenes/libero"), suite, id).unwrap();
    Arc::new(Scene::load(&path).unwrap())
}

fn at_init_state_0(scene: Arc<Scene>) -> TabletopEnv {
    let mut env = TabletopEnv::new(scene).unwrap();
    let mut o = Info::new();
    o.insert("init_state".into(), InfoValue::Int(0));
    env.reset(Some(0), Some(&o)).unwrap();
    env
}

#[test]
fn hand_written_scenes_have_no_physics_table_and_imported_ones_do() {
    for path in [
        "scenes/libero_spatial_0.toml",
        "scenes/piper_red_cube.toml",
        "scenes/panda_cube.toml",
        "scenes/piper_real/00_red_cube.toml",
    ] {
        let s = Scene::load(path).unwrap();
        assert_eq!(s.spec.physics, PhysicsSpec::default(), "{path}");
    }
    let p = &imported("libero_goal", 3).spec.physics;
    assert_eq!(p.solver_iterations, Some(1));
    assert_eq!(p.prediction_distance, Some(0.005));
    assert_eq!(p.sleep_after, Some(0.05));
    assert!(p.wake_near_robot);
    assert_eq!(p.contact_recycle_distance, Some(0.01));
}

#[test]
fn bad_physics_values_are_rejected_with_their_line() {
    let base = std::fs::read_to_string("tests/data/panda_grasp_cube.toml").unwrap();
    for (table, field) in [
        ("solver_iterations = 0", "physics.solver_iterations"),
        ("prediction_distance = -0.01", "physics.prediction_distance"),
        ("sleep_after = nan", "physics.sleep_after"),
        (
            "contact_recycle_distance = -0.001",
            "physics.contact_recycle_distance",
        ),
    ] {
        let text = format!("{base}\n[physics]\n{table}\n");
        let e = Scene::from_str(&text, Path::new("tests/data/x.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(field), "{table}: {msg}");
        let line = text.lines().position(|l| l == table).unwrap() + 1;
        assert!(msg.contains(&format!("x.toml:{line}:")), "{table}: {msg}");
    }
}

#[test]
fn imported_objects_sleep_after_the_short_delay() {
    // LIBERO's init state 0 rests: after 3 control steps (0.15 s) every object sleeps; the
    // same scene with Rapier's 0.5 s delay still has them awake.
    let scene = imported("libero_spatial", 0);
    let mut slow = (*scene).clone();
    slow.spec.physics.sleep_after = None;
    for (scene, asleep_expected) in [(scene, true), (Arc::new(slow), false)] {
        let mut env = at_init_state_0(scene);
        for _ in 0..3 {
            env.step(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
        }
        let w = env.world().unwrap();
        let asleep = w
            .objects()
            .iter()
            .filter(|o| w.bodies()[o.body].is_sleeping())
            .count();
        if asleep_expected {
            assert_eq!(asleep, w.objects().len());
        } else {
            assert_eq!(asleep, 0);
        }
    }
}

#[test]
fn nothing_near_the_robot_sleeps_through_an_expert_episode() {
    // The expert picks the bowl and places it on the plate: after every step (the wake rule
    // runs after every physics step) no sleeping body has a collider whose bounding box comes
    // within the prediction distance of a robot collider's (the broad-phase pairs are the
    // candidates; Rapier's fattened leaves make pairs of far colliders too, and those bodies
    // may sleep); the episode succeeds.
    let scene = imported("libero_spatial", 0);
    let margin = scene.spec.physics.prediction_distance.unwrap() / 2.0;
    let mut expert = GoalExpert::for_scene(&scene.spec).unwrap();
    let mut env = at_init_state_0(scene);
    let mut success = false;
    let (mut woken_near, mut far_pairs_asleep) = (0, 0);
    for _ in 0..220 {
        let a = expert.act(env.world().unwrap());
        let s = env.step(&a).unwrap();
        let w = env.world().unwrap();
        for link in &w.robot().loaded.links {
            for &c in &link.colliders {
                // The exact box (a robot hull's own `compute_aabb` is a cheaper, wider one).
                let rc = &w.colliders()[c];
                let robot_box = match phaselora_sim::phaselora_urdf::convex_polyhedron(rc.shape()) {
                    Some(hull) => hull
                        .compute_aabb(rc.position())
                        .loosened(rc.contact_skin() + margin),
                    None => rc.compute_collision_aabb(margin),
                };
                for pair in w.narrow_phase().contact_pairs_with(c) {
                    let other = if pair.collider1 == c {
                        pair.collider2
                    } else {
                        pair.collider1
                    };
                    let co = &w.colliders()[other];
                    let b = &w.bodies()[co.parent().unwrap()];
                    if !b.is_dynamic() {
                        continue;
                    }
                    if robot_box.intersects(&co.compute_collision_aabb(margin)) {
                        woken_near += 1;
                        assert!(
                            !b.is_sleeping(),
                            "a body near the robot sleeps (collider {other:?})"
                        );
                    } else if b.is_sleeping() {
                        far_pairs_asleep += 1;
                    }
                }
            }
        }
        if s.terminated {
            success = true;
            break;
        }
    }
    assert!(woken_near > 0, "the robot never came near an object");
    assert!(
        far_pairs_asleep > 0,
        "no far broad-phase pair with a sleeping body: the test no longer tells the rules apart"
    );
    assert!(
        success,
        "the expert failed libero_spatial[0] at init state 0"
    );
}
