//! The router's GRU recurrence as one fused Burn operation on the CPU (`flex`) backend, with a
//! hand-written backward pass ([`crate::gru_kernel`]).
//!
//! The composed GRU records ~17 tensor ops per time step in the autodiff graph (~500 for the
//! router's 30 steps, twice that in the backward pass); this op records one, input projection
//! included. It is a Burn backend
//! extension implemented for `Flex` and `Autodiff<Flex>`; on other devices (`cuda`, `wgpu`)
//! [`fused_last_state`] returns `None` and the caller runs the composed ops.

use crate::gru_kernel::{self, GruDims, GruTape};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, DispatchDevice, Flex, backend_extension};
use burn::tensor::{Device, Tensor, TensorData};
use std::sync::Arc;

/// The fused GRU extension: last hidden state of `x: [b, t, d_in]` with input weight
/// `w_i: [d_in, 3h]`, input bias `b_i: [3h]`, hidden weight `w_h: [h, 3h]`, hidden bias
/// `b_h: [3h]` → `[b, h]`.
#[backend_extension(Flex, Autodiff)]
pub trait GruBackend: Backend {
    /// Runs the input projection and the recurrence; returns the last hidden state.
    fn gru_last_state(
        x: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

fn host(t: &FloatTensor<Flex>) -> Vec<f32> {
    match t.as_slice::<f32>() {
        Some(s) => s.to_vec(),
        None => t
            .to_contiguous()
            .as_slice::<f32>()
            .map(<[f32]>::to_vec)
            .unwrap_or_else(|| {
                t.clone()
                    .into_data()
                    .try_into_vec::<f32>()
                    .expect("fused GRU: f32 tensor")
            }),
    }
}

fn dims_of(
    x: &FloatTensor<Flex>,
    w_i: &FloatTensor<Flex>,
    w_h: &FloatTensor<Flex>,
) -> (GruDims, usize) {
    let s = x.layout().shape();
    let (wi, wh) = (w_i.layout().shape(), w_h.layout().shape());
    assert_eq!(s.num_dims(), 3, "fused GRU: x must be [b, t, d_in]");
    assert_eq!(wh[1], 3 * wh[0], "fused GRU: w_h must be [h, 3h]");
    assert_eq!(
        (wi[0], wi[1]),
        (s[2], wh[1]),
        "fused GRU: w_i must be [d_in, 3h]"
    );
    (
        GruDims {
            batch: s[0],
            steps: s[1],
            hidden: wh[0],
        },
        s[2],
    )
}

fn from_host(v: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Flex> {
    FloatTensor::<Flex>::from_data(TensorData::new(v, shape))
}

/// What the backward pass needs: shapes, the forward activations, `x`, `W_i` and `W_h`.
#[derive(Debug)]
struct Tape {
    d: GruDims,
    d_in: usize,
    gru: GruTape,
    x: Vec<f32>,
    w_i: Vec<f32>,
    w_h: Vec<f32>,
}

type Inputs<'a> = [&'a FloatTensor<Flex>; 5];

fn run_forward(inp: Inputs, tape: bool) -> (FloatTensor<Flex>, Option<Tape>) {
    let [x, w_i, b_i, w_h, b_h] = inp;
    let (d, d_in) = dims_of(x, w_i, w_h);
    let (xv, wi, wh) = (host(x), host(w_i), host(w_h));
    let gx = gru_kernel::input_projection(d.batch * d.steps, d_in, &xv, &wi, &host(b_i));
    let (h, tp) = gru_kernel::forward(d, &gx, &wh, &host(b_h), tape);
    (
        from_host(h, vec![d.batch, d.hidden]),
        tp.map(|gru| Tape {
            d,
            d_in,
            gru,
            x: xv,
            w_i: wi,
            w_h: wh,
        }),
    )
}

impl GruBackend for Flex {
    fn gru_last_state(
        x: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        run_forward([&x, &w_i, &b_i, &w_h, &b_h], false).0
    }
}

#[derive(Clone, Debug)]
struct Saved(Arc<Tape>);

#[derive(Debug)]
struct GruBackward;

impl Backward<Flex, 5> for GruBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 5>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [n_x, n_wi, n_bi, n_wh, n_bh] = ops.parents.map(|n| n.map(|n| n.id));
        let dh = grads.consume::<Flex>(&ops.node);
        let t = &*ops.state.0;
        let (d, g) = (t.d, 3 * t.d.hidden);
        let rec = gru_kernel::backward(d, &t.gru, &t.w_h, &host(&dh));
        let (dx, dwi, dbi) =
            gru_kernel::input_projection_backward(d.batch * d.steps, t.d_in, &t.x, &t.w_i, &rec.gx);
        let mut put = |id: Option<NodeId>, v, shape| {
            if let Some(id) = id {
                grads.register::<Flex>(id, from_host(v, shape));
            }
        };
        put(n_x, dx, vec![d.batch, d.steps, t.d_in]);
        put(n_wi, dwi, vec![t.d_in, g]);
        put(n_bi, dbi, vec![g]);
        put(n_wh, rec.w_h, vec![d.hidden, g]);
        put(n_bh, rec.b_h, vec![g]);
    }
}

impl<C: CheckpointStrategy> GruBackend for Autodiff<Flex, C> {
    fn gru_last_state(
        x: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let inp = [
            x.primitive(),
            w_i.primitive(),
            b_i.primitive(),
            w_h.primitive(),
            b_h.primitive(),
        ];
        match GruBackward
            .prepare::<C>([x.node(), w_i.node(), b_i.node(), w_h.node(), b_h.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (h, tape) = run_forward(inp, true);
                prep.finish(Saved(Arc::new(tape.expect("tape requested"))), h)
            }
            OpsKind::UnTracked(prep) => prep.finish(run_forward(inp, false).0),
        }
    }
}

/// Whether `device` runs on the flex CPU backend (with or without autodiff).
pub fn is_flex(device: &Device) -> bool {
    matches!(
        device.as_dispatch().clone().inner(),
        DispatchDevice::Flex(_)
    )
}

/// The fused GRU (see [`GruBackend`]), or `None` on devices it is not implemented for.
pub fn fused_last_state(
    x: Tensor<3>,
    w_i: Tensor<2>,
    b_i: Tensor<1>,
    w_h: Tensor<2>,
    b_h: Tensor<1>,
) -> Option<Tensor<2>> {
    if !is_flex(&x.device()) {
        return None;
    }
    Some(Tensor::from_dispatch(
        <Dispatch as GruBackend>::gru_last_state(
            x.into_dispatch(),
            w_i.into_dispatch(),
            b_i.into_dispatch(),
            w_h.into_dispatch(),
            b_h.into_dispatch(),
        ),
    ))
}
