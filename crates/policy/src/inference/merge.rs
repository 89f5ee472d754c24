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

/// Host copies of the expert's PhaseLoRA layers for a fast per-chunk merge at batch 1 (closed-loop
/// inference): `W_t = W0 + A ΔB` with `W0 = W + s A B0` precomputed and
/// `ΔB = s (c_P B_P + c_E B_E + c_PE B_PE)`, one `gemm` per layer instead of ~8 tensor ops.
/// Equal to [`merge_route`] up to rounding (tested).
pub struct RouteMerger {
    layers: Vec<MergeLayer>,
}

struct MergeLayer {
    /// `(expert layer, projection)` index.
    at: (usize, usize),
    d_in: usize,
    d_out: usize,
    rank: usize,
    w0: Vec<f32>,
    a: Vec<f32>,
    /// `s B_P`, `s B_E`, `s B_PE` (absent terms `None`).
    factors: [Option<Vec<f32>>; 3],
}

impl RouteMerger {
    /// Caches the PhaseLoRA layers of `model`; `None` if its expert has other descriptor-dependent
    /// adapters (the scalar gate) or no PhaseLoRA layer at all.
    pub fn new(model: &VlaModel) -> Option<Self> {
        use crate::util::model_io::host_vec;
        let mut layers = Vec::new();
        for (li, l) in model.expert_layers.iter().enumerate() {
            for (pi, p) in l.proj.all().into_iter().enumerate() {
                match &p.adapter {
                    Some(Adapter::PhaseLora(a)) => {
                        let [d_in, d_out] = p.dims();
                        let rank = a.lora_a.dims()[1];
                        let dw = a.lora_a.val().matmul(a.lora_b0.val()).mul_scalar(a.scale);
                        let scaled = |b: &Option<burn::module::Param<Tensor<2>>>| {
                            b.as_ref().map(|b| host_vec(b.val().mul_scalar(a.scale)))
                        };
                        layers.push(MergeLayer {
                            at: (li, pi),
                            d_in,
                            d_out,
                            rank,
                            w0: host_vec(p.weight.val() + dw),
                            a: host_vec(a.lora_a.val()),
                            factors: [scaled(&a.lora_bp), scaled(&a.lora_be), scaled(&a.lora_bpe)],
                        });
                    }
                    Some(Adapter::ScalarGate(_)) => return None,
                    _ => {}
                }
            }
        }
        (!layers.is_empty()).then_some(Self { layers })
    }

    /// A copy of `model` with every PhaseLoRA layer merged for coefficients `(c_P, c_E, c_PE)`.
    pub fn merge(&self, model: &VlaModel, c: [f32; 3]) -> VlaModel {
        self.install(model, self.merged_weights(c))
    }

    /// The merged weights of every PhaseLoRA layer (host only: no tensor is touched, so this
    /// can run on another thread while the backend works).
    pub fn merged_weights(&self, c: [f32; 3]) -> MergedWeights {
        MergedWeights(self.layers.iter().map(|l| l.merged(c)).collect())
    }

    /// A copy of `model` with weights from [`merged_weights`](Self::merged_weights).
    pub fn install(&self, model: &VlaModel, weights: MergedWeights) -> VlaModel {
        let device = model.action_pos.val().device();
        let mut m = model.clone();
        for (l, w) in self.layers.iter().zip(weights.0) {
            let t = Tensor::from_data(burn::tensor::TensorData::new(w, [l.d_in, l.d_out]), &device);
            set_weight(m.expert_layers[l.at.0].proj.all_mut()[l.at.1], t);
        }
        m
    }
}

/// Host weights merged by [`RouteMerger::merged_weights`], one per PhaseLoRA layer.
pub struct MergedWeights(Vec<Vec<f32>>);

impl MergeLayer {
    /// `W0 + A ΔB` with `ΔB = Σ c_k (s B_k)`.
    fn merged(&self, c: [f32; 3]) -> Vec<f32> {
        use crate::kernels::host_gemm::{View, matmul};
        let mut db = vec![0.0f32; self.rank * self.d_out];
        for (f, ck) in self.factors.iter().zip(c) {
            if let Some(f) = f {
                db.iter_mut().zip(f).for_each(|(d, v)| *d += ck * v);
            }
        }
        let mut w = self.w0.clone();
        matmul(
            self.d_in,
            self.d_out,
            self.rank,
            &mut w,
            true,
            View {
                data: &self.a,
                rs: self.rank,
                cs: 1,
            },
            View {
                data: &db,
                rs: self.d_out,
                cs: 1,
            },
        );
        w
    }
}
