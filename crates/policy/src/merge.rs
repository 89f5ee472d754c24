//! Inference-time merging of adapters into the frozen weights.
//!
//! Static adapters (prefix LoRA, expert LoRA / high-rank LoRA / DoRA) are merged once when a
//! policy is loaded: `W ← W + s A B` (DoRA: `W ← m ⊙ (W + s A B) / ||W + s A B||`). Descriptor-
//! dependent adapters (PhaseLoRA family, scalar gate) are merged once per action chunk, after the
//! router ran: `W_t ← W + s A B_t` with `B_t = B0 + c_P B_P + c_E B_E + c_PE B_PE` (scalar gate:
//! `g_t B`). One (P̂, Ê) is shared by all denoising steps of a chunk (paper Sec. 3.2), so the 10
//! Euler steps then run at the cost of the dense model. Input-dependent adapters (LoRA-MoE,
//! LoRA-SP) are never merged. Merging is exact up to floating-point rounding.

use crate::adapters::{AdaptedLinear, Adapter, Route};
use crate::model::VlaModel;
use burn::module::Param;
use burn::tensor::Tensor;

fn set_weight(p: &mut AdaptedLinear, w: Tensor<2>) {
    p.weight = Param::from_tensor(w);
    p.adapter = None;
}

fn merge_static_layer(p: &mut AdaptedLinear) {
    let w = p.weight.val();
    match &p.adapter {
        Some(Adapter::Lora(l)) => {
            let dw = l.lora_a.val().matmul(l.lora_b.val()).mul_scalar(l.scale);
            set_weight(p, w + dw);
        }
        Some(Adapter::Dora(d)) => {
            let l = &d.lora;
            let merged = w + l.lora_a.val().matmul(l.lora_b.val()).mul_scalar(l.scale);
            let [_, d_out] = merged.dims();
            let norm = merged.clone().square().sum_dim(0).sqrt();
            let factor = d
                .magnitude
                .val()
                .reshape([1, d_out])
                .div(norm.add_scalar(1e-8));
            set_weight(p, merged.mul(factor));
        }
        _ => {}
    }
}

/// Merges every static adapter (both sides) into its base weight.
pub fn merge_static(mut model: VlaModel) -> VlaModel {
    for l in &mut model.prefix_layers {
        for p in l.proj.all_mut() {
            merge_static_layer(p);
        }
    }
    for l in &mut model.expert_layers {
        for p in l.proj.all_mut() {
            merge_static_layer(p);
        }
    }
    model
}

/// A copy of `model` with the descriptor-dependent expert adapters merged for one route.
/// The route must hold a single sample (`[1, 1, 1]` coefficients).
pub fn merge_route(model: &VlaModel, route: &Route) -> VlaModel {
    let mut m = model.clone();
    let c = |t: &Tensor<3>| t.clone().reshape([1, 1]);
    let (cp, ce, cpe) = (c(&route.c_p), c(&route.c_e), c(&route.c_pe));
    for l in &mut m.expert_layers {
        for p in l.proj.all_mut() {
            let w = p.weight.val();
            match &p.adapter {
                Some(Adapter::PhaseLora(a)) => {
                    let mut bt = a.lora_b0.val();
                    for (b, k) in [(&a.lora_bp, &cp), (&a.lora_be, &ce), (&a.lora_bpe, &cpe)] {
                        if let Some(b) = b {
                            bt = bt + b.val().mul(k.clone());
                        }
                    }
                    let dw = a.lora_a.val().matmul(bt);
                    let dw = if a.scale == 1.0 {
                        dw
                    } else {
                        dw.mul_scalar(a.scale)
                    };
                    set_weight(p, w + dw);
                }
                Some(Adapter::ScalarGate(g)) => {
                    let gate = g.gate(route).reshape([1, 1]);
                    let l = &g.lora;
                    let dw = l
                        .lora_a
                        .val()
                        .matmul(l.lora_b.val())
                        .mul_scalar(l.scale)
                        .mul(gate);
                    set_weight(p, w + dw);
                }
                _ => {}
            }
        }
    }
    m
}
