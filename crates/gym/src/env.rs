//! The [`Env`] trait and the [`Step`] it returns.

use crate::{Info, Space};

/// What one call to [`Env::step`] returns (Gymnasium's 5-tuple).
#[derive(Debug, Clone, PartialEq)]
pub struct Step<O> {
    /// Observation after the action was applied.
    pub obs: O,
    /// Scalar reward for the transition.
    pub reward: f64,
    /// The task reached a terminal state of its MDP (success, or an unrecoverable failure).
    pub terminated: bool,
    /// An outside limit (usually a time limit) ended the episode; the state itself is not terminal.
    pub truncated: bool,
    /// Auxiliary diagnostics (never needed to act).
    pub info: Info,
}

impl<O> Step<O> {
    /// `terminated || truncated`: the episode is over and the env must be reset.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A Gymnasium-style environment.
///
/// Actions are flat `f32` vectors described by [`Env::action_space`]; observations are any type
/// described by [`Env::observation_space`].
pub trait Env {
    /// Observation type.
    type Obs: Clone;
    /// Error type for invalid actions or failed resets. Errors leave the state untouched.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Starts a new episode.
    ///
    /// `seed = Some(s)` re-seeds the env's random generator with `s` before sampling the initial
    /// state: the same seed always gives the same initial state. `seed = None` continues with the
    /// generator left by the previous episode (the very first reset with `None` uses a fixed
    /// default seed, so environments are deterministic unless asked otherwise). `options` carries
    /// environment-specific reset options (Gymnasium's `options` dict).
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Info>,
    ) -> Result<(Self::Obs, Info), Self::Error>;

    /// Applies one action and advances the env by one control step.
    ///
    /// Calling `step` after `terminated` or `truncated` without a `reset` is allowed but its
    /// result is unspecified by Gymnasium; environments here keep simulating.
    fn step(&mut self, action: &[f32]) -> Result<Step<Self::Obs>, Self::Error>;

    /// The space every valid action lies in.
    fn action_space(&self) -> &Space;

    /// The space every observation lies in.
    fn observation_space(&self) -> &Space;
}
