//! Bitwise determinism: the same scene, seed and action sequence give identical state hashes
//! across runs and across VecEnv thread counts.

mod common;
use common::*;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_gym::{AutoresetMode, Env, VecEnv};
use phaselora_sim::TabletopEnv;
use rand::{Rng, SeedableRng, rngs::StdRng};

fn actions(seed: u64, n: usize) -> Vec<[f32; 7]> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            std::array::from_fn(|i| {
                if i == 6 {
                    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
                } else {
                    rng.random_range(-1.0..1.0)
                }
            })
        })
        .collect()
}

fn run(scene: &str, seed: u64) -> Vec<u64> {
    let (mut env, _) = env(scene, seed);
    let mut hashes = vec![env.world().unwrap().state_hash()];
    for a in actions(seed, 40) {
        env.step(&a).unwrap();
        hashes.push(env.world().unwrap().state_hash());
    }
    hashes
}

#[test]
fn same_seed_same_actions_same_states() {
    for scene in [
        "scenes/libero_spatial_0.toml",
        "scenes/piper_red_cube.toml",
        "scenes/panda_cube.toml",
    ] {
        let a = run(scene, 5);
        let b = run(scene, 5);
        assert_eq!(a, b, "{scene}: two runs diverged");
        let c = run(scene, 6);
        assert_ne!(
            a[0], c[0],
            "{scene}: different seeds should give different layouts"
        );
    }
}

fn run_vec(scene: &str, threads: usize) -> Vec<u64> {
    let scene = std::sync::Arc::new(phaselora_sim::Scene::load(repo(scene)).unwrap());
    let envs: Vec<_> = (0..3)
        .map(|_| TimeLimit::new(TabletopEnv::new(scene.clone()).unwrap(), 15))
        .collect();
    let mut v = VecEnv::new(envs, threads, AutoresetMode::NextStep).unwrap();
    v.reset(Some(100)).unwrap();
    let plan: Vec<Vec<[f32; 7]>> = (0..3).map(|i| actions(i, 30)).collect();
    let mut hashes = Vec::new();
    for t in 0..30 {
        let batch: Vec<Vec<f32>> = plan.iter().map(|p| p[t].to_vec()).collect();
        let s = v.step(&batch).unwrap();
        hashes.extend(s.truncated.iter().map(|&b| b as u64));
        hashes.extend(
            v.envs()
                .iter()
                .map(|e| e.inner().world().unwrap().state_hash()),
        );
    }
    hashes
}

#[test]
fn vec_env_is_bitwise_identical_for_one_and_two_threads() {
    for scene in ["scenes/libero_spatial_0.toml", "scenes/panda_cube.toml"] {
        let one = run_vec(scene, 1);
        let two = run_vec(scene, 2);
        assert_eq!(one, two, "{scene}");
        // The episodes were truncated at 15 steps and auto-reset, so resets are covered too.
        assert!(one.contains(&1), "{scene}");
    }
}

#[test]
fn vec_env_sub_env_matches_a_single_env() {
    // Sub-env i of a VecEnv reset with seed s behaves exactly like a lone env reset with s + i.
    let scene = std::sync::Arc::new(
        phaselora_sim::Scene::load(repo("scenes/piper_red_cube.toml")).unwrap(),
    );
    let mut v = VecEnv::new(
        vec![
            TabletopEnv::new(scene.clone()).unwrap(),
            TabletopEnv::new(scene.clone()).unwrap(),
        ],
        2,
        AutoresetMode::NextStep,
    )
    .unwrap();
    v.reset(Some(40)).unwrap();
    let mut lone = TabletopEnv::new(scene).unwrap();
    lone.reset(Some(41), None).unwrap();
    for a in actions(9, 10) {
        v.step(&[a.to_vec(), a.to_vec()]).unwrap();
        lone.step(&a).unwrap();
    }
    assert_eq!(
        v.envs()[1].world().unwrap().state_hash(),
        lone.world().unwrap().state_hash()
    );
}
