//! Open-loop replay: the actions of one recorded episode applied blindly to other seeds.
//!
//! `rollout --replay-demo SOURCE` measures how much of a task a single demonstration solves
//! without looking at the scene: the floor a learned, closed-loop policy must at least reach.
//! `SOURCE` is either a seed (the scripted expert's episode of the rolled-out scene at that
//! seed, recorded without images) or an episode folder of a dataset (`.../ep_000003`). After
//! the recorded actions run out, the arm holds still with the last gripper command.

use anyhow::{Context, Result, bail};
use phaselora_gym::Env;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_sim::TabletopEnv;
use phaselora_sim::scripted::PickPlace;
use std::path::Path;

/// A recorded action sequence.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The recorded actions, in order.
    pub actions: Vec<[f32; 7]>,
    /// Where they came from (for reports).
    pub source: String,
}

impl Replay {
    /// Loads `source`: a seed (u64) of the expert on `env`'s scene, or an episode folder.
    pub fn load(source: &str, env: &mut TimeLimit<TabletopEnv>) -> Result<Self> {
        if let Ok(seed) = source.parse::<u64>() {
            return Self::expert(env, seed);
        }
        let dir = Path::new(source);
        let (Some(root), Some(name)) = (dir.parent(), dir.file_name()) else {
            bail!("--replay-demo {source}: neither a seed nor an episode folder");
        };
        let ds = phaselora_policy::dataset::EpisodeDataset::open(root)
            .with_context(|| format!("--replay-demo: opening dataset {}", root.display()))?;
        let Some(ep) = ds
            .episodes
            .iter()
            .position(|e| e.dir.file_name() == Some(name))
        else {
            bail!(
                "--replay-demo: no episode {} in {}",
                name.to_string_lossy(),
                root.display()
            );
        };
        let sig = ds.read_signals(ep)?;
        Ok(Self {
            actions: sig.actions,
            source: source.to_owned(),
        })
    }

    /// The scripted expert's actions of one seeded episode (no images are rendered).
    pub fn expert(env: &mut TimeLimit<TabletopEnv>, seed: u64) -> Result<Self> {
        let (mut obs, _) = env.reset(Some(seed), None)?;
        let mut expert = PickPlace::for_scene(&env.inner().scene().spec)
            .context("the scripted expert needs an `on` goal in the scene")?;
        let mut actions = Vec::new();
        loop {
            let a = expert.act(&obs);
            actions.push(a);
            let s = env.step(&a)?;
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
        Ok(Self {
            actions,
            source: format!("expert seed {seed}"),
        })
    }

    /// The action at step `t` (past the end: no motion, the last gripper command).
    pub fn action(&self, t: usize) -> [f32; 7] {
        match self.actions.get(t) {
            Some(a) => *a,
            None => {
                let g = self.actions.last().map(|a| a[6]).unwrap_or(-1.0);
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, g]
            }
        }
    }
}
