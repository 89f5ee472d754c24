//! Batched cameras for a [`VecEnv`]: step every sub-env state-only (in parallel), then render
//! all cameras of all worlds in one queue submission.

use crate::error::RenderError;
use crate::renderer::{CameraImages, Renderer};
use phaselora_gym::wrappers::{ClipAction, TimeLimit};
use phaselora_gym::{AutoresetMode, Env, Info, VecEnv, VecEnvError, VecStep};
use phaselora_sim::{Observation, SimError, TabletopEnv, World};

/// An env that exposes the world it simulates (the tabletop env and wrappers around it).
pub trait HasWorld {
    /// The current world, `None` before the first reset.
    fn world(&self) -> Option<&World>;
}

impl HasWorld for TabletopEnv {
    fn world(&self) -> Option<&World> {
        TabletopEnv::world(self)
    }
}

impl<E: Env + HasWorld> HasWorld for TimeLimit<E> {
    fn world(&self) -> Option<&World> {
        self.inner().world()
    }
}

impl<E: Env + HasWorld> HasWorld for ClipAction<E> {
    fn world(&self) -> Option<&World> {
        self.inner().world()
    }
}

impl Renderer {
    /// Renders every scene camera of every sub-env of `envs` in one submission (sub-envs not
    /// reset yet get no images).
    pub fn render_vec_env<E>(&self, envs: &VecEnv<E>) -> Result<Vec<CameraImages>, RenderError>
    where
        E: Env + HasWorld + Send,
        E::Obs: Send,
    {
        let worlds: Vec<Option<&World>> = envs.envs().iter().map(|e| e.world()).collect();
        let present: Vec<&World> = worlds.iter().flatten().copied().collect();
        let mut images = self.render_batch(&present)?.into_iter();
        Ok(worlds
            .iter()
            .map(|w| {
                w.map(|_| images.next().unwrap_or_default())
                    .unwrap_or_default()
            })
            .collect())
    }
}

/// Errors of a [`RenderedVecEnv`].
#[derive(Debug, thiserror::Error)]
pub enum RenderedVecEnvError {
    /// A sub-env failed (boxed: the simulator's errors are large).
    #[error(transparent)]
    Env(Box<VecEnvError<SimError>>),
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] RenderError),
}

impl From<VecEnvError<SimError>> for RenderedVecEnvError {
    fn from(e: VecEnvError<SimError>) -> Self {
        Self::Env(Box::new(e))
    }
}

/// A [`VecEnv`] of tabletop envs whose observations carry camera images, rendered for all
/// sub-envs at once after the parallel state-only step (one queue submission per `step`).
///
/// The sub-envs must not have a renderer of their own. Images always show the world a
/// sub-env holds after the step, which is the world of `obs` in both autoreset modes; in
/// [`AutoresetMode::SameStep`] the `final_obs` of an ended episode has no images.
pub struct RenderedVecEnv<E: Env> {
    envs: VecEnv<E>,
    renderer: Renderer,
}

impl<E> RenderedVecEnv<E>
where
    E: Env<Obs = Observation, Error = SimError> + HasWorld + Send,
{
    /// Wraps `envs` (see [`VecEnv::new`]) with `renderer`.
    pub fn new(
        envs: Vec<E>,
        threads: usize,
        mode: AutoresetMode,
        renderer: Renderer,
    ) -> Result<Self, RenderedVecEnvError> {
        Ok(Self {
            envs: VecEnv::new(envs, threads, mode)?,
            renderer,
        })
    }

    /// The vector env.
    pub fn vec_env(&self) -> &VecEnv<E> {
        &self.envs
    }

    /// Resets every sub-env (seeds `seed + i`) and renders the first observations.
    pub fn reset(
        &mut self,
        seed: Option<u64>,
    ) -> Result<(Vec<Observation>, Vec<Info>), RenderedVecEnvError> {
        let (mut obs, infos) = self.envs.reset(seed)?;
        self.attach(&mut obs)?;
        Ok((obs, infos))
    }

    /// Steps every sub-env and renders all their cameras in one submission.
    pub fn step(
        &mut self,
        actions: &[Vec<f32>],
    ) -> Result<VecStep<Observation>, RenderedVecEnvError> {
        let mut step = self.envs.step(actions)?;
        self.attach(&mut step.obs)?;
        Ok(step)
    }

    fn attach(&self, obs: &mut [Observation]) -> Result<(), RenderError> {
        for (o, images) in obs
            .iter_mut()
            .zip(self.renderer.render_vec_env(&self.envs)?)
        {
            o.images = images;
        }
        Ok(())
    }
}
