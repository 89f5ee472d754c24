//! The mini-VLA: a prefix transformer over image patches and text (and optionally state), and an
//! action expert over H action tokens that attends to the prefix, time-conditioned with adaRMS
//! (π0.5). Each layer's prefix keys/values are computed once ([`PrefixCache`]) and reused by
//! every denoising step.

use super::config::PolicyConfig;
use super::layers::{AdaRms, Projections, RmsNorm, attention, dense, posemb_sincos, split_heads};
use super::stem::PatchStem;
use crate::adapters::{Adapter, AdapterCtx, ResolvedRanks, Side, param_match};
use crate::router::{HISTORY_FEATURES, Router};
use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::silu;
use burn::tensor::{Device, Int, Tensor, TensorData};

/// A prefix-transformer layer (plain RMSNorm, plain residual).
#[derive(Module, Debug)]
pub struct PrefixLayer {
    /// Pre-attention norm.
    pub attn_norm: RmsNorm,
    /// Pre-MLP norm.
    pub ffn_norm: RmsNorm,
    /// Projections.
    pub proj: Projections,
}

/// An action-expert layer (adaRMS norms, gated residuals).
#[derive(Module, Debug)]
pub struct ExpertLayer {
    /// Pre-attention adaRMS.
    pub attn_norm: AdaRms,
    /// Pre-MLP adaRMS.
    pub ffn_norm: AdaRms,
    /// Projections.
    pub proj: Projections,
}

/// Model inputs of a batch, on the device.
#[derive(Clone, Debug)]
pub struct ModelInput {
    /// Image patches `[b, cams·patches, 3·patch²]`, values in `[-1, 1]`.
    pub patches: Tensor<3>,
    /// Text token ids `[b, max_text_len]`.
    pub tokens: Tensor<2, Int>,
    /// Prefix validity `[b, prefix_len]` (1 = valid, 0 = padding / missing camera).
    pub prefix_valid: Tensor<2>,
    /// Normalised state `[b, state_dim]`.
    pub state: Tensor<2>,
    /// Router history features `[b, history_len, 23]`.
    pub history: Tensor<3>,
}

/// Prefix embeddings, mask and per-layer keys/values.
#[derive(Clone, Debug)]
pub struct PrefixCache {
    /// Pre-transformer prefix embeddings `[b, n, d_p]` (router summary input).
    pub embeddings: Tensor<3>,
    /// Additive key mask `[b, 1, 1, n]` (0 valid, −1e9 invalid).
    pub key_mask: Tensor<4>,
    /// Per layer `(k, v)`, each `[b, heads, n, head_dim]`.
    pub kv: Vec<(Tensor<4>, Tensor<4>)>,
}

/// Whether [`VlaModel::encode_embedded`] skips the last prefix layer's queries, attention,
/// output projection and MLP, whose results nothing reads (default). `PHASELORA_FULL_PREFIX=1`
/// runs them anyway (the A/B switch of the benchmarks; outputs and gradients are identical).
pub fn trim_last_prefix_layer() -> bool {
    static TRIM: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *TRIM.get_or_init(|| std::env::var("PHASELORA_FULL_PREFIX").map_or(true, |v| v != "1"))
}

/// Whether a prefix layer's skippable projections carry an adapter with an auxiliary loss
/// (LoRA-SP): that loss depends on their inputs, so such a layer is never trimmed.
fn has_aux_loss(l: &PrefixLayer) -> bool {
    let p = &l.proj;
    [&p.q, &p.o, &p.gate, &p.up, &p.down]
        .iter()
        .any(|a| matches!(a.adapter, Some(Adapter::Sp(_))))
}

/// The policy network.
#[derive(Module, Debug)]
pub struct VlaModel {
    /// Optional convolutional stem before the patch projection (`PolicyConfig::stem_width`).
    pub image_stem: Option<PatchStem>,
    /// Patch projection (the vision encoder's tokeniser; after the stem when there is one).
    pub patch_embed: Linear,
    /// Learned positions of image tokens `[cams·patches, d_p]`.
    pub image_pos: Param<Tensor<2>>,
    /// Token embedding table `[vocab, d_p]`.
    pub token_embed: Param<Tensor<2>>,
    /// Learned positions of text tokens `[max_text_len, d_p]`.
    pub text_pos: Param<Tensor<2>>,
    /// Optional state token projection.
    pub state_proj: Option<Linear>,
    /// Prefix transformer.
    pub prefix_layers: Vec<PrefixLayer>,
    /// Action expert.
    pub expert_layers: Vec<ExpertLayer>,
    /// Noisy action → token.
    pub action_in: Linear,
    /// Learned positions of action tokens `[H, d_a]`.
    pub action_pos: Param<Tensor<2>>,
    /// Time MLP in.
    pub time_in: Linear,
    /// Time MLP out.
    pub time_out: Linear,
    /// Final adaRMS of the expert.
    pub final_norm: AdaRms,
    /// Token → velocity.
    pub action_out: Linear,
    /// Descriptor router (methods that have one).
    pub router: Option<Router>,
    /// Heads.
    pub heads: usize,
}

impl VlaModel {
    /// A freshly initialised dense model (no adapters) from a seed.
    pub fn new(cfg: &PolicyConfig, seed: u64, device: &Device) -> Self {
        let mut rng = SeededRng::derived(seed, "model");
        let (dp, da, a) = (cfg.prefix_width, cfg.expert_width, cfg.attn_width());
        let n_img = cfg.cameras.len() * cfg.patches_per_camera();
        let patch_dim = 3 * cfg.patch_size * cfg.patch_size;
        // The stem draws from its own stream (the model stream's draws change only through
        // `patch_embed`'s input width).
        let image_stem = (cfg.stem_width > 0).then(|| {
            let mut sr = SeededRng::derived(seed, "image_stem");
            PatchStem::new(cfg.patch_size, cfg.stem_width, &mut sr, device)
        });
        let embed_in = if cfg.stem_width > 0 {
            PatchStem::out_dim(cfg.patch_size, cfg.stem_width)
        } else {
            patch_dim
        };
        Self {
            image_stem,
            patch_embed: dense(embed_in, dp, &mut rng, device),
            image_pos: Param::from_tensor(rng.normal_tensor([n_img, dp], 0.02, device)),
            token_embed: Param::from_tensor(rng.normal_tensor(
                [cfg.vocab_size, dp],
                1.0 / (dp as f32).sqrt(),
                device,
            )),
            text_pos: Param::from_tensor(rng.normal_tensor([cfg.max_text_len, dp], 0.02, device)),
            state_proj: cfg
                .state_in_prefix
                .then(|| dense(cfg.state_dim, dp, &mut rng, device)),
            prefix_layers: (0..cfg.depth)
                .map(|_| PrefixLayer {
                    attn_norm: RmsNorm::new(dp, device),
                    ffn_norm: RmsNorm::new(dp, device),
                    proj: Projections::new(dp, a, cfg.prefix_mlp, &mut rng, device),
                })
                .collect(),
            expert_layers: (0..cfg.depth)
                .map(|_| ExpertLayer {
                    attn_norm: AdaRms::new(da, da, device),
                    ffn_norm: AdaRms::new(da, da, device),
                    proj: Projections::new(da, a, cfg.expert_mlp, &mut rng, device),
                })
                .collect(),
            action_in: dense(7, da, &mut rng, device),
            action_pos: Param::from_tensor(rng.normal_tensor([cfg.horizon, da], 0.02, device)),
            time_in: dense(da, da, &mut rng, device),
            time_out: dense(da, da, &mut rng, device),
            final_norm: AdaRms::new(da, da, device),
            action_out: dense(da, 7, &mut rng, device),
            router: None,
            heads: cfg.heads,
        }
    }

    /// Sets every adaRMS modulation weight (expert layers and final norm) to `N(0, std²)` from
    /// `seed`, so that the gates are non-zero and gradients reach every expert adapter (the
    /// benchmarks' stand-in for a pretrained base; a fresh base has zero gates).
    pub fn with_random_modulation(mut self, std: f32, seed: u64) -> Self {
        let mut rng = SeededRng::derived(seed, "random_modulation");
        let mut set = |n: &mut AdaRms| {
            let [c, d3] = n.modulation.weight.dims();
            let device = n.modulation.weight.val().device();
            n.modulation.weight = Param::from_tensor(rng.normal_tensor([c, d3], std, &device));
        };
        for l in &mut self.expert_layers {
            set(&mut l.attn_norm);
            set(&mut l.ffn_norm);
        }
        set(&mut self.final_norm);
        self
    }

    /// Router parameter count for a config (0 without router).
    pub fn router_param_count(cfg: &PolicyConfig) -> usize {
        let h = cfg.router_hidden;
        let lin = |i: usize, o: usize| i * o + o;
        lin(cfg.prefix_width, h)
            + if cfg.router_state_input {
                lin(cfg.state_dim, h)
            } else {
                0
            }
            + lin(HISTORY_FEATURES, h)
            + 2 * lin(h, 3 * h)
            + 2 * lin(h, 1)
    }

    /// Ranks `cfg.adapter` resolves to (after parameter matching).
    pub fn resolved_ranks(cfg: &PolicyConfig) -> Option<ResolvedRanks> {
        cfg.adapter.as_ref().map(|s| {
            param_match::resolve_ranks(
                s,
                &cfg.prefix_projections(),
                &cfg.expert_projections(),
                Self::router_param_count(cfg),
            )
        })
    }

    /// Attaches the adapters (and router) of `cfg.adapter`; a no-op without adapter settings.
    pub fn attach_adapters(mut self, cfg: &PolicyConfig, seed: u64, device: &Device) -> Self {
        let Some(s) = &cfg.adapter else { return self };
        let ranks = Self::resolved_ranks(cfg).expect("adapter settings present");
        let mut rng = SeededRng::derived(seed, "adapters");
        for l in &mut self.prefix_layers {
            for p in l.proj.all_mut() {
                p.attach(Side::Prefix, s, ranks, &mut rng, device);
            }
        }
        for l in &mut self.expert_layers {
            for p in l.proj.all_mut() {
                p.attach(Side::Expert, s, ranks, &mut rng, device);
            }
        }
        if s.kind.has_router() {
            let mut rr = SeededRng::derived(seed, "router");
            self.router = Some(Router::new(
                cfg.prefix_width,
                cfg.router_state_input.then_some(cfg.state_dim),
                cfg.router_hidden,
                &mut rr,
                device,
            ));
        }
        self
    }

    /// Embeds the prefix and runs the prefix transformer, caching keys/values per layer.
    pub fn encode_prefix(&self, input: &ModelInput, ctx: &mut AdapterCtx) -> PrefixCache {
        self.encode_embedded(self.embed_prefix(input), input, ctx)
    }

    /// The pre-transformer prefix embeddings `[b, n, d_p]` (image patches, text, optional state).
    pub fn embed_prefix(&self, input: &ModelInput) -> Tensor<3> {
        let [b, n_img, _] = input.patches.dims();
        let [_, n_txt] = input.tokens.dims();
        let [_, dp] = self.token_embed.dims();
        let patches = match &self.image_stem {
            Some(stem) => stem.forward(input.patches.clone()),
            None => input.patches.clone(),
        };
        let img = self.patch_embed.forward(patches) + self.image_pos.val().reshape([1, n_img, dp]);
        let ids = input.tokens.clone().reshape([b * n_txt]);
        let txt = self
            .token_embed
            .val()
            .select(0, ids)
            .reshape([b, n_txt, dp])
            .mul_scalar((dp as f32).sqrt())
            + self.text_pos.val().reshape([1, n_txt, dp]);
        let mut parts = vec![img, txt];
        if let Some(sp) = &self.state_proj {
            let [_, s] = input.state.dims();
            parts.push(sp.forward(input.state.clone().reshape([b, 1, s])));
        }
        Tensor::cat(parts, 1)
    }

    /// Runs the prefix transformer over embeddings from [`embed_prefix`](Self::embed_prefix).
    pub fn encode_embedded(
        &self,
        emb: Tensor<3>,
        input: &ModelInput,
        ctx: &mut AdapterCtx,
    ) -> PrefixCache {
        self.encode_embedded_with(emb, input, ctx, trim_last_prefix_layer())
    }

    /// [`encode_embedded`](Self::encode_embedded) with an explicit choice of trimming the last
    /// layer's unread work (`trim`; see [`trim_last_prefix_layer`]).
    pub fn encode_embedded_with(
        &self,
        emb: Tensor<3>,
        input: &ModelInput,
        ctx: &mut AdapterCtx,
        trim: bool,
    ) -> PrefixCache {
        let [b, n, _] = emb.dims();
        let key_mask = input
            .prefix_valid
            .clone()
            .neg()
            .add_scalar(1.0)
            .mul_scalar(-1e9)
            .reshape([b, 1, 1, n]);
        let mut x = emb.clone();
        let depth = self.prefix_layers.len();
        let mut kv = Vec::with_capacity(depth);
        for (i, l) in self.prefix_layers.iter().enumerate() {
            let h = l.attn_norm.forward(x.clone());
            if trim && i + 1 == depth && !has_aux_loss(l) {
                // Only this layer's keys and values are read (by the action expert): its
                // queries, attention, output projection and MLP never reach an output.
                let k = split_heads(l.proj.k.forward(h.clone(), ctx), self.heads);
                let v = split_heads(l.proj.v.forward(h, ctx), self.heads);
                kv.push((k, v));
                break;
            }
            let q = split_heads(l.proj.q.forward(h.clone(), ctx), self.heads);
            let k = split_heads(l.proj.k.forward(h.clone(), ctx), self.heads);
            let v = split_heads(l.proj.v.forward(h, ctx), self.heads);
            let att = attention(q, k.clone(), v.clone(), key_mask.clone());
            x = x + l.proj.o.forward(att, ctx);
            let h2 = l.ffn_norm.forward(x.clone());
            x = x + l.proj.mlp(h2, ctx);
            kv.push((k, v));
        }
        PrefixCache {
            embeddings: emb,
            key_mask,
            kv,
        }
    }

    /// Masked mean of the prefix embeddings `[b, d_p]` (router summary), as one batched product
    /// of the normalised mask `[b, 1, n]` with the embeddings.
    pub fn prefix_summary(embeddings: &Tensor<3>, prefix_valid: &Tensor<2>) -> Tensor<2> {
        let [b, n, dp] = embeddings.dims();
        let count = prefix_valid.clone().sum_dim(1).clamp_min(1.0);
        let w = prefix_valid.clone().div(count).reshape([b, 1, n]);
        w.matmul(embeddings.clone()).reshape([b, dp])
    }

    /// Velocity `v_θ(x_τ, τ)`: `x_tau: [b, H, 7]`, `tau: [b]` → `[b, H, 7]`.
    pub fn velocity(
        &self,
        cache: &PrefixCache,
        x_tau: Tensor<3>,
        tau: Tensor<1>,
        ctx: &mut AdapterCtx,
    ) -> Tensor<3> {
        let [b, hz, _] = x_tau.dims();
        let [_, da] = self.action_pos.dims();
        let cond = silu(
            self.time_out
                .forward(silu(self.time_in.forward(posemb_sincos(tau, da)))),
        );
        let mut x = self.action_in.forward(x_tau) + self.action_pos.val().reshape([1, hz, da]);
        let device = x.device();
        let action_keys = Tensor::<4>::zeros([b, 1, 1, hz], &device);
        let mask = Tensor::cat(vec![cache.key_mask.clone(), action_keys], 3);
        for (l, (kp, vp)) in self.expert_layers.iter().zip(&cache.kv) {
            let (h, gate) = l.attn_norm.forward(x.clone(), cond.clone());
            let q = split_heads(l.proj.q.forward(h.clone(), ctx), self.heads);
            let k = split_heads(l.proj.k.forward(h.clone(), ctx), self.heads);
            let v = split_heads(l.proj.v.forward(h, ctx), self.heads);
            let k = Tensor::cat(vec![kp.clone(), k], 2);
            let v = Tensor::cat(vec![vp.clone(), v], 2);
            let att = attention(q, k, v, mask.clone());
            x = x + l.proj.o.forward(att, ctx).mul(gate);
            let (h2, gate2) = l.ffn_norm.forward(x.clone(), cond.clone());
            x = x + l.proj.mlp(h2, ctx).mul(gate2);
        }
        let (h, _) = self.final_norm.forward(x, cond);
        self.action_out.forward(h)
    }

    /// 10-step (configurable) Euler integration from `noise` at τ = 1 down to τ = 0, dt = −1/steps.
    pub fn sample(
        &self,
        cache: &PrefixCache,
        noise: Tensor<3>,
        steps: usize,
        ctx: &mut AdapterCtx,
    ) -> Tensor<3> {
        let [b, _, _] = noise.dims();
        let device = noise.device();
        let dt = -1.0 / steps as f32;
        let mut x = noise;
        for i in 0..steps {
            let tau_v = 1.0 + dt * i as f32;
            let tau = Tensor::<1>::from_data(TensorData::new(vec![tau_v; b], [b]), &device);
            let v = self.velocity(cache, x.clone(), tau, ctx);
            x = x + v.mul_scalar(dt);
        }
        x
    }
}
