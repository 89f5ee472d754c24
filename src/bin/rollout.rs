//! Runs seeded episodes of a scene with the scripted expert or a trained policy and reports
//! per-episode success, steps and simulation speed; optionally records them for Rerun
//! (`--rerun`, `--rerun-spawn`, `--rerun-connect`) and as per-step JSONL (`--records`).

use anyhow::{Context, Result, bail};
use clap::Parser;
use phaselora::demo::{policy_observation, renderer};
use phaselora::recording::{DirectionTracker, ee_pose, scene_meshes, scene_poses};
use phaselora::records::{RecordWriter, RunMeta, StepRecord, suite_of};
use phaselora_gym::{Env, InfoValue};
use phaselora_policy::policy::Policy;
use phaselora_sim::scripted::PickPlace;
use phaselora_viz::{DirectionInfo, QueryData, Recorder, RecordingOptions, Sink, StepData};
use std::path::PathBuf;
use std::time::Instant;

/// Roll out a tabletop scene with the scripted pick-and-place expert or a trained policy.
///
/// Each episode resets the scene with seed `seed + episode` (object placements are sampled
/// from the scene's init regions), then drives the arm with 7-D OSC_POSE delta actions
/// until the goal holds (success) or the scene's step limit is reached. With `--policy`, the
/// policy predicts 10-action chunks and the first 5 of each are executed (openpi's
/// `replan_steps`); its router descriptors P̂, Ê are reported per episode.
///
/// Recording: `--rerun out.rrd` writes a Rerun recording (cameras, 3D scene, action, gripper,
/// P̂/Ê, per-layer update-direction distance d_t, simulator events; the viewer layout follows
/// the paper's Fig. 3); `--rerun-spawn` streams to a viewer started from the `rerun` binary on
/// PATH; `--rerun-connect URL` to a running one. `--records out.jsonl` writes one JSON line per
/// control step for `analyze`. Ctrl-C stops at the next step and finalises both files.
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
    /// Write a Rerun recording to this `.rrd` file.
    #[arg(long, value_name = "OUT.rrd")]
    rerun: Option<PathBuf>,
    /// Stream the recording to a Rerun viewer spawned from the `rerun` binary on PATH.
    #[arg(long, conflicts_with_all = ["rerun", "rerun_connect"])]
    rerun_spawn: bool,
    /// Stream the recording to a running viewer (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    #[arg(long, value_name = "URL", conflicts_with = "rerun")]
    rerun_connect: Option<String>,
    /// Write per-step records (JSONL: step, query, per-layer d_t, P̂, Ê, events) for `analyze`.
    #[arg(long, value_name = "OUT.jsonl")]
    records: Option<PathBuf>,
    /// Label of this policy in the records (default: its adapter kind, or `scripted`).
    #[arg(long)]
    label: Option<String>,
    /// Suite of the scene in the records (default: from the scene name, `libero_spatial_0` -> `spatial`).
    #[arg(long)]
    suite: Option<String>,
}

enum Actor {
    Scripted(Option<PickPlace>),
    Learned {
        policy: Box<Policy>,
        tracker: DirectionTracker,
        queue: Vec<[f32; 7]>,
        p: Vec<f32>,
        e: Vec<f32>,
    },
}

struct Outputs {
    recorder: Option<Recorder>,
    records: Option<RecordWriter>,
}

fn main() -> Result<()> {
    let args = Args::parse();
    // One rayon worker per CPU, pinned (see `phaselora_policy::threads`; PHASELORA_PIN_THREADS=0 turns it off).
    phaselora_policy::threads::pin_global_pool();
    phaselora::interrupt::install();
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut env = phaselora_sim::make(&args.scene)
        .with_context(|| format!("loading scene {}", args.scene.display()))?;
    let scene = env.inner().scene().clone();
    let recording = args.rerun.is_some() || args.rerun_spawn || args.rerun_connect.is_some();
    let mut actor = match &args.policy {
        None => {
            if recording && !scene.spec.cameras.is_empty() {
                match renderer() {
                    Ok(r) => env.inner_mut().set_renderer(r.boxed()),
                    Err(e) => eprintln!("warning: recording without camera images ({e:#})"),
                }
            }
            Actor::Scripted(None)
        }
        Some(dir) => {
            let device = phaselora_policy::device::parse_device(&args.device)?;
            let policy = Policy::load(dir, &device)
                .with_context(|| format!("loading policy {}", dir.display()))?;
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
                tracker: DirectionTracker::new(&policy),
                policy: Box::new(policy),
                queue: Vec::new(),
                p: Vec::new(),
                e: Vec::new(),
            }
        }
    };
    let (direction, adapter, layers, execute_steps) = match &actor {
        Actor::Scripted(_) => (DirectionInfo::NoPolicy, "scripted".to_owned(), vec![], 1),
        Actor::Learned {
            policy, tracker, ..
        } => {
            let info = tracker.info();
            let adapter = match &info {
                DirectionInfo::Layers { adapter, .. } | DirectionInfo::Static { adapter } => {
                    adapter.clone()
                }
                DirectionInfo::NoPolicy => unreachable!("a policy"),
            };
            (info, adapter, tracker.layer_names(), policy.execute_steps)
        }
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
    let sink = match (&args.rerun, args.rerun_spawn, &args.rerun_connect) {
        (Some(p), _, _) => Some(Sink::File(p.clone())),
        (None, true, _) => Some(Sink::Spawn),
        (None, false, Some(url)) => Some(Sink::Connect(url.clone())),
        _ => None,
    };
    let recorder = match &sink {
        Some(s) => Some(Recorder::new(
            &RecordingOptions {
                application_id: "phaselora_rollout".into(),
                recording_name: format!("{} with the {who}", scene.spec.name),
                cameras: scene.spec.cameras.iter().map(|c| c.name.clone()).collect(),
                direction,
            },
            s,
        )?),
        None => None,
    };
    let records = match &args.records {
        Some(path) => Some(RecordWriter::create(
            path,
            &RunMeta {
                label: args.label.clone().unwrap_or_else(|| adapter.clone()),
                suite: args
                    .suite
                    .clone()
                    .unwrap_or_else(|| suite_of(&scene.spec.name)),
                scene: scene.spec.name.clone(),
                policy: args.policy.as_ref().map(|p| p.display().to_string()),
                adapter: adapter.clone(),
                layers,
                execute_steps,
            },
        )?),
        None => None,
    };
    let mut out = Outputs { recorder, records };
    let result = run(&args, &mut env, &scene, &mut actor, &mut out);
    // Finalise the files whatever happened (the recorder also does on drop).
    let finished = (|| -> Result<()> {
        if let Some(r) = out.recorder.take() {
            r.finish()?;
        }
        if let Some(r) = out.records.take() {
            r.finish()?;
        }
        Ok(())
    })();
    result?;
    finished?;
    if phaselora::interrupt::requested() {
        bail!("interrupted by Ctrl-C; the recording and records written so far are complete");
    }
    Ok(())
}

fn text(info: &phaselora_gym::Info, key: &str) -> String {
    match info.get(key) {
        Some(InfoValue::Text(t)) => t.clone(),
        _ => String::new(),
    }
}

fn run(
    args: &Args,
    env: &mut phaselora_gym::wrappers::TimeLimit<phaselora_sim::TabletopEnv>,
    scene: &phaselora_sim::Scene,
    actor: &mut Actor,
    out: &mut Outputs,
) -> Result<()> {
    let mut successes = 0;
    let mut total_steps = 0u64;
    let mut total_time = 0.0f64;
    let mut episodes_run = 0;
    for ep in 0..args.episodes {
        if phaselora::interrupt::requested() {
            break;
        }
        let seed = args.seed + ep as u64;
        let (mut obs, _) = env.reset(Some(seed), None)?;
        match actor {
            Actor::Scripted(expert) => {
                *expert = Some(
                    PickPlace::for_scene(&scene.spec)
                        .context("the scripted expert needs an `on` goal in the scene")?,
                );
            }
            Actor::Learned {
                policy,
                tracker,
                queue,
                p,
                e,
            } => {
                policy.reset(seed);
                tracker.reset();
                queue.clear();
                p.clear();
                e.clear();
            }
        }
        if let Some(r) = out.recorder.as_mut() {
            if ep == 0 {
                let world = env.inner().world().expect("reset");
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
            let mut query = None;
            let (action, phase) = match actor {
                Actor::Scripted(expert) => {
                    let x = expert.as_mut().expect("set at reset");
                    let phase = format!("{:?}", x.phase());
                    (x.act(&obs), Some(phase))
                }
                Actor::Learned {
                    policy,
                    tracker,
                    queue,
                    p,
                    e,
                } => {
                    if queue.is_empty() {
                        let chunk =
                            policy.infer(&policy_observation(&obs, &scene.spec.instruction))?;
                        p.extend(chunk.p_hat);
                        e.extend(chunk.e_hat);
                        let d_t = tracker.query(chunk.p_hat, chunk.e_hat);
                        query = Some((chunk.p_hat, chunk.e_hat, d_t));
                        queries += 1;
                        let n = policy.execute_steps.min(chunk.actions.len());
                        queue.extend(chunk.actions[..n].iter().rev());
                    }
                    (queue.pop().expect("refilled above"), None)
                }
            };
            if let (Some(r), Some((p, e, d))) = (out.recorder.as_mut(), &query) {
                r.log_query(&QueryData {
                    p_hat: *p,
                    e_hat: *e,
                    d_t: d.as_deref(),
                })?;
            }
            let step = env.step(&action)?;
            let events: Vec<String> = text(&step.info, "events")
                .split_whitespace()
                .map(str::to_owned)
                .collect();
            let held = text(&step.info, "held_object");
            obs = step.obs;
            if let Some(r) = out.recorder.as_mut() {
                let world = env.inner().world().expect("reset");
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
                let (p_hat, e_hat, d_t) = match query {
                    Some((p, e, d)) => (p, e, d),
                    None => (None, None, None),
                };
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
        report_episode(args, actor, ep, seed, success, steps, secs);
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

fn report_episode(
    args: &Args,
    actor: &Actor,
    ep: u32,
    seed: u64,
    success: bool,
    steps: u32,
    secs: f64,
) {
    let mean = |v: &Vec<f32>| {
        if v.is_empty() {
            f32::NAN
        } else {
            v.iter().sum::<f32>() / v.len() as f32
        }
    };
    let (p_mean, e_mean, detail) = match actor {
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
                "steps_per_s": steps as f64 / secs, "mean_p_hat": p_mean, "mean_e_hat": e_mean})
        );
    } else {
        println!(
            "episode {ep:3}  seed {seed:4}  success {success:5}  steps {steps:4}  {:7.1} steps/s  ({detail})",
            steps as f64 / secs
        );
    }
}
