//! Simulation benchmark: control steps/s of one env (random and scripted actions) and of a
//! VecEnv on all cores, LIBERO-Spatial-style scene, no rendering; or, with `--libero`, task 0 of
//! every LIBERO suite against that scene in the same run (`libero.rs`); or, with `--expert`,
//! the goal-driven expert's episodes per minute on LIBERO-Spatial (`expert.rs`). Prints medians over
//! `--runs` runs; the last stdout line is one JSON object.

use anyhow::{Context, Result};
use clap::Parser;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_gym::{AutoresetMode, Env, VecEnv};
use phaselora_sim::scripted::PickPlace;
use phaselora_sim::{Scene, TabletopEnv};
use rand::{Rng, SeedableRng, rngs::StdRng};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

mod expert;
mod libero;

/// Measure simulator throughput (control steps per second, 1 step = 25 physics substeps).
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Scene file.
    #[arg(long, default_value = "scenes/libero_spatial_0.toml")]
    scene: PathBuf,
    /// Repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Control steps per run.
    #[arg(long, default_value_t = 200)]
    steps: usize,
    /// VecEnv size (0 = two envs per core).
    #[arg(long, default_value_t = 0)]
    envs: usize,
    /// Instead: LIBERO suites (task 0 at init state 0, the Panda, random actions, no cameras)
    /// against `--scene` measured in the same run; reports steps/s, reset time and the ratio.
    #[arg(long)]
    libero: bool,
    /// With `--libero`: measure only these rows (`baseline` or a suite name; repeatable).
    #[arg(long = "only")]
    only: Vec<String>,
    /// With `--libero`: each run times this many episodes of `--steps` back to back per row
    /// (each from a fresh reset, the same seed), so that one sample covers `repeat x steps`
    /// steps and swings less on a shared host (1: one episode, as before).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// With `--libero`: skip the runs with both cameras (128 x 128, Mesa lavapipe on a machine
    /// without a GPU).
    #[arg(long)]
    no_cameras: bool,
    /// With `--libero`: the renderer's level of detail (`Renderer::set_lod_pixels`; 0 draws
    /// every triangle; default: the renderer's).
    #[arg(long)]
    lod_pixels: Option<f32>,
    /// With `--libero`: the renderer's proxy threshold for objects of many parts
    /// (`Renderer::set_proxy_pixels`; 0 draws every part; default: the renderer's).
    #[arg(long)]
    proxy_pixels: Option<f32>,
    /// Instead: episodes per minute of the goal-driven expert on LIBERO-Spatial (LIBERO's
    /// protocol, one env, no cameras; `expert.rs`), median over `--runs`.
    #[arg(long)]
    expert: bool,
    /// With `--expert`: initial states per task (each run plays 10 x this many episodes).
    #[arg(long, default_value_t = 2)]
    expert_states: usize,
    /// With `--expert`: the LIBERO scenes root.
    #[arg(long, default_value = "scenes/libero")]
    libero_scenes: PathBuf,
    /// With `--libero`: print each scene's contact statistics at the end of its first run
    /// (colliders, bodies asleep, contact pairs by owner, solver contacts) to stderr.
    #[arg(long)]
    stats: bool,
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

pub(crate) fn random_action(rng: &mut StdRng) -> Vec<f32> {
    (0..7)
        .map(|i| {
            if i == 6 {
                if rng.random_bool(0.5) { 1.0 } else { -1.0 }
            } else {
                rng.random_range(-0.5..0.5)
            }
        })
        .collect()
}

fn single_random(scene: &Arc<Scene>, steps: usize, seed: u64) -> Result<f64> {
    let mut env = TabletopEnv::new(scene.clone())?;
    env.reset(Some(seed), None)?;
    let mut rng = StdRng::seed_from_u64(seed);
    let actions: Vec<Vec<f32>> = (0..steps).map(|_| random_action(&mut rng)).collect();
    let t = Instant::now();
    for a in &actions {
        env.step(a)?;
    }
    Ok(steps as f64 / t.elapsed().as_secs_f64())
}

fn single_scripted(scene: &Arc<Scene>, steps: usize, seed: u64) -> Result<f64> {
    let mut env = TabletopEnv::new(scene.clone())?;
    let (mut obs, _) = env.reset(Some(seed), None)?;
    let mut expert = PickPlace::for_scene(&scene.spec).context("scene needs an `on` goal")?;
    let t = Instant::now();
    for _ in 0..steps {
        obs = env.step(&expert.act(&obs))?.obs;
    }
    Ok(steps as f64 / t.elapsed().as_secs_f64())
}

fn vec_random(
    scene: &Arc<Scene>,
    n: usize,
    threads: usize,
    steps: usize,
    seed: u64,
) -> Result<f64> {
    let envs = (0..n)
        .map(|_| TabletopEnv::new(scene.clone()).map(|e| TimeLimit::new(e, 10_000)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut v = VecEnv::new(envs, threads, AutoresetMode::NextStep)?;
    v.reset(Some(seed))?;
    let mut rng = StdRng::seed_from_u64(seed);
    let plan: Vec<Vec<Vec<f32>>> = (0..steps)
        .map(|_| (0..n).map(|_| random_action(&mut rng)).collect())
        .collect();
    let t = Instant::now();
    for batch in &plan {
        v.step(batch)?;
    }
    Ok((steps * n) as f64 / t.elapsed().as_secs_f64())
}

fn main() -> Result<()> {
    let args = Args::parse();
    if args.libero {
        return libero::bench(&args);
    }
    if args.expert {
        return expert::bench(&args);
    }
    let scene = Arc::new(Scene::load(&args.scene)?);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let n = if args.envs == 0 { 2 * cores } else { args.envs };
    let mut random = Vec::new();
    let mut scripted = Vec::new();
    let mut vec1 = Vec::new();
    let mut vec_all = Vec::new();
    for run in 0..args.runs {
        let seed = run as u64;
        random.push(single_random(&scene, args.steps, seed)?);
        scripted.push(single_scripted(
            &scene,
            args.steps.min(scene.spec.max_episode_steps as usize),
            seed,
        )?);
        vec1.push(vec_random(&scene, n, 1, args.steps / 2, seed)?);
        vec_all.push(vec_random(&scene, n, cores, args.steps / 2, seed)?);
        eprintln!(
            "run {run}: single random {:.1}, single scripted {:.1}, vec({n}) 1 thread {:.1}, vec({n}) {cores} threads {:.1} steps/s",
            random[run], scripted[run], vec1[run], vec_all[run]
        );
    }
    let (r, s, v1, va) = (
        median(random),
        median(scripted),
        median(vec1),
        median(vec_all),
    );
    println!(
        "scene {} ({} runs x {} steps, medians)",
        scene.spec.name, args.runs, args.steps
    );
    println!("  one env, random actions:   {r:8.1} control steps/s");
    println!("  one env, scripted expert:  {s:8.1} control steps/s");
    println!("  VecEnv {n} envs, 1 thread:   {v1:8.1} env steps/s");
    println!(
        "  VecEnv {n} envs, {cores} threads:  {va:8.1} env steps/s  (scaling {:.2}x on {cores} cores)",
        va / v1
    );
    println!(
        "{}",
        serde_json::json!({
            "bench": "sim", "scene": scene.spec.name, "runs": args.runs, "steps": args.steps,
            "single_random_steps_per_s": r, "single_scripted_steps_per_s": s,
            "vec_envs": n, "vec_1_thread_steps_per_s": v1, "vec_threads": cores,
            "vec_all_threads_steps_per_s": va, "vec_scaling": va / v1
        })
    );
    Ok(())
}
