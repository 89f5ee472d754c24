//! Per-episode diagnostics, open-loop replay and the Markovian expert.

mod common;
use common::*;
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora::replay::Replay;
use phaselora_gym::Env;
use phaselora_sim::scripted::PickPlace;

#[test]
fn the_expert_is_a_function_of_the_observation() {
    // A fresh expert that has seen only the reset observation (its one scene constant, the
    // reference tilt) acts exactly like the one that ran the whole episode.
    let mut env = phaselora_sim::make(repo("scenes/piper_red_cube.toml")).unwrap();
    let (mut obs, _) = env.reset(Some(3), None).unwrap();
    let reset = obs.clone();
    let spec = env.inner().scene().spec.clone();
    let mut running = PickPlace::for_scene(&spec).unwrap();
    let mut phases = std::collections::HashSet::new();
    for _ in 0..200 {
        let a = running.act(&obs);
        let mut fresh = PickPlace::for_scene(&spec).unwrap();
        fresh.act(&reset);
        assert_eq!(fresh.act(&obs), a);
        phases.insert(format!("{:?}", running.phase()));
        let s = env.step(&a).unwrap();
        obs = s.obs;
        if s.terminated || s.truncated {
            assert!(s.terminated, "the expert failed seed 3");
            break;
        }
    }
    for p in ["Approach", "Descend", "Close", "Lift", "Carry", "Lower"] {
        assert!(phases.contains(p), "phase {p} never used: {phases:?}");
    }
}

#[test]
fn diagnostics_of_an_expert_episode_show_the_grasp_and_lift() {
    let mut env = phaselora_sim::make(repo("scenes/piper_red_cube.toml")).unwrap();
    let (mut obs, _) = env.reset(Some(0), None).unwrap();
    let spec = env.inner().scene().spec.clone();
    let mut diag = EpisodeDiagnostics::for_scene(&spec, &obs);
    let mut x = PickPlace::for_scene(&spec).unwrap();
    loop {
        let a = x.act(&obs);
        let s = env.step(&a).unwrap();
        diag.record(&obs, &a, &s.obs);
        obs = s.obs;
        if s.terminated || s.truncated {
            break;
        }
    }
    let d = diag.summary();
    let f = |k: &str| d[k].as_f64().unwrap_or(f64::NAN);
    assert!(f("max_lift") > 0.03, "{d}");
    assert!(f("closest_approach") < 0.05, "{d}");
    assert!(f("final_object_target_xy") < 0.03, "{d}");
    assert!(d["gripper_flips"].as_u64().unwrap() >= 1, "{d}");
    assert!(d["first_close_step"].as_u64().is_some(), "{d}");
    assert!(f("hover_share") < 0.5, "{d}");
}

#[test]
fn a_replayed_demonstration_solves_its_own_seed() {
    // Same seed, same actions: the simulation is deterministic, so the blind replay succeeds.
    let mut env = phaselora_sim::make(repo("scenes/piper_red_cube.toml")).unwrap();
    let replay = Replay::load("2", &mut env).unwrap();
    let (_, _) = env.reset(Some(2), None).unwrap();
    let mut t = 0;
    let success = loop {
        let s = env.step(&replay.action(t)).unwrap();
        t += 1;
        if s.terminated {
            break true;
        }
        if s.truncated {
            break false;
        }
    };
    assert!(success);
    assert_eq!(t, replay.actions.len());
    // Past the end the arm holds still with the last gripper command.
    let past = replay.action(replay.actions.len() + 3);
    assert_eq!(&past[..6], &[0.0; 6]);
    assert!(Replay::load("no/such/episode_dir", &mut env).is_err());
}
