//! Flow matching (π0 convention, τ = 1 is noise): `x_τ = τ ε + (1 − τ) a`, target velocity
//! `u = ε − a`, `τ ~ Beta(1.5, 1) · 0.999 + 0.001`; inference integrates `dx = v dτ` with
//! Euler steps from τ = 1 to 0 ([`crate::model::VlaModel::sample`]).

use crate::util::rng::SeededRng;
use burn::tensor::{Device, Tensor, TensorData};

/// Draws `b` flow times.
pub fn sample_tau(rng: &mut SeededRng, b: usize) -> Vec<f32> {
    (0..b).map(|_| rng.beta(1.5, 1.0) * 0.999 + 0.001).collect()
}

/// Gaussian noise `[b, h, d]` from a seeded generator.
pub fn noise(rng: &mut SeededRng, shape: [usize; 3], device: &Device) -> Tensor<3> {
    rng.normal_tensor(shape, 1.0, device)
}

/// `(x_τ, u)` for actions `a: [b, h, d]`, noise `eps` and times `tau`.
pub fn interpolate(
    actions: Tensor<3>,
    eps: Tensor<3>,
    tau: &[f32],
    device: &Device,
) -> (Tensor<3>, Tensor<3>) {
    let b = tau.len();
    let t = Tensor::<3>::from_data(TensorData::new(tau.to_vec(), [b, 1, 1]), device);
    let x = eps.clone().mul(t.clone()) + actions.clone().mul(t.neg().add_scalar(1.0));
    (x, eps - actions)
}
