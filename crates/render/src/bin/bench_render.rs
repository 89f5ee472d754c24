//! Benchmark (not a test): env control steps/s with the scene's cameras (both 128 x 128 on the
//! LIBERO-Spatial scene) and frames/s of the renderer alone. Medians over `--runs` runs; the
//! last stdout line is one JSON object.
//!
//! `cargo run --release -p phaselora-render --bin bench_render`

use clap::Parser;
use phaselora_gym::{AutoresetMode, Env};
use phaselora_render::{GpuOptions, RenderedVecEnv, Renderer};
use phaselora_sim::scripted::PickPlace;
use phaselora_sim::{Observation, Scene, TabletopEnv, World};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Measure env steps/s with cameras and renderer frames/s.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Scene file.
    #[arg(long, default_value = "scenes/libero_spatial_0.toml")]
    scene: PathBuf,
    /// Timed runs per measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Control steps per run of the env measurements.
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Renderer calls per run of the renderer-alone measurements.
    #[arg(long, default_value_t = 100)]
    frames: usize,
    /// Sub-envs of the vector-env measurement.
    #[arg(long, default_value_t = 8)]
    envs: usize,
    /// Worker threads of the vector env (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

/// CPU seconds (user + system, all threads) this process has used, from `/proc/self/stat`;
/// `None` off Linux. Robust to other processes sharing the cores, unlike wall time.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Steps one env for `steps` control steps under the scripted expert (reset when done).
fn run_env(env: &mut TabletopEnv, steps: usize) -> Result<f64, Box<dyn std::error::Error>> {
    let spec = env.scene().spec.clone();
    let (mut obs, _) = env.reset(Some(0), None)?;
    let mut expert = PickPlace::for_scene(&spec);
    let start = Instant::now();
    for _ in 0..steps {
        let action = expert.as_mut().map_or([0.0; 7], |x| x.act(&obs));
        let step = env.step(&action)?;
        obs = step.obs;
        if step.terminated || step.truncated {
            obs = env.reset(None, None)?.0;
            expert = PickPlace::for_scene(&spec);
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let scene = Arc::new(Scene::load(&args.scene)?);
    let renderer = Renderer::new(&GpuOptions::default())?;
    let cams = scene.spec.cameras.len();
    let sizes: Vec<String> = scene
        .spec
        .cameras
        .iter()
        .map(|c| format!("{}:{}x{}", c.name, c.width, c.height))
        .collect();
    eprintln!("adapter: {}", renderer.gpu().adapter_description());
    eprintln!("cameras: {}", sizes.join(", "));

    let mut state_only = TabletopEnv::new(scene.clone())?;
    run_env(&mut state_only, 5)?;
    let state_only: Vec<f64> = (0..args.runs)
        .map(|_| run_env(&mut state_only, args.steps))
        .collect::<Result<_, _>>()?;
    eprintln!("state-only env steps/s: {state_only:.1?}");

    let mut with_cams = TabletopEnv::new(scene.clone())?;
    with_cams.set_renderer(Box::new(renderer.clone()));
    run_env(&mut with_cams, 5)?;
    let with_cams: Vec<f64> = (0..args.runs)
        .map(|_| run_env(&mut with_cams, args.steps))
        .collect::<Result<_, _>>()?;
    eprintln!("env steps/s with {cams} cameras: {with_cams:.1?}");

    // A vector env, stepped in parallel state-only, then one submission for all cameras.
    let envs: Vec<TabletopEnv> = (0..args.envs)
        .map(|_| TabletopEnv::new(scene.clone()))
        .collect::<Result<_, _>>()?;
    let mut vec = RenderedVecEnv::new(
        envs,
        args.threads,
        AutoresetMode::NextStep,
        renderer.clone(),
    )?;
    let mut vec_runs = Vec::new();
    for run in 0..=args.runs {
        let (mut obs, _) = vec.reset(Some(run as u64 * 1000))?;
        let mut experts: Vec<Option<PickPlace>> = obs
            .iter()
            .map(|_| PickPlace::for_scene(&scene.spec))
            .collect();
        let start = Instant::now();
        let per_env_steps = args.steps.div_ceil(args.envs).max(10);
        for _ in 0..per_env_steps {
            let actions: Vec<Vec<f32>> = experts
                .iter_mut()
                .zip(&obs)
                .map(|(x, o): (&mut Option<PickPlace>, &Observation)| {
                    x.as_mut().map_or([0.0; 7], |x| x.act(o)).to_vec()
                })
                .collect();
            let step = vec.step(&actions)?;
            for (i, x) in experts.iter_mut().enumerate() {
                if step.terminated[i] || step.truncated[i] {
                    *x = PickPlace::for_scene(&scene.spec);
                }
            }
            obs = step.obs;
        }
        let rate = (per_env_steps * args.envs) as f64 / start.elapsed().as_secs_f64();
        if run > 0 {
            vec_runs.push(rate);
        }
    }
    eprintln!(
        "vector env ({} envs, {} threads) steps/s with {cams} cameras each: {vec_runs:.1?}",
        args.envs,
        vec.vec_env().threads()
    );

    // The renderer alone: one world, all its cameras per call; then all worlds per call.
    let mut env = TabletopEnv::new(scene.clone())?;
    env.reset(Some(0), None)?;
    let world = env.world().expect("reset");
    let mut cpu_ms_per_frame = Vec::new();
    let mut time_frames = |worlds: &[&World]| -> Result<f64, Box<dyn std::error::Error>> {
        renderer.render_batch(worlds)?;
        let cpu = cpu_seconds();
        let start = Instant::now();
        for _ in 0..args.frames {
            renderer.render_batch(worlds)?;
        }
        let frames = (args.frames * cams * worlds.len()) as f64;
        if let (Some(a), Some(b)) = (cpu, cpu_seconds()) {
            cpu_ms_per_frame.push(1000.0 * (b - a) / frames);
        }
        Ok(frames / start.elapsed().as_secs_f64())
    };
    let single: Vec<f64> = (0..args.runs)
        .map(|_| time_frames(&[world]))
        .collect::<Result<_, _>>()?;
    eprintln!("renderer frames/s (1 world x {cams} cameras per submission): {single:.1?}");
    let worlds: Vec<&World> = vec
        .vec_env()
        .envs()
        .iter()
        .filter_map(|e| e.world())
        .collect();
    let batched: Vec<f64> = (0..args.runs)
        .map(|_| time_frames(&worlds))
        .collect::<Result<_, _>>()?;
    eprintln!(
        "renderer frames/s ({} worlds x {cams} cameras per submission): {batched:.1?}",
        worlds.len()
    );
    let (cpu_single, cpu_batched) = cpu_ms_per_frame.split_at(cpu_ms_per_frame.len() / 2);
    eprintln!("renderer CPU ms per frame: single {cpu_single:.3?}, batched {cpu_batched:.3?}");

    let json = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "adapter": renderer.gpu().adapter_description(),
        "cameras": sizes,
        "runs": args.runs,
        "steps_per_run": args.steps,
        "env_steps_per_s_state_only": median(state_only),
        "env_steps_per_s_with_cameras": median(with_cams),
        "vec_env_envs": args.envs,
        "vec_env_threads": vec.vec_env().threads(),
        "vec_env_steps_per_s_with_cameras": median(vec_runs),
        "renderer_frames_per_s": median(single),
        "renderer_frames_per_s_batched": median(batched),
        "renderer_batched_worlds": worlds.len(),
        "renderer_cpu_ms_per_frame": (!cpu_single.is_empty()).then(|| median(cpu_single.to_vec())),
        "renderer_cpu_ms_per_frame_batched": (!cpu_batched.is_empty()).then(|| median(cpu_batched.to_vec())),
    });
    println!("{json}");
    Ok(())
}
