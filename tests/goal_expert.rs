//! The goal-driven expert on LIBERO tasks: plans in a valid order, refuses the goals it has
//! no skill for, and solves a pick-and-place task from its fixed initial state with LIBERO's
//! protocol (10 wait steps, the suite's step limit).

use phaselora::eval::{DUMMY_ACTION, WAIT_STEPS, step_limit};
use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::expert::{Destination, ExpertError, GoalExpert, Skill};
use phaselora_sim::{Scene, TabletopEnv};
use std::path::Path;
use std::sync::Arc;

fn scene(suite: &str, id: usize) -> Arc<Scene> {
    let path = scene_path(Path::new("scenes/libero"), suite, id).unwrap();
    Arc::new(Scene::load(&path).unwrap())
}

#[test]
fn plans_switch_on_before_placing_and_place_objects_in_bddl_order() {
    // LIBERO-10 task 8: on(moka_pot_1, cook) & on(moka_pot_2, cook) & turn_on(stove).
    let s = scene("libero_10", 8);
    let plan = phaselora_sim::expert::plan::plan(&s.spec).unwrap();
    let names: Vec<String> = plan
        .iter()
        .map(|p| format!("{}({})", p.goal.predicate, p.goal.args.join(",")))
        .collect();
    assert_eq!(names[0], "turn_on(flat_stove_1)", "{names:?}");
    assert!(names[1].starts_with("on(moka_pot_1"), "{names:?}");
    assert!(names[2].starts_with("on(moka_pot_2"), "{names:?}");
    // Its destination is a fixture site.
    assert!(matches!(
        &plan[1].skill,
        Skill::PickPlace {
            destination: Destination::Site(_),
            inside: false,
            ..
        }
    ));
    // Close comes after in (LIBERO-10 task 9: in microwave & close microwave).
    let plan = phaselora_sim::expert::plan::plan(&scene("libero_10", 9).spec).unwrap();
    assert_eq!(plan[0].goal.predicate, "in");
    assert_eq!(plan[1].goal.predicate, "close");
}

#[test]
fn goals_without_a_skill_are_refused_with_the_reason() {
    let e = GoalExpert::for_scene(&scene("libero_goal", 7).spec).unwrap_err();
    assert!(matches!(e, ExpertError::NoSkill { .. }), "{e}");
    assert!(e.to_string().contains("turn_on"), "{e}");
    // Into a drawer needs it opened first.
    let e = GoalExpert::for_scene(&scene("libero_goal", 3).spec).unwrap_err();
    assert!(e.to_string().contains("open"), "{e}");
}

#[test]
fn solves_libero_object_task_0_from_init_state_0() {
    let s = scene("libero_object", 0);
    let mut env = TabletopEnv::new(s.clone()).unwrap();
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(0));
    env.reset(Some(0), Some(&opts)).unwrap();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION).unwrap();
    }
    let mut expert = GoalExpert::for_scene(&s.spec).unwrap();
    let mut rotation = 0.0f32;
    let mut success = false;
    for _ in 0..step_limit("libero_object").unwrap() {
        let a = expert.act(env.world().unwrap());
        rotation += a[3].abs() + a[4].abs();
        if env.step(&a).unwrap().terminated {
            success = true;
            break;
        }
    }
    assert!(success, "last {:?}", expert.last());
    // Rotation is commanded as feedback (real non-zero actions), not frozen at zero.
    assert!(rotation > 0.0);
}

#[test]
fn the_expert_is_markovian_same_world_same_action() {
    // Two experts, one fresh and one that has acted for 40 steps, give the same action for
    // the same world state (no hidden timer or phase memory; the reference axis is a
    // constant of the scene's fixed initial joints).
    let s = scene("libero_object", 0);
    let mut env = TabletopEnv::new(s.clone()).unwrap();
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(0));
    env.reset(Some(0), Some(&opts)).unwrap();
    let mut a = GoalExpert::for_scene(&s.spec).unwrap();
    let mut b = GoalExpert::for_scene(&s.spec).unwrap();
    b.act(env.world().unwrap());
    for _ in 0..40 {
        let x = a.act(env.world().unwrap());
        env.step(&x).unwrap();
    }
    assert_eq!(a.act(env.world().unwrap()), b.act(env.world().unwrap()));
}
