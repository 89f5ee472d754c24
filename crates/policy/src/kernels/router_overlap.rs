//! The fused router op ([`crate::kernels::router_op`]) run beside the prefix transformer, forward
//! and backward, on a helper thread (training on the CPU backend; same values and gradients).
//!
//! The router reads only the pre-transformer prefix embeddings, and the prefix transformer does
//! not read the router, so on two cores the two can overlap:
//!
//! - **Forward**: [`start_last_state`] copies the op's inputs to the host and runs the input side
//!   and the recurrence on a helper thread (kernels serial there, the calling thread keeps the
//!   rayon pool) while the caller runs the prefix transformer; [`PendingLastState::finish`]
//!   records the op with the computed values and tape.
//! - **Backward**: Burn runs backward steps deepest node first. The op is recorded with an
//!   ordering parent `after` (a tensor of the last prefix layer, read by nothing), so its backward
//!   step runs right after the action expert's, before the prefix transformer's. That step only
//!   starts the router's backward on a helper thread. The conditioning `c` enters the op through
//!   a join op (identity) recorded just before it; being shallower, the join's backward step
//!   runs after the prefix transformer's: it waits for the helper thread and registers every
//!   gradient of the router op (its parameters' and `c`'s, passed on to `c`'s producer).
//!
//! Nothing else reads those gradients in between (the join is `c`'s only consumer and the
//! router's parameters feed nothing else), and each gradient is the same host computation as in
//! the plain op, so results are bitwise those of [`crate::kernels::router_op::fused_last_state`]
//! (tested). Switched off with `PHASELORA_ROUTER_OVERLAP=0` (see
//! [`crate::train::loss::overlap_router`]).

use crate::kernels::gru_kernel::input::InputDims;
use crate::kernels::router_op::{
    HostInputs, PRECOMPUTED, RouterGrads, RouterInputs, Tape, compute, dense_mask,
    fused_last_state, register_grads, router_grads,
};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::autodiff::{Autodiff, NodeId};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, Flex, backend_extension};
use burn::tensor::Tensor;
use std::cell::RefCell;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// The router backward deferred by the op to its join op.
pub(crate) struct Deferred {
    work: Work,
    /// The op's parents (index 3, `c`, is the join op itself).
    ids: [Option<NodeId>; 10],
}

enum Work {
    Running(JoinHandle<RouterGrads>),
    /// Computed in place (no thread could be started).
    Done(Box<RouterGrads>),
}

impl std::fmt::Debug for Deferred {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Deferred")
    }
}

/// Shared by one router op and its join op.
pub(crate) type Slot = Arc<Mutex<Option<Deferred>>>;

fn helper<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> std::io::Result<JoinHandle<T>> {
    std::thread::Builder::new()
        .name("router".into())
        .spawn(move || {
            super::set_serial_kernels(true);
            f()
        })
}

/// Called by the router op's backward step: starts its backward pass on a helper thread and
/// leaves it in `slot` for the join op.
pub(crate) fn defer(slot: Slot, tape: Arc<Tape>, dh: Vec<f32>, ids: [Option<NodeId>; 10]) {
    let work = {
        let (t, g) = (tape.clone(), dh.clone());
        match helper(move || router_grads(&t, &g)) {
            Ok(job) => Work::Running(job),
            Err(_) => Work::Done(Box::new(router_grads(&tape, &dh))),
        }
    };
    *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(Deferred { work, ids });
}

/// The identity on `c` whose backward step completes the deferred router backward.
#[backend_extension(Flex, Autodiff)]
pub trait RouterJoinBackend: Backend {
    /// Returns `c`.
    fn router_join(c: FloatTensor<Self>) -> FloatTensor<Self>;
}

thread_local! {
    /// The slot of the join op being recorded on this thread.
    static JOIN_SLOT: RefCell<Option<Slot>> = const { RefCell::new(None) };
}

impl RouterJoinBackend for Flex {
    fn router_join(c: FloatTensor<Self>) -> FloatTensor<Self> {
        c
    }
}

#[derive(Debug)]
struct JoinBackward;

impl Backward<Flex, 1> for JoinBackward {
    type State = Slot;

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let deferred = ops.state.lock().unwrap_or_else(|e| e.into_inner()).take();
        let Some(Deferred { work, mut ids }) = deferred else {
            return;
        };
        let outs = match work {
            Work::Running(job) => job.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
            Work::Done(outs) => *outs,
        };
        DEFERRED_RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // `c`'s gradient goes to the producer of the join's input.
        ids[3] = ops.parents[0].as_ref().map(|n| n.id);
        register_grads(grads, &ids[..9], outs);
    }
}

impl<C: CheckpointStrategy> RouterJoinBackend for Autodiff<Flex, C> {
    fn router_join(c: FloatTensor<Self>) -> FloatTensor<Self> {
        let slot = JOIN_SLOT.with(|s| s.borrow_mut().take());
        let inner = c.primitive().clone();
        match JoinBackward
            .prepare::<C>([c.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(slot.unwrap_or_default(), inner),
            OpsKind::UnTracked(prep) => prep.finish(inner),
        }
    }
}

fn join(c: Tensor<2>, slot: &Slot) -> Tensor<2> {
    JOIN_SLOT.with(|s| *s.borrow_mut() = Some(slot.clone()));
    let out = Tensor::from_dispatch(<Dispatch as RouterJoinBackend>::router_join(
        c.into_dispatch(),
    ));
    JOIN_SLOT.with(|s| s.borrow_mut().take());
    out
}

/// The fused router op started on a helper thread ([`start_last_state`]).
pub struct PendingLastState {
    job: JoinHandle<(Vec<f32>, Tape)>,
    inputs: Box<RouterInputs>,
    /// `c` before the join op (what the composed fallback must read).
    raw_c: Tensor<2>,
    slot: Slot,
}

/// Starts the fused op's host computation for `r` on a helper thread. `Err(r)` where the fused
/// op does not run for these tensors (other devices, [`super::with_composed_ops`]) or no thread
/// could be started; the caller then runs [`fused_last_state`] or the composed ops as usual.
pub fn start_last_state(mut r: Box<RouterInputs>) -> Result<PendingLastState, Box<RouterInputs>> {
    if !super::fused_available(&r.features.device()) {
        return Err(r);
    }
    use crate::util::model_io::host_vec;
    let [b, t, f] = r.features.dims();
    let d = InputDims {
        batch: b,
        steps: t,
        features: f,
        hidden: r.w_h.dims()[0],
    };
    let mask = r.mask.clone().and_then(|m| {
        let dense = m.shape().num_elements() != 1;
        dense_mask(d, dense, host_vec(m))
    });
    let hi = HostInputs {
        d,
        f: host_vec(r.features.clone()),
        p: host_vec(r.p.clone()),
        b_p: host_vec(r.b_p.clone()),
        c: host_vec(r.c.clone()),
        mask,
        w_i: host_vec(r.w_i.clone()),
        b_i: host_vec(r.b_i.clone()),
        w_h: host_vec(r.w_h.clone()),
        b_h: host_vec(r.b_h.clone()),
    };
    let job = helper(move || {
        let (h, t) = compute(hi, true);
        (h, t.expect("tape requested"))
    });
    match job {
        Ok(job) => {
            let slot = Slot::default();
            let raw_c = r.c.clone();
            r.c = join(r.c.clone(), &slot);
            Ok(PendingLastState {
                job,
                inputs: r,
                raw_c,
                slot,
            })
        }
        Err(_) => Err(r),
    }
}

impl PendingLastState {
    /// Waits for the helper thread and records the op, with `after` as its ordering parent
    /// (see the module doc; `None`: none). `Err` with the inputs if the fused path was switched
    /// off since (the caller runs the composed ops).
    pub fn finish(self, after: Option<Tensor<4>>) -> Result<Tensor<2>, Box<RouterInputs>> {
        let (h, tape) = self
            .job
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e));
        let mut inputs = self.inputs;
        if !super::fused_available(&inputs.features.device()) {
            inputs.c = self.raw_c;
            return Err(inputs);
        }
        inputs.after = after;
        PRECOMPUTED.with(|s| *s.borrow_mut() = Some((h, tape, self.slot)));
        let out = fused_last_state(*inputs);
        // Taken by the op; cleared all the same so that no later op can read it.
        PRECOMPUTED.with(|s| s.borrow_mut().take());
        Ok(out.expect("fused router: the fused path is available (checked)"))
    }
}

/// Deferred router backward passes completed so far (lets tests check the path ran).
static DEFERRED_RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many router backward passes have run on a helper thread in this process.
pub fn deferred_runs() -> u64 {
    DEFERRED_RUNS.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(test)]
mod tests;
