//! DoRA (Liu et al. 2024): `W' = m ⊙ (W + s B A) / ||W + s B A||`, the norm taken per output
//! feature over the input dimension (the PEFT convention), detached as the DoRA paper recommends
//! (Sec. 4.3), `m` initialised to `||W||`.

use super::lora::LoraAdapter;
use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};

/// LoRA factors plus a per-output magnitude.
#[derive(Module, Debug)]
pub struct DoraAdapter {
    /// The LoRA factors of the direction update.
    pub lora: LoraAdapter,
    /// Magnitude `m`, `[d_out]`.
    pub magnitude: Param<Tensor<1>>,
}

/// Per-output norms of a row-layout weight `[d_in, d_out]` → `[d_out]`.
fn column_norm(w: Tensor<2>) -> Tensor<1> {
    let [_, d_out] = w.dims();
    w.square().sum_dim(0).sqrt().reshape([d_out])
}

impl DoraAdapter {
    /// A new adapter for the frozen weight `base_weight` (`[d_in, d_out]`).
    pub fn new(
        base_weight: Tensor<2>,
        rank: usize,
        alpha: f32,
        init_std: f32,
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        let [d_in, d_out] = base_weight.dims();
        Self {
            lora: LoraAdapter::new(d_in, d_out, rank, alpha, init_std, rng, device),
            magnitude: Param::from_tensor(column_norm(base_weight).detach()),
        }
    }

    /// Full output `x W'` (not a delta): `(xW + s(xA)B) ⊙ m / ||W + sAB||`.
    pub fn forward(&self, x: Tensor<3>, base_weight: Tensor<2>) -> Tensor<3> {
        let l = &self.lora;
        let merged =
            base_weight.clone() + l.lora_a.val().matmul(l.lora_b.val()).mul_scalar(l.scale);
        let norm = column_norm(merged).detach();
        let [d_out] = norm.dims();
        let factor = self
            .magnitude
            .val()
            .div(norm.add_scalar(1e-8))
            .reshape([1, 1, d_out]);
        (linear(x.clone(), base_weight, None) + l.delta(x)).mul(factor)
    }

    /// Trainable parameters `r (d_in + d_out) + d_out`.
    pub fn count(d_in: usize, d_out: usize, rank: usize) -> usize {
        LoraAdapter::count(d_in, d_out, rank) + d_out
    }
}
