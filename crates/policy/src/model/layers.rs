//! Building blocks: dense layers, RMSNorm, adaRMS modulation, attention, time embedding.

use crate::adapters::{AdaptedLinear, AdapterCtx};
use crate::util::rng::SeededRng;
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::softmax;
use burn::tensor::{Device, Tensor, TensorData};

/// A dense layer with bias, Kaiming-uniform init from a [`SeededRng`].
pub fn dense(d_in: usize, d_out: usize, rng: &mut SeededRng, device: &Device) -> Linear {
    let bound = 1.0 / (d_in as f32).sqrt();
    Linear {
        weight: Param::from_tensor(rng.uniform_tensor([d_in, d_out], bound, device)),
        bias: Some(Param::from_tensor(rng.uniform_tensor(
            [d_out],
            bound,
            device,
        ))),
    }
}

/// A zero-initialised dense layer (adaRMS modulation).
pub fn dense_zero(d_in: usize, d_out: usize, device: &Device) -> Linear {
    Linear {
        weight: Param::from_tensor(Tensor::zeros([d_in, d_out], device)),
        bias: Some(Param::from_tensor(Tensor::zeros([d_out], device))),
    }
}

/// `x · rsqrt(mean(x²) + 1e-6)` over the last dim.
pub fn rms(x: Tensor<3>) -> Tensor<3> {
    let ms = x.clone().square().mean_dim(2).add_scalar(1e-6);
    x.div(ms.sqrt())
}

/// Gemma RMSNorm `rms(x) · (1 + scale)`, scale zero-initialised.
#[derive(Module, Debug)]
pub struct RmsNorm {
    /// Scale `[d]`.
    pub scale: Param<Tensor<1>>,
}

impl RmsNorm {
    /// A new norm.
    pub fn new(d: usize, device: &Device) -> Self {
        Self {
            scale: Param::from_tensor(Tensor::zeros([d], device)),
        }
    }

    /// `[b, t, d]` → `[b, t, d]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [d] = self.scale.dims();
        rms(x).mul(self.scale.val().add_scalar(1.0).reshape([1, 1, d]))
    }
}

/// adaRMS (π0.5): `Dense(cond → 3d)`, zero-init, gives (scale, shift, gate);
/// `y = rms(x)(1 + scale) + shift`, and the residual is `x + f(y) · gate`.
#[derive(Module, Debug)]
pub struct AdaRms {
    /// Modulation layer.
    pub modulation: Linear,
}

impl AdaRms {
    /// A new modulation for width `d` and condition width `c`.
    pub fn new(c: usize, d: usize, device: &Device) -> Self {
        Self {
            modulation: dense_zero(c, 3 * d, device),
        }
    }

    /// Returns `(y, gate)`; `x: [b, t, d]`, `cond: [b, c]`, gate `[b, 1, d]`.
    pub fn forward(&self, x: Tensor<3>, cond: Tensor<2>) -> (Tensor<3>, Tensor<3>) {
        let [b, _, d] = x.dims();
        let m = self.modulation.forward(cond).reshape([b, 1, 3 * d]);
        let scale = m.clone().slice([0..b, 0..1, 0..d]);
        let shift = m.clone().slice([0..b, 0..1, d..2 * d]);
        let gate = m.slice([0..b, 0..1, 2 * d..3 * d]);
        (rms(x).mul(scale.add_scalar(1.0)) + shift, gate)
    }
}

/// The seven adapted projections of one transformer layer.
#[derive(Module, Debug)]
pub struct Projections {
    /// Query.
    pub q: AdaptedLinear,
    /// Key.
    pub k: AdaptedLinear,
    /// Value.
    pub v: AdaptedLinear,
    /// Attention output.
    pub o: AdaptedLinear,
    /// MLP gate.
    pub gate: AdaptedLinear,
    /// MLP up.
    pub up: AdaptedLinear,
    /// MLP down.
    pub down: AdaptedLinear,
}

impl Projections {
    /// New projections for width `d`, attention width `a`, MLP hidden `m`.
    pub fn new(d: usize, a: usize, m: usize, rng: &mut SeededRng, device: &Device) -> Self {
        Self {
            q: AdaptedLinear::new(d, a, rng, device),
            k: AdaptedLinear::new(d, a, rng, device),
            v: AdaptedLinear::new(d, a, rng, device),
            o: AdaptedLinear::new(a, d, rng, device),
            gate: AdaptedLinear::new(d, m, rng, device),
            up: AdaptedLinear::new(d, m, rng, device),
            down: AdaptedLinear::new(m, d, rng, device),
        }
    }

    /// The projections in q, k, v, o, gate, up, down order (mutable).
    pub fn all_mut(&mut self) -> [&mut AdaptedLinear; 7] {
        [
            &mut self.q,
            &mut self.k,
            &mut self.v,
            &mut self.o,
            &mut self.gate,
            &mut self.up,
            &mut self.down,
        ]
    }

    /// The projections in q, k, v, o, gate, up, down order.
    pub fn all(&self) -> [&AdaptedLinear; 7] {
        [
            &self.q, &self.k, &self.v, &self.o, &self.gate, &self.up, &self.down,
        ]
    }

    /// GeGLU MLP `down(gelu_tanh(gate(x)) · up(x))`.
    pub fn mlp(&self, x: Tensor<3>, ctx: &mut AdapterCtx) -> Tensor<3> {
        let g = gelu_tanh(self.gate.forward(x.clone(), ctx));
        let u = self.up.forward(x, ctx);
        self.down.forward(g.mul(u), ctx)
    }
}

/// `[b, t, h·hd]` → `[b, h, t, hd]`.
pub fn split_heads(x: Tensor<3>, heads: usize) -> Tensor<4> {
    let [b, t, w] = x.dims();
    x.reshape([b, t, heads, w / heads]).swap_dims(1, 2)
}

/// Scaled dot-product attention with an additive key mask `[b, 1, 1, tk]`; returns `[b, tq, h·hd]`.
pub fn attention(q: Tensor<4>, k: Tensor<4>, v: Tensor<4>, key_mask: Tensor<4>) -> Tensor<3> {
    let [b, h, tq, hd] = q.dims();
    let scores = q
        .matmul(k.swap_dims(2, 3))
        .mul_scalar(1.0 / (hd as f32).sqrt())
        + key_mask;
    let out = softmax(scores, 3).matmul(v);
    out.swap_dims(1, 2).reshape([b, tq, h * hd])
}

/// Sin-cos embedding of flow time (π0: `min_period 4e-3`, `max_period 4.0`); `tau: [b]` → `[b, width]`.
pub fn posemb_sincos(tau: Tensor<1>, width: usize) -> Tensor<2> {
    let [b] = tau.dims();
    let half = width / 2;
    let device = tau.device();
    let (min_p, max_p) = (4e-3f64, 4.0f64);
    let freqs: Vec<f32> = (0..half)
        .map(|i| {
            let frac = if half > 1 {
                i as f64 / (half - 1) as f64
            } else {
                0.0
            };
            let period = min_p * (max_p / min_p).powf(frac);
            (2.0 * std::f64::consts::PI / period) as f32
        })
        .collect();
    let f = Tensor::<2>::from_data(TensorData::new(freqs, [1, half]), &device);
    let arg = tau.reshape([b, 1]).mul(f);
    Tensor::cat(vec![arg.clone().sin(), arg.cos()], 1)
}

/// `σ(x) = 1 / (1 + e^{−x})` through `exp` (the flex backend's `exp` is several times faster than
/// its `tanh`/`sigmoid`); the exponent is clamped to ±80 so neither value nor gradient overflows.
pub fn sigmoid_fast<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.neg().clamp(-80.0, 80.0).exp().add_scalar(1.0).recip()
}

/// `tanh(x) = 2σ(2x) − 1`.
pub fn tanh_fast<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    sigmoid_fast(x.mul_scalar(2.0))
        .mul_scalar(2.0)
        .sub_scalar(1.0)
}

/// Tanh-approximated GELU (Gemma's `gelu_tanh`), written with the identity
/// `0.5 (1 + tanh(u)) = σ(2u)`: `x · σ(2 √(2/π) (x + 0.044715 x³))`.
pub fn gelu_tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    const K: f32 = 1.595_769; // 2·sqrt(2/π)
    let inner = x.clone() + x.clone().powi_scalar(3).mul_scalar(0.044715);
    x.mul(sigmoid_fast(inner.mul_scalar(K)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::model_io::host_vec;

    #[test]
    fn fast_activations_match_burn() {
        let dev = Device::flex();
        let v: Vec<f32> = (-120..=120).map(|i| i as f32 * 0.25).collect();
        let n = v.len();
        let x = Tensor::<1>::from_data(TensorData::new(v, [n]), &dev);
        let close = |a: Tensor<1>, b: Tensor<1>, tol: f32| {
            let (a, b) = (host_vec(a), host_vec(b));
            a.iter()
                .zip(&b)
                .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
        };
        assert!(close(
            gelu_tanh(x.clone()),
            burn::tensor::activation::gelu_approximate(x.clone()),
            1e-5
        ));
        assert!(close(
            sigmoid_fast(x.clone()),
            burn::tensor::activation::sigmoid(x.clone()),
            1e-6
        ));
        assert!(close(tanh_fast(x.clone()), x.clone().tanh(), 1e-5));
        // Gradients stay finite at the clamp.
        let dad = Device::flex().autodiff();
        let xa = Tensor::<1>::from_floats([-200.0, -50.0, 0.0, 50.0, 200.0], &dad).require_grad();
        let g = gelu_tanh(xa.clone()).sum().backward();
        assert!(host_vec(xa.grad(&g).unwrap()).iter().all(|v| v.is_finite()));
    }
}
