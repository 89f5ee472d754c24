//! PhaseLoRA (paper eqs. 2-3): `ΔW_t = B_t A`, `B_t = B0 + P̂ B_P + Ê B_E + P̂Ê B_PE`.
//!
//! One shared right factor `A` per layer; B0 follows LoRA init (zero, with `A ~ N(0, 0.01²)`) and
//! `B_P = B_E = B_PE = 0`, so a fresh layer is exactly LoRA. One (P̂, Ê) pair per sample is shared
//! by all layers, tokens and denoising steps. The forward never materialises `B_t`: it computes
//! `(xA) B0` as LoRA does and adds the descriptor terms `[c_P xA, c_E xA, c_PE xA] [B_P; B_E; B_PE]`
//! in one matmul, which is exactly zero while the descriptor factors are zero.

use super::Route;
use crate::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};

/// PhaseLoRA factors of one linear layer (row layout: `A: [d_in, r]`, `B*: [r, d_out]`).
#[derive(Module, Debug)]
pub struct PhaseLoraAdapter {
    /// Shared right factor `A`.
    pub lora_a: Param<Tensor<2>>,
    /// Shared left factor `B0`.
    pub lora_b0: Param<Tensor<2>>,
    /// Fine-control factor `B_P` (absent in the E-only ablation).
    pub lora_bp: Option<Param<Tensor<2>>>,
    /// Event factor `B_E` (absent in the P-only ablation).
    pub lora_be: Option<Param<Tensor<2>>>,
    /// Interaction factor `B_PE` (absent in the no-PE, P-only and E-only ablations).
    pub lora_bpe: Option<Param<Tensor<2>>>,
    /// Scale `α / r`.
    pub scale: f32,
}

impl PhaseLoraAdapter {
    /// A new adapter with the given descriptor terms `[B_P, B_E, B_PE]` present.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        d_in: usize,
        d_out: usize,
        rank: usize,
        alpha: f32,
        init_std: f32,
        terms: [bool; 3],
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        let zero = |on: bool| on.then(|| Param::from_tensor(Tensor::zeros([rank, d_out], device)));
        Self {
            lora_a: Param::from_tensor(rng.normal_tensor([d_in, rank], init_std, device)),
            lora_b0: Param::from_tensor(Tensor::zeros([rank, d_out], device)),
            lora_bp: zero(terms[0]),
            lora_be: zero(terms[1]),
            lora_bpe: zero(terms[2]),
            scale: alpha / rank as f32,
        }
    }

    /// The update for `x: [batch, tokens, d_in]` with per-sample coefficients in `route`.
    pub fn delta(&self, x: Tensor<3>, route: &Route) -> Tensor<3> {
        let h = linear(x, self.lora_a.val(), None);
        let base = linear(h.clone(), self.lora_b0.val(), None);
        let mut hs = Vec::with_capacity(3);
        let mut bs = Vec::with_capacity(3);
        for (b, c) in [
            (&self.lora_bp, &route.c_p),
            (&self.lora_be, &route.c_e),
            (&self.lora_bpe, &route.c_pe),
        ] {
            if let Some(b) = b {
                hs.push(h.clone().mul(c.clone()));
                bs.push(b.val());
            }
        }
        let out = if hs.is_empty() {
            base
        } else {
            base + linear(Tensor::cat(hs, 2), Tensor::cat(bs, 0), None)
        };
        out.mul_scalar(self.scale)
    }

    /// `Σ ||B_P||² + ||B_E||² + ||B_PE||²` of this layer (the regulariser of eq. 12).
    pub fn descriptor_sq_norm(&self) -> Option<Tensor<1>> {
        [&self.lora_bp, &self.lora_be, &self.lora_bpe]
            .into_iter()
            .flatten()
            .map(|b| b.val().square().sum())
            .reduce(|a, b| a + b)
    }

    /// The effective left factor `B_t` for scalar coefficients (analysis only), `[r, d_out]`.
    pub fn left_factor(&self, c: [f32; 3]) -> Tensor<2> {
        let mut b = self.lora_b0.val();
        for (f, ci) in [&self.lora_bp, &self.lora_be, &self.lora_bpe]
            .into_iter()
            .zip(c)
        {
            if let Some(f) = f {
                b = b + f.val().mul_scalar(ci);
            }
        }
        b
    }

    /// Trainable parameters `r d_in + n_B r d_out` (n_B = 4 for full PhaseLoRA).
    pub fn count(d_in: usize, d_out: usize, rank: usize, terms: [bool; 3]) -> usize {
        rank * d_in + (1 + terms.iter().filter(|&&t| t).count()) * rank * d_out
    }
}
