//! The GeGLU product `gelu_tanh(g) · u` of the MLPs as one fused Burn operation on the CPU
//! (`flex`) backend, with a hand-written backward pass.
//!
//! Composed ([`crate::model::layers::gelu_tanh`] then a product), one MLP records ~11 autodiff
//! element-wise ops, each a pass over `[rows, mlp]` with its own allocation, and the flex
//! backend's `exp` is a scalar library call per element; this op records one and runs one
//! vectorised loop forward (and one backward) with a branch-free `exp`. On other devices
//! [`fused_geglu`] returns `None` and the caller runs the composed ops, which are the reference
//! it is tested against.
//!
//! `gelu_tanh(g) = g s`, `s = σ(z)`, `z = K g (1 + 0.044715 g²)`, `K = 2 √(2/π)`;
//! `d/dg gelu_tanh(g) = s + g s (1 − s) K (1 + 3 · 0.044715 g²)`.

use crate::kernels::flex_io::{from_host, host};
use crate::kernels::gru_kernel::exp_approx;
use crate::kernels::simd::{Isa, isa, simd_dispatch};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::tensor::Tensor;
use rayon::prelude::*;
use std::sync::Arc;

const K: f32 = 1.595_769; // 2·sqrt(2/π), as in `gelu_tanh`
const C: f32 = 0.044715;
/// Elements per parallel work item (fixed, so results do not depend on the thread count; the
/// op is element-wise anyway).
const CHUNK: usize = 16 * 1024;

/// `gelu_tanh(g) · u` for `g`, `u` of the same shape.
#[backend_extension(Flex, Autodiff)]
pub trait GegluBackend: Backend {
    /// `gelu_tanh(g) · u`.
    fn geglu(g: FloatTensor<Self>, u: FloatTensor<Self>) -> FloatTensor<Self>;
}

#[inline(always)]
fn sig(z: f32) -> f32 {
    1.0 / (1.0 + exp_approx(-z))
}

#[inline(always)]
fn forward_body(g: &[f32], u: &[f32], out: &mut [f32]) {
    for ((o, &gv), &uv) in out.iter_mut().zip(g).zip(u) {
        let s = sig(K * gv * (1.0 + C * gv * gv));
        *o = gv * s * uv;
    }
}
simd_dispatch!(forward_body, forward_avx512, forward_avx2, (g: &[f32], u: &[f32], out: &mut [f32]));

/// `dg`, `du` from `dy` (written into `dg`, `du`).
#[inline(always)]
fn backward_body(g: &[f32], u: &[f32], dy: &[f32], dg: &mut [f32], du: &mut [f32]) {
    for i in 0..g
        .len()
        .min(u.len())
        .min(dy.len())
        .min(dg.len())
        .min(du.len())
    {
        let (gv, uv, d) = (g[i], u[i], dy[i]);
        let g2 = gv * gv;
        let s = sig(K * gv * (1.0 + C * g2));
        let act = gv * s;
        let dact = s + act * (1.0 - s) * K * (1.0 + 3.0 * C * g2);
        du[i] = d * act;
        dg[i] = d * uv * dact;
    }
}
simd_dispatch!(backward_body, backward_avx512, backward_avx2, (g: &[f32], u: &[f32], dy: &[f32], dg: &mut [f32], du: &mut [f32]));

/// Host forward: `gelu_tanh(g) · u`.
pub fn forward(g: &[f32], u: &[f32]) -> Vec<f32> {
    assert_eq!(g.len(), u.len(), "geglu: g and u differ in size");
    let mut out = vec![0.0; g.len()];
    let is = isa();
    out.par_chunks_mut(CHUNK)
        .zip(g.par_chunks(CHUNK).zip(u.par_chunks(CHUNK)))
        .for_each(|(o, (g, u))| match is {
            // SAFETY: the CPU has the feature (checked by `isa()`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { forward_avx512(g, u, o) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { forward_avx2(g, u, o) },
            Isa::Base => forward_body(g, u, o),
        });
    out
}

/// Host backward: `(dg, du)` for the output gradient `dy`.
pub fn backward(g: &[f32], u: &[f32], dy: &[f32]) -> (Vec<f32>, Vec<f32>) {
    assert!(
        g.len() == u.len() && g.len() == dy.len(),
        "geglu: sizes differ"
    );
    let (mut dg, mut du) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    let is = isa();
    dg.par_chunks_mut(CHUNK)
        .zip(du.par_chunks_mut(CHUNK))
        .zip(
            g.par_chunks(CHUNK)
                .zip(u.par_chunks(CHUNK))
                .zip(dy.par_chunks(CHUNK)),
        )
        .for_each(|((dg, du), ((g, u), dy))| match is {
            // SAFETY: the CPU has the feature (checked by `isa()`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { backward_avx512(g, u, dy, dg, du) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { backward_avx2(g, u, dy, dg, du) },
            Isa::Base => backward_body(g, u, dy, dg, du),
        });
    (dg, du)
}

fn shape_of(t: &FloatTensor<Flex>) -> Vec<usize> {
    let s = t.layout().shape();
    (0..s.num_dims()).map(|i| s[i]).collect()
}

impl GegluBackend for Flex {
    fn geglu(g: FloatTensor<Self>, u: FloatTensor<Self>) -> FloatTensor<Self> {
        let shape = shape_of(&g);
        assert_eq!(shape, shape_of(&u), "geglu: g and u differ in shape");
        from_host(forward(&host(&g), &host(&u)), shape)
    }
}

#[derive(Debug)]
struct Tape {
    g: Vec<f32>,
    u: Vec<f32>,
    shape: Vec<usize>,
}

#[derive(Clone, Debug)]
struct Saved(Arc<Tape>);

#[derive(Debug)]
struct GegluBackward;

impl Backward<Flex, 2> for GegluBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let ids: [Option<NodeId>; 2] = ops.parents.map(|n| n.map(|n| n.id));
        let dy = grads.consume::<Flex>(&ops.node);
        let t = &*ops.state.0;
        let (dg, du) = backward(&t.g, &t.u, &host(&dy));
        if let Some(id) = ids[0] {
            grads.register::<Flex>(id, from_host(dg, t.shape.clone()));
        }
        if let Some(id) = ids[1] {
            grads.register::<Flex>(id, from_host(du, t.shape.clone()));
        }
    }
}

impl<CS: CheckpointStrategy> GegluBackend for Autodiff<Flex, CS> {
    fn geglu(g: FloatTensor<Self>, u: FloatTensor<Self>) -> FloatTensor<Self> {
        let (gp, up) = (g.primitive(), u.primitive());
        match GegluBackward
            .prepare::<CS>([g.node(), u.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let shape = shape_of(gp);
                assert_eq!(shape, shape_of(up), "geglu: g and u differ in shape");
                let (gv, uv) = (host(gp), host(up));
                let out = from_host(forward(&gv, &uv), shape.clone());
                prep.finish(
                    Saved(Arc::new(Tape {
                        g: gv,
                        u: uv,
                        shape,
                    })),
                    out,
                )
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(<Flex as GegluBackend>::geglu(gp.clone(), up.clone()))
            }
        }
    }
}

/// `gelu_tanh(g) · u` fused (see [`GegluBackend`]), or `None` on devices it is not implemented
/// for (and inside [`super::with_composed_ops`]).
pub fn fused_geglu<const D: usize>(g: Tensor<D>, u: Tensor<D>) -> Option<Tensor<D>> {
    if !super::fused_enabled(&g.device()) {
        return None;
    }
    Some(Tensor::from_dispatch(<Dispatch as GegluBackend>::geglu(
        g.into_dispatch(),
        u.into_dispatch(),
    )))
}

#[cfg(test)]
mod tests {
    use crate::model::layers::gelu_tanh;
    use crate::util::model_io::host_vec;
    use crate::util::rng::SeededRng;
    use burn::tensor::{Device, Tensor};

    #[test]
    fn fused_geglu_matches_composed_values_and_gradients() {
        let dev = Device::flex().autodiff();
        let mut rng = SeededRng::new(8);
        // Large enough for several parallel chunks, values out to ±12 (both tails).
        let (b, t, m) = (3, 50, 256);
        let g = rng.normal_tensor([b, t, m], 4.0, &dev).require_grad();
        let u = rng.normal_tensor([b, t, m], 1.0, &dev).require_grad();
        let w = rng.normal_tensor([b, t, m], 1.0, &dev);
        let run = |fused: bool| {
            let y = if fused {
                super::fused_geglu(g.clone(), u.clone()).unwrap()
            } else {
                gelu_tanh(g.clone()).mul(u.clone())
            };
            let grads = y.clone().mul(w.clone()).sum().backward();
            let flat = |x: Tensor<3>| host_vec(x.flatten::<1>(0, 2));
            (
                flat(y),
                flat(g.grad(&grads).unwrap()),
                flat(u.grad(&grads).unwrap()),
            )
        };
        let (f, e) = (run(true), run(false));
        for (name, a, b) in [("y", &f.0, &e.0), ("dg", &f.1, &e.1), ("du", &f.2, &e.2)] {
            assert_eq!(a.len(), b.len());
            for (i, (p, q)) in a.iter().zip(b.iter()).enumerate() {
                assert!(
                    (p - q).abs() <= 2e-5 * (1.0 + q.abs()),
                    "{name}[{i}]: {p} vs {q}"
                );
            }
        }
        assert_eq!(run(true), f, "not bitwise repeatable");
        // Without autodiff, and with one untracked input.
        let plain = Device::flex();
        let gp = rng.normal_tensor([2, 3, 4], 1.0, &plain);
        let up = rng.normal_tensor([2, 3, 4], 1.0, &plain);
        let y = super::fused_geglu(gp.clone(), up.clone()).unwrap();
        let r = gelu_tanh(gp).mul(up);
        for (p, q) in host_vec(y.flatten::<1>(0, 2))
            .iter()
            .zip(host_vec(r.flatten::<1>(0, 2)))
        {
            assert!((p - q).abs() <= 2e-5 * (1.0 + q.abs()));
        }
        let g2 = rng.normal_tensor([2, 3, 4], 1.0, &dev).require_grad();
        let u2 = rng.normal_tensor([2, 3, 4], 1.0, &dev);
        let grads = super::fused_geglu(g2.clone(), u2.clone())
            .unwrap()
            .sum()
            .backward();
        assert!(g2.grad(&grads).is_some() && u2.grad(&grads).is_none());
    }
}
