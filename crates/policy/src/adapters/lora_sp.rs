//! LoRA-SP (spectral LoRA, per the public code's `SpectralLoRALinear`):
//! `ΔW(x) = U diag(s(x)) V` with `s(x) = softplus(MLP_SiLU(x))` per token, i.e. here
//! `((xA) ⊙ s(x)) B`. At inference the singular values are energy-pruned: per token only the
//! largest values whose cumulative energy `Σ s²` reaches `η = 0.9` of the total are kept.
//!
//! Training losses (weights from the reference notes; their exact form is **derived**, the
//! public code's definitions were not available): spectral `1e-2 · (1 − E_k)`, with `E_k` the
//! energy fraction of the top `k = ⌈r/2⌉` values, and router `1e-3 · (balance + z)`, with
//! `balance = r Σ_j p̄_j² − 1` (`p̄` the token-mean of `s/Σs`) and `z = mean(logsumexp(logits)²)`.

use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::activation::{silu, softplus};
use burn::tensor::module::linear;
use burn::tensor::{Device, Tensor};

/// Spectral LoRA factors and the singular-value MLP.
#[derive(Module, Debug)]
pub struct SpAdapter {
    /// Right factor `V` as `[d_in, r]`.
    pub lora_a: Param<Tensor<2>>,
    /// Left factor `U` as `[r, d_out]` (zero at init).
    pub lora_b: Param<Tensor<2>>,
    /// MLP first layer `[d_in, hidden]`.
    pub sv_w1: Param<Tensor<2>>,
    /// MLP first bias `[hidden]`.
    pub sv_b1: Param<Tensor<1>>,
    /// MLP second layer `[hidden, r]`.
    pub sv_w2: Param<Tensor<2>>,
    /// MLP second bias `[r]`.
    pub sv_b2: Param<Tensor<1>>,
    /// Scale `α / r`.
    pub scale: f32,
    /// Energy threshold η.
    pub energy: f32,
}

/// Mask of entries among the largest whose cumulative energy (from the top) is below `limit`
/// times the total, plus the entry that crosses it. `s: [b, t, r]`.
fn energy_mask(s2: Tensor<3>, frac: f32) -> Tensor<3> {
    let total = s2.clone().sum_dim(2); // [b, t, 1]
    // energy strictly above each entry: Σ_i s_i² [s_i > s_j]
    let si = s2.clone().unsqueeze_dim::<4>(2); // [b, t, 1, r] (i)
    let sj = s2.clone().unsqueeze_dim::<4>(3); // [b, t, r, 1] (j)
    let above = si
        .clone()
        .greater(sj)
        .float()
        .mul(si)
        .sum_dim(3)
        .squeeze_dim::<3>(3); // [b,t,r]
    above.lower(total.mul_scalar(frac)).float()
}

/// `rank_j = #{i : s_i > s_j}` top-k mask.
fn topk_mask(s: Tensor<3>, k: usize) -> Tensor<3> {
    let si = s.clone().unsqueeze_dim::<4>(2);
    let sj = s.unsqueeze_dim::<4>(3);
    let rank = si.greater(sj).float().sum_dim(3).squeeze_dim::<3>(3);
    rank.lower_elem(k as f32).float()
}

impl SpAdapter {
    /// A new adapter.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        d_in: usize,
        d_out: usize,
        rank: usize,
        hidden: usize,
        alpha: f32,
        energy: f32,
        init_std: f32,
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        let b1 = 1.0 / (d_in as f32).sqrt();
        let b2 = 1.0 / (hidden as f32).sqrt();
        Self {
            lora_a: Param::from_tensor(rng.normal_tensor([d_in, rank], init_std, device)),
            lora_b: Param::from_tensor(Tensor::zeros([rank, d_out], device)),
            sv_w1: Param::from_tensor(rng.uniform_tensor([d_in, hidden], b1, device)),
            sv_b1: Param::from_tensor(Tensor::zeros([hidden], device)),
            sv_w2: Param::from_tensor(rng.uniform_tensor([hidden, rank], b2, device)),
            sv_b2: Param::from_tensor(Tensor::zeros([rank], device)),
            scale: alpha / rank as f32,
            energy,
        }
    }

    /// The update and, in training, the adapter's auxiliary loss (already weighted).
    pub fn delta(&self, x: Tensor<3>, inference: bool) -> (Tensor<3>, Option<Tensor<1>>) {
        let logits = linear(
            silu(linear(x.clone(), self.sv_w1.val(), Some(self.sv_b1.val()))),
            self.sv_w2.val(),
            Some(self.sv_b2.val()),
        );
        let s = softplus(logits.clone(), 1.0);
        let rank = s.dims()[2];
        let (s_used, aux) = if inference {
            let mask = energy_mask(s.clone().square(), self.energy);
            (s.mul(mask), None)
        } else {
            let s2 = s.clone().square();
            let total = s2.clone().sum_dim(2).add_scalar(1e-12);
            let ek = s2
                .clone()
                .mul(topk_mask(s.clone(), rank.div_ceil(2)))
                .sum_dim(2)
                .div(total);
            let spectral = ek.neg().add_scalar(1.0).mean();
            let share = s.clone().div(s.clone().sum_dim(2).add_scalar(1e-12));
            let pbar = share.mean_dim(0).mean_dim(1); // [1, 1, r]
            let balance = pbar.square().sum().mul_scalar(rank as f32).sub_scalar(1.0);
            let lse = logits.exp().sum_dim(2).log();
            let z = lse.square().mean();
            let aux = spectral.mul_scalar(1e-2) + (balance + z).mul_scalar(1e-3);
            (s, Some(aux))
        };
        let h = linear(x, self.lora_a.val(), None).mul(s_used);
        (
            linear(h, self.lora_b.val(), None).mul_scalar(self.scale),
            aux,
        )
    }

    /// Trainable parameters `r (d_in + d_out) + d_in h + h + h r + r`.
    pub fn count(d_in: usize, d_out: usize, rank: usize, hidden: usize) -> usize {
        rank * (d_in + d_out) + d_in * hidden + hidden + hidden * rank + rank
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::model_io::host_vec;
    use burn::tensor::TensorData;

    #[test]
    fn energy_pruning_keeps_the_smallest_top_set_reaching_the_threshold() {
        let dev = Device::flex();
        // s = [1, 3, 0.5, 2]: energies 1, 9, 0.25, 4 (total 14.25, 90 % = 12.825).
        let s = Tensor::<3>::from_data(
            TensorData::new(vec![1.0f32, 3.0, 0.5, 2.0], [1, 1, 4]),
            &dev,
        );
        let keep = host_vec(energy_mask(s.clone().square(), 0.9));
        assert_eq!(keep, vec![0.0, 1.0, 0.0, 1.0]); // 9 + 4 = 13 ≥ 12.825
        let top1 = host_vec(topk_mask(s, 1));
        assert_eq!(top1, vec![0.0, 1.0, 0.0, 0.0]);
    }
}
