//! Helpers shared by the cross-crate simulation tests.
#![allow(dead_code)]

use phaselora_gym::Env;
use phaselora_sim::{Observation, TabletopEnv};
use std::path::PathBuf;

/// Path of a file relative to the repository root.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A reset env of a repository scene.
pub fn env(scene: &str, seed: u64) -> (TabletopEnv, Observation) {
    let mut env = TabletopEnv::from_file(repo(scene)).expect("scene loads");
    let (obs, _) = env.reset(Some(seed), None).expect("reset");
    (env, obs)
}

/// Proportional delta action towards `goal` for the grasp site (0.05 m per unit, clipped).
pub fn towards(obs: &Observation, goal: [f32; 3], gripper: f32) -> [f32; 7] {
    let p = obs.grasp_site_position;
    let c = |i: usize| ((goal[i] - p[i]) / 0.05).clamp(-1.0, 1.0);
    [c(0), c(1), c(2), 0.0, 0.0, 0.0, gripper]
}

/// Euclidean distance.
pub fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
