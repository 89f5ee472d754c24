//! LoRA-MoE: `ΔW(x) = Σ_i g_i(x) B_i A_i` with a learned per-token softmax gate
//! `g(x) = softmax(x W_g)` over `N` LoRA experts (soft routing, no top-k). Expert ranks are chosen
//! to match PhaseLoRA's trainable parameters.

use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::activation::softmax;
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};

/// `N` stacked LoRA experts and their gate.
#[derive(Module, Debug)]
pub struct MoeAdapter {
    /// Stacked right factors `[d_in, N r]`.
    pub lora_a: Param<Tensor<2>>,
    /// Stacked left factors `[N r, d_out]` (zero at init).
    pub lora_b: Param<Tensor<2>>,
    /// Gate weight `[d_in, N]`.
    pub gate: Param<Tensor<2>>,
    /// Number of experts.
    pub experts: usize,
    /// Rank per expert.
    pub rank: usize,
    /// Scale `α / r`.
    pub scale: f32,
}

impl MoeAdapter {
    /// A new mixture.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        d_in: usize,
        d_out: usize,
        experts: usize,
        rank: usize,
        alpha: f32,
        init_std: f32,
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        Self {
            lora_a: Param::from_tensor(rng.normal_tensor([d_in, experts * rank], init_std, device)),
            lora_b: Param::from_tensor(Tensor::zeros([experts * rank, d_out], device)),
            gate: Param::from_tensor(rng.normal_tensor([d_in, experts], init_std, device)),
            experts,
            rank,
            scale: alpha / rank as f32,
        }
    }

    /// The update for `x: [batch, tokens, d_in]`.
    pub fn delta(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, t, _] = x.dims();
        let g = softmax(linear(x.clone(), self.gate.val(), None), 2); // [b, t, N]
        let h = linear(x, self.lora_a.val(), None).reshape([b, t, self.experts, self.rank]);
        let h = h
            .mul(g.unsqueeze_dim::<4>(3))
            .reshape([b, t, self.experts * self.rank]);
        linear(h, self.lora_b.val(), None).mul_scalar(self.scale)
    }

    /// Trainable parameters `N r (d_in + d_out) + d_in N`.
    pub fn count(d_in: usize, d_out: usize, experts: usize, rank: usize) -> usize {
        experts * rank * (d_in + d_out) + d_in * experts
    }
}
