//! Runs seeded episodes of a scene with the scripted expert, an open-loop replay or a trained
//! policy and reports per-episode success, steps and simulation speed; optionally records them
//! for Rerun (`--rerun`, `--rerun-spawn`, `--rerun-connect`) and as per-step JSONL (`--records`).

mod actor;
mod args;
mod libero;
mod outputs;

use actor::Actor;
use anyhow::{Context, Result, bail};
use args::Args;
use clap::Parser;
use outputs::Outputs;
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora::libero_scenes::{DUMMY_ACTION, WAIT_STEPS};
use phaselora::recording::{ee_pose, scene_meshes, scene_poses};
use phaselora::records::StepRecord;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::TabletopEnv;
use phaselora_viz::{QueryData, StepData};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn main() -> Result<()> {
    let args = Args::parse();
    // One rayon worker per CPU, pinned (see `phaselora_policy::util::threads`;
    // PHASELORA_PIN_THREADS=0 turns it off).
    phaselora_policy::util::threads::pin_global_pool();
    phaselora::interrupt::install();
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if args.list_tasks {
        return libero::list_tasks();
    }
    let scene_path = match (&args.scene, &args.suite, args.task) {
        (Some(p), _, _) => p.clone(),
        (None, Some(suite), Some(task)) => {
            phaselora::libero_scenes::scene_path(Path::new(libero::LIBERO_SCENES), suite, task)?
        }
        _ => PathBuf::from("scenes/libero_spatial_0.toml"),
    };
    let mut env = phaselora_sim::make(&scene_path)
        .with_context(|| format!("loading scene {}", scene_path.display()))?;
    if let Some(actions) = &args.replay {
        return libero::replay(env.inner_mut(), actions, args.init_state, args.seed);
    }
    let scene = env.inner().scene().clone();
    let mut actor = Actor::from_args(&args, &mut env)?;
    let who = actor.who();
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
    let mut out = Outputs::open(&args, &scene, &who, actor.meta())?;
    let result = run(&args, &mut env, &scene, &mut actor, &mut out);
    // Finalise the files whatever happened (the recorder also does on drop).
    let finished = out.finish();
    result?;
    finished?;
    if phaselora::interrupt::requested() {
        bail!("interrupted by Ctrl-C; the recording and records written so far are complete");
    }
    Ok(())
}

fn text(info: &Info, key: &str) -> String {
    match info.get(key) {
        Some(InfoValue::Text(t)) => t.clone(),
        _ => String::new(),
    }
}

/// Resets episode `ep`: seeded layout, or fixed initial state K + ep and LIBERO's wait steps.
fn reset(
    env: &mut TimeLimit<TabletopEnv>,
    init_state: Option<usize>,
    ep: u32,
    seed: u64,
) -> Result<phaselora_sim::Observation> {
    Ok(match init_state {
        None => env.reset(Some(seed), None)?.0,
        Some(k) => {
            let mut o = Info::new();
            o.insert(
                "init_state".into(),
                InfoValue::Int((k + ep as usize) as i64),
            );
            let (mut obs, _) = env.reset(Some(seed), Some(&o))?;
            for _ in 0..WAIT_STEPS {
                obs = env.step(&DUMMY_ACTION)?.obs;
            }
            obs
        }
    })
}

fn run(
    args: &Args,
    env: &mut TimeLimit<TabletopEnv>,
    scene: &phaselora_sim::Scene,
    actor: &mut Actor,
    out: &mut Outputs,
) -> Result<()> {
    let descriptors = actor.descriptors();
    let mut successes = 0;
    let mut total_steps = 0u64;
    let mut total_time = 0.0f64;
    let mut episodes_run = 0;
    for ep in 0..args.episodes {
        if phaselora::interrupt::requested() {
            break;
        }
        let seed = args.seed + ep as u64;
        let mut obs = reset(env, args.init_state, ep, seed)?;
        let mut diag = EpisodeDiagnostics::for_scene(&scene.spec, &obs);
        actor.reset(scene, seed)?;
        if let Some(r) = out.recorder.as_mut() {
            if ep == 0 {
                let world = env.inner().world().context("reset")?;
                r.log_scene(&scene_meshes(world))?;
            }
            r.begin_episode(ep, seed)?;
        }
        let start = Instant::now();
        let mut steps = 0u32;
        let mut queries = 0u32;
        let success = loop {
            if phaselora::interrupt::requested() {
                break false;
            }
            let (action, phase, query) =
                actor.act(env, &obs, &scene.spec.instruction, steps as usize)?;
            if let (Some(r), Some((p, e, d))) = (out.recorder.as_mut(), &query) {
                r.log_query(&QueryData {
                    p_hat: *p,
                    e_hat: *e,
                    d_t: d.as_deref(),
                })?;
            }
            queries += query.is_some() as u32;
            let step = env.step(&action)?;
            let events: Vec<String> = text(&step.info, "events")
                .split_whitespace()
                .map(str::to_owned)
                .collect();
            let held = text(&step.info, "held_object");
            diag.record(&obs, &action, &step.obs);
            obs = step.obs;
            if let Some(r) = out.recorder.as_mut() {
                let world = env.inner().world().context("reset")?;
                let poses = scene_poses(world);
                r.log_step(&StepData {
                    images: obs
                        .images
                        .iter()
                        .map(|(n, im)| (n.as_str(), im.width, im.height, im.data.as_slice()))
                        .collect(),
                    poses: &poses,
                    action,
                    ee: Some(ee_pose(&obs)),
                    gripper_internal: obs.gripper_command,
                    gripper_opening: obs.finger_positions.first().copied().unwrap_or(0.0),
                    events: &events,
                    held: (!held.is_empty()).then_some(held.as_str()),
                    phase: phase.as_deref(),
                })?;
            }
            if let Some(w) = out.records.as_mut() {
                let query_step = query.is_some();
                let (p_hat, e_hat, d_t) = query.unwrap_or((None, None, None));
                w.step(&StepRecord {
                    episode: ep,
                    seed,
                    step: steps,
                    query: queries.checked_sub(1),
                    query_step,
                    p_hat,
                    e_hat,
                    d_t,
                    gripper: action[6],
                    events,
                    success: step.terminated,
                })?;
            }
            steps += 1;
            if step.terminated {
                break true;
            }
            if step.truncated {
                break false;
            }
        };
        episodes_run += 1;
        let secs = start.elapsed().as_secs_f64();
        successes += success as u32;
        total_steps += steps as u64;
        total_time += secs;
        let (p_mean, e_mean, detail) = actor.episode_summary();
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
        episodes_run,
        100.0 * successes as f64 / episodes_run.max(1) as f64,
        total_steps as f64 / total_time.max(1e-9)
    );
    if args.json {
        eprintln!("{summary}");
    } else {
        println!("{summary}");
    }
    Ok(())
}
