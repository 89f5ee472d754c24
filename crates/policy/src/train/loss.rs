//! Training losses (paper eq. 11, App. A.6): flow-matching MSE (mean over `[b, H, 7]`, times
//! 7/32 with [`FlowNorm::Padded32`](crate::train::config::FlowNorm), the default)
//! `+ 0.5 Huber(P̂, P; δ = 0.1) + 0.2 BCE(Ê, E)` (router-supervised methods)
//! `+ 1e-5 Σ_layers (||B_P||² + ||B_E||² + ||B_PE||²)` (PhaseLoRA family; the public code has no
//! such term: set `reg_weight = 0` to follow it) `+` the adapters' auxiliary losses (LoRA-SP's;
//! LoRA-MoE's optional load balancing), averaged over the layers by default ([`AuxReduction`]).
//! P̂ and Ê are not detached, so the flow loss also trains the router.
//!
//! The L2 term is not built into the autodiff graph: [`compute_loss`] returns the data terms and
//! the trainer applies the L2 term through the optimizer as its exact gradient `2λB`, added before
//! clipping ([`crate::train::optim::L2Penalty`]), and adds its value to the reported loss. The update is
//! the same as with the term in the graph (tested), without ~250 graph nodes per step.

use crate::adapters::{Adapter, AdapterCtx, AdapterKind, Route};
use crate::dataset::TrainBatch;
use crate::model::descriptors::start_descriptors;
use crate::model::{PolicyConfig, VlaModel};
use crate::train::config::{AuxReduction, TrainConfig};
use crate::util::rng::SeededRng;
use burn::tensor::activation::softplus;
use burn::tensor::{Tensor, TensorData};

/// Loss terms of one step.
#[derive(Clone, Debug)]
pub struct LossParts {
    /// Total loss (differentiable).
    pub total: Tensor<1>,
    /// Flow-matching MSE.
    pub flow: Tensor<1>,
    /// P Huber loss (0 when unsupervised).
    pub p: Option<Tensor<1>>,
    /// E BCE loss (0 when unsupervised).
    pub e: Option<Tensor<1>>,
    /// The adapters' auxiliary losses as added to the total (reduced over layers), if any.
    pub aux: Option<Tensor<1>>,
    /// Predicted descriptors `[b]`, if any.
    pub descriptors: Option<(Tensor<1>, Tensor<1>)>,
}

/// `0.5 x²` for `|x| < δ`, else `δ (|x| − δ/2)`, averaged (PyTorch `huber_loss`).
pub fn huber(pred: Tensor<1>, target: Tensor<1>, delta: f32) -> Tensor<1> {
    let ax = (pred - target).abs();
    let m = ax.clone().clamp_max(delta);
    (m.clone().square().mul_scalar(0.5) + (ax - m).mul_scalar(delta)).mean()
}

/// Binary cross-entropy from logits, averaged: `softplus(l) − y l`.
pub fn bce_with_logits(logit: Tensor<1>, target: Tensor<1>) -> Tensor<1> {
    (softplus(logit.clone(), 1.0) - logit.mul(target)).mean()
}

/// Whether a parameter path is a PhaseLoRA descriptor factor (`B_P`, `B_E`, `B_PE`): the
/// parameters of the L2 term.
pub fn is_descriptor_factor_path(path: &str) -> bool {
    path.ends_with(".lora_bp") || path.ends_with(".lora_be") || path.ends_with(".lora_bpe")
}

/// The L2 term of the loss as an optimizer penalty (`None` when `reg_weight` is 0).
pub fn descriptor_penalty(tc: &TrainConfig) -> Option<crate::train::optim::L2Penalty> {
    (tc.reg_weight != 0.0).then_some(crate::train::optim::L2Penalty {
        weight: tc.reg_weight,
        select: is_descriptor_factor_path,
    })
}

/// Sum of `||B_P||² + ||B_E||² + ||B_PE||²` over the expert's PhaseLoRA layers.
pub fn descriptor_regulariser(model: &VlaModel) -> Option<Tensor<1>> {
    model
        .expert_layers
        .iter()
        .flat_map(|l| l.proj.all())
        .filter_map(|p| match &p.adapter {
            Some(Adapter::PhaseLora(a)) => a.descriptor_sq_norm(),
            _ => None,
        })
        .reduce(|a, b| a + b)
}

/// Whether [`compute_loss`] runs the router's fused recurrence on a helper thread beside the
/// prefix transformer (default). `PHASELORA_ROUTER_OVERLAP=0` runs it after the prefix
/// transformer on the calling thread (the A/B switch of the benchmarks; outputs and gradients are
/// identical).
pub fn overlap_router() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    OVERLAP_OVERRIDE.with(|o| o.get()).unwrap_or_else(|| {
        *ON.get_or_init(|| std::env::var("PHASELORA_ROUTER_OVERLAP").map_or(true, |v| v != "0"))
    })
}

thread_local! {
    static OVERLAP_OVERRIDE: std::cell::Cell<Option<bool>> = const { std::cell::Cell::new(None) };
}

/// Runs `f` with [`overlap_router`] set to `on` on this thread (the in-process A/B of
/// `bench_policy`'s `<adapter>:no_overlap` variants); the previous setting is restored after.
pub fn with_router_overlap<R>(on: bool, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<bool>);
    impl Drop for Restore {
        fn drop(&mut self) {
            OVERLAP_OVERRIDE.with(|o| o.set(self.0));
        }
    }
    let _restore = Restore(OVERLAP_OVERRIDE.with(|o| o.replace(Some(on))));
    f()
}

/// The training loss of a batch (draws noise, τ, dropout and random descriptors from `rng`).
pub fn compute_loss(
    model: &VlaModel,
    cfg: &PolicyConfig,
    tc: &TrainConfig,
    batch: &TrainBatch,
    rng: &mut SeededRng,
) -> LossParts {
    let device = batch.actions.device();
    let mut ctx = AdapterCtx::plain(false);
    // The router reads only the pre-transformer embeddings: its recurrence runs on a helper
    // thread while the prefix transformer runs here (same values and gradients).
    let emb = model.embed_prefix(&batch.input);
    let pending = start_descriptors(model, cfg, &emb, &batch.input, rng, true, overlap_router());
    let cache = model.encode_embedded(emb, &batch.input, &mut ctx);
    // The last prefix layer's keys: the router op's ordering parent, so that its backward runs
    // on the helper thread during the prefix transformer's (`kernels::router_overlap`).
    let desc = pending.finish(cache.kv.last().map(|kv| kv.0.clone()));
    let kind = cfg.adapter.as_ref().map(|a| a.kind);
    let reference = cfg
        .adapter
        .as_ref()
        .map(|a| a.reference_route_modes)
        .unwrap_or(false);
    if let (Some((d, _)), Some(k)) = (&desc, kind) {
        ctx.route = Some(Route::new(k, d.p.clone(), d.e.clone(), reference));
    }
    let [b, h, ad] = batch.actions.dims();
    let eps = crate::model::flow::noise(rng, [b, h, ad], &device);
    let tau = crate::model::flow::sample_tau(rng, b);
    let (x_tau, u) = crate::model::flow::interpolate(batch.actions.clone(), eps, &tau, &device);
    let tau_t = Tensor::<1>::from_data(TensorData::new(tau, [b]), &device);
    let v = model.velocity(&cache, x_tau, tau_t, &mut ctx);
    let flow = (v - u).square().mean();
    let w_flow = tc.flow_norm.weight();
    let mut total = if w_flow == 1.0 {
        flow.clone()
    } else {
        flow.clone().mul_scalar(w_flow)
    };
    let (mut lp, mut le) = (None, None);
    if let (Some((d, true)), Some(k)) = (&desc, kind)
        && k.router_supervised()
    {
        let [use_p, use_e] = match (k, reference || tc.supervise_both_descriptors) {
            (AdapterKind::POnly, false) => [true, false],
            (AdapterKind::EOnly, false) => [false, true],
            _ => [true, true],
        };
        let p_loss = huber(d.p.clone(), batch.p_target.clone(), tc.huber_delta);
        let e_loss = bce_with_logits(d.e_logit.clone(), batch.e_target.clone());
        if use_p {
            total = total + p_loss.clone().mul_scalar(tc.p_loss_weight);
        }
        if use_e {
            total = total + e_loss.clone().mul_scalar(tc.e_loss_weight);
        }
        lp = Some(p_loss);
        le = Some(e_loss);
    }
    let aux = ctx.aux.take().map(|aux| match tc.aux_reduction {
        AuxReduction::Sum => aux,
        AuxReduction::MeanOverLayers => aux.div_scalar(ctx.aux_layers.max(1) as f32),
    });
    if let Some(aux) = &aux {
        total = total + aux.clone();
    }
    LossParts {
        total,
        flow,
        p: lp,
        e: le,
        aux,
        descriptors: desc.map(|(d, _)| (d.p, d.e)),
    }
}
