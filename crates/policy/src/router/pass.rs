//! A router pass in two halves ([`Router::start`], [`RouterStarted::finish`]), so that the fused
//! recurrence can run on a helper thread beside the prefix transformer
//! ([`crate::kernels::router_overlap`]).

use super::{Router, RouterOutput};
use crate::model::layers::sigmoid_fast;
use burn::tensor::Tensor;
use burn::tensor::activation::silu;

impl Router {
    /// [`forward`](Self::forward) in two halves; with `overlap`, the fused recurrence is started
    /// on a helper thread ([`crate::kernels::router_overlap::start_last_state`]) and the caller does
    /// other work before [`RouterStarted::finish`], which gives the same output (values, graph and
    /// gradients). Without `overlap`, or where the fused op does not run, the recurrence runs
    /// here and `finish` applies the heads.
    pub fn start(
        &self,
        pool: Tensor<2>,
        state: Option<Tensor<2>>,
        features: Tensor<3>,
        dropout: Option<Tensor<3>>,
        overlap: bool,
    ) -> RouterStarted<'_> {
        self.begin(pool, state, features, dropout, true, overlap)
    }

    pub(super) fn run(
        &self,
        pool: Tensor<2>,
        state: Option<Tensor<2>>,
        features: Tensor<3>,
        dropout: Option<Tensor<3>>,
        allow_fused: bool,
    ) -> RouterOutput {
        self.begin(pool, state, features, dropout, allow_fused, false)
            .finish(None)
    }

    fn begin(
        &self,
        pool: Tensor<2>,
        state: Option<Tensor<2>>,
        features: Tensor<3>,
        dropout: Option<Tensor<3>>,
        allow_fused: bool,
        overlap: bool,
    ) -> RouterStarted<'_> {
        use crate::kernels::router_op::{RouterInputs, fused_last_state};
        use crate::kernels::router_overlap::start_last_state;
        let mut c = self.prefix_proj.forward(pool);
        if let (Some(sp), Some(s)) = (&self.state_proj, state) {
            c = c + sp.forward(s);
        }
        let c = silu(c);
        let [b, hdim] = c.dims();
        let biases = (
            &self.action_proj.bias,
            &self.gru.input.bias,
            &self.gru.hidden.bias,
        );
        let composed = |features: Tensor<3>, c: Tensor<2>, dropout: Option<Tensor<3>>| {
            let mut x = self.action_proj.forward(features) + c.reshape([b, 1, hdim]);
            if let Some(m) = dropout {
                x = x.mul(m);
            }
            self.gru.last_state(x)
        };
        let state = match biases {
            (Some(b_p), Some(b_i), Some(b_h)) if allow_fused => {
                let inputs = RouterInputs {
                    features: features.clone(),
                    p: self.action_proj.weight.val(),
                    b_p: b_p.val(),
                    c: c.clone(),
                    mask: dropout.clone(),
                    w_i: self.gru.input.weight.val(),
                    b_i: b_i.val(),
                    w_h: self.gru.hidden.weight.val(),
                    b_h: b_h.val(),
                    after: None,
                };
                let ready = if overlap {
                    match start_last_state(Box::new(inputs)) {
                        Ok(p) => {
                            return RouterStarted {
                                router: self,
                                b,
                                state: LastState::Pending(p),
                            };
                        }
                        Err(inputs) => fused_last_state(*inputs),
                    }
                } else {
                    fused_last_state(inputs)
                };
                ready.unwrap_or_else(|| composed(features, c, dropout))
            }
            _ => composed(features, c, dropout),
        };
        RouterStarted {
            router: self,
            b,
            state: LastState::Ready(state),
        }
    }

    /// The heads on the GRU's last state `h: [b, hidden]`.
    fn heads(&self, h: Tensor<2>, b: usize) -> RouterOutput {
        let p_logit = self.p_head.forward(h.clone()).reshape([b]);
        let e_logit = self.e_head.forward(h).reshape([b]);
        RouterOutput {
            p: sigmoid_fast(p_logit.clone()),
            e: sigmoid_fast(e_logit.clone()),
            p_logit,
            e_logit,
        }
    }
}

/// The GRU's last state, computed or being computed on a helper thread.
enum LastState {
    Ready(Tensor<2>),
    Pending(crate::kernels::router_overlap::PendingLastState),
}

/// A router pass begun by [`Router::start`].
pub struct RouterStarted<'a> {
    router: &'a Router,
    b: usize,
    state: LastState,
}

impl RouterStarted<'_> {
    /// Waits for the recurrence (if it runs on a helper thread) and applies the heads. `after`:
    /// the ordering parent of the overlapped op (see [`crate::kernels::router_overlap`]), a
    /// tensor of the last prefix layer; ignored when nothing overlaps.
    pub fn finish(self, after: Option<Tensor<4>>) -> RouterOutput {
        let h = match self.state {
            LastState::Ready(h) => h,
            LastState::Pending(p) => match p.finish(after) {
                Ok(h) => h,
                // The fused path was switched off in between: the composed ops.
                Err(r) => {
                    let [b, hdim] = r.c.dims();
                    let mut x =
                        self.router.action_proj.forward(r.features) + r.c.reshape([b, 1, hdim]);
                    if let Some(m) = r.mask {
                        x = x.mul(m);
                    }
                    self.router.gru.last_state(x)
                }
            },
        };
        self.router.heads(h, self.b)
    }
}
