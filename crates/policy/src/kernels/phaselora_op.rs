//! The PhaseLoRA update `(c ⊙ x A) [B0; B_P; B_E; B_PE]` as one fused Burn operation on the CPU
//! (`flex`) backend, with a hand-written backward pass ([`crate::kernels::phaselora_kernel`]).
//!
//! Composed, one adapted layer records ~8 autodiff ops (two products, the coefficient broadcast,
//! reshapes, the concatenation) and moves the `[n, k r]` scaled activations through the graph;
//! this op records one. Its inputs are read in place from the flex tensors' storage (no host
//! copies; the backward keeps their handles). It is a Burn backend extension implemented for
//! `Flex` and `Autodiff<Flex>`; on other devices (`cuda`, `wgpu`) [`fused_delta`] returns `None`
//! and the adapter runs the composed ops.

use crate::kernels::flex_io::from_host;
use crate::kernels::phaselora_kernel::{self, DeltaDims, DeltaInputs, DeltaTape};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::tensor::Tensor;
use std::sync::Arc;

/// The fused PhaseLoRA delta: `x: [b, t, d_in]`, `a: [d_in, r]`, per-sample coefficients
/// `c: [b, k]` and the factors `B0, B1, B2, B3: [r, d_out]` (absent ones `[0, d_out]`; the `k`
/// present ones are stacked in order) → `(c ⊙ x A) [B0; ..]`, `[b, t, d_out]`.
#[backend_extension(Flex, Autodiff)]
pub trait PhaseLoraBackend: Backend {
    /// `(c ⊙ x A) B` per sample.
    fn phaselora_delta(
        x: FloatTensor<Self>,
        a: FloatTensor<Self>,
        c: FloatTensor<Self>,
        b0: FloatTensor<Self>,
        b1: FloatTensor<Self>,
        b2: FloatTensor<Self>,
        b3: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// Inputs of the op, in its argument order.
type Inputs<'a> = [&'a FloatTensor<Flex>; 7];

fn dims_of(inp: &Inputs) -> (DeltaDims, [bool; 4]) {
    let [x, a, c, ..] = inp;
    let (xs, as_, cs) = (x.layout().shape(), a.layout().shape(), c.layout().shape());
    assert_eq!(xs.num_dims(), 3, "fused PhaseLoRA: x must be [b, t, d_in]");
    let (rank, terms) = (as_[1], cs[1]);
    assert_eq!(as_[0], xs[2], "fused PhaseLoRA: A must be [d_in, r]");
    assert_eq!(cs[0], xs[0], "fused PhaseLoRA: c must be [b, k]");
    let d_out = inp[3].layout().shape()[1];
    let present = [3, 4, 5, 6].map(|i| inp[i].layout().shape()[0] != 0);
    for f in &inp[3..] {
        let s = f.layout().shape();
        assert!(
            (s[0] == rank || s[0] == 0) && s[1] == d_out,
            "fused PhaseLoRA: factors must be [r, d_out] or [0, d_out]"
        );
    }
    assert_eq!(
        present.iter().filter(|&&p| p).count(),
        terms,
        "fused PhaseLoRA: one coefficient per present factor"
    );
    (
        DeltaDims {
            batch: xs[0],
            tokens: xs[1],
            d_in: xs[2],
            rank,
            terms,
            d_out,
        },
        present,
    )
}

/// Inputs and activations kept for the backward pass. The inputs are the tensors themselves
/// (shared storage, not copies), read in place by the backward pass.
#[derive(Debug)]
struct Tape {
    d: DeltaDims,
    /// Which of `B0..B3` were given.
    present: [bool; 4],
    x: FloatTensor<Flex>,
    a: FloatTensor<Flex>,
    c: FloatTensor<Flex>,
    /// The present factors, in order.
    b: Vec<FloatTensor<Flex>>,
    act: DeltaTape,
}

/// `t` itself when its elements can be read in place as a row-major `f32` slice, else a
/// contiguous copy.
fn readable(t: &FloatTensor<Flex>) -> FloatTensor<Flex> {
    if t.as_slice::<f32>().is_some() {
        t.clone()
    } else {
        t.to_contiguous()
    }
}

/// The row-major elements of a tensor returned by [`readable`].
fn slice(t: &FloatTensor<Flex>) -> &[f32] {
    t.as_slice::<f32>()
        .expect("fused PhaseLoRA: readable() gives a contiguous f32 tensor")
}

fn run_forward(inp: Inputs, tape: bool) -> (FloatTensor<Flex>, Option<Tape>) {
    let (d, present) = dims_of(&inp);
    let (x, a, c) = (readable(inp[0]), readable(inp[1]), readable(inp[2]));
    let b: Vec<FloatTensor<Flex>> = present
        .iter()
        .zip(&inp[3..])
        .filter(|(p, _)| **p)
        .map(|(_, t)| readable(t))
        .collect();
    let bs: Vec<&[f32]> = b.iter().map(slice).collect();
    let inputs = DeltaInputs {
        x: slice(&x),
        a: slice(&a),
        b: &bs,
        c: slice(&c),
    };
    let (out, act) = phaselora_kernel::forward(d, inputs, tape);
    drop(bs);
    (
        from_host(out, vec![d.batch, d.tokens, d.d_out]),
        act.map(|act| Tape {
            d,
            present,
            x,
            a,
            c,
            b,
            act,
        }),
    )
}

impl PhaseLoraBackend for Flex {
    fn phaselora_delta(
        x: FloatTensor<Self>,
        a: FloatTensor<Self>,
        c: FloatTensor<Self>,
        b0: FloatTensor<Self>,
        b1: FloatTensor<Self>,
        b2: FloatTensor<Self>,
        b3: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        run_forward([&x, &a, &c, &b0, &b1, &b2, &b3], false).0
    }
}

#[derive(Clone, Debug)]
struct Saved(Arc<Tape>);

#[derive(Debug)]
struct DeltaBackward;

impl Backward<Flex, 7> for DeltaBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 7>, grads: &mut Gradients, _: &mut Checkpointer) {
        let ids: [Option<NodeId>; 7] = ops.parents.map(|n| n.map(|n| n.id));
        let dout = readable(&grads.consume::<Flex>(&ops.node));
        let t = &*ops.state.0;
        let d = t.d;
        let need_b = ids[3..].iter().any(Option::is_some);
        let bs: Vec<&[f32]> = t.b.iter().map(slice).collect();
        let g = phaselora_kernel::backward(
            d,
            &t.act,
            DeltaInputs {
                x: slice(&t.x),
                a: slice(&t.a),
                b: &bs,
                c: slice(&t.c),
            },
            slice(&dout),
            [ids[0].is_some(), ids[1].is_some(), need_b, ids[2].is_some()],
        );
        let put = |grads: &mut Gradients, id: Option<NodeId>, v: Option<Vec<f32>>, shape| {
            if let (Some(id), Some(v)) = (id, v) {
                grads.register::<Flex>(id, from_host(v, shape));
            }
        };
        put(grads, ids[0], g.x, vec![d.batch, d.tokens, d.d_in]);
        put(grads, ids[1], g.a, vec![d.d_in, d.rank]);
        put(grads, ids[2], g.c, vec![d.batch, d.terms]);
        if let Some(db) = g.b {
            let m = d.rank * d.d_out;
            let mut pieces = db.chunks_exact(m);
            for (i, p) in t.present.iter().enumerate() {
                if *p {
                    let piece = pieces.next().map(<[f32]>::to_vec);
                    put(grads, ids[3 + i], piece, vec![d.rank, d.d_out]);
                }
            }
        }
    }
}

impl<C: CheckpointStrategy> PhaseLoraBackend for Autodiff<Flex, C> {
    fn phaselora_delta(
        x: FloatTensor<Self>,
        a: FloatTensor<Self>,
        c: FloatTensor<Self>,
        b0: FloatTensor<Self>,
        b1: FloatTensor<Self>,
        b2: FloatTensor<Self>,
        b3: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let inp = [
            x.primitive(),
            a.primitive(),
            c.primitive(),
            b0.primitive(),
            b1.primitive(),
            b2.primitive(),
            b3.primitive(),
        ];
        match DeltaBackward
            .prepare::<C>([
                x.node(),
                a.node(),
                c.node(),
                b0.node(),
                b1.node(),
                b2.node(),
                b3.node(),
            ])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (out, tape) = run_forward(inp, true);
                prep.finish(Saved(Arc::new(tape.expect("tape requested"))), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(run_forward(inp, false).0),
        }
    }
}

/// The fused delta (see [`PhaseLoraBackend`]) for `x`, `a`, coefficients `c: [b, k]` and the
/// factors `[B0, B_P, B_E, B_PE]` (`None` where absent; `k` present), or `None` on devices it is
/// not implemented for.
pub fn fused_delta(
    x: Tensor<3>,
    a: Tensor<2>,
    c: Tensor<2>,
    factors: [Option<Tensor<2>>; 4],
) -> Option<Tensor<3>> {
    let device = x.device();
    if !super::fused_enabled(&device) {
        return None;
    }
    let d_out = factors.iter().flatten().next()?.dims()[1];
    let [b0, b1, b2, b3] =
        factors.map(|f| f.unwrap_or_else(|| Tensor::<2>::empty([0, d_out], &device)));
    Some(Tensor::from_dispatch(
        <Dispatch as PhaseLoraBackend>::phaselora_delta(
            x.into_dispatch(),
            a.into_dispatch(),
            c.into_dispatch(),
            b0.into_dispatch(),
            b1.into_dispatch(),
            b2.into_dispatch(),
            b3.into_dispatch(),
        ),
    ))
}

#[cfg(test)]
mod tests {
    use crate::util::model_io::host_vec;
    use crate::util::rng::SeededRng;
    use burn::tensor::module::linear;
    use burn::tensor::{Device, Tensor};

    #[test]
    fn fused_delta_matches_composed_values_and_gradients() {
        let dev = Device::flex().autodiff();
        let mut rng = SeededRng::new(5);
        let (b, t, d_in, r, k, d_out) = (5, 3, 6, 2, 4, 7);
        let x = rng.normal_tensor([b, t, d_in], 1.0, &dev).require_grad();
        let a = rng.normal_tensor([d_in, r], 1.0, &dev).require_grad();
        let bs = rng.normal_tensor([k * r, d_out], 1.0, &dev).require_grad();
        let c = rng.normal_tensor([b, k], 1.0, &dev).require_grad();
        let w = rng.normal_tensor([b, t, d_out], 1.0, &dev);
        let run = |fused: bool| {
            let out = if fused {
                let f = |i: usize| Some(bs.clone().slice([i * r..(i + 1) * r, 0..d_out]));
                super::fused_delta(x.clone(), a.clone(), c.clone(), [f(0), f(1), f(2), f(3)])
                    .unwrap()
            } else {
                let h = linear(x.clone(), a.clone(), None).reshape([b, t, 1, r]);
                let hk = h
                    .mul(c.clone().reshape([b, 1, k, 1]))
                    .reshape([b, t, k * r]);
                linear(hk, bs.clone(), None)
            };
            let g = out.clone().mul(w.clone()).sum().backward();
            (
                host_vec(out),
                host_vec(x.grad(&g).unwrap()),
                host_vec(a.grad(&g).unwrap()),
                host_vec(bs.grad(&g).unwrap()),
                host_vec(c.grad(&g).unwrap()),
            )
        };
        let (f, e) = (run(true), run(false));
        let close = |name: &str, u: &[f32], v: &[f32]| {
            assert_eq!(u.len(), v.len(), "{name}");
            for (i, (p, q)) in u.iter().zip(v).enumerate() {
                assert!(
                    (p - q).abs() < 1e-5 * (1.0 + q.abs()),
                    "{name}[{i}]: {p} vs {q}"
                );
            }
        };
        close("out", &f.0, &e.0);
        close("dx", &f.1, &e.1);
        close("dA", &f.2, &e.2);
        close("dB", &f.3, &e.3);
        close("dc", &f.4, &e.4);
        // Bitwise repeatable.
        assert_eq!(run(true).3, f.3);
    }

    #[test]
    fn untracked_inputs_get_no_gradient_and_inference_runs_without_autodiff() {
        let mut rng = SeededRng::new(6);
        let dev = Device::flex();
        let x = rng.normal_tensor([2, 3, 4], 1.0, &dev);
        let a = rng.normal_tensor([4, 2], 1.0, &dev);
        let bs = rng.normal_tensor([4, 5], 1.0, &dev);
        let c = rng.normal_tensor([2, 2], 1.0, &dev);
        let b = |i: usize| Some(bs.clone().slice([2 * i..2 * i + 2, 0..5]));
        let out: Tensor<3> = super::fused_delta(x, a, c, [b(0), None, b(1), None]).unwrap();
        assert_eq!(out.dims(), [2, 3, 5]);
        let ad = Device::flex().autodiff();
        let x = rng.normal_tensor([2, 3, 4], 1.0, &ad);
        let a = rng.normal_tensor([4, 2], 1.0, &ad).require_grad();
        let bs = rng.normal_tensor([4, 5], 1.0, &ad);
        let c = rng.normal_tensor([2, 2], 1.0, &ad);
        let b = |i: usize| Some(bs.clone().slice([2 * i..2 * i + 2, 0..5]));
        let g = super::fused_delta(x.clone(), a.clone(), c, [b(0), None, None, b(1)])
            .unwrap()
            .sum()
            .backward();
        assert!(a.grad(&g).is_some());
        assert!(x.grad(&g).is_none() && bs.grad(&g).is_none());
    }
}
