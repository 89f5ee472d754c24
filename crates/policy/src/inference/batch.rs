//! Batched closed-loop inference for evaluation: one chunk for each of several episodes in one
//! forward pass, each episode keeping its own router history and noise generator.
//!
//! ```no_run
//! # use phaselora_policy::{inference::policy::Policy, dataset::Observation};
//! # let device = burn::tensor::Device::flex();
//! let mut policy = Policy::load("runs/ft/checkpoint", &device)?;
//! let mut streams = vec![policy.stream(100), policy.stream(101)]; // one per episode
//! # let obs = |i: &str| Observation { images: vec![], state: vec![], instruction: i.into() };
//! # let (a, b) = (obs("pick up the bowl"), obs("open the drawer"));
//! let chunks = policy.infer_batch(&mut streams, &[&a, &b])?; // chunks[i] for episode i
//! # Ok::<(), phaselora_policy::PolicyError>(())
//! ```
//!
//! Methods whose chunks depend on per-episode descriptors (the PhaseLoRA family and the scalar
//! gate: one merge of the adapters per chunk and episode) run their episodes one after the other
//! through [`Policy::infer`], so their chunks are exactly those of a serial loop. The others
//! (pretrained, LoRA, DoRA, LoRA-MoE, LoRA-SP: adapters merged once or applied per token) stack
//! the episodes into one batch. The batch shares matrix products across episodes, so a chunk
//! can differ from the batch-1 chunk in the last bits of floating point (the tests bound it);
//! the result of an evaluation is reproducible for the same episode schedule.

use crate::adapters::{AdapterCtx, AdapterKind};
use crate::dataset::loader::SampleRef;
use crate::dataset::{Observation, RgbImage, build_input};
use crate::error::{PolicyError, Result};
use crate::inference::policy::{ActionChunk, Policy};
use crate::router::ActionHistory;
use crate::util::rng::SeededRng;

/// The per-episode part of a policy's inference state: the online action history and the
/// generators of the flow noise (and of eval-time random descriptors).
#[derive(Clone, Debug)]
pub struct EpisodeStream {
    history: ActionHistory,
    rng: SeededRng,
    random_eval: Option<SeededRng>,
}

impl Policy {
    /// A fresh episode stream seeded as [`Policy::reset`] with `seed` seeds the policy's own.
    pub fn stream(&self, seed: u64) -> EpisodeStream {
        EpisodeStream {
            history: ActionHistory::new(
                self.cfg.router_history_chunks,
                self.cfg.router_chunk_prefix,
            ),
            rng: SeededRng::derived(seed, "inference"),
            random_eval: self
                .random_eval
                .as_ref()
                .map(|_| SeededRng::derived(seed, "eval-descriptors")),
        }
    }

    /// Whether each chunk needs per-episode descriptors (and so cannot share a batch).
    pub fn chunks_need_descriptors(&self) -> bool {
        self.random_eval.is_some()
            || self
                .cfg
                .adapter
                .as_ref()
                .is_some_and(|a| a.kind.is_phaselora_family() || a.kind == AdapterKind::ScalarGate)
    }

    /// One chunk per episode: `obs[i]` is episode `i`'s observation and `streams[i]` its state,
    /// advanced as [`Policy::infer`] advances the policy's own (the executed prefix is pushed
    /// into its history).
    pub fn infer_batch(
        &mut self,
        streams: &mut [EpisodeStream],
        obs: &[&Observation],
    ) -> Result<Vec<ActionChunk>> {
        if streams.len() != obs.len() {
            return Err(PolicyError::config(
                "infer_batch",
                format!("{} streams for {} observations", streams.len(), obs.len()),
            ));
        }
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        if self.chunks_need_descriptors() || obs.len() == 1 {
            return streams
                .iter_mut()
                .zip(obs)
                .map(|(s, o)| self.with_stream(s, |p| p.infer(o)))
                .collect();
        }
        self.infer_stacked(streams, obs)
    }

    /// Runs `f` with `stream` installed as the policy's own history and generators.
    fn with_stream<T>(&mut self, stream: &mut EpisodeStream, f: impl FnOnce(&mut Self) -> T) -> T {
        self.swap_stream(stream);
        let out = f(self);
        self.swap_stream(stream);
        out
    }

    fn swap_stream(&mut self, stream: &mut EpisodeStream) {
        std::mem::swap(&mut self.history, &mut stream.history);
        std::mem::swap(&mut self.rng, &mut stream.rng);
        std::mem::swap(&mut self.random_eval, &mut stream.random_eval);
    }

    /// The stacked path: one prefix encoding and one flow sampling for the whole batch.
    fn infer_stacked(
        &mut self,
        streams: &mut [EpisodeStream],
        obs: &[&Observation],
    ) -> Result<Vec<ActionChunk>> {
        let states: Vec<Vec<f32>> = obs
            .iter()
            .map(|o| {
                let mut s = o.state.clone();
                self.norm.state.normalise(&mut s);
                s
            })
            .collect();
        let windows: Vec<Vec<[f32; 7]>> = streams.iter().map(|s| s.history.window()).collect();
        let samples: Vec<SampleRef<'_>> = obs
            .iter()
            .zip(&states)
            .map(|(o, s)| {
                let images: &[(String, RgbImage)] = &o.images;
                (images, s.as_slice(), o.instruction.as_str())
            })
            .collect();
        let input = build_input(
            &self.cfg,
            &self.tokenizer,
            &samples,
            &windows,
            None,
            &self.device,
        )?;
        let emb = self.model.embed_prefix(&input);
        let mut ctx = AdapterCtx::plain(true);
        let cache = self.model.encode_embedded(emb, &input, &mut ctx);
        let noise: Vec<_> = streams
            .iter_mut()
            .map(|s| self.chunk_noise_with(Some(&mut s.rng)))
            .collect();
        let x = self.model.sample(
            &cache,
            burn::tensor::Tensor::cat(noise, 0),
            self.cfg.euler_steps,
            &mut ctx,
        );
        let v = crate::util::model_io::host_vec(x);
        let per = self.cfg.horizon * 7;
        let n = self.execute_steps;
        Ok(streams
            .iter_mut()
            .zip(v.chunks_exact(per))
            .map(|(s, rows)| {
                let (normalised, actions) = self.split_chunk(rows);
                s.history
                    .push_executed(&normalised[..n.min(normalised.len())]);
                ActionChunk {
                    actions,
                    p_hat: None,
                    e_hat: None,
                }
            })
            .collect())
    }
}
