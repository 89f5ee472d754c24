//! Runs seeded episodes of a scene with the scripted pick-and-place expert and reports
//! per-episode success, steps and simulation speed.

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora_gym::Env;
use phaselora_sim::scripted::PickPlace;
use std::path::PathBuf;
use std::time::Instant;

/// Roll out a tabletop scene with the scripted pick-and-place expert.
///
/// Each episode resets the scene with seed `seed + episode` (object placements are sampled
/// from the scene's init regions), then drives the Piper with 7-D OSC_POSE delta actions
/// until the goal holds (success) or the scene's step limit is reached.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Scene file (TOML, see scenes/README.md).
    #[arg(long, default_value = "scenes/libero_spatial_0.toml")]
    scene: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 5)]
    episodes: u32,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON object per episode instead of a table.
    #[arg(long)]
    json: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut env = phaselora_sim::make(&args.scene)
        .with_context(|| format!("loading scene {}", args.scene.display()))?;
    let scene = env.inner().scene().clone();
    println!(
        "scene {} ({}): \"{}\"",
        scene.spec.name,
        args.scene.display(),
        scene.spec.instruction
    );
    let mut successes = 0;
    let mut total_steps = 0u64;
    let mut total_time = 0.0f64;
    for ep in 0..args.episodes {
        let seed = args.seed + ep as u64;
        let (mut obs, _) = env.reset(Some(seed), None)?;
        let mut expert = PickPlace::for_scene(&scene.spec)
            .context("the scripted expert needs an `on` goal in the scene")?;
        let start = Instant::now();
        let mut steps = 0u32;
        let success = loop {
            let action = expert.act(&obs);
            let step = env.step(&action)?;
            steps += 1;
            obs = step.obs;
            if step.terminated {
                break true;
            }
            if step.truncated {
                break false;
            }
        };
        let secs = start.elapsed().as_secs_f64();
        successes += success as u32;
        total_steps += steps as u64;
        total_time += secs;
        if args.json {
            println!(
                "{}",
                serde_json::json!({"episode": ep, "seed": seed, "success": success, "steps": steps, "steps_per_s": steps as f64 / secs})
            );
        } else {
            println!(
                "episode {ep:3}  seed {seed:4}  success {:5}  steps {steps:4}  {:7.1} steps/s  (last phase {:?})",
                success,
                steps as f64 / secs,
                expert.phase()
            );
        }
    }
    println!(
        "success rate {}/{} = {:.1}%, {:.1} control steps/s overall",
        successes,
        args.episodes,
        100.0 * successes as f64 / args.episodes as f64,
        total_steps as f64 / total_time
    );
    Ok(())
}
