//! The descriptor router (paper Sec. 3.4, App. A.4) and its action history.
//!
//! Inputs: the masked mean of the prefix *embeddings* (pre-transformer, as in the public code),
//! optionally the normalised state (public code, behind `router_state_input`), and a 30-step
//! history (6 past chunks × first 5 executed actions; chunks start `execute_steps` apart) of
//! normalised actions with 23 features per
//! step: action (7), first difference (7), second difference (7), gripper (1), |gripper change| (1).
//! Differences run across chunk boundaries; rows before the first step are 0 (`Δa_0 = 0`,
//! `Δ²a_0 = Δ²a_1 = 0`). Fusion: `x_k = action_proj(f_k) + SiLU(prefix_proj(pool) [+ state_proj(s)])`,
//! dropout 0.1 in training, a 1-layer GRU, and two sigmoid heads read at the last step.

mod pass;
pub mod weak_targets;

pub use pass::RouterStarted;

use crate::model::layers::dense;
use crate::util::rng::SeededRng;
use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor};
use std::collections::VecDeque;

/// Features per history step.
pub const HISTORY_FEATURES: usize = 23;

/// Per-step router features of a left-padded history `[T][7]` → `T × 23` floats.
pub fn history_features(history: &[[f32; 7]]) -> Vec<f32> {
    let t_len = history.len();
    let mut out = Vec::with_capacity(t_len * HISTORY_FEATURES);
    for t in 0..t_len {
        let a = &history[t];
        let d1 = |k: usize, t: usize| {
            if t == 0 {
                0.0
            } else {
                history[t][k] - history[t - 1][k]
            }
        };
        out.extend_from_slice(a);
        for k in 0..7 {
            out.push(d1(k, t));
        }
        for k in 0..7 {
            out.push(if t < 2 { 0.0 } else { d1(k, t) - d1(k, t - 1) });
        }
        out.push(a[6]);
        out.push(d1(6, t).abs());
    }
    out
}

/// Offline history for training at dataset step `t`: what the online [`ActionHistory`] holds when
/// a chunk is predicted at `t`. Chunks start `executed` steps apart (`t − executed`,
/// `t − 2·executed`, …), and of each of the last `chunks` chunks the first `kept` executed
/// dataset actions are taken; steps before the episode start are zeros (left padding). Never
/// reads the target chunk (`≥ t`). With `executed == kept` this is the `chunks · kept` actions
/// just before `t`.
pub fn offline_history(
    actions_normalised: &[[f32; 7]],
    t: usize,
    chunks: usize,
    kept: usize,
    executed: usize,
) -> Vec<[f32; 7]> {
    assert!(
        kept <= executed,
        "offline_history: kept steps must have been executed"
    );
    let mut h = vec![[0.0f32; 7]; chunks * kept];
    for c in 0..chunks {
        // Slot c holds the chunk that started (chunks − c) replans before t.
        let back = (chunks - c) * executed;
        for j in 0..kept {
            if let Some(i) = (t + j).checked_sub(back)
                && i < t
            {
                h[c * kept + j] = actions_normalised[i];
            }
        }
    }
    h
}

/// Online history for closed-loop use: push the executed prefix of each chunk (normalised), reset
/// at each episode start. Keeps the last `chunks` chunk prefixes of `chunk_prefix` steps each.
#[derive(Clone, Debug)]
pub struct ActionHistory {
    chunks: VecDeque<Vec<[f32; 7]>>,
    max_chunks: usize,
    chunk_prefix: usize,
}

impl ActionHistory {
    /// An empty history (all-zero window).
    pub fn new(max_chunks: usize, chunk_prefix: usize) -> Self {
        Self {
            chunks: VecDeque::new(),
            max_chunks,
            chunk_prefix,
        }
    }

    /// Clears the history (call at every episode start).
    pub fn reset(&mut self) {
        self.chunks.clear();
    }

    /// Records the executed prefix of a chunk (only the first `chunk_prefix` steps are kept;
    /// a shorter prefix is right-aligned within its slot, zero-padded on the left).
    pub fn push_executed(&mut self, executed: &[[f32; 7]]) {
        let n = executed.len().min(self.chunk_prefix);
        let mut slot = vec![[0.0f32; 7]; self.chunk_prefix];
        slot[self.chunk_prefix - n..].copy_from_slice(&executed[..n]);
        self.chunks.push_back(slot);
        while self.chunks.len() > self.max_chunks {
            self.chunks.pop_front();
        }
    }

    /// The `[chunks × chunk_prefix][7]` window, missing chunks left-padded with zeros.
    pub fn window(&self) -> Vec<[f32; 7]> {
        let mut w = vec![[0.0f32; 7]; (self.max_chunks - self.chunks.len()) * self.chunk_prefix];
        for c in &self.chunks {
            w.extend_from_slice(c);
        }
        w
    }
}

/// A GRU layer (PyTorch gate convention, `h0 = 0`): `r = σ(W_ir x + W_hr h)`,
/// `z = σ(W_iz x + W_hz h)`, `n = tanh(W_in x + r ⊙ (W_hn h))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
#[derive(Module, Debug)]
pub struct Gru {
    /// Input weights for (r, z, n).
    pub input: Linear,
    /// Hidden weights for (r, z, n).
    pub hidden: Linear,
}

impl Gru {
    /// A new GRU with input and hidden size `h`.
    pub fn new(d_in: usize, h: usize, rng: &mut SeededRng, device: &Device) -> Self {
        Self {
            input: dense(d_in, 3 * h, rng, device),
            hidden: dense(h, 3 * h, rng, device),
        }
    }

    /// Last hidden state of `x: [b, t, d_in]` → `[b, h]` (composed tensor ops; the router runs
    /// the fused op of [`crate::kernels::router_op`] instead on the CPU backend).
    pub fn last_state(&self, x: Tensor<3>) -> Tensor<2> {
        // [b, t, 3h], input projection of all steps at once
        self.last_state_composed(self.input.forward(x))
    }

    /// The recurrence as composed tensor ops (any backend), from the input projection `gx`.
    pub fn last_state_composed(&self, gx: Tensor<3>) -> Tensor<2> {
        let [b, t, _] = gx.dims();
        let h3 = gx.dims()[2];
        let hd = h3 / 3;
        let mut h = Tensor::<2>::zeros([b, hd], &gx.device());
        for gxk in gx.chunk(t, 1) {
            let gxk = gxk.reshape([b, h3]);
            let gh = self.hidden.forward(h.clone());
            let rz = burn::tensor::activation::sigmoid(
                gxk.clone().slice([0..b, 0..2 * hd]) + gh.clone().slice([0..b, 0..2 * hd]),
            );
            let r = rz.clone().slice([0..b, 0..hd]);
            let z = rz.slice([0..b, hd..2 * hd]);
            let n = burn::tensor::activation::tanh(
                gxk.slice([0..b, 2 * hd..h3]) + r.mul(gh.slice([0..b, 2 * hd..h3])),
            );
            // (1 − z) ⊙ n + z ⊙ h = n + z ⊙ (h − n)
            h = n.clone() + z.mul(h - n);
        }
        h
    }
}

/// Router output: descriptors and their logits, each `[b]`.
#[derive(Clone, Debug)]
pub struct RouterOutput {
    /// P̂ ∈ (0, 1).
    pub p: Tensor<1>,
    /// Ê ∈ (0, 1).
    pub e: Tensor<1>,
    /// Logit of P̂.
    pub p_logit: Tensor<1>,
    /// Logit of Ê (used for a stable BCE).
    pub e_logit: Tensor<1>,
}

/// The router `h_φ`.
#[derive(Module, Debug)]
pub struct Router {
    /// Prefix-summary projection.
    pub prefix_proj: Linear,
    /// State projection (public-code variant only).
    pub state_proj: Option<Linear>,
    /// History-feature projection.
    pub action_proj: Linear,
    /// Temporal GRU.
    pub gru: Gru,
    /// P head.
    pub p_head: Linear,
    /// E head.
    pub e_head: Linear,
}

impl Router {
    /// A new router.
    pub fn new(
        prefix_width: usize,
        state_dim: Option<usize>,
        hidden: usize,
        rng: &mut SeededRng,
        device: &Device,
    ) -> Self {
        Self {
            prefix_proj: dense(prefix_width, hidden, rng, device),
            state_proj: state_dim.map(|s| dense(s, hidden, rng, device)),
            action_proj: dense(HISTORY_FEATURES, hidden, rng, device),
            gru: Gru::new(hidden, hidden, rng, device),
            p_head: dense(hidden, 1, rng, device),
            e_head: dense(hidden, 1, rng, device),
        }
    }

    /// `pool: [b, d_p]`, `state: [b, s]`, `features: [b, t, 23]`, optional dropout keep-mask
    /// (already scaled by `1/(1-p)`) `[b, t, hidden]`. On the CPU backend the history projection,
    /// dropout and GRU run as one fused op ([`crate::kernels::router_op`]); elsewhere as
    /// [`forward_composed`](Self::forward_composed).
    pub fn forward(
        &self,
        pool: Tensor<2>,
        state: Option<Tensor<2>>,
        features: Tensor<3>,
        dropout: Option<Tensor<3>>,
    ) -> RouterOutput {
        self.run(pool, state, features, dropout, true)
    }

    /// The same maths as composed tensor ops on any backend (the reference for the fused op).
    pub fn forward_composed(
        &self,
        pool: Tensor<2>,
        state: Option<Tensor<2>>,
        features: Tensor<3>,
        dropout: Option<Tensor<3>>,
    ) -> RouterOutput {
        self.run(pool, state, features, dropout, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_and_history_windows() {
        let h = vec![
            [0.0; 7],
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0],
            [3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        ];
        let f = history_features(&h);
        assert_eq!(f.len(), 3 * 23);
        let row2 = &f[46..69];
        assert_eq!(row2[0], 3.0);
        assert_eq!(row2[7], 2.0); // Δ
        assert_eq!(row2[14], 1.0); // Δ²: 2 - 1
        assert_eq!(row2[21], 1.0); // gripper
        assert_eq!(row2[22], 2.0); // |Δg|
        assert!(
            f[14..21].iter().all(|&v| v == 0.0) && f[14 + 23..21 + 23].iter().all(|&v| v == 0.0)
        );

        let acts: Vec<[f32; 7]> = (0..8).map(|i| [i as f32; 7]).collect();
        let off = offline_history(&acts, 3, 1, 5, 5);
        assert_eq!(off[0], [0.0; 7]);
        assert_eq!(off[2], [0.0; 7]);
        assert_eq!(off[4], [2.0; 7]);

        let mut on = ActionHistory::new(2, 2);
        assert_eq!(on.window(), vec![[0.0; 7]; 4]);
        on.push_executed(&acts[1..4]);
        on.push_executed(&acts[4..6]);
        on.push_executed(&acts[6..8]);
        assert_eq!(on.window(), vec![[4.0; 7], [5.0; 7], [6.0; 7], [7.0; 7]]);
        on.reset();
        assert_eq!(on.window(), vec![[0.0; 7]; 4]);
    }

    /// The real-world setting of the paper (H = 50, 10 executed per chunk, 5 kept): the offline
    /// history at every replanning step equals the online one fed with the executed actions, and
    /// differs from the `30 actions before t` window that is only right when executed == kept.
    #[test]
    fn offline_history_equals_online_when_executed_differs_from_kept() {
        let (chunks, kept, executed, horizon) = (6, 5, 10, 50);
        let acts: Vec<[f32; 7]> = (0..230)
            .map(|i| std::array::from_fn(|k| (i * 7 + k) as f32 * 0.01 + 1.0))
            .collect();
        let mut online = ActionHistory::new(chunks, kept);
        let mut differs = 0;
        for t in (0..acts.len() - horizon).step_by(executed) {
            let off = offline_history(&acts, t, chunks, kept, executed);
            assert_eq!(off, online.window(), "t = {t}");
            if off != offline_history(&acts, t, 1, chunks * kept, chunks * kept) {
                differs += 1;
            }
            // The loop executes the first `executed` steps of the chunk predicted at t.
            online.push_executed(&acts[t..t + executed]);
        }
        assert!(differs > 10, "the contiguous window should differ here");
        // At t = 70 the slots hold steps 10..15, 20..25, …, 60..65.
        let off = offline_history(&acts, 70, chunks, kept, executed);
        assert_eq!(off[0], acts[10]);
        assert_eq!(off[4], acts[14]);
        assert_eq!(off[29], acts[64]);
    }

    #[test]
    fn gru_matches_a_host_reference() {
        use crate::util::model_io::host_vec;
        let dev = Device::flex();
        let mut rng = SeededRng::new(1);
        let (b, t, d, h) = (2, 4, 3, 5);
        let gru = Gru::new(d, h, &mut rng, &dev);
        let x = rng.normal_tensor([b, t, d], 1.0, &dev);
        let got = host_vec(gru.last_state(x.clone()));
        let (wi, bi) = (
            host_vec(gru.input.weight.val()),
            host_vec(gru.input.bias.as_ref().unwrap().val()),
        );
        let (wh, bh) = (
            host_vec(gru.hidden.weight.val()),
            host_vec(gru.hidden.bias.as_ref().unwrap().val()),
        );
        let xv = host_vec(x);
        let sig = |v: f32| 1.0 / (1.0 + (-v).exp());
        for bi_ in 0..b {
            let mut hs = vec![0.0f32; h];
            for k in 0..t {
                let xk = &xv[(bi_ * t + k) * d..(bi_ * t + k + 1) * d];
                let gx: Vec<f32> = (0..3 * h)
                    .map(|j| bi[j] + (0..d).map(|i| xk[i] * wi[i * 3 * h + j]).sum::<f32>())
                    .collect();
                let gh: Vec<f32> = (0..3 * h)
                    .map(|j| bh[j] + (0..h).map(|i| hs[i] * wh[i * 3 * h + j]).sum::<f32>())
                    .collect();
                hs = (0..h)
                    .map(|j| {
                        let r = sig(gx[j] + gh[j]);
                        let z = sig(gx[h + j] + gh[h + j]);
                        let n = (gx[2 * h + j] + r * gh[2 * h + j]).tanh();
                        (1.0 - z) * n + z * hs[j]
                    })
                    .collect();
            }
            for j in 0..h {
                assert!(
                    (got[bi_ * h + j] - hs[j]).abs() < 1e-5,
                    "{} vs {}",
                    got[bi_ * h + j],
                    hs[j]
                );
            }
        }
    }

    #[test]
    fn fused_router_matches_composed_values_and_gradients() {
        use crate::util::model_io::{host_vec, list_params};
        let dev = Device::flex().autodiff();
        // h = 32 also runs the in-place kernel of the GRU backward (widths multiple of 32).
        for (state_input, h) in [(false, 7), (true, 7), (false, 32)] {
            let mut rng = SeededRng::new(3);
            // 19 samples: one full fused chunk and a partial one.
            let (b, t, dp, s) = (19, 6, 9, 4);
            let router = Router::new(dp, state_input.then_some(s), h, &mut rng, &dev);
            let pool = rng.normal_tensor([b, dp], 1.0, &dev);
            let state = rng.normal_tensor([b, s], 1.0, &dev);
            let feats = rng.normal_tensor([b, t, HISTORY_FEATURES], 1.0, &dev);
            let keep: Vec<f32> = (0..b * t * h)
                .map(|_| if rng.uniform() < 0.9 { 1.0 / 0.9 } else { 0.0 })
                .collect();
            let mask = Tensor::<3>::from_data(burn::tensor::TensorData::new(keep, [b, t, h]), &dev);
            let cp = rng.normal_tensor([b], 1.0, &dev);
            let ce = rng.normal_tensor([b], 1.0, &dev);
            for m in [Some(mask.clone()), None] {
                let run = |fused: bool| {
                    let args = (pool.clone(), Some(state.clone()), feats.clone(), m.clone());
                    let out = if fused {
                        router.forward(args.0, args.1, args.2, args.3)
                    } else {
                        router.forward_composed(args.0, args.1, args.2, args.3)
                    };
                    let loss = out.p_logit.clone().mul(cp.clone()).sum()
                        + out.e_logit.clone().mul(ce.clone()).sum();
                    let grads = loss.backward();
                    let mut g = Vec::new();
                    struct V<'a>(&'a burn::tensor::Gradients, &'a mut Vec<Vec<f32>>);
                    impl burn::module::ModuleVisitor for V<'_> {
                        fn visit_float<const D: usize>(
                            &mut self,
                            p: &burn::module::Param<Tensor<D>>,
                        ) {
                            self.1
                                .push(host_vec(p.val().grad(self.0).expect("gradient")));
                        }
                    }
                    router.visit(&mut V(&grads, &mut g));
                    (host_vec(out.p_logit), host_vec(out.e_logit), g)
                };
                let (f, c) = (run(true), run(false));
                let close = |name: &str, a: &[f32], b: &[f32]| {
                    assert_eq!(a.len(), b.len(), "{name}");
                    for (i, (x, y)) in a.iter().zip(b).enumerate() {
                        assert!(
                            (x - y).abs() < 2e-5 * (1.0 + y.abs()),
                            "{name}[{i}]: {x} vs {y} (state {state_input})"
                        );
                    }
                };
                close("p logit", &f.0, &c.0);
                close("e logit", &f.1, &c.1);
                let names = list_params(&router);
                assert_eq!(f.2.len(), names.len());
                for ((a, b), n) in f.2.iter().zip(&c.2).zip(&names) {
                    close(&n.path, a, b);
                }
                // Bitwise repeatable.
                assert_eq!(run(true).2, f.2);
            }
        }
    }
}
