//! LIBERO's evaluation protocol over a suite: every task x its fixed initial states x seeds.

use anyhow::{Context, Result, bail};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use phaselora::demo::renderer;
use phaselora::eval::{self, EpisodeLog, WAIT_STEPS};
use phaselora::libero_scenes::scene_path;
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::GoalExpert;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

mod episodes;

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
    /// `expert` (the goal-driven expert), `replay` (open-loop replay: the expert's
    /// demonstration of each task from init state `--replay-state`, applied blindly to every
    /// episode of that task; the floor a closed-loop policy must reach) or a checkpoint folder.
    #[arg(long, default_value = "expert")]
    policy: String,
    /// The initial state whose expert demonstration `--policy replay` replays.
    #[arg(long, default_value_t = 0)]
    replay_state: usize,
    /// Seeds, comma separated (each episode resets with this seed).
    #[arg(long, default_value = "0", value_delimiter = ',')]
    seeds: Vec<u64>,
    /// Initial states per task (the first N of the 50 shipped).
    #[arg(long, default_value_t = 50)]
    trials_per_task: usize,
    /// Only these task ids (comma separated); default all.
    #[arg(long, value_delimiter = ',')]
    tasks: Option<Vec<usize>>,
    /// Only these initial states (comma separated, each below `--trials-per-task`); default
    /// the first `--trials-per-task` (debugging: `--trace` one state).
    #[arg(long, value_delimiter = ',')]
    init_states: Option<Vec<usize>>,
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
    /// Print the expert's phase, the site and the action every step to stderr (debugging;
    /// needs `--envs 1`).
    #[arg(long)]
    trace: bool,
    /// Episodes in flight at once, each on its own sub-env of a VecEnv (stepped in parallel; a
    /// policy's chunks for all of them inferred in one batch). The expert's episodes and those
    /// of descriptor methods (PhaseLoRA family) do not depend on it; the chunks of the other
    /// policies can differ in the last bits of floating point with another value.
    #[arg(long, default_value_t = 4)]
    envs: usize,
    /// Worker threads of the VecEnv (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Seeded layouts instead of the shipped initial states: episode `j` of a task (j <
    /// `--trials-per-task`) resets with seed `seed + j` and no fixed state, so the objects are
    /// placed by sampling the task's BDDL regions (issue 10's LIBERO-90 protocol: 20 seeded
    /// layouts per task). Records carry `"layout": "seeded"` and the reset seed; an output
    /// folder holds one kind of episode only.
    #[arg(long)]
    seeded_layouts: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let limit =
        eval::step_limit(&args.suite).with_context(|| format!("unknown suite {:?}", args.suite))?;
    if args.seeds.is_empty() || args.trials_per_task == 0 {
        bail!("need at least one seed and one trial per task");
    }
    if args.envs == 0 {
        bail!("--envs must be at least 1");
    }
    if args.trace && args.envs > 1 {
        bail!("--trace prints one episode's steps: run it with --envs 1");
    }
    let replaying = args.policy == "replay";
    let mut policy = if args.policy == "expert" || replaying {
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
    let layout = if args.seeded_layouts {
        "seeded"
    } else {
        "init_state"
    };
    if let Some(r) = log.records().iter().find(|r| {
        r.get("layout")
            .and_then(|v| v.as_str())
            .unwrap_or("init_state")
            != layout
    }) {
        bail!(
            "{} holds episodes with layout {:?}, this run's is {layout:?}: use another --out",
            args.out.display(),
            r.get("layout")
                .and_then(|v| v.as_str())
                .unwrap_or("init_state")
        );
    }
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
    let mut jobs = Vec::new();
    let mut instructions = BTreeMap::new();
    for &task in &tasks {
        let path = scene_path(&args.scenes, &args.suite, task)?;
        let env =
            TabletopEnv::from_file(&path).with_context(|| format!("loading {}", path.display()))?;
        let spec = &env.scene().spec;
        instructions.insert(task, spec.instruction.clone());
        if policy.is_none()
            && let Err(e) = GoalExpert::for_scene(spec)
        {
            missing.insert(task, (spec.instruction.clone(), format!("expert: {e}")));
            bar.inc((args.trials_per_task * args.seeds.len()) as u64);
            continue;
        }
        for &seed in &args.seeds {
            for k in 0..args.trials_per_task {
                if args.init_states.as_ref().is_some_and(|v| !v.contains(&k)) {
                    continue;
                }
                if done.contains(&(task, k, seed)) {
                    bar.inc(1);
                } else {
                    jobs.push(episodes::Job {
                        task,
                        init_state: k,
                        seed,
                    });
                }
            }
        }
    }
    let mut replays = BTreeMap::new();
    if replaying {
        for task in jobs
            .iter()
            .map(|j| j.task)
            .collect::<std::collections::BTreeSet<_>>()
        {
            let path = scene_path(&args.scenes, &args.suite, task)?;
            let (replay, ok) = episodes::record_demo(&path, args.replay_state, 0, limit)?;
            if !ok {
                eprintln!(
                    "task {task}: the expert's demonstration from init state {} failed; replaying it anyway",
                    args.replay_state
                );
            }
            replays.insert(task, replay);
        }
    }
    let renderers = match &policy {
        Some(p) if !p.cfg.cameras.is_empty() => Some(renderer()?),
        _ => None,
    };
    let scene_paths = |task: usize| scene_path(&args.scenes, &args.suite, task);
    let setup = episodes::Setup {
        scene_paths: &scene_paths,
        envs: args.envs,
        threads: args.threads,
        step_limit: limit,
        expert_noise: args.expert_noise,
        renderers,
        trace: args.trace,
        seeded_layouts: args.seeded_layouts,
        replays: replaying.then_some(&replays),
    };
    let mut ran = 0u32;
    let start = Instant::now();
    episodes::run(&setup, policy.as_mut(), jobs, |f| {
        let instruction = instructions.get(&f.job.task).cloned().unwrap_or_default();
        log.append(serde_json::json!({
            "suite": args.suite, "task": f.job.task, "instruction": instruction,
            "init_state": f.job.init_state, "seed": f.job.seed, "success": f.success,
            "steps": f.steps, "wait_steps": WAIT_STEPS, "step_limit": limit,
            "policy": args.policy, "expert_last": f.expert_last, "seconds": f.seconds,
            "diagnostics": f.diagnostics, "layout": layout,
            "reset_seed": episodes::reset_seed(&f.job, args.seeded_layouts),
            "replay_source": replays.get(&f.job.task).map(|r| r.source.clone()),
        }))?;
        ran += 1;
        bar.inc(1);
        bar.set_message(format!("task {}", f.job.task));
        Ok(())
    })?;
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
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "{ran} episodes run in {secs:.0} s ({:.1} episodes/min, {} envs); summary in {}",
        f64::from(ran) * 60.0 / secs.max(1e-9),
        args.envs,
        args.out.join("summary.md").display()
    );
    println!(
        "{}",
        serde_json::json!({
            "suite": args.suite, "policy": args.policy, "episodes_run": ran,
            "seconds": secs, "episodes_per_minute": f64::from(ran) * 60.0 / secs.max(1e-9),
            "envs": args.envs, "threads": args.threads,
        })
    );
    Ok(())
}
