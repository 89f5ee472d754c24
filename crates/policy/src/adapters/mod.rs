//! Adapters wrapping the frozen linear projections of both transformers.
//!
//! The action expert gets the method chosen by [`AdapterKind`]. The prefix (VLM) side gets plain
//! LoRA, except for the DoRA / LoRA-MoE / LoRA-SP baselines, which replace LoRA on both sides
//! when [`AdapterSettings::baseline_on_prefix`] is set (the default, as in the paper). Every adapter follows Burn's row layout (`y = x W`, `W: [d_in, d_out]`).

pub mod dora;
pub mod kind;
pub mod lora;
pub mod lora_sp;
pub mod moe;
pub mod param_match;
pub mod phaselora;
pub mod scalar_gate;

pub use kind::AdapterKind;

use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// Per-sample descriptors and PhaseLoRA coefficients, each `[batch, 1, 1]`.
#[derive(Clone, Debug)]
pub struct Route {
    /// P̂ (raw descriptor).
    pub p: Tensor<3>,
    /// Ê (raw descriptor).
    pub e: Tensor<3>,
    /// Coefficient of `B_P`.
    pub c_p: Tensor<3>,
    /// Coefficient of `B_E`.
    pub c_e: Tensor<3>,
    /// Coefficient of `B_PE`.
    pub c_pe: Tensor<3>,
    /// `[batch, 1 + n_terms]`: `1` (for `B0`) then the coefficients of the descriptor factors
    /// this kind has, in `(B_P, B_E, B_PE)` order (PhaseLoRA family only).
    pub coefficients: Option<Tensor<2>>,
}

impl Route {
    /// Builds the coefficients of `kind` from descriptors `p, e: [batch]`.
    pub fn new(kind: AdapterKind, p: Tensor<1>, e: Tensor<1>, reference_route_modes: bool) -> Self {
        let [b] = p.dims();
        let p = p.reshape([b, 1, 1]);
        let e = e.reshape([b, 1, 1]);
        let one = p.ones_like();
        let zero = p.zeros_like();
        let pe = p.clone().mul(e.clone());
        let (c_p, c_e, c_pe) = match (kind, reference_route_modes) {
            (AdapterKind::POnly, true) => (p.clone(), one, p.clone()),
            (AdapterKind::EOnly, true) => (one, e.clone(), e.clone()),
            (AdapterKind::NoPe, true) => (p.clone(), e.clone(), one),
            (AdapterKind::POnly, false) => (p.clone(), zero.clone(), zero),
            (AdapterKind::EOnly, false) => (zero.clone(), e.clone(), zero),
            (AdapterKind::NoPe, false) => (p.clone(), e.clone(), zero),
            _ => (p.clone(), e.clone(), pe),
        };
        let coefficients = kind.is_phaselora_family().then(|| {
            let terms = kind.phase_terms(reference_route_modes);
            let mut cols = vec![p.ones_like()];
            for (on, c) in terms.into_iter().zip([&c_p, &c_e, &c_pe]) {
                if on {
                    cols.push(c.clone());
                }
            }
            let k = cols.len();
            Tensor::cat(cols, 2).reshape([b, k])
        });
        Self {
            p,
            e,
            c_p,
            c_e,
            c_pe,
            coefficients,
        }
    }
}

/// Forward context shared by all adapted layers of one forward pass.
pub struct AdapterCtx {
    /// Descriptors of this pass (PhaseLoRA family, scalar gate).
    pub route: Option<Route>,
    /// Inference mode (LoRA-SP energy pruning, no auxiliary losses).
    pub inference: bool,
    /// Sum of auxiliary adapter losses collected during the pass (LoRA-SP's, LoRA-MoE's
    /// load-balancing term), already weighted.
    pub aux: Option<Tensor<1>>,
    /// Number of layers that added to `aux` (to average over layers).
    pub aux_layers: usize,
}

impl AdapterCtx {
    /// A context without descriptors.
    pub fn plain(inference: bool) -> Self {
        Self {
            route: None,
            inference,
            aux: None,
            aux_layers: 0,
        }
    }

    fn add_aux(&mut self, t: Tensor<1>) {
        self.aux_layers += 1;
        self.aux = Some(match self.aux.take() {
            Some(a) => a + t,
            None => t,
        });
    }
}

/// Adapter settings of a model (part of the policy config).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AdapterSettings {
    /// Method of the action expert.
    pub kind: AdapterKind,
    /// Prefix-side (VLM) LoRA rank (paper 48; scaled down in the presets).
    pub vlm_rank: usize,
    /// Action-expert rank (paper 96).
    pub expert_rank: usize,
    /// `α / r` scale (the paper and public code use α = r, i.e. 1).
    pub alpha_over_rank: f32,
    /// Std of the Gaussian init of A (0.01).
    pub init_std: f32,
    /// LoRA-MoE experts (4; every expert is used for every token: a dense softmax mixture, no
    /// top-k).
    pub moe_experts: usize,
    /// Weight of LoRA-MoE's Switch-style load-balancing loss `N Σ_i f_i P_i` per layer (0 = off,
    /// the default: neither the paper nor the public code gives one).
    #[serde(default)]
    pub moe_balance_weight: f32,
    /// LoRA-SP singular-value MLP hidden size (paper 256 at π0.5 scale; see
    /// [`AdapterSettings::sp_hidden_for`]).
    pub sp_hidden: usize,
    /// LoRA-SP energy threshold (0.9).
    pub sp_energy: f32,
    /// Use the public code's ablation route modes (`(p,1,p)`, `(1,e,e)`, `(p,e,1)`) instead of
    /// dropping the unused terms.
    pub reference_route_modes: bool,
    /// DoRA / LoRA-MoE / LoRA-SP replace LoRA on the prefix side too (paper's baseline-fairness
    /// setting; default). Off: the prefix gets plain LoRA for every method (this crate's earlier
    /// behaviour; also what checkpoints without the field load as).
    #[serde(default)]
    pub baseline_on_prefix: bool,
}

impl AdapterSettings {
    /// Defaults for `kind` at the given ranks.
    pub fn new(kind: AdapterKind, vlm_rank: usize, expert_rank: usize) -> Self {
        Self {
            kind,
            vlm_rank,
            expert_rank,
            alpha_over_rank: 1.0,
            init_std: 0.01,
            moe_experts: 4,
            moe_balance_weight: 0.0,
            sp_hidden: 32,
            sp_energy: 0.9,
            reference_route_modes: false,
            baseline_on_prefix: true,
        }
    }
}

impl AdapterSettings {
    /// LoRA-SP's MLP hidden size for an action expert of width `expert_width`: the paper's 256 at
    /// π0.5's width 1024, scaled with the width for the smaller presets (tiny 8, small 16, base
    /// 64), at least 8.
    pub fn sp_hidden_for(expert_width: usize) -> usize {
        (256 * expert_width / 1024).max(8)
    }
}

/// The adapter attached to one linear layer.
#[derive(Module, Debug)]
pub enum Adapter {
    /// Plain or high-rank LoRA.
    Lora(lora::LoraAdapter),
    /// PhaseLoRA (and its ablations).
    PhaseLora(phaselora::PhaseLoraAdapter),
    /// Scalar-gated LoRA.
    ScalarGate(scalar_gate::ScalarGateAdapter),
    /// DoRA.
    Dora(dora::DoraAdapter),
    /// LoRA-MoE.
    Moe(moe::MoeAdapter),
    /// LoRA-SP.
    Sp(lora_sp::SpAdapter),
}

/// Which side of the model a layer belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// Prefix (VLM) transformer: plain LoRA.
    Prefix,
    /// Action expert: the method's adapter.
    Expert,
}

/// A frozen linear projection (no bias, as in Gemma) with an optional adapter.
#[derive(Module, Debug)]
pub struct AdaptedLinear {
    /// Base weight `[d_in, d_out]`.
    pub weight: Param<Tensor<2>>,
    /// Adapter, if any.
    pub adapter: Option<Adapter>,
}

/// Ranks actually used by a model (after parameter matching).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResolvedRanks {
    /// Prefix-side LoRA rank.
    pub vlm: usize,
    /// Action-expert rank (per expert for LoRA-MoE).
    pub expert: usize,
}

impl AdaptedLinear {
    /// A new layer with Kaiming-uniform base weight and no adapter.
    pub fn new(d_in: usize, d_out: usize, rng: &mut SeededRng, device: &Device) -> Self {
        let bound = 1.0 / (d_in as f32).sqrt();
        Self {
            weight: Param::from_tensor(rng.uniform_tensor([d_in, d_out], bound, device)),
            adapter: None,
        }
    }

    /// `[d_in, d_out]` of the base weight.
    pub fn dims(&self) -> [usize; 2] {
        self.weight.shape().dims()
    }

    /// Attaches the adapter for `side` according to `settings` and the resolved ranks.
    pub fn attach(
        &mut self,
        side: Side,
        s: &AdapterSettings,
        ranks: ResolvedRanks,
        rng: &mut SeededRng,
        device: &Device,
    ) {
        let [d_in, d_out] = self.dims();
        let alpha_of = |r: usize| s.alpha_over_rank * r as f32;
        let (method, r) = match side {
            Side::Prefix => (s.kind.prefix_kind(s.baseline_on_prefix), ranks.vlm),
            Side::Expert => (s.kind, ranks.expert),
        };
        let adapter =
            match method {
                AdapterKind::Lora | AdapterKind::HighrankLora => Adapter::Lora(
                    lora::LoraAdapter::new(d_in, d_out, r, alpha_of(r), s.init_std, rng, device),
                ),
                AdapterKind::ScalarGate => {
                    Adapter::ScalarGate(scalar_gate::ScalarGateAdapter::new(
                        d_in,
                        d_out,
                        r,
                        alpha_of(r),
                        s.init_std,
                        rng,
                        device,
                    ))
                }
                AdapterKind::Dora => Adapter::Dora(dora::DoraAdapter::new(
                    self.weight.val(),
                    r,
                    alpha_of(r),
                    s.init_std,
                    rng,
                    device,
                )),
                AdapterKind::LoraMoe => Adapter::Moe(
                    moe::MoeAdapter::new(
                        d_in,
                        d_out,
                        s.moe_experts,
                        r,
                        alpha_of(r),
                        s.init_std,
                        rng,
                        device,
                    )
                    .with_balance_weight(s.moe_balance_weight),
                ),
                AdapterKind::LoraSp => Adapter::Sp(lora_sp::SpAdapter::new(
                    d_in,
                    d_out,
                    r,
                    s.sp_hidden,
                    alpha_of(r),
                    s.sp_energy,
                    s.init_std,
                    rng,
                    device,
                )),
                k => Adapter::PhaseLora(phaselora::PhaseLoraAdapter::new(
                    d_in,
                    d_out,
                    r,
                    alpha_of(r),
                    s.init_std,
                    k.phase_terms(s.reference_route_modes),
                    rng,
                    device,
                )),
            };
        self.adapter = Some(adapter);
    }

    /// `x: [batch, tokens, d_in]` → `[batch, tokens, d_out]`.
    pub fn forward(&self, x: Tensor<3>, ctx: &mut AdapterCtx) -> Tensor<3> {
        let w = self.weight.val();
        match &self.adapter {
            None => linear(x, w, None),
            Some(Adapter::Dora(d)) => d.forward(x, w),
            Some(a) => {
                let delta = match a {
                    Adapter::Lora(l) => l.delta(x.clone()),
                    Adapter::PhaseLora(p) => p.delta(
                        x.clone(),
                        ctx.route.as_ref().expect("PhaseLoRA layer needs a route"),
                    ),
                    Adapter::ScalarGate(g) => g.delta(
                        x.clone(),
                        ctx.route.as_ref().expect("scalar-gate layer needs a route"),
                    ),
                    Adapter::Moe(m) => {
                        let (d, aux) = m.delta(x.clone(), ctx.inference);
                        if let Some(aux) = aux {
                            ctx.add_aux(aux);
                        }
                        d
                    }
                    Adapter::Sp(sp) => {
                        let (d, aux) = sp.delta(x.clone(), ctx.inference);
                        if let Some(aux) = aux {
                            ctx.add_aux(aux);
                        }
                        d
                    }
                    Adapter::Dora(_) => unreachable!("handled above"),
                };
                linear(x, w, None) + delta
            }
        }
    }
}

#[cfg(test)]
mod tests;
