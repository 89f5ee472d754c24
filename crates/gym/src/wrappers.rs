//! Wrappers compose behaviour around an [`Env`] without touching it (Gymnasium's `wrappers`).

use crate::{Env, Info, InfoValue, Space, Step};

/// Ends episodes after `max_episode_steps` steps by setting `truncated` (Gymnasium's
/// `TimeLimit`). `terminated` is passed through unchanged; both can be true on the same step.
#[derive(Debug, Clone)]
pub struct TimeLimit<E> {
    env: E,
    max_episode_steps: u64,
    elapsed_steps: u64,
}

impl<E: Env> TimeLimit<E> {
    /// Wraps `env`; episodes are truncated on their `max_episode_steps`-th step.
    pub fn new(env: E, max_episode_steps: u64) -> Self {
        Self {
            env,
            max_episode_steps,
            elapsed_steps: 0,
        }
    }
    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> u64 {
        self.elapsed_steps
    }
    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.env
    }
    /// The wrapped env, mutably.
    pub fn inner_mut(&mut self) -> &mut E {
        &mut self.env
    }
}

impl<E: Env> Env for TimeLimit<E> {
    type Obs = E::Obs;
    type Error = E::Error;

    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Info>,
    ) -> Result<(E::Obs, Info), E::Error> {
        let out = self.env.reset(seed, options)?;
        self.elapsed_steps = 0;
        Ok(out)
    }

    fn step(&mut self, action: &[f32]) -> Result<Step<E::Obs>, E::Error> {
        let mut step = self.env.step(action)?;
        self.elapsed_steps += 1;
        if self.elapsed_steps >= self.max_episode_steps {
            step.truncated = true;
        }
        Ok(step)
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }
    fn observation_space(&self) -> &Space {
        self.env.observation_space()
    }
}

/// Clips actions into the wrapped env's box action space before stepping (Gymnasium's
/// `ClipAction`) and reports it in `info["action_clipped"]`. Non-finite actions are passed on
/// unclipped so that the env can reject them with its own error.
#[derive(Debug, Clone)]
pub struct ClipAction<E> {
    env: E,
    buffer: Vec<f32>,
}

impl<E: Env> ClipAction<E> {
    /// Wraps `env`, whose action space must be a [`Space::Box`] (otherwise actions pass through).
    pub fn new(env: E) -> Self {
        Self {
            env,
            buffer: Vec::new(),
        }
    }
    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.env
    }
}

impl<E: Env> Env for ClipAction<E> {
    type Obs = E::Obs;
    type Error = E::Error;

    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Info>,
    ) -> Result<(E::Obs, Info), E::Error> {
        self.env.reset(seed, options)
    }

    fn step(&mut self, action: &[f32]) -> Result<Step<E::Obs>, E::Error> {
        self.buffer.clear();
        self.buffer.extend_from_slice(action);
        let clipped = match self.env.action_space() {
            Space::Box(b) if action.iter().all(|v| v.is_finite()) => b.clip(&mut self.buffer),
            _ => false,
        };
        let mut step = self.env.step(&self.buffer)?;
        step.info
            .insert("action_clipped".into(), InfoValue::Bool(clipped));
        Ok(step)
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }
    fn observation_space(&self) -> &Space {
        self.env.observation_space()
    }
}
