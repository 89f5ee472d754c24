//! Loading a checkpoint and running closed-loop inference.
//!
//! ```no_run
//! # use phaselora_policy::{inference::policy::Policy, dataset::{Observation, RgbImage}};
//! let device = burn::tensor::Device::flex();
//! let mut policy = Policy::load("runs/ft/checkpoint", &device)?;
//! policy.reset(0); // at every episode start: clears the router history, reseeds the noise
//! # let obs = Observation { images: vec![], state: vec![], instruction: String::new() };
//! let chunk = policy.infer(&obs)?; // H = 10 unnormalised 7-D actions
//! // execute chunk.actions[..5]; infer() already pushed those 5 (normalised) into the history
//! # Ok::<(), phaselora_policy::PolicyError>(())
//! ```

use crate::adapters::{AdapterCtx, AdapterKind, Route};
use crate::checkpoint;
use crate::dataset::tokenizer::Tokenizer;
use crate::dataset::{NormStats, Observation, RgbImage, build_input};
use crate::error::Result;
use crate::model::{PolicyConfig, VlaModel};
use crate::router::ActionHistory;
use crate::util::rng::SeededRng;
use burn::tensor::Device;
use std::path::Path;

/// The output of one policy query.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionChunk {
    /// `H` unnormalised actions `[dx, dy, dz, drx, dry, drz, gripper]`.
    pub actions: Vec<[f32; 7]>,
    /// Router descriptor P̂ (methods with descriptors).
    pub p_hat: Option<f32>,
    /// Router descriptor Ê.
    pub e_hat: Option<f32>,
}

/// A loaded policy with its online router history.
pub struct Policy {
    /// Config.
    pub cfg: PolicyConfig,
    /// Network (inference device, no autodiff).
    pub model: VlaModel,
    /// Normalisation statistics.
    pub norm: NormStats,
    /// Tokenizer.
    pub tokenizer: Tokenizer,
    /// Online action history (normalised executed actions).
    pub history: ActionHistory,
    /// Steps of each chunk that the loop executes (`cfg.execute_steps`, 5 on LIBERO); the first
    /// `cfg.router_chunk_prefix` of them are pushed into the history.
    pub execute_steps: usize,
    /// Scale of the initial flow noise (1 = the paper's sampling from N(0, I); 0 starts every
    /// chunk from the same point, a deterministic policy without fresh noise per chunk).
    pub noise_scale: f32,
    /// Host cache of the PhaseLoRA layers for the per-chunk merge (built from `model` at
    /// construction: build a new policy, not just a new `model`, after changing weights).
    merger: Option<crate::inference::merge::RouteMerger>,
    /// Host copy of the router with its input projections folded (see [`crate::inference::host_router`]).
    host_router: Option<crate::inference::host_router::HostRouter>,
    /// Eval-time random descriptors (the public code's `--randomize-router-pe`): a trained model
    /// served with `P̂, Ê ~ U(0, 1)` per chunk instead of its router; reseeded by `reset`.
    pub(crate) random_eval: Option<SeededRng>,
    pub(crate) rng: SeededRng,
    pub(crate) device: Device,
}

/// Where the descriptors of a policy's chunks come from, to label results with the variant of
/// the random-descriptor control they use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DescriptorSource {
    /// No descriptors (LoRA, DoRA, LoRA-MoE, LoRA-SP, pretrained).
    None,
    /// The learned router.
    Router,
    /// `random_descriptors` trained and evaluated with U(0, 1) draws (the paper's control).
    RandomTrainAndEval,
    /// A router-trained model served with U(0, 1) draws (the public code's eval-time variant).
    RandomEvalOnly,
}

impl DescriptorSource {
    /// Label used in result files.
    pub fn name(self) -> &'static str {
        match self {
            DescriptorSource::None => "none",
            DescriptorSource::Router => "router",
            DescriptorSource::RandomTrainAndEval => "random_train_and_eval",
            DescriptorSource::RandomEvalOnly => "random_eval_only",
        }
    }
}

impl Policy {
    /// Loads a checkpoint folder (pretrained or fine-tuned).
    pub fn load(dir: impl AsRef<Path>, device: &Device) -> Result<Self> {
        let dir = dir.as_ref();
        let (meta, norm, tokenizer) = checkpoint::load_meta(dir)?;
        let cfg = meta.policy;
        let model = VlaModel::new(&cfg, meta.init_seed, device).attach_adapters(
            &cfg,
            meta.init_seed,
            device,
        );
        let model = checkpoint::load_params(model, dir)?;
        Ok(Self::from_parts(cfg, model, norm, tokenizer, device))
    }

    /// Wraps an in-memory model (static adapters are merged into the weights, see [`crate::inference::merge`]).
    pub fn from_parts(
        cfg: PolicyConfig,
        model: VlaModel,
        norm: NormStats,
        tokenizer: Tokenizer,
        device: &Device,
    ) -> Self {
        let model = crate::inference::merge::merge_static(model);
        let merger = crate::inference::merge::RouteMerger::new(&model);
        let host_router = model
            .router
            .as_ref()
            .map(crate::inference::host_router::HostRouter::new);
        let history = ActionHistory::new(cfg.router_history_chunks, cfg.router_chunk_prefix);
        let execute_steps = cfg.execute_steps;
        Self {
            cfg,
            model,
            norm,
            tokenizer,
            history,
            execute_steps,
            noise_scale: 1.0,
            merger,
            host_router,
            random_eval: None,
            rng: SeededRng::derived(0, "inference"),
            device: device.clone(),
        }
    }

    /// Starts an episode: clears the history and reseeds the sampling noise (and eval-time random
    /// descriptors) with `seed`.
    pub fn reset(&mut self, seed: u64) {
        self.history.reset();
        self.rng = SeededRng::derived(seed, "inference");
        if self.random_eval.is_some() {
            self.random_eval = Some(SeededRng::derived(seed, "eval-descriptors"));
        }
    }

    /// Serves this model with `P̂, Ê ~ U(0, 1)` (seeded, one pair per chunk) instead of its
    /// router: the public code's eval-time random-descriptor variant. Needs descriptor-dependent
    /// adapters (PhaseLoRA family or scalar gate).
    pub fn set_random_eval_descriptors(&mut self, on: bool) -> Result<()> {
        let kind = self.cfg.adapter.as_ref().map(|a| a.kind);
        if on && !kind.is_some_and(|k| k.is_phaselora_family() || k == AdapterKind::ScalarGate) {
            return Err(crate::error::PolicyError::config(
                "adapter",
                format!(
                    "eval-time random descriptors need a PhaseLoRA-family or scalar-gate model, not {}",
                    kind.map(|k| k.name()).unwrap_or("a pretrained one")
                ),
            ));
        }
        self.random_eval = on.then(|| SeededRng::derived(0, "eval-descriptors"));
        Ok(())
    }

    /// Which descriptors this policy's chunks use.
    pub fn descriptor_source(&self) -> DescriptorSource {
        match self.cfg.adapter.as_ref().map(|a| a.kind) {
            _ if self.random_eval.is_some() => DescriptorSource::RandomEvalOnly,
            Some(AdapterKind::RandomDescriptors) => DescriptorSource::RandomTrainAndEval,
            Some(k) if k.has_router() => DescriptorSource::Router,
            _ => DescriptorSource::None,
        }
    }

    /// Predicts an action chunk (10 Euler steps) and pushes the first `execute_steps` predicted
    /// (normalised) actions into the online history (which keeps the first
    /// `router_chunk_prefix`), as the closed loop executes them.
    pub fn infer(&mut self, obs: &Observation) -> Result<ActionChunk> {
        let window = self.history.window();
        let (chunk, normalised) = self.infer_with_history(obs, &window)?;
        let n = self.execute_steps.min(normalised.len());
        self.history.push_executed(&normalised[..n]);
        Ok(chunk)
    }

    /// Predicts a chunk for an explicit normalised history window; returns the chunk and its
    /// normalised actions. Does not touch the online history.
    pub fn infer_with_history(
        &mut self,
        obs: &Observation,
        history: &[[f32; 7]],
    ) -> Result<(ActionChunk, Vec<[f32; 7]>)> {
        let mut state = obs.state.clone();
        self.norm.state.normalise(&mut state);
        let images: &[(String, RgbImage)] = &obs.images;
        let input = build_input(
            &self.cfg,
            &self.tokenizer,
            &[(images, &state, &obs.instruction)],
            &[history.to_vec()],
            None,
            &self.device,
        )?;
        let emb = self.model.embed_prefix(&input);
        let adapter = self
            .cfg
            .adapter
            .as_ref()
            .map(|a| (a.kind, a.reference_route_modes));
        // Fast path (PhaseLoRA family): the router and the merge on host slices.
        let fast = match (&self.host_router, &self.merger, adapter) {
            (Some(hr), Some(mg), Some((kind, reference)))
                if kind != AdapterKind::RandomDescriptors && self.random_eval.is_none() =>
            {
                let pool = crate::inference::host_router::prefix_summary(
                    &crate::util::model_io::host_vec(emb.clone()),
                    &crate::util::model_io::host_vec(input.prefix_valid.clone()),
                );
                let features = crate::router::history_features(history);
                Some((hr, mg, kind, reference, pool, features))
            }
            _ => None,
        };
        // The host work runs on a scoped thread while this one runs the prefix transformer
        // (batch-1 ops, too small to be split over threads). Both halves are pure functions of
        // their inputs, so the result does not depend on the scheduling.
        let (cache, routed) = std::thread::scope(|scope| {
            let job = fast.map(|(hr, mg, kind, reference, pool, features)| {
                let state = &state;
                scope.spawn(move || {
                    let (p, e) = hr.descriptors(&pool, state, &features);
                    let w = mg.merged_weights(kind.route_coefficients(p, e, reference));
                    (p, e, w)
                })
            });
            let mut ctx = AdapterCtx::plain(true);
            let cache = self.model.encode_embedded(emb.clone(), &input, &mut ctx);
            let routed = job.map(|j| j.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
            (cache, routed)
        });
        // One (P̂, Ê) per chunk (Sec. 3.2): merge the descriptor-dependent adapters once, then
        // run the Euler steps on the merged weights.
        let mut ctx = AdapterCtx::plain(true);
        let (p_hat, e_hat, merged) = match (routed, &self.merger) {
            (Some((p, e, w)), Some(mg)) => (Some(p), Some(e), Some(mg.install(&self.model, w))),
            _ => match self.descriptors(&emb, &input, &state, history) {
                Some((p, e)) => {
                    let a = self
                        .cfg
                        .adapter
                        .as_ref()
                        .expect("descriptors imply an adapter");
                    let merged = match &self.merger {
                        Some(mg) => mg.merge(
                            &self.model,
                            a.kind.route_coefficients(p, e, a.reference_route_modes),
                        ),
                        None => {
                            let t = |v: f32| {
                                burn::tensor::Tensor::<1>::from_data(
                                    burn::tensor::TensorData::new(vec![v], [1]),
                                    &self.device,
                                )
                            };
                            let route = Route::new(a.kind, t(p), t(e), a.reference_route_modes);
                            let merged = crate::inference::merge::merge_route(&self.model, &route);
                            ctx.route = Some(route);
                            merged
                        }
                    };
                    (Some(p), Some(e), Some(merged))
                }
                None => (None, None, None),
            },
        };
        let noise = self.chunk_noise_with(None);
        let x = merged.as_ref().unwrap_or(&self.model).sample(
            &cache,
            noise,
            self.cfg.euler_steps,
            &mut ctx,
        );
        let v = crate::util::model_io::host_vec(x);
        let (normalised, actions) = self.split_chunk(&v);
        Ok((
            ActionChunk {
                actions,
                p_hat,
                e_hat,
            },
            normalised,
        ))
    }

    /// The initial flow noise of one chunk, `[1, H, 7]`, from `rng` (the policy's own generator
    /// when `None`), scaled by [`Self::noise_scale`]. The draw is made at every scale, so the
    /// generator advances the same way whatever the scale.
    pub(crate) fn chunk_noise_with(
        &mut self,
        rng: Option<&mut SeededRng>,
    ) -> burn::tensor::Tensor<3> {
        let shape = [1, self.cfg.horizon, 7];
        let noise = crate::model::flow::noise(rng.unwrap_or(&mut self.rng), shape, &self.device);
        if self.noise_scale == 1.0 {
            noise
        } else {
            noise.mul_scalar(self.noise_scale)
        }
    }

    /// Host rows `[H][7]` of a sampled chunk: its normalised actions and the unnormalised ones.
    pub(crate) fn split_chunk(&self, v: &[f32]) -> (Vec<[f32; 7]>, Vec<[f32; 7]>) {
        let normalised: Vec<[f32; 7]> = v
            .chunks_exact(7)
            .map(|c| {
                let mut a = [0.0; 7];
                a.copy_from_slice(c);
                a
            })
            .collect();
        let actions = normalised
            .iter()
            .map(|a| {
                let mut a = *a;
                self.norm.action.unnormalise(&mut a);
                a
            })
            .collect();
        (normalised, actions)
    }

    /// `(P̂, Ê)` of one observation (methods with descriptors): the host router when the model
    /// has a router, the tensor path otherwise (random descriptors draw from the policy RNG).
    fn descriptors(
        &mut self,
        emb: &burn::tensor::Tensor<3>,
        input: &crate::model::ModelInput,
        state: &[f32],
        history: &[[f32; 7]],
    ) -> Option<(f32, f32)> {
        let kind = self.cfg.adapter.as_ref()?.kind;
        if let Some(r) = &mut self.random_eval {
            return Some((r.uniform(), r.uniform()));
        }
        if let Some(hr) = &self.host_router
            && kind != AdapterKind::RandomDescriptors
        {
            let pool = crate::inference::host_router::prefix_summary(
                &crate::util::model_io::host_vec(emb.clone()),
                &crate::util::model_io::host_vec(input.prefix_valid.clone()),
            );
            return Some(hr.descriptors(&pool, state, &crate::router::history_features(history)));
        }
        let (d, _) = crate::model::descriptors::descriptors(
            &self.model,
            &self.cfg,
            emb,
            input,
            &mut self.rng,
            false,
        )?;
        let p = crate::util::model_io::host_vec(d.p).first().copied()?;
        let e = crate::util::model_io::host_vec(d.e).first().copied()?;
        Some((p, e))
    }
}
