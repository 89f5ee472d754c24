//! End to end: the scripted expert solves the shipped scenes (Piper and Panda) through the
//! Gym-style API, and
//! success sets `terminated` with reward 1.

mod common;
use common::*;
use phaselora_gym::Env;
use phaselora_sim::scripted::PickPlace;

#[test]
fn scripted_expert_solves_the_shipped_scenes() {
    for (scene, seeds) in [
        ("scenes/libero_spatial_0.toml", 0..3u64),
        ("scenes/piper_red_cube.toml", 0..3u64),
        ("scenes/panda_cube.toml", 0..3u64),
    ] {
        let mut solved = 0;
        for seed in seeds.clone() {
            let mut env = phaselora_sim::make(repo(scene)).unwrap();
            let (mut obs, info) = env.reset(Some(seed), None).unwrap();
            assert!(matches!(
                info.get("instruction"),
                Some(phaselora_gym::InfoValue::Text(_))
            ));
            let mut expert = PickPlace::for_scene(&env.inner().scene().spec).unwrap();
            loop {
                let s = env.step(&expert.act(&obs)).unwrap();
                obs = s.obs;
                if s.terminated {
                    assert_eq!(s.reward, 1.0);
                    assert_eq!(s.info.get("success").and_then(|v| v.as_bool()), Some(true));
                    solved += 1;
                    break;
                }
                assert_eq!(s.reward, 0.0);
                if s.truncated {
                    break;
                }
            }
        }
        assert!(
            solved >= 2,
            "{scene}: the expert solved only {solved} of {} seeded episodes",
            seeds.count()
        );
    }
}

#[test]
fn success_is_false_at_reset() {
    let (env, _) = env("scenes/libero_spatial_0.toml", 0);
    assert!(!env.world().unwrap().success());
}
