//! LIBERO's 130 tasks in the simulator with the Panda: every task resets (sampled and at
//! fixed init state 0); every eval task settles at init state 0 as LIBERO's does; the
//! predicate families hold and fail on live worlds.

use phaselora::libero_scenes::{DUMMY_ACTION, WAIT_STEPS, scene_path, settle};
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::rapier3d::math::{Pose, Rotation, Vector};
use phaselora_sim::scene::PredicateSpec;
use phaselora_sim::{Scene, TabletopEnv};
use std::path::Path;
use std::sync::Arc;

const EVAL_SUITES: [&str; 4] = [
    "libero_spatial",
    "libero_object",
    "libero_goal",
    "libero_10",
];

fn env_for(suite: &str, id: usize) -> TabletopEnv {
    let path = scene_path(Path::new("scenes/libero"), suite, id).unwrap();
    TabletopEnv::new(Arc::new(Scene::load(&path).unwrap())).unwrap()
}

fn init_state(k: i64) -> Info {
    let mut o = Info::new();
    o.insert("init_state".into(), InfoValue::Int(k));
    o
}

fn p(predicate: &str, args: &[&str]) -> PredicateSpec {
    PredicateSpec {
        predicate: predicate.into(),
        args: args.iter().map(|s| s.to_string()).collect(),
    }
}

#[test]
fn all_130_tasks_reset_sampled_and_at_init_state_0() {
    let mut n = 0;
    for suite in phaselora_libero::SUITES {
        for id in 0.. {
            let Ok(path) = scene_path(Path::new("scenes/libero"), suite, id) else {
                break;
            };
            let mut env = TabletopEnv::new(Arc::new(Scene::load(&path).unwrap())).unwrap();
            let (obs, info) = env
                .reset(Some(id as u64), None)
                .unwrap_or_else(|e| panic!("{suite}[{id}] sampled reset: {e}"));
            assert_eq!(obs.joint_positions.len(), 7, "{suite}[{id}]: the Panda");
            assert!(matches!(info.get("instruction"), Some(InfoValue::Text(t)) if !t.is_empty()));
            env.reset(Some(0), Some(&init_state(0)))
                .unwrap_or_else(|e| panic!("{suite}[{id}] init state 0: {e}"));
            n += 1;
        }
    }
    assert_eq!(n, 130);
}

/// Imported articulated fixtures have collision groups of their own (crates/sim/src/world/build.rs,
/// `fixture_groups`): no contact pair ever exists between a fixture's housing and its parts or
/// between two of its parts (their contacts are disabled anyway), while the parts still collide
/// with the table, the objects and the robot.
#[test]
fn articulated_fixture_self_pairs_never_enter_the_broad_phase() {
    // libero_spatial[0]: a wooden cabinet with three drawers, a stove with its knob. With
    // Rapier's 2 cm prediction distance (the scene's 5 mm pairs no part with the table).
    let path = scene_path(Path::new("scenes/libero"), "libero_spatial", 0).unwrap();
    let mut scene = Scene::load(&path).unwrap();
    scene.spec.physics.prediction_distance = None;
    let mut env = TabletopEnv::new(Arc::new(scene)).unwrap();
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    env.step(&DUMMY_ACTION).unwrap();
    let w = env.world().unwrap();
    let parent =
        |c: phaselora_sim::rapier3d::prelude::ColliderHandle| w.colliders()[c].parent().unwrap();
    let robot: Vec<_> = w.robot().loaded.links.iter().map(|l| l.body).collect();
    let (mut part_table, mut checked) = (0, 0);
    for f in w.fixtures().iter().filter(|f| !f.parts.is_empty()) {
        let own: Vec<_> = std::iter::once(f.housing)
            .chain(f.parts.iter().map(|p| p.body))
            .collect();
        for p in w.narrow_phase().contact_pairs() {
            let (a, b) = (parent(p.collider1), parent(p.collider2));
            assert!(
                !(own.contains(&a) && own.contains(&b)),
                "{}: a pair inside the fixture",
                f.name
            );
            let table = w.colliders()[w.table_collider()].parent();
            part_table += usize::from(
                (own[1..].contains(&a) && Some(b) == table)
                    || (own[1..].contains(&b) && Some(a) == table),
            );
        }
        // Groups: housing and parts do not collide with each other, but with the robot and
        // the objects.
        let groups = |body: phaselora_sim::rapier3d::prelude::RigidBodyHandle| {
            w.colliders()[w.bodies()[body].colliders()[0]].collision_groups()
        };
        let (housing, part) = (groups(f.housing), groups(f.parts[0].body));
        assert!(!housing.test(part) && !part.test(part));
        let robot_body = robot
            .iter()
            .find(|b| !w.bodies()[**b].colliders().is_empty())
            .unwrap();
        let robot_groups = groups(*robot_body);
        let object_groups = groups(w.objects()[0].body);
        for g in [housing, part] {
            assert!(robot_groups.test(g) && object_groups.test(g));
        }
        checked += 1;
    }
    assert_eq!(checked, 2);
    assert!(
        part_table > 0,
        "the parts near the table are still paired with it"
    );
}

#[test]
fn init_state_option_is_checked() {
    let mut env = env_for("libero_spatial", 0);
    assert!(
        env.reset(Some(0), Some(&init_state(50))).is_err(),
        "50 states: 0..49"
    );
    let mut bad = Info::new();
    bad.insert("init_state".into(), InfoValue::Text("3".into()));
    assert!(env.reset(Some(0), Some(&bad)).is_err());
    // The state is applied: the arm and objects are where LIBERO exported them.
    let (obs, _) = env.reset(Some(0), Some(&init_state(3))).unwrap();
    let states = env.init_states().unwrap();
    let s = &states.init_states[3];
    for (q, want) in obs.joint_positions.iter().zip(&s.robot_joints) {
        assert!((*q as f64 - want).abs() < 1e-4, "{q} vs {want}");
    }
    let bowl = obs
        .objects
        .iter()
        .find(|o| o.name == "akita_black_bowl_1")
        .unwrap();
    let exported = s.objects["akita_black_bowl_1"].pos;
    assert!((bowl.position[0] as f64 - exported[0]).abs() < 1e-5);
    assert!((bowl.position[1] as f64 - exported[1]).abs() < 1e-5);
}

/// The settle thresholds: no interpenetration deeper than 1 mm at the state, the goal
/// false, and after LIBERO's 10 wait steps every object within 5 mm (horizontally) of its
/// exported pose and at rest, every articulated joint within 2 mm / 1 deg. Returns what the
/// state misses (empty: it settles).
fn settle_misses(env: &mut TabletopEnv, suite: &str, id: usize, k: usize) -> Vec<String> {
    let r = settle(env, k).unwrap();
    let at = format!("{suite}[{id}] state {k}");
    let mut misses = Vec::new();
    if r.max_penetration > 1e-3 {
        misses.push(format!(
            "{at}: {:.2} mm ({})",
            r.max_penetration * 1e3,
            r.penetration_pair
        ));
    }
    if r.goal_at_init || r.goal_after_wait {
        misses.push(format!("{at}: goal holds"));
    }
    if r.max_xy_drift.0 > 5e-3 {
        misses.push(format!(
            "{at}: {} drifted {:.2} mm",
            r.max_xy_drift.1,
            r.max_xy_drift.0 * 1e3
        ));
    }
    if r.max_speed >= 0.02 {
        misses.push(format!("{at}: objects still moving at {} m/s", r.max_speed));
    }
    let joint_limit = if r.max_joint_change.1.contains("level") {
        2e-3
    } else {
        1f32.to_radians()
    };
    if r.max_joint_change.0 > joint_limit {
        misses.push(format!(
            "{at}: joint {} moved {}",
            r.max_joint_change.1, r.max_joint_change.0
        ));
    }
    misses
}

fn assert_settles(suite: &str, id: usize, states: usize) {
    let mut env = env_for(suite, id);
    for k in 0..states {
        let misses = settle_misses(&mut env, suite, id, k);
        assert!(misses.is_empty(), "{misses:?}");
    }
}

#[test]
fn eval_tasks_settle_at_init_state_0() {
    for suite in EVAL_SUITES {
        for id in 0..10 {
            assert_settles(suite, id, 1);
        }
    }
}

/// The 33 of the 2,000 eval states that miss a threshold, as measured and explained in
/// `runs/libero_settle/RESULTS.md`: LIBERO's own exported states overlap a bowl and the plate
/// (Spatial 0, 2, 8), two LIBERO-10 objects (0, 7) or a bottle and the cabinet (LIBERO-10 3),
/// and in 15 of Spatial 4's states the drawer is opened less and the bowl slides off the cabinet's
/// front into it (drift 5-15 mm).
const KNOWN_MISSES: [(&str, usize, &[usize]); 7] = [
    ("libero_spatial", 0, &[2, 3, 18, 26, 29, 47]),
    ("libero_spatial", 2, &[7, 17, 20, 27, 35]),
    (
        "libero_spatial",
        4,
        &[5, 8, 10, 11, 12, 16, 17, 22, 28, 30, 33, 42, 44, 45, 47],
    ),
    ("libero_spatial", 8, &[3, 35, 47]),
    ("libero_10", 0, &[2, 45]),
    ("libero_10", 3, &[19]),
    ("libero_10", 7, &[39]),
];

/// All 50 fixed states of the 40 eval tasks (2000 resets; about a minute): every state settles
/// but the documented [`KNOWN_MISSES`]; prints each miss. Run with
/// `cargo test --release --test libero_scenes -- --ignored --nocapture`.
#[test]
#[ignore]
fn eval_tasks_settle_at_all_50_init_states() {
    let mut unexpected = Vec::new();
    let mut known = 0;
    for suite in EVAL_SUITES {
        for id in 0..10 {
            let mut env = env_for(suite, id);
            for k in 0..50 {
                let misses = settle_misses(&mut env, suite, id, k);
                if misses.is_empty() {
                    continue;
                }
                println!("{misses:?}");
                let expected = KNOWN_MISSES
                    .iter()
                    .any(|(s, t, ks)| *s == suite && *t == id && ks.contains(&k));
                if expected {
                    known += 1;
                } else {
                    unexpected.extend(misses);
                }
            }
        }
    }
    println!("{known} known misses of 2000 states");
    assert!(unexpected.is_empty(), "new misses: {unexpected:#?}");
}

#[test]
fn drawer_opens_and_closes_past_libero_thresholds() {
    // libero_goal[0]: "open the middle drawer of the cabinet".
    let mut env = env_for("libero_goal", 0);
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    let w = env.world_mut().unwrap();
    let (open, close) = (
        p("open", &["wooden_cabinet_1_middle_region"]),
        p("close", &["wooden_cabinet_1_middle_region"]),
    );
    let q0 = w.part_position("wooden_cabinet_1", "middle_level").unwrap();
    assert!(
        !w.predicate_holds(&open) && !w.success(),
        "closed at the start (q = {q0})"
    );
    // Pull it out (the drawer opens towards negative joint positions).
    w.push_part("wooden_cabinet_1", "middle_level", -40.0, 400);
    let q = w.part_position("wooden_cabinet_1", "middle_level").unwrap();
    assert!((-0.1601..-0.14).contains(&q), "pulled to {q}");
    assert!(w.predicate_holds(&open) && !w.predicate_holds(&close) && w.success());
    // Part way back: neither open nor closed.
    w.set_part_position("wooden_cabinet_1", "middle_level", -0.10);
    w.hold(1);
    assert!(!w.predicate_holds(&open) && !w.predicate_holds(&close));
    // Push it home: LIBERO's Close needs q > 0 (the range reaches +0.01).
    w.push_part("wooden_cabinet_1", "middle_level", 40.0, 400);
    let q = w.part_position("wooden_cabinet_1", "middle_level").unwrap();
    assert!(q > 0.0, "pushed to {q}");
    assert!(w.predicate_holds(&close) && !w.predicate_holds(&open));
    // The other drawers stayed where they were.
    assert!(
        w.part_position("wooden_cabinet_1", "top_level")
            .unwrap()
            .abs()
            < 2e-3
    );
}

#[test]
fn microwave_door_opens_and_closes_past_libero_thresholds() {
    // libero_10[9]: the door starts open, the goal needs it closed (and the mug inside).
    let mut env = env_for("libero_10", 9);
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    let w = env.world_mut().unwrap();
    let (open, close) = (p("open", &["microwave_1"]), p("close", &["microwave_1"]));
    let q = w.part_position("microwave_1", "microjoint").unwrap();
    assert!(
        q < -1.3 && w.predicate_holds(&open) && !w.predicate_holds(&close),
        "starts open at {q}"
    );
    w.push_part("microwave_1", "microjoint", 2.0, 600);
    let q = w.part_position("microwave_1", "microjoint").unwrap();
    assert!(q > -0.005, "closed to {q}");
    assert!(w.predicate_holds(&close) && !w.predicate_holds(&open));
    w.push_part("microwave_1", "microjoint", -2.0, 600);
    assert!(w.predicate_holds(&open));
}

#[test]
fn stove_knob_turns_on_and_off_at_libero_thresholds() {
    // libero_goal[7]: "turn on the stove".
    let mut env = env_for("libero_goal", 7);
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    let w = env.world_mut().unwrap();
    let (on, off) = (
        p("turn_on", &["flat_stove_1"]),
        p("turn_off", &["flat_stove_1"]),
    );
    assert!(!w.predicate_holds(&on) && !w.success());
    w.push_part("flat_stove_1", "button", 2.0, 300);
    let q = w.part_position("flat_stove_1", "button").unwrap();
    assert!((0.5..=2.1 + 1e-3).contains(&q), "turned to {q}");
    assert!(w.predicate_holds(&on) && !w.predicate_holds(&off) && w.success());
    // LIBERO's TurnOff needs q < 0 (the range reaches -0.005).
    w.push_part("flat_stove_1", "button", -2.0, 600);
    let q = w.part_position("flat_stove_1", "button").unwrap();
    assert!(q < 0.0, "turned back to {q}");
    assert!(w.predicate_holds(&off) && !w.predicate_holds(&on));
}

#[test]
fn in_basket_and_on_plate_on_live_worlds() {
    // libero_object[0]: the alphabet soup into the basket.
    let mut env = env_for("libero_object", 0);
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION).unwrap();
    }
    let w = env.world_mut().unwrap();
    let goal = p("in", &["alphabet_soup_1", "basket_1_contain_region"]);
    assert!(!w.predicate_holds(&goal));
    let site = w
        .scene()
        .spec
        .sites
        .iter()
        .find(|s| s.name == "basket_1_contain_region")
        .unwrap()
        .clone();
    let c = w.site_pose(&site).unwrap().translation;
    let soup = w
        .objects()
        .iter()
        .find(|o| o.name == "alphabet_soup_1")
        .unwrap()
        .body;
    let rot = *w.bodies()[soup].rotation();
    w.set_object_pose(
        "alphabet_soup_1",
        Pose::from_parts(Vector::new(c.x, c.y, c.z + 0.02), rot),
    );
    w.hold(500);
    assert!(
        w.predicate_holds(&goal) && w.success(),
        "dropped into the basket"
    );
    // Beside the basket it is not in.
    w.set_object_pose(
        "alphabet_soup_1",
        Pose::from_parts(Vector::new(c.x + 0.2, c.y, 0.05), rot),
    );
    w.hold(200);
    assert!(!w.predicate_holds(&goal));

    // libero_spatial[0]: the bowl onto the plate.
    let mut env = env_for("libero_spatial", 0);
    env.reset(Some(0), Some(&init_state(0))).unwrap();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION).unwrap();
    }
    let w = env.world_mut().unwrap();
    let goal = p("on", &["akita_black_bowl_1", "plate_1"]);
    assert!(!w.predicate_holds(&goal));
    let plate = w
        .objects()
        .iter()
        .find(|o| o.name == "plate_1")
        .unwrap()
        .body;
    let pp = w.bodies()[plate].translation();
    w.set_object_pose(
        "akita_black_bowl_1",
        Pose::from_parts(Vector::new(pp.x, pp.y, pp.z + 0.03), Rotation::IDENTITY),
    );
    w.hold(500);
    assert!(w.predicate_holds(&goal) && w.success(), "bowl on the plate");
    // 4 cm off-centre: LIBERO's On needs the origins within 3 cm.
    w.set_object_pose(
        "akita_black_bowl_1",
        Pose::from_parts(
            Vector::new(pp.x + 0.3, pp.y, pp.z + 0.01),
            Rotation::IDENTITY,
        ),
    );
    w.hold(300);
    assert!(!w.predicate_holds(&goal));
}

/// Same init state and actions -> bitwise the same world, also with the two runs on different
/// threads at once (a LIBERO-10 kitchen scene: drawers, bottle, bowl, Panda).
#[test]
fn libero_scene_is_deterministic_across_runs_and_threads() {
    fn run() -> Vec<u64> {
        let mut env = env_for("libero_10", 3);
        env.reset(Some(5), Some(&init_state(7))).unwrap();
        let mut h = vec![env.world().unwrap().state_hash()];
        for t in 0..20 {
            let s = (t as f32 * 0.7).sin();
            env.step(&[
                0.6 * s,
                -0.4 * s,
                0.3,
                0.1 * s,
                0.0,
                -0.2,
                if t < 10 { -1.0 } else { 1.0 },
            ])
            .unwrap();
            h.push(env.world().unwrap().state_hash());
        }
        h
    }
    let here = run();
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(run);
        let b = s.spawn(run);
        (a.join().unwrap(), b.join().unwrap())
    });
    assert_eq!(here, a);
    assert_eq!(here, b);
}
