//! LoRA-MoE: `ΔW(x) = Σ_i g_i(x) B_i A_i` with a learned per-token softmax gate
//! `g(x) = softmax(x W_g)` over `N` LoRA experts (default 4). Routing is soft and dense: every
//! expert contributes to every token with its gate weight (no top-k, no noise, no capacity
//! limit); the gate has no bias and is initialised N(0, 0.01²). Expert ranks are chosen to match
//! PhaseLoRA's trainable parameters. The paper does not give these details (its baseline cites
//! D-MoLE) and the public code enables no mixture config, so they are this crate's choice.
//!
//! Optional load-balancing loss (`moe_balance_weight`, off by default), Switch-Transformer style
//! per layer: `w · N Σ_i f_i P_i`, with `f_i` the fraction of tokens whose largest gate is `i`
//! (no gradient) and `P_i` the mean gate probability of expert `i`; it is 1 for a uniform gate.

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
    /// Weight of the load-balancing loss (0 = off).
    pub balance_weight: f32,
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
            balance_weight: 0.0,
        }
    }

    /// Sets the load-balancing loss weight.
    pub fn with_balance_weight(mut self, w: f32) -> Self {
        self.balance_weight = w;
        self
    }

    /// `N Σ_i f_i P_i` of gate probabilities `g: [b, t, N]`.
    pub fn balance_loss(g: Tensor<3>) -> Tensor<1> {
        let [b, t, n] = g.dims();
        let g = g.reshape([b * t, n]);
        // One-hot of each token's largest gate (ties count for each tied expert).
        let f = (g.clone() - g.clone().max_dim(1))
            .equal_elem(0.0)
            .float()
            .mean_dim(0)
            .detach();
        let p = g.mean_dim(0);
        (f * p).sum().mul_scalar(n as f32)
    }

    /// The update for `x: [batch, tokens, d_in]` and, in training with a non-zero weight, the
    /// weighted load-balancing loss.
    pub fn delta(&self, x: Tensor<3>, inference: bool) -> (Tensor<3>, Option<Tensor<1>>) {
        let [b, t, _] = x.dims();
        let g = softmax(linear(x.clone(), self.gate.val(), None), 2); // [b, t, N]
        let aux = (!inference && self.balance_weight != 0.0)
            .then(|| Self::balance_loss(g.clone()).mul_scalar(self.balance_weight));
        let h = linear(x, self.lora_a.val(), None).reshape([b, t, self.experts, self.rank]);
        let h = h
            .mul(g.unsqueeze_dim::<4>(3))
            .reshape([b, t, self.experts * self.rank]);
        (
            linear(h, self.lora_b.val(), None).mul_scalar(self.scale),
            aux,
        )
    }

    /// Trainable parameters `N r (d_in + d_out) + d_in N`.
    pub fn count(d_in: usize, d_out: usize, experts: usize, rank: usize) -> usize {
        experts * rank * (d_in + d_out) + d_in * experts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::model_io::host_vec;
    use burn::tensor::TensorData;

    #[test]
    fn balance_loss_is_one_when_uniform_and_larger_when_collapsed() {
        let dev = Device::flex();
        let g = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [1, 2, 2]), &dev);
        let uniform = host_vec(MoeAdapter::balance_loss(g(vec![0.6, 0.4, 0.4, 0.6])))[0];
        assert!((uniform - 1.0).abs() < 1e-6, "{uniform}");
        let collapsed = host_vec(MoeAdapter::balance_loss(g(vec![0.9, 0.1, 0.8, 0.2])))[0];
        assert!((collapsed - 2.0 * 0.85).abs() < 1e-6, "{collapsed}");
    }
}
