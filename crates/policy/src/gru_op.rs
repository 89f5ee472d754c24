//! The router's GRU recurrence as one fused Burn operation on the CPU (`flex`) backend, with a
//! hand-written backward pass ([`crate::gru_kernel`]).
//!
//! The composed GRU records ~17 tensor ops per time step in the autodiff graph (~500 for the
//! router's 30 steps, twice that in the backward pass); this op records one. It is a Burn backend
//! extension implemented for `Flex` and `Autodiff<Flex>`; on other devices (`cuda`, `wgpu`)
//! [`fused_last_state`] returns `None` and the caller runs the composed ops.

use crate::gru_kernel::{self, GruDims, GruTape};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::Autodiff;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::tensor::{Device, Tensor, TensorData};
use std::sync::Arc;

/// The fused GRU extension: last hidden state of `gx: [b, t, 3h]` (input projection with bias),
/// hidden weight `w_h: [h, 3h]`, hidden bias `b_h: [3h]` → `[b, h]`.
#[backend_extension(Flex, Autodiff)]
pub trait GruBackend: Backend {
    /// Runs the recurrence and returns the last hidden state.
    fn gru_last_state(
        gx: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

fn host(t: &FloatTensor<Flex>) -> Vec<f32> {
    match t.as_slice::<f32>() {
        Some(s) => s.to_vec(),
        None => t.to_contiguous().as_slice::<f32>().map(<[f32]>::to_vec).unwrap_or_else(|| {
            t.clone()
                .into_data()
                .try_into_vec::<f32>()
                .expect("fused GRU: f32 tensor")
        }),
    }
}

fn dims_of(gx: &FloatTensor<Flex>, w_h: &FloatTensor<Flex>) -> GruDims {
    let s = gx.layout().shape();
    let w = w_h.layout().shape();
    assert_eq!(s.num_dims(), 3, "fused GRU: gx must be [b, t, 3h]");
    assert_eq!(w[1], 3 * w[0], "fused GRU: w_h must be [h, 3h]");
    assert_eq!(s[2], w[1], "fused GRU: gx and w_h disagree on 3h");
    GruDims {
        batch: s[0],
        steps: s[1],
        hidden: w[0],
    }
}

fn from_host(v: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Flex> {
    FloatTensor::<Flex>::from_data(TensorData::new(v, shape))
}

fn run_forward(
    gx: &FloatTensor<Flex>,
    w_h: &FloatTensor<Flex>,
    b_h: &FloatTensor<Flex>,
    tape: bool,
) -> (FloatTensor<Flex>, Option<(GruDims, GruTape, Vec<f32>)>) {
    let d = dims_of(gx, w_h);
    let w = host(w_h);
    let (h, tp) = gru_kernel::forward(d, &host(gx), &w, &host(b_h), tape);
    (
        from_host(h, vec![d.batch, d.hidden]),
        tp.map(|tp| (d, tp, w)),
    )
}

impl GruBackend for Flex {
    fn gru_last_state(
        gx: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        run_forward(&gx, &w_h, &b_h, false).0
    }
}

/// What the backward pass needs: shapes, the forward activations and `W_h`.
#[derive(Clone, Debug)]
struct Saved(Arc<(GruDims, GruTape, Vec<f32>)>);

#[derive(Debug)]
struct GruBackward;

impl Backward<Flex, 3> for GruBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [n_gx, n_w, n_b] = ops.parents;
        let dh = grads.consume::<Flex>(&ops.node);
        let (d, tape, w) = &*ops.state.0;
        let g = gru_kernel::backward(*d, tape, w, &host(&dh));
        let gates = 3 * d.hidden;
        if let Some(n) = n_gx {
            grads.register::<Flex>(n.id, from_host(g.gx, vec![d.batch, d.steps, gates]));
        }
        if let Some(n) = n_w {
            grads.register::<Flex>(n.id, from_host(g.w_h, vec![d.hidden, gates]));
        }
        if let Some(n) = n_b {
            grads.register::<Flex>(n.id, from_host(g.b_h, vec![gates]));
        }
    }
}

impl<C: CheckpointStrategy> GruBackend for Autodiff<Flex, C> {
    fn gru_last_state(
        gx: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        match GruBackward
            .prepare::<C>([gx.node(), w_h.node(), b_h.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (h, saved) = run_forward(gx.primitive(), w_h.primitive(), b_h.primitive(), true);
                prep.finish(Saved(Arc::new(saved.expect("tape requested"))), h)
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(run_forward(gx.primitive(), w_h.primitive(), b_h.primitive(), false).0)
            }
        }
    }
}

/// Whether `device` runs on the flex CPU backend (with or without autodiff).
pub fn is_flex(device: &Device) -> bool {
    matches!(device.as_dispatch().clone().inner(), DispatchDevice::Flex(_))
}

/// The fused recurrence (see [`GruBackend`]), or `None` on devices it is not implemented for.
pub fn fused_last_state(gx: Tensor<3>, w_h: Tensor<2>, b_h: Tensor<1>) -> Option<Tensor<2>> {
    if !is_flex(&gx.device()) {
        return None;
    }
    Some(Tensor::from_dispatch(<Dispatch as GruBackend>::gru_last_state(
        gx.into_dispatch(),
        w_h.into_dispatch(),
        b_h.into_dispatch(),
    )))
}
