//! The router's history projection, dropout, GRU input projection and recurrence as one fused
//! Burn operation on the CPU (`flex`) backend, with a hand-written backward pass
//! ([`crate::kernels::gru_kernel`], [`crate::kernels::gru_kernel::input`]).
//!
//! Composed, the router records ~17 tensor ops per time step (~500 for its 30 steps, twice that
//! in the backward pass) plus the projection, conditioning and dropout ops; this op records one.
//! It is a Burn backend extension implemented for `Flex` and `Autodiff<Flex>`; on other devices
//! (`cuda`, `wgpu`) [`fused_last_state`] returns `None` and the caller runs the composed ops.

use super::router_overlap::Slot;
use crate::kernels::flex_io::{from_host, host};
use crate::kernels::gru_kernel::input::{self, InputDims, InputParams, InputTape};
use crate::kernels::gru_kernel::{self, GruDims, GruTape};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::tensor::Tensor;
use std::cell::RefCell;
use std::sync::Arc;

/// The fused router recurrence: history features `f: [b, t, F]`, history projection
/// `p: [F, h]`, `b_p: [h]`, per-sample conditioning `c: [b, h]`, dropout keep-mask `m` (already
/// scaled; `[b, t, h]`, or `[1, 1, 1]` for none), GRU weights `w_i: [h, 3h]`, `b_i: [3h]`,
/// `w_h: [h, 3h]`, `b_h: [3h]` → the last hidden state `[b, h]` of the GRU over
/// `x = m ⊙ (f P + b_p + c)`. `after` is read by nothing and gets a zero gradient: an ordering
/// parent (see [`crate::kernels::router_overlap`]).
#[backend_extension(Flex, Autodiff)]
pub trait RouterBackend: Backend {
    /// Runs the input side and the recurrence; returns the last hidden state.
    #[allow(clippy::too_many_arguments)]
    fn router_last_state(
        f: FloatTensor<Self>,
        p: FloatTensor<Self>,
        b_p: FloatTensor<Self>,
        c: FloatTensor<Self>,
        m: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
        after: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

type Inputs<'a> = [&'a FloatTensor<Flex>; 9];

fn dims_of(inp: &Inputs) -> (InputDims, bool) {
    let [f, p, _, c, m, w_i, _, w_h, _] = inp;
    let s = f.layout().shape();
    let (ps, cs, ms, wi, wh) = (
        p.layout().shape(),
        c.layout().shape(),
        m.layout().shape(),
        w_i.layout().shape(),
        w_h.layout().shape(),
    );
    assert_eq!(s.num_dims(), 3, "fused router: features must be [b, t, F]");
    let h = wh[0];
    assert_eq!(wh[1], 3 * h, "fused router: w_h must be [h, 3h]");
    assert_eq!(
        (wi[0], wi[1]),
        (h, 3 * h),
        "fused router: w_i must be [h, 3h]"
    );
    assert_eq!((ps[0], ps[1]), (s[2], h), "fused router: p must be [F, h]");
    assert_eq!((cs[0], cs[1]), (s[0], h), "fused router: c must be [b, h]");
    let dense = ms.num_elements() != 1;
    if dense {
        assert_eq!(
            (ms[0], ms[1], ms[2]),
            (s[0], s[1], h),
            "fused router: mask must be [b, t, h] or [1, 1, 1]"
        );
    }
    (
        InputDims {
            batch: s[0],
            steps: s[1],
            features: s[2],
            hidden: h,
        },
        dense,
    )
}

/// What the backward pass needs.
#[derive(Debug)]
pub(crate) struct Tape {
    d: InputDims,
    f: Vec<f32>,
    p: Vec<f32>,
    b_p: Vec<f32>,
    c: Vec<f32>,
    w_i: Vec<f32>,
    b_i: Vec<f32>,
    w_h: Vec<f32>,
    mask: Option<Vec<f32>>,
    input: InputTape,
    gru: GruTape,
}

impl Tape {
    fn params(&self) -> InputParams<'_> {
        InputParams {
            p: &self.p,
            b_p: &self.b_p,
            c: &self.c,
            w_i: &self.w_i,
            b_i: &self.b_i,
        }
    }
}

/// Host copies of the op's inputs (the mask as a dense mask, `None` for none).
pub(crate) struct HostInputs {
    pub(crate) d: InputDims,
    pub(crate) f: Vec<f32>,
    pub(crate) p: Vec<f32>,
    pub(crate) b_p: Vec<f32>,
    pub(crate) c: Vec<f32>,
    pub(crate) mask: Option<Vec<f32>>,
    pub(crate) w_i: Vec<f32>,
    pub(crate) b_i: Vec<f32>,
    pub(crate) w_h: Vec<f32>,
    pub(crate) b_h: Vec<f32>,
}

/// A `[1, 1, 1]` mask is a uniform scale (1 for no dropout), applied as a dense mask.
pub(crate) fn dense_mask(d: InputDims, dense: bool, m: Vec<f32>) -> Option<Vec<f32>> {
    if dense {
        Some(m)
    } else {
        let scale = m[0];
        (scale != 1.0).then(|| vec![scale; d.batch * d.steps * d.hidden])
    }
}

fn gather(inp: Inputs) -> HostInputs {
    let (d, dense) = dims_of(&inp);
    let [f, p, b_p, c, m, w_i, b_i, w_h, b_h] = inp;
    HostInputs {
        d,
        f: host(f),
        p: host(p),
        b_p: host(b_p),
        c: host(c),
        mask: dense_mask(d, dense, host(m)),
        w_i: host(w_i),
        b_i: host(b_i),
        w_h: host(w_h),
        b_h: host(b_h),
    }
}

/// The input side and the recurrence on host copies: the last hidden state `[b, h]` and, if
/// `tape`, what the backward pass needs.
pub(crate) fn compute(hi: HostInputs, tape: bool) -> (Vec<f32>, Option<Tape>) {
    let HostInputs {
        d,
        f,
        p,
        b_p,
        c,
        mask,
        w_i,
        b_i,
        w_h,
        b_h,
    } = hi;
    let prm = InputParams {
        p: &p,
        b_p: &b_p,
        c: &c,
        w_i: &w_i,
        b_i: &b_i,
    };
    let (gx, input_tape) = input::forward(d, &f, &prm, mask.as_deref());
    let gd = GruDims {
        batch: d.batch,
        steps: d.steps,
        hidden: d.hidden,
    };
    let (h, gru) = gru_kernel::forward(gd, &gx, &w_h, &b_h, tape);
    (
        h,
        gru.map(|gru| Tape {
            d,
            f,
            p,
            b_p,
            c,
            w_i,
            b_i,
            w_h,
            mask,
            input: input_tape,
            gru,
        }),
    )
}

/// A result computed ahead on a helper thread, with the slot its backward pass defers to.
pub(crate) type Precomputed = (Vec<f32>, Tape, Slot);

thread_local! {
    /// Set by [`crate::kernels::router_overlap`] right before it records the op on this thread.
    pub(crate) static PRECOMPUTED: RefCell<Option<Precomputed>> = const { RefCell::new(None) };
}

/// The op's output and, if `tape`, its tape (with the overlap slot when precomputed).
type Forward = (FloatTensor<Flex>, Option<(Tape, Option<Slot>)>);

fn run_forward(inp: Inputs, tape: bool) -> Forward {
    let (h, t, d) = match PRECOMPUTED.with(|s| s.borrow_mut().take()) {
        Some((h, t, slot)) => {
            let d = dims_of(&inp).0;
            assert_eq!(
                t.d, d,
                "fused router: the precomputed state has other shapes"
            );
            (h, tape.then_some((t, Some(slot))), d)
        }
        None => {
            let hi = gather(inp);
            let d = hi.d;
            let (h, t) = compute(hi, tape);
            (h, t.map(|t| (t, None)), d)
        }
    };
    (from_host(h, vec![d.batch, d.hidden]), t)
}

impl RouterBackend for Flex {
    fn router_last_state(
        f: FloatTensor<Self>,
        p: FloatTensor<Self>,
        b_p: FloatTensor<Self>,
        c: FloatTensor<Self>,
        m: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
        _after: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        run_forward([&f, &p, &b_p, &c, &m, &w_i, &b_i, &w_h, &b_h], false).0
    }
}

#[derive(Clone, Debug)]
struct Saved(Arc<Tape>, Option<Slot>, Vec<usize>);

/// Gradients of the op's first nine inputs (`None` for the features and the mask) with shapes.
pub(crate) type RouterGrads = [(Option<Vec<f32>>, Vec<usize>); 9];

/// The backward pass on host slices from `∂L/∂h_T` (`dh: [b, h]`).
pub(crate) fn router_grads(t: &Tape, dh: &[f32]) -> RouterGrads {
    let d = t.d;
    let gd = GruDims {
        batch: d.batch,
        steps: d.steps,
        hidden: d.hidden,
    };
    let rec = gru_kernel::backward(gd, &t.gru, &t.w_h, dh);
    let g = input::backward(d, &t.f, &t.params(), t.mask.as_deref(), &t.input, &rec.gx);
    let (h, g3) = (d.hidden, 3 * d.hidden);
    [
        (None, vec![]), // features
        (Some(g.p), vec![d.features, h]),
        (Some(g.b_p), vec![h]),
        (Some(g.c), vec![d.batch, h]),
        (None, vec![]), // mask
        (Some(g.w_i), vec![h, g3]),
        (Some(g.b_i), vec![g3]),
        (Some(rec.w_h), vec![h, g3]),
        (Some(rec.b_h), vec![g3]),
    ]
}

/// Registers `outs` for the nodes `ids` (those present).
pub(crate) fn register_grads(grads: &mut Gradients, ids: &[Option<NodeId>], outs: RouterGrads) {
    for (id, (v, shape)) in ids.iter().zip(outs) {
        if let (Some(id), Some(v)) = (id, v) {
            grads.register::<Flex>(*id, from_host(v, shape));
        }
    }
}

#[derive(Debug)]
struct RouterBackward;

impl Backward<Flex, 10> for RouterBackward {
    type State = Saved;

    fn backward(self, ops: Ops<Self::State, 10>, grads: &mut Gradients, _: &mut Checkpointer) {
        let ids: [Option<NodeId>; 10] = ops.parents.map(|n| n.map(|n| n.id));
        let dh = host(&grads.consume::<Flex>(&ops.node));
        let Saved(tape, slot, after_shape) = ops.state;
        if let Some(id) = ids[9] {
            // The ordering parent reads nothing: a zero gradient (its backward step runs when the
            // loss reaches it only through this op, e.g. the router's supervision alone).
            let n = after_shape.iter().product();
            grads.register::<Flex>(id, from_host(vec![0.0; n], after_shape));
        }
        match slot {
            // `c` comes from the join op, which runs later: defer the work to a helper thread.
            Some(slot) if ids[3].is_some() => super::router_overlap::defer(slot, tape, dh, ids),
            _ => register_grads(grads, &ids[..9], router_grads(&tape, &dh)),
        }
    }
}

impl<C: CheckpointStrategy> RouterBackend for Autodiff<Flex, C> {
    fn router_last_state(
        f: FloatTensor<Self>,
        p: FloatTensor<Self>,
        b_p: FloatTensor<Self>,
        c: FloatTensor<Self>,
        m: FloatTensor<Self>,
        w_i: FloatTensor<Self>,
        b_i: FloatTensor<Self>,
        w_h: FloatTensor<Self>,
        b_h: FloatTensor<Self>,
        after: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let inp = [
            f.primitive(),
            p.primitive(),
            b_p.primitive(),
            c.primitive(),
            m.primitive(),
            w_i.primitive(),
            b_i.primitive(),
            w_h.primitive(),
            b_h.primitive(),
        ];
        match RouterBackward
            .prepare::<C>([
                f.node(),
                p.node(),
                b_p.node(),
                c.node(),
                m.node(),
                w_i.node(),
                b_i.node(),
                w_h.node(),
                b_h.node(),
                after.node(),
            ])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (h, tape) = run_forward(inp, true);
                let (tape, slot) = tape.expect("tape requested");
                let after_shape = after.primitive().layout().shape().to_vec();
                prep.finish(Saved(Arc::new(tape), slot, after_shape), h)
            }
            OpsKind::UnTracked(prep) => prep.finish(run_forward(inp, false).0),
        }
    }
}

/// Router tensors for [`fused_last_state`].
pub struct RouterInputs {
    /// History features `[b, t, F]`.
    pub features: Tensor<3>,
    /// History projection weight `[F, h]`.
    pub p: Tensor<2>,
    /// Its bias `[h]`.
    pub b_p: Tensor<1>,
    /// Per-sample conditioning `[b, h]`.
    pub c: Tensor<2>,
    /// Dropout keep-mask, already scaled, `[b, t, h]` (`None`: no dropout).
    pub mask: Option<Tensor<3>>,
    /// GRU input weight `[h, 3h]`.
    pub w_i: Tensor<2>,
    /// Its bias `[3h]`.
    pub b_i: Tensor<1>,
    /// GRU hidden weight `[h, 3h]`.
    pub w_h: Tensor<2>,
    /// Its bias `[3h]`.
    pub b_h: Tensor<1>,
    /// An ordering parent (no gradient; `None`: none), see [`crate::kernels::router_overlap`].
    pub after: Option<Tensor<4>>,
}

/// The fused router recurrence (see [`RouterBackend`]), or `None` on devices it is not
/// implemented for.
pub fn fused_last_state(r: RouterInputs) -> Option<Tensor<2>> {
    let device = r.features.device();
    if !super::fused_enabled(&device) {
        return None;
    }
    let mask = r
        .mask
        .unwrap_or_else(|| Tensor::<3>::ones([1, 1, 1], &device));
    let after = r
        .after
        .unwrap_or_else(|| Tensor::<4>::zeros([1, 1, 1, 1], &device));
    Some(Tensor::from_dispatch(
        <Dispatch as RouterBackend>::router_last_state(
            r.features.into_dispatch(),
            r.p.into_dispatch(),
            r.b_p.into_dispatch(),
            r.c.into_dispatch(),
            mask.into_dispatch(),
            r.w_i.into_dispatch(),
            r.b_i.into_dispatch(),
            r.w_h.into_dispatch(),
            r.b_h.into_dispatch(),
            after.into_dispatch(),
        ),
    ))
}
