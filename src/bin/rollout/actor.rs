//! Who drives the robot in `rollout`: the scripted expert (the observation-driven pick-and-place
//! expert of the hand-written scenes, else the goal-driven expert of the LIBERO tasks), an
//! open-loop replay, or a trained policy with its update-direction tracker.

use crate::args::Args;
use crate::outputs::ActorMeta;
use anyhow::{Context, Result, bail};
use phaselora::demo::{policy_observation, renderer};
use phaselora::recording::DirectionTracker;
use phaselora::replay::Replay;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::GoalExpert;
use phaselora_sim::scripted::PickPlace;
use phaselora_viz::DirectionInfo;

pub enum Actor {
    /// The observation-driven expert (hand-written scenes with one primitive `on` goal).
    Scripted(Option<PickPlace>),
    /// The goal-driven expert (any task whose goals it has skills for).
    Goal(Option<Box<GoalExpert>>),
    Replay(Replay),
    Learned {
        policy: Box<Policy>,
        tracker: DirectionTracker,
        queue: Vec<[f32; 7]>,
        p: Vec<f32>,
        e: Vec<f32>,
    },
}

/// A policy query made at this step: P̂, Ê and the per-layer d_t.
pub type Query = (Option<f32>, Option<f32>, Option<Vec<f32>>);

impl Actor {
    /// The actor the arguments ask for; sets the renderer when cameras are needed.
    pub fn from_args(args: &Args, env: &mut TimeLimit<TabletopEnv>) -> Result<Self> {
        let scene = env.inner().scene().clone();
        let wants_images = |env: &mut TimeLimit<TabletopEnv>| {
            if args.recording() && !scene.spec.cameras.is_empty() {
                match renderer() {
                    Ok(r) => env.inner_mut().set_renderer(r.boxed()),
                    Err(e) => eprintln!("warning: recording without camera images ({e:#})"),
                }
            }
        };
        Ok(match &args.policy {
            None if args.replay_demo.is_some() => {
                let src = args.replay_demo.as_deref().expect("checked");
                let r = Replay::load(src, env)?;
                wants_images(env);
                Actor::Replay(r)
            }
            None => {
                wants_images(env);
                if PickPlace::for_scene(&scene.spec).is_some() {
                    Actor::Scripted(None)
                } else {
                    GoalExpert::for_scene(&scene.spec)
                        .with_context(|| format!("no scripted expert for {}", scene.spec.name))?;
                    Actor::Goal(None)
                }
            }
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
                            scene.spec.name
                        );
                    }
                    env.inner_mut().set_renderer(renderer()?.boxed());
                } else {
                    // A state-only policy: the cameras are rendered for the recording only.
                    wants_images(env);
                }
                Actor::Learned {
                    tracker: DirectionTracker::new(&policy),
                    policy: Box::new(policy),
                    queue: Vec::new(),
                    p: Vec::new(),
                    e: Vec::new(),
                }
            }
        })
    }

    /// Who this is, for the header line.
    pub fn who(&self) -> String {
        match self {
            Actor::Learned { .. } => "policy".to_owned(),
            Actor::Replay(r) => format!("open-loop replay of {}", r.source),
            Actor::Scripted(_) => "scripted expert".to_owned(),
            Actor::Goal(_) => "goal-driven expert".to_owned(),
        }
    }

    /// The descriptor source label of the JSON output.
    pub fn descriptors(&self) -> &'static str {
        match self {
            Actor::Learned { policy, .. } => policy.descriptor_source().name(),
            _ => "none",
        }
    }

    /// What the recorder and the records need to know.
    pub fn meta(&self) -> ActorMeta {
        match self {
            Actor::Learned {
                policy, tracker, ..
            } => {
                let direction = tracker.info();
                let adapter = match &direction {
                    DirectionInfo::Layers { adapter, .. } | DirectionInfo::Static { adapter } => {
                        adapter.clone()
                    }
                    DirectionInfo::NoPolicy => "none".to_owned(),
                };
                ActorMeta {
                    direction,
                    adapter,
                    layers: tracker.layer_names(),
                    execute_steps: policy.execute_steps,
                }
            }
            other => ActorMeta {
                direction: DirectionInfo::NoPolicy,
                adapter: match other {
                    Actor::Replay(_) => "replay",
                    _ => "scripted",
                }
                .to_owned(),
                layers: vec![],
                execute_steps: 1,
            },
        }
    }

    /// Starts an episode.
    pub fn reset(&mut self, scene: &phaselora_sim::Scene, seed: u64) -> Result<()> {
        match self {
            Actor::Replay(_) => {}
            Actor::Scripted(expert) => {
                *expert = Some(PickPlace::for_scene(&scene.spec).context("checked at start")?);
            }
            Actor::Goal(expert) => *expert = Some(Box::new(GoalExpert::for_scene(&scene.spec)?)),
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
        Ok(())
    }

    /// The action at control step `t`, the expert's phase (if scripted) and the policy query
    /// made at this step (if any).
    pub fn act(
        &mut self,
        env: &TimeLimit<TabletopEnv>,
        obs: &phaselora_sim::Observation,
        instruction: &str,
        t: usize,
    ) -> Result<([f32; 7], Option<String>, Option<Query>)> {
        Ok(match self {
            Actor::Scripted(expert) => {
                let x = expert.as_mut().expect("set at reset");
                let phase = format!("{:?}", x.phase());
                (x.act(obs), Some(phase), None)
            }
            Actor::Goal(expert) => {
                let x = expert.as_mut().expect("set at reset");
                let a = x.act(env.inner().world().context("reset")?);
                let phase = x.last().map(|(i, ph)| format!("step {i} {ph:?}"));
                (a, phase, None)
            }
            Actor::Replay(r) => (r.action(t), None, None),
            Actor::Learned {
                policy,
                tracker,
                queue,
                p,
                e,
            } => {
                let mut query = None;
                if queue.is_empty() {
                    let chunk = policy.infer(&policy_observation(obs, instruction))?;
                    p.extend(chunk.p_hat);
                    e.extend(chunk.e_hat);
                    let d_t = tracker.query(chunk.p_hat, chunk.e_hat);
                    query = Some((chunk.p_hat, chunk.e_hat, d_t));
                    let n = policy.execute_steps.min(chunk.actions.len());
                    queue.extend(chunk.actions[..n].iter().rev());
                }
                (queue.pop().expect("refilled above"), None, query)
            }
        })
    }

    /// Mean P̂, Ê of the episode (NaN without a policy) and a short detail for the table.
    pub fn episode_summary(&self) -> (f32, f32, String) {
        let mean = |v: &Vec<f32>| {
            if v.is_empty() {
                f32::NAN
            } else {
                v.iter().sum::<f32>() / v.len() as f32
            }
        };
        match self {
            Actor::Replay(_) => (f32::NAN, f32::NAN, String::new()),
            Actor::Scripted(expert) => (
                f32::NAN,
                f32::NAN,
                expert
                    .as_ref()
                    .map(|x| format!("last phase {:?}", x.phase()))
                    .unwrap_or_default(),
            ),
            Actor::Goal(expert) => (
                f32::NAN,
                f32::NAN,
                expert
                    .as_ref()
                    .and_then(|x| x.last())
                    .map(|(i, ph)| format!("plan step {i}, phase {ph:?}"))
                    .unwrap_or_default(),
            ),
            Actor::Learned { p, e, .. } => (
                mean(p),
                mean(e),
                format!("mean P̂ {:.2} Ê {:.2}", mean(p), mean(e)),
            ),
        }
    }
}
