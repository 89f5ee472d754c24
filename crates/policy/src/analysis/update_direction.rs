//! Update-direction utilities (paper eq. 13): the effective update `ΔW_t = B_t A` of each adapted
//! expert layer and the adjacent-step Frobenius cosine distance
//! `d_t = 1 − ⟨ΔW_t, ΔW_{t−1}⟩_F / (||ΔW_t||_F ||ΔW_{t−1}||_F)`.
//!
//! Nothing `d_out × d_in` is materialised: in Burn's row layout `ΔW = A B` (`A: [d_in, r]`,
//! `B: [r, d_out]`), and `⟨A B_t, A B_s⟩_F = Σ_ij (AᵀA)_ij (B_s B_tᵀ)_ij`, an `r × r` Gram form.
//! For scalar-gated layers `ΔW_t = g_t B A` and `d_t = 0` exactly in exact arithmetic.

use crate::adapters::{Adapter, AdapterKind};
use crate::model::VlaModel;
use crate::util::model_io::host_vec;
use burn::tensor::Tensor;

/// How one layer's update depends on the descriptors.
#[allow(clippy::large_enum_variant)]
pub enum LayerUpdate {
    /// PhaseLoRA: `B_t = B0 + c_P B_P + c_E B_E + c_PE B_PE`.
    Phase {
        /// Shared `A`.
        a: Tensor<2>,
        /// `[B0, B_P, B_E, B_PE]` (absent terms as zeros).
        b: [Tensor<2>; 4],
    },
    /// Scalar gate: `g_t B`, `g_t = exp(a · (P, E, PE))`.
    Gate {
        /// `A`.
        a: Tensor<2>,
        /// `B`.
        b: Tensor<2>,
        /// `[a_P, a_E, a_PE]`.
        coef: [f32; 3],
    },
}

/// Named per-layer updates of the action expert, in layer order (`layer_03.q` …).
pub fn expert_updates(model: &VlaModel) -> Vec<(String, LayerUpdate)> {
    let names = ["q", "k", "v", "o", "gate", "up", "down"];
    let mut out = Vec::new();
    for (li, l) in model.expert_layers.iter().enumerate() {
        for (p, n) in l.proj.all().into_iter().zip(names) {
            let u = match &p.adapter {
                Some(Adapter::PhaseLora(a)) => {
                    let z = a.lora_b0.val().zeros_like();
                    let g = |o: &Option<burn::module::Param<Tensor<2>>>| {
                        o.as_ref().map(|b| b.val()).unwrap_or_else(|| z.clone())
                    };
                    LayerUpdate::Phase {
                        a: a.lora_a.val(),
                        b: [
                            a.lora_b0.val(),
                            g(&a.lora_bp),
                            g(&a.lora_be),
                            g(&a.lora_bpe),
                        ],
                    }
                }
                Some(Adapter::ScalarGate(s)) => {
                    let c = host_vec(s.gate_coef.val());
                    LayerUpdate::Gate {
                        a: s.lora.lora_a.val(),
                        b: s.lora.lora_b.val(),
                        coef: [c[0], c[1], c[2]],
                    }
                }
                _ => continue,
            };
            out.push((format!("layer_{li:02}.{n}"), u));
        }
    }
    out
}

impl LayerUpdate {
    /// `(A, B_t)` for descriptors `(p, e)` with coefficients of `kind`.
    pub fn factors(
        &self,
        kind: AdapterKind,
        p: f32,
        e: f32,
        reference: bool,
    ) -> (Tensor<2>, Tensor<2>) {
        match self {
            LayerUpdate::Phase { a, b } => {
                let c = kind.route_coefficients(p, e, reference);
                let bt = b[0].clone()
                    + b[1].clone().mul_scalar(c[0])
                    + b[2].clone().mul_scalar(c[1])
                    + b[3].clone().mul_scalar(c[2]);
                (a.clone(), bt)
            }
            LayerUpdate::Gate { a, b, coef } => {
                let g = (coef[0] * p + coef[1] * e + coef[2] * p * e).exp();
                (a.clone(), b.clone().mul_scalar(g))
            }
        }
    }
}

/// `⟨A B_t, A B_s⟩_F` via the `r × r` Gram form.
pub fn update_inner(a: &Tensor<2>, bt: &Tensor<2>, bs: &Tensor<2>) -> f32 {
    let gram = a.clone().transpose().matmul(a.clone()); // [r, r]
    let m = bs.clone().matmul(bt.clone().transpose()); // [r, r]
    host_vec(gram.mul(m).sum())[0]
}

/// Frobenius cosine distance between the updates of two descriptor values.
pub fn direction_distance(a: &Tensor<2>, bt: &Tensor<2>, bs: &Tensor<2>) -> f32 {
    let ts = update_inner(a, bt, bs);
    let tt = update_inner(a, bt, bt);
    let ss = update_inner(a, bs, bs);
    let denom = (tt * ss).sqrt();
    if denom <= 0.0 { 0.0 } else { 1.0 - ts / denom }
}

/// `d_t` per layer for a descriptor sequence: `result[t][layer]`, `t ≥ 1`.
pub fn direction_series(
    model: &VlaModel,
    kind: AdapterKind,
    reference: bool,
    descriptors: &[(f32, f32)],
) -> Vec<Vec<f32>> {
    let layers = expert_updates(model);
    descriptors
        .windows(2)
        .map(|w| {
            layers
                .iter()
                .map(|(_, u)| {
                    let (a, bs) = u.factors(kind, w[0].0, w[0].1, reference);
                    let (_, bt) = u.factors(kind, w[1].0, w[1].1, reference);
                    direction_distance(&a, &bt, &bs)
                })
                .collect()
        })
        .collect()
}
