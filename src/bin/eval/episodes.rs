//! The episode scheduler of `eval`: each sub-env of a [`VecEnv`] runs one episode at a time
//! (LIBERO's wait steps, then the expert or the policy until the goal holds or the step limit)
//! and takes the next episode of the queue when it finishes. The sub-envs step in parallel; the
//! expert acts for all of them in parallel; the policy's chunks for every sub-env that needs one
//! on a step are inferred in one batch (`Policy::infer_batch`). Cameras are rendered only when a
//! chunk is inferred (every `--execute` steps, not every step), for all those sub-envs in one
//! submission: the images are those the env would have observed in that state.
//!
//! What an episode does depends only on its task, initial state and seed: sub-envs own their
//! worlds, the expert is a function of its world, and each episode has its own policy stream.
//! The one exception is the stacked batch of the policies without descriptors (pretrained,
//! LoRA, ...), whose matrix products span the episodes batched together: their chunks can
//! differ in the last bits with another `--envs` (see `phaselora_policy::inference::batch`).

use anyhow::{Context, Result};
use phaselora::demo::{Renderers, policy_observation};
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora::eval::{DUMMY_ACTION, WAIT_STEPS};
use phaselora::replay::Replay;
use phaselora_gym::{AutoresetMode, Info, InfoValue, VecEnv};
use phaselora_policy::inference::batch::EpisodeStream;
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::expert::GoalExpert;
use phaselora_sim::scene::SceneFile;
use phaselora_sim::{Observation, TabletopEnv, World};
use rayon::prelude::*;
use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::time::Instant;

/// One episode to run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Job {
    pub task: usize,
    pub init_state: usize,
    pub seed: u64,
}

/// A finished episode.
pub(crate) struct Finished {
    pub job: Job,
    pub success: bool,
    pub steps: u32,
    pub seconds: f64,
    pub expert_last: Option<String>,
    pub diagnostics: serde_json::Value,
}

/// What the scheduler needs to know about the run.
pub(crate) struct Setup<'a> {
    /// Scene file of each task id.
    pub scene_paths: &'a dyn Fn(usize) -> Result<PathBuf>,
    /// Sub-envs (episodes in flight) and worker threads (0 = one per core).
    pub envs: usize,
    pub threads: usize,
    pub step_limit: u32,
    pub expert_noise: f32,
    /// Camera renderers (policies with cameras).
    pub renderers: Option<Renderers>,
    /// Print the expert's state every step (needs `envs == 1`).
    pub trace: bool,
    /// Open-loop replay instead of the expert: the recorded actions of each task.
    pub replays: Option<&'a BTreeMap<usize, Replay>>,
    /// Reset with seed `seed + init_state` and no fixed initial state (the BDDL regions sampled
    /// with that seed) instead of the shipped initial state `init_state`.
    pub seeded_layouts: bool,
}

/// The seed an episode's reset uses: its own seed for a fixed initial state, `seed + j` for
/// seeded layout `j`.
pub(crate) fn reset_seed(job: &Job, seeded_layouts: bool) -> u64 {
    if seeded_layouts {
        job.seed.wrapping_add(job.init_state as u64)
    } else {
        job.seed
    }
}

/// An episode in flight on one sub-env.
struct Running {
    job: Job,
    scene: SceneFile,
    instruction: String,
    wait_left: usize,
    obs: Observation,
    diag: Option<EpisodeDiagnostics>,
    expert: Option<GoalExpert>,
    stream: Option<EpisodeStream>,
    queue: Vec<[f32; 7]>,
    steps: u32,
    t0: Instant,
}

/// Runs every job; `done` gets each finished episode as it ends (in a deterministic order).
pub(crate) fn run(
    setup: &Setup<'_>,
    mut policy: Option<&mut Policy>,
    jobs: Vec<Job>,
    mut done: impl FnMut(Finished) -> Result<()>,
) -> Result<()> {
    let mut queue: VecDeque<Job> = jobs.into();
    let Some(first) = queue.front().copied() else {
        return Ok(());
    };
    let n = setup.envs.max(1).min(queue.len());
    let make_env = |task: usize| -> Result<TabletopEnv> {
        let path = (setup.scene_paths)(task)?;
        TabletopEnv::from_file(&path).with_context(|| format!("loading {}", path.display()))
    };
    let envs = (0..n)
        .map(|_| make_env(first.task))
        .collect::<Result<Vec<_>>>()?;
    let mut vec = VecEnv::new(envs, setup.threads, AutoresetMode::NextStep)?;
    let mut loaded = vec![first.task; n];
    let mut running: Vec<Option<Running>> = (0..n).map(|_| None).collect();
    loop {
        for i in 0..n {
            if running[i].is_some() {
                continue;
            }
            let Some(job) = queue.pop_front() else { break };
            if loaded[i] != job.task {
                vec.envs_mut()[i] = make_env(job.task)?;
                loaded[i] = job.task;
            }
            let mut opts = Info::new();
            opts.insert("init_state".into(), InfoValue::Int(job.init_state as i64));
            let opts = (!setup.seeded_layouts).then_some(&opts);
            let (obs, _) = vec.reset_at(i, Some(reset_seed(&job, setup.seeded_layouts)), opts)?;
            let scene = vec.envs()[i].scene().spec.clone();
            running[i] = Some(Running {
                job,
                instruction: scene.instruction.clone(),
                scene,
                wait_left: WAIT_STEPS,
                obs,
                diag: None,
                expert: None,
                stream: None,
                queue: Vec::new(),
                steps: 0,
                t0: Instant::now(),
            });
            start_acting(
                running[i].as_mut().expect("just set"),
                setup,
                policy.as_deref(),
            )?;
        }
        if running.iter().all(Option::is_none) {
            return Ok(());
        }
        // The worlds, not the envs, cross threads (an env's camera renderer is not `Sync`).
        let worlds: Vec<Option<&World>> = vec.envs().iter().map(|e| e.world()).collect();
        let expert_actions: Vec<Option<[f32; 7]>> = running
            .par_iter_mut()
            .zip(worlds.par_iter())
            .map(|(r, world)| match (r, world) {
                (Some(r), Some(world)) if r.wait_left == 0 => {
                    r.expert.as_mut().map(|x| x.act(world))
                }
                _ => None,
            })
            .collect();
        if let Some(p) = policy.as_deref_mut() {
            refill_chunks(p, &mut running, &vec, setup.renderers.as_ref())?;
        }
        let mut actions: Vec<Option<[f32; 7]>> = vec![None; n];
        for (i, r) in running.iter_mut().enumerate() {
            let Some(r) = r else { continue };
            actions[i] = Some(if r.wait_left > 0 {
                DUMMY_ACTION
            } else if let Some(a) = expert_actions[i] {
                a
            } else if let Some(replays) = setup.replays {
                let replay = replays
                    .get(&r.job.task)
                    .context("no replay for this task")?;
                replay.action(r.steps as usize)
            } else {
                r.queue
                    .pop()
                    .context("the policy returned an empty chunk")?
            });
            if setup.trace
                && r.wait_left == 0
                && let Some(a) = &actions[i]
            {
                trace_line(r, vec.envs()[i].world().expect("reset"), a);
            }
        }
        let as_vec: Vec<Option<Vec<f32>>> = actions.iter().map(|a| a.map(|a| a.to_vec())).collect();
        let steps = vec.step_masked(&as_vec)?;
        for (i, step) in steps.into_iter().enumerate() {
            let (Some(step), Some(r)) = (step, running[i].as_mut()) else {
                continue;
            };
            if r.wait_left > 0 {
                r.wait_left -= 1;
                r.obs = step.obs;
                start_acting(r, setup, policy.as_deref())?;
                continue;
            }
            let action = actions[i].expect("stepped with an action");
            r.steps += 1;
            if let Some(d) = r.diag.as_mut() {
                d.record(&r.obs, &action, &step.obs);
            }
            r.obs = step.obs;
            if step.terminated || r.steps >= setup.step_limit {
                let r = running[i].take().expect("running");
                done(Finished {
                    job: r.job,
                    success: step.terminated,
                    steps: r.steps,
                    seconds: r.t0.elapsed().as_secs_f64(),
                    expert_last: r
                        .expert
                        .as_ref()
                        .and_then(|x| x.last())
                        .map(|(i, p)| format!("step {i} {p:?}")),
                    diagnostics: r.diag.map(|d| d.summary()).unwrap_or_default(),
                })?;
            }
        }
    }
}

/// Once the wait steps are over: the diagnostics start from the settled observation, and the
/// expert (or the policy stream) of the episode is made.
fn start_acting(r: &mut Running, setup: &Setup<'_>, policy: Option<&Policy>) -> Result<()> {
    if r.wait_left > 0 || r.diag.is_some() {
        return Ok(());
    }
    r.diag = Some(EpisodeDiagnostics::for_scene(&r.scene, &r.obs));
    let Job {
        init_state: k,
        seed,
        ..
    } = r.job;
    match policy {
        None if setup.replays.is_some() => {}
        None => {
            r.expert = Some(
                GoalExpert::for_scene(&r.scene)?
                    .with_noise(setup.expert_noise, seed ^ (k as u64) << 20),
            )
        }
        Some(p) => r.stream = Some(p.stream(seed.wrapping_mul(1000).wrapping_add(k as u64))),
    }
    Ok(())
}

/// Infers, in one batch, a chunk for every acting episode whose queue is empty (after rendering
/// their cameras in one submission).
fn refill_chunks(
    policy: &mut Policy,
    running: &mut [Option<Running>],
    vec: &VecEnv<TabletopEnv>,
    renderers: Option<&Renderers>,
) -> Result<()> {
    let need: Vec<usize> = running
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            r.as_ref()
                .is_some_and(|r| r.wait_left == 0 && r.stream.is_some() && r.queue.is_empty())
                .then_some(i)
        })
        .collect();
    if need.is_empty() {
        return Ok(());
    }
    if let Some(r) = renderers {
        let worlds: Vec<&World> = need
            .iter()
            .map(|&i| vec.envs()[i].world().context("reset before rendering"))
            .collect::<Result<_>>()?;
        for (&i, images) in need.iter().zip(r.render_batch(&worlds)?) {
            running[i].as_mut().expect("running").obs.images = images;
        }
    }
    let obs: Vec<_> = need
        .iter()
        .map(|&i| {
            let r = running[i].as_ref().expect("running");
            policy_observation(&r.obs, &r.instruction)
        })
        .collect();
    let mut streams: Vec<EpisodeStream> = need
        .iter()
        .map(|&i| {
            running[i]
                .as_mut()
                .and_then(|r| r.stream.take())
                .expect("stream")
        })
        .collect();
    let refs: Vec<_> = obs.iter().collect();
    let chunks = policy.infer_batch(&mut streams, &refs);
    for (&i, s) in need.iter().zip(streams) {
        running[i].as_mut().expect("running").stream = Some(s);
    }
    for (&i, chunk) in need.iter().zip(chunks?) {
        let r = running[i].as_mut().expect("running");
        let k = policy.execute_steps.min(chunk.actions.len());
        r.queue.extend(chunk.actions[..k].iter().rev());
    }
    Ok(())
}

/// One `--trace` line: the expert's phase and target, site, object, tilt, fingers, action.
fn trace_line(r: &Running, world: &World, action: &[f32; 7]) {
    let round = |v: f32| (v * 1000.0).round() / 1000.0;
    let goal = r
        .scene
        .goal
        .iter()
        .find(|g| g.predicate == "on" || g.predicate == "in");
    let object = goal.and_then(|g| r.obs.object(g.args.first()?));
    let tilt = object.map(|o| {
        let [x, y, z, w] = o.quaternion;
        [round(2.0 * (x * z + w * y)), round(2.0 * (y * z - w * x))]
    });
    let parts: Vec<f32> = r
        .scene
        .fixtures
        .iter()
        .flat_map(|f| world.part_positions(&f.name, None))
        .map(round)
        .collect();
    eprint!("parts {parts:?} ");
    let touch: Vec<String> = world
        .robot_contacts()
        .iter()
        .map(|(l, o, d)| format!("{l}-{o}:{:.1}", d * 1000.0))
        .collect();
    if !touch.is_empty() {
        eprint!("touch {touch:?} ");
    }
    eprintln!(
        "{:3} {:?} {:?} site {:?} obj {:?} tilt {:?} fingers {:?} cmd {:.2} a {:?} q {:?}",
        r.steps,
        r.expert.as_ref().and_then(|x| x.last()),
        r.expert.as_ref().and_then(|x| x.last_target()),
        r.obs.grasp_site_position.map(round),
        object.map(|o| o.position.map(round)),
        tilt,
        r.obs.finger_positions,
        r.obs.gripper_command,
        action.map(|v| (v * 100.0).round() / 100.0),
        r.obs
            .joint_positions
            .iter()
            .map(|v| (v * 100.0).round() / 100.0)
            .collect::<Vec<_>>()
    );
}

/// The expert's demonstration of one task from a fixed initial state (LIBERO's wait steps, then
/// the expert until the goal holds or `step_limit`), as an open-loop replay; the flag says
/// whether the demonstration itself succeeded.
pub(crate) fn record_demo(
    path: &std::path::Path,
    init_state: usize,
    seed: u64,
    step_limit: u32,
) -> Result<(Replay, bool)> {
    use phaselora_gym::Env;
    let mut env =
        TabletopEnv::from_file(path).with_context(|| format!("loading {}", path.display()))?;
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(init_state as i64));
    env.reset(Some(seed), Some(&opts))?;
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION)?;
    }
    let mut expert = GoalExpert::for_scene(&env.scene().spec)?;
    let mut actions = Vec::new();
    let mut success = false;
    while actions.len() < step_limit as usize {
        let a = expert.act(env.world().context("reset")?);
        actions.push(a);
        if env.step(&a)?.terminated {
            success = true;
            break;
        }
    }
    let source = format!("expert demonstration from init state {init_state}, seed {seed}");
    Ok((Replay { actions, source }, success))
}
