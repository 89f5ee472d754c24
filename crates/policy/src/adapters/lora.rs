//! Plain LoRA: `ΔW = (α/r) B A`, A ~ N(0, 0.01²), B = 0 (Hu et al. 2022; PyTorch-path init of
//! the public code). Stored in Burn's row layout: `A: [d_in, r]`, `B: [r, d_out]`, so the update of
//! `y = x W` is `(α/r) (x A) B`.

use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};

/// LoRA factors of one linear layer.
#[derive(Module, Debug)]
pub struct LoraAdapter {
    /// Right factor `A`, `[d_in, r]`.
    pub lora_a: Param<Tensor<2>>,
    /// Left factor `B`, `[r, d_out]`.
    pub lora_b: Param<Tensor<2>>,
    /// Scale `α / r`.
    pub scale: f32,
}

impl LoraAdapter {
    /// A new adapter: A ~ N(0, init_std²), B = 0.
    pub fn new(
        d_in: usize,
        d_out: usize,
        rank: usize,
        alpha: f32,
        init_std: f32,
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        Self {
            lora_a: Param::from_tensor(rng.normal_tensor([d_in, rank], init_std, device)),
            lora_b: Param::from_tensor(Tensor::zeros([rank, d_out], device)),
            scale: alpha / rank as f32,
        }
    }

    /// The update `(α/r)(x A) B`; `x: [batch, tokens, d_in]` → `[batch, tokens, d_out]`.
    pub fn delta(&self, x: Tensor<3>) -> Tensor<3> {
        let out = linear(linear(x, self.lora_a.val(), None), self.lora_b.val(), None);
        if self.scale == 1.0 {
            out
        } else {
            out.mul_scalar(self.scale)
        }
    }

    /// Trainable parameter count `r (d_in + d_out)`.
    pub fn count(d_in: usize, d_out: usize, rank: usize) -> usize {
        rank * (d_in + d_out)
    }
}
