//! The goal-driven expert's contact skills and the Piper tasks, each from a fixed initial
//! state with LIBERO's protocol (10 wait steps, then the suite's step limit): turning the
//! stove's knob on (LIBERO-goal 7), pulling a drawer open (LIBERO-goal 0), removing the
//! cuboid from the blue plate (Piper), and the shipped Piper initial states, and LIBERO-10
//! task 2 (knob on, then the moka pot), and two LIBERO-object picks that used to fail: the
//! flat cream cheese beside a lying can (the palm sat on the can) and the milk carton (it
//! stayed on the opened fingers), and the drawer tasks: the bowl moved from under the top
//! drawer before it is opened (LIBERO-goal 3) and put into the bottom drawer, which is then
//! pushed shut (LIBERO-10 3). All run in about a second in release.

use phaselora::eval::{DUMMY_ACTION, WAIT_STEPS, step_limit};
use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::expert::{GoalExpert, Phase};
use phaselora_sim::{Scene, TabletopEnv};
use std::path::Path;
use std::sync::Arc;

fn scene(root: &str, suite: &str, id: usize) -> Arc<Scene> {
    let path = scene_path(Path::new(root), suite, id).unwrap();
    Arc::new(Scene::load(&path).unwrap())
}

/// Runs the expert from init state `k`; returns (success, steps, (plan step, phase) seen, each
/// change once).
fn episode_steps(s: Arc<Scene>, k: i64, limit: u32) -> (bool, u32, Vec<(usize, Phase)>) {
    let mut env = TabletopEnv::new(s.clone()).unwrap();
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(k));
    env.reset(Some(0), Some(&opts)).unwrap();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION).unwrap();
    }
    let mut expert = GoalExpert::for_scene(&s.spec).unwrap();
    let mut seen = Vec::new();
    for t in 0..limit {
        let a = expert.act(env.world().unwrap());
        if let Some(l) = expert.last()
            && seen.last() != Some(&l)
        {
            seen.push(l);
        }
        if env.step(&a).unwrap().terminated {
            return (true, t + 1, seen);
        }
    }
    (false, limit, seen)
}

/// Runs the expert from init state `k`; returns (success, steps, phases seen).
fn episode(s: Arc<Scene>, k: i64, limit: u32) -> (bool, u32, Vec<Phase>) {
    let (ok, steps, seen) = episode_steps(s, k, limit);
    let mut phases: Vec<Phase> = seen.into_iter().map(|(_, p)| p).collect();
    phases.dedup();
    (ok, steps, phases)
}

#[test]
fn turns_the_stove_on_by_pushing_its_knob() {
    let s = scene("scenes/libero", "libero_goal", 7);
    let (ok, steps, phases) = episode(s, 0, step_limit("libero_goal").unwrap());
    assert!(ok, "not on after {steps} steps; phases {phases:?}");
    assert!(phases.contains(&Phase::Turn), "{phases:?}");
}

#[test]
fn pulls_the_middle_drawer_open_by_a_front_grasp_of_its_handle() {
    // LIBERO-goal 0: the middle drawer's bar sits 5.7 cm under the top drawer's bar, so only
    // a front grasp (hand turned horizontal, fingers closing vertically) reaches it.
    let s = scene("scenes/libero", "libero_goal", 0);
    let (ok, steps, phases) = episode(s, 0, step_limit("libero_goal").unwrap());
    assert!(ok, "not open after {steps} steps; phases {phases:?}");
    assert!(phases.contains(&Phase::Pull), "{phases:?}");
}

#[test]
fn moves_the_bowl_from_under_the_top_drawer_then_opens_it_and_puts_the_bowl_in() {
    // LIBERO-goal 3, state 1: the open top drawer would overhang the bowl (every rim grasp's
    // palm met the drawer's wall): the bowl is set down clear of it first (plan step 0, a
    // release), then the drawer is pulled open (step 1) and the bowl put in (step 2). (State 1:
    // the expert solves 48 of the 50 states, and state 0 is one of the two misses since the
    // physics changes of 2026-12-25 reordered contact pairs; state 1 succeeds under both.)
    let s = scene("scenes/libero", "libero_goal", 3);
    let (ok, _, seen) = episode_steps(s, 1, step_limit("libero_goal").unwrap());
    assert!(ok, "not in the drawer; (step, phase) seen {seen:?}");
    let first = |step: usize, phase: Phase| seen.iter().position(|&l| l == (step, phase));
    let (set_down, pulled) = (first(0, Phase::Release), first(1, Phase::Pull));
    assert!(
        set_down.is_some() && pulled.is_some() && set_down < pulled,
        "{seen:?}"
    );
}

#[test]
fn puts_the_bowl_in_the_bottom_drawer_and_pushes_it_shut() {
    // LIBERO-10 3, state 0: the rim grasp closes along the drawer's front (the palm clear of
    // the middle drawer above), and the drawer is pushed in with the fingers pitched towards
    // the cabinet (the forearm clear of its top).
    let s = scene("scenes/libero", "libero_10", 3);
    let (ok, steps, phases) = episode(s, 0, step_limit("libero_10").unwrap());
    assert!(ok, "not done after {steps} steps; phases {phases:?}");
    assert!(phases.contains(&Phase::Push), "{phases:?}");
}

#[test]
fn grasps_the_flat_cream_cheese_beside_the_lying_can() {
    // LIBERO-object 1, state 1: the tomato-sauce can lies 1.5 cm off along the box's long
    // side and 7-13 cm along the closing axis; over the box's centre the palm (20 cm along
    // the closing axis) sits on the can 3 cm above the grasp. The grasp moves along the box.
    let s = scene("scenes/libero", "libero_object", 1);
    let (ok, steps, phases) = episode(s, 1, step_limit("libero_object").unwrap());
    assert!(
        ok,
        "not in the basket after {steps} steps; phases {phases:?}"
    );
}

#[test]
fn the_released_milk_carton_leaves_the_opened_fingers() {
    // LIBERO-object 7, state 2: with Rapier's 5 cm contact-recycling bound the carton kept
    // its closed-grasp contacts after release and rose with the open hand; imported scenes
    // recycle within 1 cm.
    let s = scene("scenes/libero", "libero_object", 7);
    let (ok, steps, phases) = episode(s, 2, step_limit("libero_object").unwrap());
    assert!(
        ok,
        "not in the basket after {steps} steps; phases {phases:?}"
    );
}

#[test]
fn removes_the_cuboid_from_the_blue_plate_on_the_piper() {
    let s = scene("scenes", "piper_real", 2);
    let (ok, steps, phases) = episode(s, 0, step_limit("piper_real").unwrap());
    assert!(ok, "not removed after {steps} steps; phases {phases:?}");
}

#[test]
fn every_piper_task_ships_50_initial_states_that_load() {
    for id in 0..4 {
        let s = scene("scenes", "piper_real", id);
        let mut env = TabletopEnv::new(s.clone()).unwrap();
        let states = env.init_states().unwrap();
        assert_eq!(states.init_states.len(), 50, "task {id}");
        // State 49 puts every object where the file says.
        let mut opts = Info::new();
        opts.insert("init_state".into(), InfoValue::Int(49));
        let (obs, _) = env.reset(Some(7), Some(&opts)).unwrap();
        for o in &obs.objects {
            let want = states.init_states[49].objects[&o.name].pos;
            let d = (0..3)
                .map(|i| (o.position[i] as f64 - want[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                d < 0.01,
                "task {id} {}: {d} m from the shipped state",
                o.name
            );
        }
        assert!(!states.init_states[49].success, "task {id} starts solved");
    }
}

#[test]
fn turns_the_stove_on_then_puts_the_moka_pot_on_it() {
    let s = scene("scenes/libero", "libero_10", 2);
    let (ok, steps, phases) = episode(s, 0, step_limit("libero_10").unwrap());
    assert!(ok, "not done after {steps} steps; phases {phases:?}");
    let turn = phases.iter().position(|p| *p == Phase::Turn).expect("turn");
    let lift = phases.iter().position(|p| *p == Phase::Lift).expect("lift");
    assert!(turn < lift, "the stove goes on before the pot: {phases:?}");
}
