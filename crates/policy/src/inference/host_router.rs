//! The router at batch 1 on host `f32` slices, for closed-loop inference.
//!
//! Without dropout the history projection and the GRU input projection are both linear, so they
//! are folded once when the policy is loaded: `W_i (W_a f + b_a + c) + b_i =
//! (W_a W_i) f + (c W_i + b_a W_i + b_i)` (row layout). Per chunk this leaves one small product
//! for the per-chunk constant, 30 rows of `23 × 3h`, and the recurrence
//! ([`crate::kernels::gru_kernel::forward`]). Equal to [`crate::router::Router::forward`] up to rounding
//! (tested); the exact `exp` is used for the heads.

use crate::kernels::gru_kernel::{self, GruDims};
use crate::kernels::host_gemm::{View, matmul};
use crate::router::{HISTORY_FEATURES, Router};
use crate::util::model_io::host_vec;
use burn::nn::Linear;

/// Host copy of a linear layer (`w: [d_in, d_out]`, row layout).
struct HostLinear {
    d_in: usize,
    d_out: usize,
    w: Vec<f32>,
    b: Vec<f32>,
}

impl HostLinear {
    fn new(l: &Linear) -> Self {
        let [d_in, d_out] = l.weight.dims();
        Self {
            d_in,
            d_out,
            w: host_vec(l.weight.val()),
            b: l.bias
                .as_ref()
                .map(|b| host_vec(b.val()))
                .unwrap_or_else(|| vec![0.0; d_out]),
        }
    }

    /// `acc += x W` for one row `x`.
    fn accumulate(&self, x: &[f32], acc: &mut [f32]) {
        matmul(
            1,
            self.d_out,
            self.d_in,
            acc,
            true,
            View {
                data: x,
                rs: self.d_in,
                cs: 1,
            },
            View {
                data: &self.w,
                rs: self.d_out,
                cs: 1,
            },
        );
    }

    fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut y = self.b.clone();
        self.accumulate(x, &mut y);
        y
    }
}

/// The router's weights on the host, with the input projections folded (see the module docs).
pub struct HostRouter {
    hidden: usize,
    prefix_proj: HostLinear,
    state_proj: Option<HostLinear>,
    /// GRU input weights `W_i: [h, 3h]` (for the per-chunk conditioning term).
    w_i: HostLinear,
    /// `W_a W_i: [23, 3h]`.
    folded: Vec<f32>,
    /// `b_a W_i + b_i: [3h]`.
    folded_bias: Vec<f32>,
    w_h: Vec<f32>,
    b_h: Vec<f32>,
    p_head: HostLinear,
    e_head: HostLinear,
}

impl HostRouter {
    /// Copies and folds the weights of `router`.
    pub fn new(router: &Router) -> Self {
        let action = HostLinear::new(&router.action_proj);
        let w_i = HostLinear::new(&router.gru.input);
        let (h, g) = (w_i.d_in, w_i.d_out);
        let mut folded = vec![0.0f32; HISTORY_FEATURES * g];
        matmul(
            HISTORY_FEATURES,
            g,
            h,
            &mut folded,
            false,
            View {
                data: &action.w,
                rs: h,
                cs: 1,
            },
            View {
                data: &w_i.w,
                rs: g,
                cs: 1,
            },
        );
        let folded_bias = w_i.forward(&action.b);
        let hidden = HostLinear::new(&router.gru.hidden);
        Self {
            hidden: h,
            prefix_proj: HostLinear::new(&router.prefix_proj),
            state_proj: router.state_proj.as_ref().map(HostLinear::new),
            w_i,
            folded,
            folded_bias,
            w_h: hidden.w,
            b_h: hidden.b,
            p_head: HostLinear::new(&router.p_head),
            e_head: HostLinear::new(&router.e_head),
        }
    }

    /// `(P̂, Ê)` for one sample: the prefix summary `pool`, the normalised state (used only by
    /// the state-input variant) and the `[t × 23]` history features.
    pub fn descriptors(&self, pool: &[f32], state: &[f32], features: &[f32]) -> (f32, f32) {
        let g = 3 * self.hidden;
        let mut c = self.prefix_proj.forward(pool);
        if let Some(sp) = &self.state_proj {
            c.iter_mut().zip(&sp.b).for_each(|(c, b)| *c += b);
            sp.accumulate(state, &mut c);
        }
        for v in &mut c {
            *v /= 1.0 + (-*v).exp(); // SiLU
        }
        let mut constant = self.folded_bias.clone();
        self.w_i.accumulate(&c, &mut constant);
        let steps = features.len() / HISTORY_FEATURES;
        let mut gx = Vec::with_capacity(steps * g);
        for _ in 0..steps {
            gx.extend_from_slice(&constant);
        }
        matmul(
            steps,
            g,
            HISTORY_FEATURES,
            &mut gx,
            true,
            View {
                data: features,
                rs: HISTORY_FEATURES,
                cs: 1,
            },
            View {
                data: &self.folded,
                rs: g,
                cs: 1,
            },
        );
        let d = GruDims {
            batch: 1,
            steps,
            hidden: self.hidden,
        };
        let (h, _) = gru_kernel::forward(d, &gx, &self.w_h, &self.b_h, false);
        let sig = |v: f32| 1.0 / (1.0 + (-v).exp());
        (
            sig(self.p_head.forward(&h)[0]),
            sig(self.e_head.forward(&h)[0]),
        )
    }
}

/// The masked mean of one sample's prefix embeddings `[n, d]` with validity `[n]`.
pub fn prefix_summary(embeddings: &[f32], valid: &[f32]) -> Vec<f32> {
    let d = embeddings.len() / valid.len().max(1);
    let mut s = vec![0.0f32; d];
    for (row, &m) in embeddings.chunks_exact(d).zip(valid) {
        for (o, &v) in s.iter_mut().zip(row) {
            *o += v * m;
        }
    }
    let count = valid.iter().sum::<f32>().max(1.0);
    s.iter_mut().for_each(|v| *v /= count);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::VlaModel;
    use crate::util::rng::SeededRng;
    use burn::tensor::{Device, Tensor, TensorData};

    #[test]
    fn host_router_matches_the_tensor_router() {
        let dev = Device::flex();
        for state_input in [false, true] {
            let mut rng = SeededRng::new(21);
            let (dp, s, h, t) = (12, 5, 16, 30);
            let router = Router::new(dp, state_input.then_some(s), h, &mut rng, &dev);
            let host = HostRouter::new(&router);
            let emb: Vec<f32> = (0..7 * dp).map(|_| rng.uniform() * 2.0 - 1.0).collect();
            let valid = vec![1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0];
            let state: Vec<f32> = (0..s).map(|_| rng.uniform() - 0.5).collect();
            let history: Vec<[f32; 7]> = (0..t)
                .map(|k| {
                    let mut a = [0.0f32; 7];
                    if k >= 10 {
                        a.iter_mut().for_each(|v| *v = rng.uniform() * 2.0 - 1.0);
                    }
                    a
                })
                .collect();
            let feats = crate::router::history_features(&history);
            let (p, e) = host.descriptors(&prefix_summary(&emb, &valid), &state, &feats);

            let emb_t = Tensor::<3>::from_data(TensorData::new(emb, [1, 7, dp]), &dev);
            let valid_t = Tensor::<2>::from_data(TensorData::new(valid, [1, 7]), &dev);
            let pool = VlaModel::prefix_summary(&emb_t, &valid_t);
            let st = Tensor::<2>::from_data(TensorData::new(state, [1, s]), &dev);
            let ft = Tensor::<3>::from_data(TensorData::new(feats, [1, t, HISTORY_FEATURES]), &dev);
            let out = router.forward(pool, Some(st), ft, None);
            let (pt, et) = (host_vec(out.p)[0], host_vec(out.e)[0]);
            assert!(
                (p - pt).abs() < 1e-5,
                "P̂ {p} vs {pt} (state input {state_input})"
            );
            assert!(
                (e - et).abs() < 1e-5,
                "Ê {e} vs {et} (state input {state_input})"
            );
            assert!(p > 0.0 && p < 1.0 && e > 0.0 && e < 1.0);
        }
    }
}
