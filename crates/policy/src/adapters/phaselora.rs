//! PhaseLoRA (paper eqs. 2-3): `ΔW_t = B_t A`, `B_t = B0 + P̂ B_P + Ê B_E + P̂Ê B_PE`.
//!
//! One shared right factor `A` per layer; B0 follows LoRA init (zero, with `A ~ N(0, 0.01²)`) and
//! `B_P = B_E = B_PE = 0`, so a fresh layer is exactly LoRA. One (P̂, Ê) pair per sample is shared
//! by all layers, tokens and denoising steps. The composed forward (GPU devices) never
//! materialises `B_t`: it scales the rank-`r` activations `h = xA` by `[1, c_P, c_E, c_PE]` and
//! multiplies once by the stacked factors `[B0; B_P; B_E; B_PE]` (an inner size of `4r`). On the
//! CPU backend one fused op ([`crate::kernels::phaselora_op`]) computes the same per sample with
//! `B_t(s)` formed once per sample (fewer multiply-adds, same LoRA equality).

use super::Route;
use crate::util::rng::SeededRng;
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

    /// The update for `x: [batch, tokens, d_in]` with per-sample coefficients in `route`:
    /// `[h, c_P h, c_E h, c_PE h] [B0; B_P; B_E; B_PE]` with `h = x A`, one matmul of inner size
    /// `(1 + n_terms) r`. The descriptor rows contribute exact zeros while their factors are zero.
    pub fn delta(&self, x: Tensor<3>, route: &Route) -> Tensor<3> {
        let factors: Vec<Tensor<2>> = std::iter::once(&self.lora_b0)
            .chain(
                [&self.lora_bp, &self.lora_be, &self.lora_bpe]
                    .into_iter()
                    .flatten(),
            )
            .map(|b| b.val())
            .collect();
        let out = if factors.len() == 1 {
            linear(linear(x, self.lora_a.val(), None), self.lora_b0.val(), None)
        } else {
            let c = route
                .coefficients
                .clone()
                .expect("PhaseLoRA route carries coefficients");
            let [b, t, _] = x.dims();
            let k = factors.len();
            assert_eq!(
                c.dims()[1],
                k,
                "route terms do not match the adapter's factors"
            );
            let given = [
                Some(self.lora_b0.val()),
                self.lora_bp.as_ref().map(|p| p.val()),
                self.lora_be.as_ref().map(|p| p.val()),
                self.lora_bpe.as_ref().map(|p| p.val()),
            ];
            match crate::kernels::phaselora_op::fused_delta(
                x.clone(),
                self.lora_a.val(),
                c.clone(),
                given,
            ) {
                Some(out) => out,
                None => {
                    let h = linear(x, self.lora_a.val(), None);
                    let r = h.dims()[2];
                    let hk = h
                        .reshape([b, t, 1, r])
                        .mul(c.reshape([b, 1, k, 1]))
                        .reshape([b, t, k * r]);
                    linear(hk, Tensor::cat(factors, 0), None)
                }
            }
        };
        if self.scale == 1.0 {
            out
        } else {
            out.mul_scalar(self.scale)
        }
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
