//! A vector of environments stepped in parallel with Gymnasium's autoreset semantics.

use crate::{Env, Info, Space, Step};
use rayon::prelude::*;

/// How a [`VecEnv`] restarts sub-environments whose episode ended (Gymnasium 1.x
/// `AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AutoresetMode {
    /// Gymnasium 1.x default: the step that ends an episode returns its final observation; the
    /// *next* `step` call resets that sub-env instead of stepping it (its action is ignored) and
    /// returns the first observation of the new episode with reward 0 and both flags false.
    #[default]
    NextStep,
    /// The step that ends an episode resets the sub-env at once: `obs` is the first observation
    /// of the new episode and the final observation is returned in [`VecStep::final_obs`].
    SameStep,
}

/// Errors of a [`VecEnv`].
#[derive(Debug, thiserror::Error)]
pub enum VecEnvError<E: std::error::Error + 'static> {
    /// A sub-environment failed; the index says which.
    #[error("sub-environment {index}: {source}")]
    Env {
        /// Index of the failing sub-env.
        index: usize,
        /// Its error.
        #[source]
        source: E,
    },
    /// The number of actions does not match the number of envs.
    #[error("expected {expected} actions (one per sub-environment), got {got}")]
    ActionCount {
        /// Number of envs.
        expected: usize,
        /// Number of actions given.
        got: usize,
    },
    /// A sub-env index past the end.
    #[error("no sub-environment {index} (the vector has {len})")]
    Index {
        /// Requested index.
        index: usize,
        /// Number of sub-envs.
        len: usize,
    },
    /// The thread pool could not be built.
    #[error("could not build a thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// Reason.
        message: String,
    },
}

/// The batched result of [`VecEnv::step`]; element `i` belongs to sub-env `i`.
#[derive(Debug, Clone)]
pub struct VecStep<O> {
    /// Observations.
    pub obs: Vec<O>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Terminated flags.
    pub terminated: Vec<bool>,
    /// Truncated flags.
    pub truncated: Vec<bool>,
    /// Infos.
    pub infos: Vec<Info>,
    /// Only in [`AutoresetMode::SameStep`]: the final observation of each episode that ended
    /// on this step.
    pub final_obs: Vec<Option<O>>,
}

/// What [`VecEnv::reset`] returns: one observation and one info per sub-env.
pub type VecResetResult<E> =
    Result<(Vec<<E as Env>::Obs>, Vec<Info>), VecEnvError<<E as Env>::Error>>;

/// What [`VecEnv::step_masked`] returns: a step for each sub-env that was given an action.
pub type VecMaskedResult<E> =
    Result<Vec<Option<Step<<E as Env>::Obs>>>, VecEnvError<<E as Env>::Error>>;

/// N environments stepped in parallel on a private rayon pool.
///
/// Each sub-env owns all of its state and its own random generator, and results are gathered
/// in index order, so the outcome is bitwise identical for every thread count.
pub struct VecEnv<E: Env> {
    envs: Vec<E>,
    needs_reset: Vec<bool>,
    mode: AutoresetMode,
    pool: rayon::ThreadPool,
}

impl<E> VecEnv<E>
where
    E: Env + Send,
    E::Obs: Send,
{
    /// Builds a vector env over `envs` using `threads` worker threads (0 = one per core).
    pub fn new(
        envs: Vec<E>,
        threads: usize,
        mode: AutoresetMode,
    ) -> Result<Self, VecEnvError<E::Error>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| VecEnvError::ThreadPool {
                threads,
                message: e.to_string(),
            })?;
        let n = envs.len();
        Ok(Self {
            envs,
            needs_reset: vec![false; n],
            mode,
            pool,
        })
    }

    /// Number of sub-environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    /// True when there are no sub-environments.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    /// Worker threads in the pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
    /// The sub-environments.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }
    /// The sub-environments, mutable: for callers that schedule episodes themselves with
    /// [`VecEnv::reset_at`] and [`VecEnv::step_masked`] (an evaluation that gives each sub-env
    /// its own task and initial state, for instance).
    pub fn envs_mut(&mut self) -> &mut [E] {
        &mut self.envs
    }

    /// Resets sub-env `index` alone with its own seed and options (no autoreset bookkeeping:
    /// meant for [`VecEnv::step_masked`]).
    pub fn reset_at(
        &mut self,
        index: usize,
        seed: Option<u64>,
        options: Option<&Info>,
    ) -> Result<(E::Obs, Info), VecEnvError<E::Error>> {
        let n = self.envs.len();
        let env = self
            .envs
            .get_mut(index)
            .ok_or(VecEnvError::Index { index, len: n })?;
        let out = env
            .reset(seed, options)
            .map_err(|source| VecEnvError::Env { index, source })?;
        self.needs_reset[index] = false;
        Ok(out)
    }

    /// Steps, in parallel, only the sub-envs given `Some(action)`; the others are left as they
    /// are and get `None`. No autoreset: the caller resets an ended sub-env with
    /// [`VecEnv::reset_at`] before stepping it again. Results are in index order, bitwise the
    /// same for every thread count.
    pub fn step_masked(&mut self, actions: &[Option<Vec<f32>>]) -> VecMaskedResult<E> {
        if actions.len() != self.envs.len() {
            return Err(VecEnvError::ActionCount {
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        type One<E> = Option<Result<Step<<E as Env>::Obs>, <E as Env>::Error>>;
        let results: Vec<One<E>> = self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(actions.par_iter())
                .map(|(env, a)| a.as_ref().map(|a| env.step(a)))
                .collect()
        });
        results
            .into_iter()
            .enumerate()
            .map(|(index, r)| {
                r.transpose()
                    .map_err(|source| VecEnvError::Env { index, source })
            })
            .collect()
    }

    /// Action space of sub-env 0 (all sub-envs are expected to share it).
    pub fn single_action_space(&self) -> Option<&Space> {
        self.envs.first().map(|e| e.action_space())
    }

    /// Resets every sub-env. With `Some(seed)`, sub-env `i` gets seed `seed + i` (Gymnasium's
    /// convention); with `None` each continues its own generator.
    pub fn reset(&mut self, seed: Option<u64>) -> VecResetResult<E> {
        let results: Vec<_> = self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .enumerate()
                .map(|(i, env)| env.reset(seed.map(|s| s.wrapping_add(i as u64)), None))
                .collect()
        });
        self.needs_reset.iter_mut().for_each(|r| *r = false);
        let mut obs = Vec::with_capacity(results.len());
        let mut infos = Vec::with_capacity(results.len());
        for (index, r) in results.into_iter().enumerate() {
            let (o, i) = r.map_err(|source| VecEnvError::Env { index, source })?;
            obs.push(o);
            infos.push(i);
        }
        Ok((obs, infos))
    }

    /// Steps every sub-env with its action, autoresetting as [`AutoresetMode`] says.
    pub fn step(&mut self, actions: &[Vec<f32>]) -> Result<VecStep<E::Obs>, VecEnvError<E::Error>> {
        if actions.len() != self.envs.len() {
            return Err(VecEnvError::ActionCount {
                expected: self.envs.len(),
                got: actions.len(),
            });
        }
        let mode = self.mode;
        type Out<O, Er> = Result<(O, f64, bool, bool, Info, Option<O>), Er>;
        let results: Vec<Out<E::Obs, E::Error>> = self.pool.install(|| {
            self.envs
                .par_iter_mut()
                .zip(self.needs_reset.par_iter_mut())
                .zip(actions.par_iter())
                .map(|((env, needs_reset), action)| {
                    if *needs_reset {
                        let (obs, info) = env.reset(None, None)?;
                        *needs_reset = false;
                        return Ok((obs, 0.0, false, false, info, None));
                    }
                    let step = env.step(action)?;
                    let done = step.done();
                    match (mode, done) {
                        (AutoresetMode::NextStep, true) => {
                            *needs_reset = true;
                            Ok((
                                step.obs,
                                step.reward,
                                step.terminated,
                                step.truncated,
                                step.info,
                                None,
                            ))
                        }
                        (AutoresetMode::SameStep, true) => {
                            let (obs, _reset_info) = env.reset(None, None)?;
                            Ok((
                                obs,
                                step.reward,
                                step.terminated,
                                step.truncated,
                                step.info,
                                Some(step.obs),
                            ))
                        }
                        (_, false) => Ok((step.obs, step.reward, false, false, step.info, None)),
                    }
                })
                .collect()
        });
        let n = results.len();
        let mut out = VecStep {
            obs: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            infos: Vec::with_capacity(n),
            final_obs: Vec::with_capacity(n),
        };
        for (index, r) in results.into_iter().enumerate() {
            let (o, r, te, tr, i, f) = r.map_err(|source| VecEnvError::Env { index, source })?;
            out.obs.push(o);
            out.rewards.push(r);
            out.terminated.push(te);
            out.truncated.push(tr);
            out.infos.push(i);
            out.final_obs.push(f);
        }
        Ok(out)
    }
}
