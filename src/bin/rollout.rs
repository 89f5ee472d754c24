//! Runs seeded episodes of a scene with the scripted expert or a trained policy and reports
//! per-episode success, steps and simulation speed.

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora::demo::{policy_observation, renderer};
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora::libero_scenes::{DUMMY_ACTION, WAIT_STEPS};
use phaselora::replay::Replay;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::scripted::PickPlace;
use std::path::PathBuf;
use std::time::Instant;

/// Roll out a tabletop scene with the scripted pick-and-place expert or a trained policy.
///
/// Each episode resets the scene with seed `seed + episode` (object placements are sampled
/// from the scene's init regions; with `--init-state K` episode e starts from the scene's fixed
/// initial state K + e instead, LIBERO's `set_init_state`, preceded by LIBERO's 10 wait steps),
/// then drives the scene's robot with 7-D OSC_POSE delta actions
/// until the goal holds (success) or the scene's step limit is reached. With `--policy`, the
/// policy predicts 10-action chunks and the first 5 of each are executed (openpi's
/// `replan_steps`); its router descriptors P̂, Ê are reported per episode.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Scene file (TOML, see scenes/README.md); default scenes/libero_spatial_0.toml.
    #[arg(long, conflicts_with_all = ["suite", "task"])]
    scene: Option<PathBuf>,
    /// LIBERO suite (libero_spatial, libero_object, libero_goal, libero_10, libero_90), with
    /// `--task`: runs scenes/libero/<suite>/<task>_*.toml.
    #[arg(long, requires = "task")]
    suite: Option<String>,
    /// Task id within `--suite` (LIBERO's order).
    #[arg(long, requires = "suite")]
    task: Option<usize>,
    /// Print every LIBERO task (suite, id, instruction) and exit.
    #[arg(long)]
    list_tasks: bool,
    /// Start episode e from the scene's fixed initial state K + e (LIBERO scenes: 50 states).
    #[arg(long)]
    init_state: Option<usize>,
    /// Replay a JSON list of 7-D actions after LIBERO's 10 wait steps, printing one JSON line
    /// per step (action, joints, fingers, robot0_eef_pos / robot0_eef_quat, object poses).
    #[arg(long)]
    replay: Option<PathBuf>,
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
    /// Print one JSON object per episode instead of a table (with per-episode diagnostics:
    /// max lift, gripper flips, closest approach, final distances, orientation drift, hover share).
    #[arg(long)]
    json: bool,
    /// Serve the policy with P̂, Ê ~ U(0, 1) per chunk instead of its router (the public code's
    /// eval-time random-descriptor variant; PhaseLoRA-family or scalar-gate checkpoints). The
    /// JSON output's `descriptors` field labels the variant.
    #[arg(long)]
    random_eval_descriptors: bool,
    /// Open-loop replay instead of the expert: the actions of one recorded episode (a seed of
    /// the expert on this scene, or a dataset episode folder) applied blindly to every episode.
    #[arg(long, value_name = "SEED|EPISODE_DIR", conflicts_with = "policy")]
    replay_demo: Option<String>,
    /// Scale of the policy's initial flow noise per chunk (1 = sampling, as the paper; 0 =
    /// every chunk starts from the same point).
    #[arg(long, default_value_t = 1.0)]
    noise_scale: f32,
}

enum Actor {
    Scripted(Option<PickPlace>),
    Replay(Replay),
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
    if args.list_tasks {
        return list_tasks();
    }
    let scene_path = match (&args.scene, &args.suite, args.task) {
        (Some(p), _, _) => p.clone(),
        (None, Some(suite), Some(task)) => {
            phaselora::libero_scenes::scene_path(std::path::Path::new(LIBERO_SCENES), suite, task)?
        }
        _ => PathBuf::from("scenes/libero_spatial_0.toml"),
    };
    let mut env = phaselora_sim::make(&scene_path)
        .with_context(|| format!("loading scene {}", scene_path.display()))?;
    if let Some(actions) = &args.replay {
        return replay(env.inner_mut(), actions, args.init_state, args.seed);
    }
    let scene = env.inner().scene().clone();
    let mut actor = match &args.policy {
        None if args.replay_demo.is_some() => {
            let src = args.replay_demo.as_deref().expect("checked");
            Actor::Replay(Replay::load(src, &mut env)?)
        }
        None => Actor::Scripted(None),
        Some(dir) => {
            let device = phaselora_policy::util::device::parse_device(&args.device)?;
            let mut policy = Policy::load(dir, &device)
                .with_context(|| format!("loading policy {}", dir.display()))?;
            policy.set_random_eval_descriptors(args.random_eval_descriptors)?;
            policy.noise_scale = args.noise_scale;
            if !policy.cfg.cameras.is_empty() {
                if scene.spec.cameras.is_empty() {
                    bail!(
                        "the policy expects cameras {:?} but scene {} declares none",
                        policy.cfg.cameras,
                        scene_path.display()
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
        _ => "none",
    };
    let who = match &actor {
        Actor::Learned { .. } => "policy".to_owned(),
        Actor::Replay(r) => format!("open-loop replay of {}", r.source),
        Actor::Scripted(_) => "scripted expert".to_owned(),
    };
    let header = format!(
        "scene {} ({}): \"{}\" with the {who}",
        scene.spec.name,
        scene_path.display(),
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
        let (mut obs, _) = match args.init_state {
            None => env.reset(Some(seed), None)?,
            Some(k) => {
                let mut o = Info::new();
                o.insert(
                    "init_state".into(),
                    InfoValue::Int((k + ep as usize) as i64),
                );
                env.reset(Some(seed), Some(&o))?;
                let mut last = None;
                for _ in 0..WAIT_STEPS {
                    last = Some(env.step(&DUMMY_ACTION)?.obs);
                }
                (last.expect("10 wait steps"), Info::new())
            }
        };
        let mut diag = EpisodeDiagnostics::for_scene(&scene.spec, &obs);
        match &mut actor {
            Actor::Replay(_) => {}
            Actor::Scripted(expert) => {
                *expert = Some(
                    PickPlace::for_scene(&scene.spec).context(
                        "the scripted expert needs an `on` goal with a primitive object (imported LIBERO \
                         objects are compounds it cannot grasp): use --policy or --replay",
                    )?,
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
                Actor::Replay(r) => r.action(steps as usize),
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
            diag.record(&obs, &action, &step.obs);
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
            Actor::Replay(_) => (f32::NAN, f32::NAN, String::new()),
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
                    "descriptors": descriptors, "diagnostics": diag.summary()})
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

const LIBERO_SCENES: &str = "scenes/libero";

fn list_tasks() -> Result<()> {
    for suite in phaselora_libero::SUITES {
        for id in 0.. {
            let Ok(path) = phaselora::libero_scenes::scene_path(
                std::path::Path::new(LIBERO_SCENES),
                suite,
                id,
            ) else {
                break;
            };
            let scene = phaselora_sim::Scene::load(&path)?;
            println!("{suite}\t{id}\t{}", scene.spec.instruction);
        }
    }
    Ok(())
}

/// LIBERO's wait steps, then the given actions; one JSON line per step in LIBERO's frames:
/// `robot0_eef_pos` is the grip site, `robot0_eef_quat` the `right_hand` body (x, y, z, w),
/// object poses are their root bodies (x, y, z; quaternion x, y, z, w).
fn replay(
    env: &mut phaselora_sim::TabletopEnv,
    actions: &std::path::Path,
    init_state: Option<usize>,
    seed: u64,
) -> Result<()> {
    let text = std::fs::read_to_string(actions)
        .with_context(|| format!("reading {}", actions.display()))?;
    let list: Vec<Vec<f32>> = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: expected a JSON list of 7-number lists",
            actions.display()
        )
    })?;
    if let Some((i, a)) = list.iter().enumerate().find(|(_, a)| a.len() != 7) {
        bail!(
            "{}: action {i} has {} entries, expected 7",
            actions.display(),
            a.len()
        );
    }
    let mut opts = Info::new();
    if let Some(k) = init_state {
        opts.insert("init_state".into(), InfoValue::Int(k as i64));
    }
    env.reset(Some(seed), Some(&opts))?;
    let all: Vec<Vec<f32>> = std::iter::repeat_n(DUMMY_ACTION.to_vec(), WAIT_STEPS)
        .chain(list)
        .collect();
    for (t, a) in all.iter().enumerate() {
        let step = env.step(a)?;
        let w = env.world().context("reset")?;
        let hand = w
            .robot_frame_pose("right_hand")
            .unwrap_or_else(|| w.robot().site_pose(w.bodies()));
        let objects: serde_json::Map<String, serde_json::Value> = step
            .obs
            .objects
            .iter()
            .map(|o| {
                (
                    o.name.clone(),
                    serde_json::json!({"pos": o.position, "quat_xyzw": o.quaternion}),
                )
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "step": t, "wait": t < WAIT_STEPS, "action": a,
                "joint_pos": step.obs.joint_positions, "gripper_qpos": step.obs.finger_positions,
                "eef_pos": step.obs.grasp_site_position,
                "eef_quat_xyzw": [hand.rotation.x, hand.rotation.y, hand.rotation.z, hand.rotation.w],
                "objects": objects, "success": step.terminated,
            })
        );
    }
    Ok(())
}
