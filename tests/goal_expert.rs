//! The goal-driven expert on LIBERO tasks: plans in a valid order, refuses the goals it has
//! no skill for, and solves a pick-and-place task from its fixed initial state with LIBERO's
//! protocol (10 wait steps, the suite's step limit).

use phaselora::eval::{DUMMY_ACTION, WAIT_STEPS, step_limit};
use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::expert::handled::Handled;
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
    // Pulling the microwave door open needs a handle grasp (LIBERO-90 task 35).
    let e = GoalExpert::for_scene(&scene("libero_90", 35).spec).unwrap_err();
    assert!(matches!(e, ExpertError::NoSkill { .. }), "{e}");
    assert!(e.to_string().contains("door"), "{e}");
    // Drawers, knobs, closing doors, pushes and the caddy have skills.
    for (suite, id) in [
        ("libero_goal", 0),
        ("libero_goal", 3),
        ("libero_goal", 5),
        ("libero_goal", 7),
        ("libero_10", 3),
        ("libero_10", 5),
        ("libero_10", 9),
    ] {
        GoalExpert::for_scene(&scene(suite, id).spec)
            .unwrap_or_else(|e| panic!("{suite} {id}: {e}"));
    }
}

#[test]
fn into_a_drawer_opens_it_first_and_pushes_are_pushes() {
    // LIBERO-goal 3: open(top drawer) & in(bowl, top drawer): the bowl is first moved out
    // from under the drawer's open footprint (skipped once the drawer is open), then the
    // drawer is opened, then the bowl goes in.
    let plan = phaselora_sim::expert::plan::plan(&scene("libero_goal", 3).spec).unwrap();
    let names: Vec<&str> = plan.iter().map(|p| p.goal.predicate.as_str()).collect();
    assert_eq!(names, ["clear_of", "open", "in"], "{names:?}");
    assert_eq!(plan[1].goal.args, ["wooden_cabinet_1_top_region"]);
    let unless = plan[0].unless.as_ref().expect("skipped once open");
    assert_eq!(
        (unless.predicate.as_str(), &unless.args),
        ("open", &plan[1].goal.args)
    );
    assert!(matches!(
        &plan[0].skill,
        Skill::PickPlace {
            destination: Destination::Clear { .. },
            inside: false,
            ..
        }
    ));
    // LIBERO-10 3: in(bowl, bottom drawer) & close: make room, an implied open (skipped once
    // the bowl is in), then in, then close.
    let plan = phaselora_sim::expert::plan::plan(&scene("libero_10", 3).spec).unwrap();
    let names: Vec<&str> = plan.iter().map(|p| p.goal.predicate.as_str()).collect();
    assert_eq!(names, ["clear_of", "open", "in", "close"], "{names:?}");
    assert_eq!(
        plan[1].unless.as_ref().map(|u| u.predicate.as_str()),
        Some("in")
    );
    // "push the plate to the front of the stove" is a push.
    let plan = phaselora_sim::expert::plan::plan(&scene("libero_goal", 5).spec).unwrap();
    assert!(
        matches!(plan[0].skill, Skill::Push { .. }),
        "{:?}",
        plan[0].skill
    );
}

#[test]
fn solves_libero_object_task_2_from_init_state_0() {
    // Task 2 (salad dressing into the basket): 10/10 over the first 10 fixed states in
    // runs/eval/expert_libero_object. Task 0 (the alphabet soup, a tight grasp) is marginal
    // (1-3/10) and flips with small physics changes, so it is no regression test.
    let s = scene("libero_object", 2);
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

#[test]
fn only_the_frying_pan_has_a_side_handle() {
    // The handled-object grasp (expert/handled.rs) changes no other LIBERO-90 object.
    let mut pans = 0;
    for id in 0..90 {
        let s = scene("libero_90", id);
        for o in &s.spec.objects {
            let h = Handled::of(o);
            assert_eq!(
                h.is_some(),
                o.name.contains("frypan"),
                "task {id}: {}",
                o.name
            );
            if let Some(h) = h {
                pans += 1;
                // The handle sticks out along the pan's +x; the rim is the body's (9-11 cm),
                // not the bounds of body and handle.
                assert!(h.handle[0] > 0.99, "{:?}", h.handle);
                assert!((0.09..0.11).contains(&h.rim[2]), "{:?}", h.rim);
                assert!(
                    h.rim[0].abs() < 0.02 && h.rim[1].abs() < 0.02,
                    "{:?}",
                    h.rim
                );
            }
        }
    }
    // Kitchen scenes 3 (tasks 18-21) and 9 (tasks 40-45).
    assert_eq!(pans, 10);
}

#[test]
fn puts_the_frying_pan_on_the_stove_in_seeded_layout_0() {
    // LIBERO-90 task 18: 0/20 before the rim grasp of handled objects, 20/20 with it.
    let s = scene("libero_90", 18);
    let mut env = TabletopEnv::new(s.clone()).unwrap();
    env.reset(Some(0), None).unwrap();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION).unwrap();
    }
    let mut expert = GoalExpert::for_scene(&s.spec).unwrap();
    let mut success = false;
    for _ in 0..step_limit("libero_90").unwrap() {
        let a = expert.act(env.world().unwrap());
        if env.step(&a).unwrap().terminated {
            success = true;
            break;
        }
    }
    assert!(success, "last {:?}", expert.last());
}
