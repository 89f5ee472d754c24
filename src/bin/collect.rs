//! Collects scripted pick-and-place demonstrations from one or more scenes into an episode
//! dataset (`phaselora-policy`'s format v1) for pretraining and fine-tuning.

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora::demo::{ActionNoise, record_episode_with_noise, to_policy_images};
use phaselora_policy::dataset::{EpisodeMeta, EpisodeWriter};
use std::path::PathBuf;

/// Record scripted demonstrations as a training dataset.
///
/// For every scene, runs `--episodes` seeded episodes (seed `seed + episode`) of the scripted
/// expert and writes each as one crash-safe episode folder under `--out`. The state is
/// openpi's 8-D LIBERO state (grasp-site position, axis-angle, finger positions), the action the
/// expert's 7-D OSC_POSE delta action, and the images those of the scene's cameras (only with
/// `--images`, which needs a Vulkan driver).
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Scene files (repeat for a multi-task dataset).
    #[arg(long = "scene", default_value = "scenes/libero_spatial_0.toml")]
    scenes: Vec<PathBuf>,
    /// Episodes per scene.
    #[arg(long, default_value_t = 20)]
    episodes: u32,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 1000)]
    seed: u64,
    /// Output dataset folder (created if missing; episodes are appended).
    #[arg(long)]
    out: PathBuf,
    /// Keep failed episodes too (marked `success = false`).
    #[arg(long)]
    keep_failures: bool,
    /// Render the scene's cameras into the episodes.
    #[arg(long)]
    images: bool,
    /// A suite instead of `--scene`: every task of it with the goal-driven expert on seeded
    /// layouts (libero_90, libero_spatial, libero_object, libero_goal, libero_10, or
    /// piper_real: the paper's four Piper tasks of `scenes/piper_real/`). Only successful
    /// episodes are kept; the run ends with kept / dropped per task. Resumable: rerun with the
    /// same `--out` to continue where a killed run stopped.
    #[arg(long, conflicts_with = "scenes")]
    suite: Option<String>,
    /// Successful episodes per task with `--suite` (default: 50 for a LIBERO suite, as LIBERO
    /// ships, and 100 for piper_real, as the paper collects).
    #[arg(long)]
    per_task: Option<u32>,
    /// Attempts per task at most with `--suite`.
    #[arg(long, default_value_t = 200)]
    max_attempts: u32,
    /// Standard deviation of the expert's seeded action noise with `--suite` (0: off).
    #[arg(long, default_value_t = 0.0)]
    noise: f32,
    /// Scenes root for `--suite` (default: `scenes/libero`, or `scenes` for piper_real).
    #[arg(long)]
    scenes_root: Option<PathBuf>,
    /// Only the first N tasks of the suite.
    #[arg(long)]
    tasks: Option<usize>,
    /// DART-style noise injection with `--scene` (off by default; the paper's demonstrations
    /// have none): std of seeded Gaussian noise, in action units, added to the translation
    /// dims of the action applied to the env; the recorded label stays the expert's clean
    /// action. Seeded by the episode seed.
    #[arg(long, default_value_t = 0.0, conflicts_with = "suite")]
    action_noise: f32,
    /// Std of the injected noise on the rotation dims (default: `--action-noise`).
    #[arg(long, conflicts_with = "suite")]
    rotation_noise: Option<f32>,
    /// Step-to-step correlation of the injected noise (AR(1), 0 = independent per step).
    #[arg(long, default_value_t = 0.0, conflicts_with = "suite")]
    noise_corr: f32,
}

fn main() -> Result<()> {
    let args = Args::parse();
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut renderer = if args.images {
        Some(phaselora::demo::renderer()?)
    } else {
        None
    };
    if let Some(suite) = &args.suite {
        let piper = suite == phaselora::collect_suite::PIPER_SUITE;
        let root = args
            .scenes_root
            .clone()
            .unwrap_or_else(|| PathBuf::from(if piper { "scenes" } else { "scenes/libero" }));
        let per_task = args.per_task.unwrap_or(if piper { 100 } else { 50 });
        if per_task == 0 {
            bail!("--per-task must be at least 1");
        }
        let opts = phaselora::collect_suite::SuiteOptions {
            scenes: &root,
            suite,
            per_task,
            seed: args.seed,
            max_attempts: args.max_attempts,
            tasks: args.tasks,
            noise: args.noise,
            renderer: renderer.clone(),
        };
        let r = phaselora::collect_suite::collect_suite(&args.out, &opts)?;
        for (task, why) in &r.skipped {
            println!("{task}: skipped ({why})");
        }
        for t in &r.tasks {
            println!(
                "{}: {} kept of {} attempts ({} dropped){}",
                t.task,
                t.kept,
                t.attempts,
                t.attempts - t.kept,
                if t.kept < per_task {
                    "  SHORT of --per-task"
                } else {
                    ""
                }
            );
        }
        println!(
            "this run: kept {} episodes, dropped {} failed ones, in {}",
            r.kept,
            r.dropped,
            args.out.display()
        );
        return Ok(());
    }
    let rot = args.rotation_noise.unwrap_or(args.action_noise);
    let noise = (args.action_noise > 0.0 || rot > 0.0)
        .then(|| ActionNoise::new(args.action_noise, rot, args.noise_corr))
        .transpose()?;
    let (mut kept, mut total, mut steps) = (0u32, 0u32, 0usize);
    for scene_path in &args.scenes {
        let mut env = phaselora_sim::make(scene_path)
            .with_context(|| format!("loading {}", scene_path.display()))?;
        if let Some(r) = renderer.as_mut() {
            env.inner_mut().set_renderer(r.boxed());
        }
        let scene = env.inner().scene().clone();
        for ep in 0..args.episodes {
            let seed = args.seed + ep as u64;
            let demo = record_episode_with_noise(&mut env, seed, noise)?;
            total += 1;
            if !demo.success && !args.keep_failures {
                eprintln!(
                    "{} seed {seed}: expert failed, episode dropped",
                    scene.spec.name
                );
                continue;
            }
            let meta = EpisodeMeta {
                instruction: scene.spec.instruction.clone(),
                task_id: scene.spec.name.clone(),
                suite: scene.spec.suite.clone(),
            };
            let mut w = EpisodeWriter::create(&args.out, meta)?;
            steps += demo.steps.len();
            for s in demo.steps {
                w.push_step(phaselora_policy::dataset::StepRecord {
                    images: to_policy_images(s.images),
                    state: s.state,
                    action: s.action,
                    gripper: s.action[6],
                })?;
            }
            let dir = w.finish(demo.success)?;
            kept += 1;
            println!(
                "{} seed {seed}: {} steps, success {} -> {}",
                scene.spec.name,
                demo.len,
                demo.success,
                dir.display()
            );
        }
    }
    println!(
        "wrote {kept} of {total} episodes ({steps} steps) to {}",
        args.out.display()
    );
    Ok(())
}
