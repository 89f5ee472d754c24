//! LIBERO's evaluation protocol over a suite: every task x its fixed initial states x seeds.

use anyhow::{Context, Result, bail};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use phaselora::demo::{policy_observation, renderer};
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora::eval::{self, DUMMY_ACTION, EpisodeLog, WAIT_STEPS};
use phaselora::libero_scenes::scene_path;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::GoalExpert;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

/// Evaluate the goal-driven expert or a trained policy with LIBERO's protocol.
///
/// For each task of the suite, each fixed initial state (`reset(seed, {init_state: k})`) and
/// each seed: LIBERO's 10 wait steps with the action [0,0,0,0,0,0,-1], then up to the suite's
/// step limit (spatial 220, object 280, goal 300, libero_10 520, libero_90 400) of actions;
/// success when the goal holds. A policy predicts chunks of H actions and the first
/// `--execute` of each are run (5 of H = 10 by default).
///
/// Output in `--out`: `episodes.jsonl` (one line per episode with task, init state, seed,
/// success, steps and diagnostics), `summary.json` and `summary.md` (per task: success mean
/// ± std over seeds). A rerun with the same `--out` skips the episodes already in
/// `episodes.jsonl` (a killed run loses at most the episode in flight).
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Suite: libero_spatial, libero_object, libero_goal, libero_10, libero_90.
    #[arg(long)]
    suite: String,
    /// `expert` (the goal-driven expert) or a checkpoint folder.
    #[arg(long, default_value = "expert")]
    policy: String,
    /// Seeds, comma separated (each episode resets with this seed).
    #[arg(long, default_value = "0", value_delimiter = ',')]
    seeds: Vec<u64>,
    /// Initial states per task (the first N of the 50 shipped).
    #[arg(long, default_value_t = 50)]
    trials_per_task: usize,
    /// Only these task ids (comma separated); default all.
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<usize>>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Scenes root.
    #[arg(long, default_value = "scenes/libero")]
    scenes: PathBuf,
    /// Actions executed per predicted chunk (policies).
    #[arg(long, default_value_t = 5)]
    execute: usize,
    /// Device for the policy.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Standard deviation of the expert's seeded action noise (0: off, the reference).
    #[arg(long, default_value_t = 0.0)]
    expert_noise: f32,
    /// Print the expert's phase, the site and the action every step to stderr (debugging).
    #[arg(long)]
    trace: bool,
}

fn diag_object(
    scene: &phaselora_sim::scene::SceneFile,
    obs: &phaselora_sim::Observation,
) -> Option<[f32; 3]> {
    let g = scene
        .goal
        .iter()
        .find(|g| g.predicate == "on" || g.predicate == "in")?;
    obs.object(g.args.first()?).map(|o| o.position)
}

/// Horizontal components of the object of interest's up axis (its tilt), for `--trace`.
fn diag_tilt(
    scene: &phaselora_sim::scene::SceneFile,
    obs: &phaselora_sim::Observation,
) -> Option<[f32; 2]> {
    let g = scene
        .goal
        .iter()
        .find(|g| g.predicate == "on" || g.predicate == "in")?;
    obs.object(g.args.first()?).map(|o| {
        let [x, y, z, w] = o.quaternion;
        let r = |v: f32| (v * 1000.0).round() / 1000.0;
        [r(2.0 * (x * z + w * y)), r(2.0 * (y * z - w * x))]
    })
}

fn main() -> Result<()> {
    let args = Args::parse();
    let limit =
        eval::step_limit(&args.suite).with_context(|| format!("unknown suite {:?}", args.suite))?;
    if args.seeds.is_empty() || args.trials_per_task == 0 {
        bail!("need at least one seed and one trial per task");
    }
    let mut policy = if args.policy == "expert" {
        None
    } else {
        let device = phaselora_policy::util::device::parse_device(&args.device)?;
        let mut p = Policy::load(&args.policy, &device)
            .with_context(|| format!("loading policy {}", args.policy))?;
        p.execute_steps = args.execute.max(1);
        Some(p)
    };
    let n_tasks = std::fs::read_dir(args.scenes.join(&args.suite))
        .with_context(|| format!("{}", args.scenes.join(&args.suite).display()))?
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "toml"))
        })
        .count();
    let tasks: Vec<usize> = args.tasks.clone().unwrap_or_else(|| (0..n_tasks).collect());
    let mut log = EpisodeLog::open(&args.out)?;
    let done = log.done();
    let mut missing = BTreeMap::new();
    let total = tasks.len() * args.trials_per_task * args.seeds.len();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .expect("template"),
    );
    let mut ran = 0u32;
    let start = Instant::now();
    for &task in &tasks {
        let path = scene_path(&args.scenes, &args.suite, task)?;
        let mut env =
            TabletopEnv::from_file(&path).with_context(|| format!("loading {}", path.display()))?;
        let scene = env.scene().clone();
        let instruction = scene.spec.instruction.clone();
        if policy.is_none()
            && let Err(e) = GoalExpert::for_scene(&scene.spec)
        {
            missing.insert(task, (instruction.clone(), format!("expert: {e}")));
            bar.inc((args.trials_per_task * args.seeds.len()) as u64);
            continue;
        }
        if let Some(p) = &policy
            && !p.cfg.cameras.is_empty()
        {
            env.set_renderer(renderer()?.boxed());
        }
        for &seed in &args.seeds {
            for k in 0..args.trials_per_task {
                if done.contains(&(task, k, seed)) {
                    bar.inc(1);
                    continue;
                }
                let mut opts = Info::new();
                opts.insert("init_state".into(), InfoValue::Int(k as i64));
                let (mut obs, _) = env.reset(Some(seed), Some(&opts))?;
                for _ in 0..WAIT_STEPS {
                    obs = env.step(&DUMMY_ACTION)?.obs;
                }
                let mut diag = EpisodeDiagnostics::for_scene(&scene.spec, &obs);
                let mut expert = match &policy {
                    None => Some(
                        GoalExpert::for_scene(&scene.spec)?
                            .with_noise(args.expert_noise, seed ^ (k as u64) << 20),
                    ),
                    Some(_) => None,
                };
                if let Some(p) = policy.as_mut() {
                    p.reset(seed.wrapping_mul(1000).wrapping_add(k as u64));
                }
                let mut queue: Vec<[f32; 7]> = Vec::new();
                let t0 = Instant::now();
                let mut steps = 0u32;
                let mut success = false;
                while steps < limit {
                    let action = match (&mut expert, policy.as_mut()) {
                        (Some(x), _) => x.act(env.world().expect("reset")),
                        (None, Some(p)) => {
                            if queue.is_empty() {
                                let chunk = p.infer(&policy_observation(&obs, &instruction))?;
                                let n = p.execute_steps.min(chunk.actions.len());
                                queue.extend(chunk.actions[..n].iter().rev());
                            }
                            queue.pop().context("the policy returned an empty chunk")?
                        }
                        (None, None) => unreachable!("expert or policy"),
                    };
                    if args.trace {
                        let o = diag_object(&scene.spec, &obs);
                        let w = env.world().expect("reset");
                        let parts: Vec<f32> = scene
                            .spec
                            .fixtures
                            .iter()
                            .flat_map(|f| w.part_positions(&f.name, None))
                            .map(|v| (v * 1000.0).round() / 1000.0)
                            .collect();
                        eprint!("parts {parts:?} ");
                        let touch: Vec<String> = w
                            .robot_contacts()
                            .iter()
                            .map(|(l, o, d)| format!("{l}-{o}:{:.1}", d * 1000.0))
                            .collect();
                        if !touch.is_empty() {
                            eprint!("touch {touch:?} ");
                        }
                        eprintln!(
                            "{steps:3} {:?} {:?} site {:?} obj {:?} tilt {:?} fingers {:?} cmd {:.2} a {:?} q {:?}",
                            expert.as_ref().and_then(|x| x.last()),
                            expert.as_ref().and_then(|x| x.last_target()),
                            obs.grasp_site_position
                                .map(|v| (v * 1000.0).round() / 1000.0),
                            o.map(|p| p.map(|v| (v * 1000.0).round() / 1000.0)),
                            diag_tilt(&scene.spec, &obs),
                            obs.finger_positions,
                            obs.gripper_command,
                            action.map(|v| (v * 100.0).round() / 100.0),
                            obs.joint_positions
                                .iter()
                                .map(|v| (v * 100.0).round() / 100.0)
                                .collect::<Vec<_>>()
                        );
                    }
                    let step = env.step(&action)?;
                    steps += 1;
                    diag.record(&obs, &action, &step.obs);
                    obs = step.obs;
                    if step.terminated {
                        success = true;
                        break;
                    }
                }
                let secs = t0.elapsed().as_secs_f64();
                let phase = expert
                    .as_ref()
                    .and_then(|x| x.last())
                    .map(|(i, p)| format!("step {i} {p:?}"));
                log.append(serde_json::json!({
                    "suite": args.suite, "task": task, "instruction": instruction,
                    "init_state": k, "seed": seed, "success": success, "steps": steps,
                    "wait_steps": WAIT_STEPS, "step_limit": limit, "policy": args.policy,
                    "expert_last": phase, "seconds": secs,
                    "diagnostics": diag.summary(),
                }))?;
                ran += 1;
                bar.inc(1);
                bar.set_message(format!("task {task}"));
            }
        }
    }
    bar.finish();
    let summary = eval::summarize(log.records(), &missing);
    eval::write_atomic(
        &args.out.join("summary.json"),
        &serde_json::to_string_pretty(&summary)?,
    )?;
    let title = format!("{} with {}", args.suite, args.policy);
    eval::write_atomic(
        &args.out.join("summary.md"),
        &eval::markdown(&title, &summary),
    )?;
    eprintln!(
        "{ran} episodes run in {:.0} s; summary in {}",
        start.elapsed().as_secs_f64(),
        args.out.join("summary.md").display()
    );
    Ok(())
}
