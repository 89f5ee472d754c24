//! Scalar-gating control (paper eq. 14): `ΔW_t = g_t B A`,
//! `g_t = exp(a_P P̂ + a_E Ê + a_PE P̂Ê)`, with `a = 0` at init so it starts as LoRA. The update
//! direction never changes with the descriptors; only its scale does.

use super::{Route, lora::LoraAdapter};
use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor};

/// LoRA factors plus three gate coefficients.
#[derive(Module, Debug)]
pub struct ScalarGateAdapter {
    /// The LoRA factors.
    pub lora: LoraAdapter,
    /// `[a_P, a_E, a_PE]`, zero at init.
    pub gate_coef: Param<Tensor<1>>,
}

impl ScalarGateAdapter {
    /// A new adapter.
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
            lora: LoraAdapter::new(d_in, d_out, rank, alpha, init_std, rng, device),
            gate_coef: Param::from_tensor(Tensor::zeros([3], device)),
        }
    }

    /// Per-sample gate `g_t`, `[batch, 1, 1]`, from the raw descriptors (P̂, Ê, P̂Ê).
    pub fn gate(&self, route: &Route) -> Tensor<3> {
        let a = self.gate_coef.val();
        let ap = a.clone().narrow(0, 0, 1).reshape([1, 1, 1]);
        let ae = a.clone().narrow(0, 1, 1).reshape([1, 1, 1]);
        let ape = a.narrow(0, 2, 1).reshape([1, 1, 1]);
        (route.p.clone().mul(ap)
            + route.e.clone().mul(ae)
            + route.p.clone().mul(route.e.clone()).mul(ape))
        .exp()
    }

    /// The update `g_t (α/r)(xA)B`.
    pub fn delta(&self, x: Tensor<3>, route: &Route) -> Tensor<3> {
        self.lora.delta(x).mul(self.gate(route))
    }

    /// Trainable parameters `r (d_in + d_out) + 3`.
    pub fn count(d_in: usize, d_out: usize, rank: usize) -> usize {
        LoraAdapter::count(d_in, d_out, rank) + 3
    }
}
