//! Runs seeded episodes of a scene with the scripted expert or a trained policy and reports
//! per-episode success, steps and simulation speed.

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora::demo::{policy_observation, renderer};
use phaselora_gym::Env;
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::scripted::PickPlace;
use std::path::PathBuf;
use std::time::Instant;

/// Roll out a tabletop scene with the scripted pick-and-place expert or a trained policy.
///
/// Each episode resets the scene with seed `seed + episode` (object placements are sampled
/// from the scene's init regions), then drives the Piper with 7-D OSC_POSE delta actions
/// until the goal holds (success) or the scene's step limit is reached. With `--policy`, the
/// policy predicts 10-action chunks and the first 5 of each are executed (openpi's
/// `replan_steps`); its router descriptors P̂, Ê are reported per episode.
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
    /// A checkpoint folder written by `train pretrain`/`train finetune`; default: the scripted expert.
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Device for the policy (`cpu`, or `cuda`/`wgpu` when built with those features).
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Print one JSON object per episode instead of a table.
    #[arg(long)]
    json: bool,
    /// Serve the policy with P̂, Ê ~ U(0, 1) per chunk instead of its router (the public code's
    /// eval-time random-descriptor variant; PhaseLoRA-family or scalar-gate checkpoints). The
    /// JSON output's `descriptors` field labels the variant.
    #[arg(long)]
    random_eval_descriptors: bool,
}

enum Actor {
    Scripted(Option<PickPlace>),
    Learned {
        policy: Box<Policy>,
        queue: Vec<[f32; 7]>,
        p: Vec<f32>,
        e: Vec<f32>,
    },
}

fn main() -> Result<()> {
    let args = Args::parse();
    // One rayon worker per CPU, pinned (see `phaselora_policy::util::threads`; PHASELORA_PIN_THREADS=0 turns it off).
    phaselora_policy::util::threads::pin_global_pool();
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut env = phaselora_sim::make(&args.scene)
        .with_context(|| format!("loading scene {}", args.scene.display()))?;
    let scene = env.inner().scene().clone();
    let mut actor = match &args.policy {
        None => Actor::Scripted(None),
        Some(dir) => {
            let device = phaselora_policy::util::device::parse_device(&args.device)?;
            let mut policy = Policy::load(dir, &device)
                .with_context(|| format!("loading policy {}", dir.display()))?;
            policy.set_random_eval_descriptors(args.random_eval_descriptors)?;
            if !policy.cfg.cameras.is_empty() {
                if scene.spec.cameras.is_empty() {
                    bail!(
                        "the policy expects cameras {:?} but scene {} declares none",
                        policy.cfg.cameras,
                        args.scene.display()
                    );
                }
                env.inner_mut().set_renderer(renderer()?.boxed());
            }
            Actor::Learned {
                policy: Box::new(policy),
                queue: Vec::new(),
                p: Vec::new(),
                e: Vec::new(),
            }
        }
    };
    let descriptors = match &actor {
        Actor::Learned { policy, .. } => policy.descriptor_source().name(),
        Actor::Scripted(_) => "none",
    };
    let who = if args.policy.is_some() {
        "policy"
    } else {
        "scripted expert"
    };
    let header = format!(
        "scene {} ({}): \"{}\" with the {who}",
        scene.spec.name,
        args.scene.display(),
        scene.spec.instruction
    );
    // With --json, stdout carries only the per-episode JSON lines.
    if args.json {
        eprintln!("{header}");
    } else {
        println!("{header}");
    }
    let mut successes = 0;
    let mut total_steps = 0u64;
    let mut total_time = 0.0f64;
    for ep in 0..args.episodes {
        let seed = args.seed + ep as u64;
        let (mut obs, _) = env.reset(Some(seed), None)?;
        match &mut actor {
            Actor::Scripted(expert) => {
                *expert = Some(
                    PickPlace::for_scene(&scene.spec)
                        .context("the scripted expert needs an `on` goal in the scene")?,
                );
            }
            Actor::Learned {
                policy,
                queue,
                p,
                e,
            } => {
                policy.reset(seed);
                queue.clear();
                p.clear();
                e.clear();
            }
        }
        let start = Instant::now();
        let mut steps = 0u32;
        let success = loop {
            let action = match &mut actor {
                Actor::Scripted(expert) => expert.as_mut().expect("set at reset").act(&obs),
                Actor::Learned {
                    policy,
                    queue,
                    p,
                    e,
                } => {
                    if queue.is_empty() {
                        let chunk =
                            policy.infer(&policy_observation(&obs, &scene.spec.instruction))?;
                        p.extend(chunk.p_hat);
                        e.extend(chunk.e_hat);
                        let n = policy.execute_steps.min(chunk.actions.len());
                        queue.extend(chunk.actions[..n].iter().rev());
                    }
                    queue.pop().expect("refilled above")
                }
            };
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
        let mean = |v: &Vec<f32>| {
            if v.is_empty() {
                f32::NAN
            } else {
                v.iter().sum::<f32>() / v.len() as f32
            }
        };
        let (p_mean, e_mean, detail) = match &actor {
            Actor::Scripted(expert) => (
                f32::NAN,
                f32::NAN,
                match expert {
                    Some(x) => format!("last phase {:?}", x.phase()),
                    None => String::new(),
                },
            ),
            Actor::Learned { p, e, .. } => (
                mean(p),
                mean(e),
                format!("mean P̂ {:.2} Ê {:.2}", mean(p), mean(e)),
            ),
        };
        if args.json {
            println!(
                "{}",
                serde_json::json!({"episode": ep, "seed": seed, "success": success, "steps": steps,
                    "steps_per_s": steps as f64 / secs, "mean_p_hat": p_mean, "mean_e_hat": e_mean,
                    "descriptors": descriptors})
            );
        } else {
            println!(
                "episode {ep:3}  seed {seed:4}  success {success:5}  steps {steps:4}  {:7.1} steps/s  ({detail})",
                steps as f64 / secs
            );
        }
    }
    let summary = format!(
        "success rate {}/{} = {:.1}%, {:.1} control steps/s overall",
        successes,
        args.episodes,
        100.0 * successes as f64 / args.episodes as f64,
        total_steps as f64 / total_time
    );
    if args.json {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
    }
    Ok(())
}
