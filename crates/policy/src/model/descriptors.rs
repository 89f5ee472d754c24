//! Per-sample descriptors `(P̂, Ê)` of a batch: from the router, or U(0, 1) draws for
//! `random_descriptors`, or none (methods without descriptors). Shared by the training loss and
//! the tensor path of inference.

use crate::adapters::AdapterKind;
use crate::model::{PolicyConfig, VlaModel};
use crate::router::{RouterOutput, RouterStarted};
use crate::util::rng::SeededRng;
use burn::tensor::{Tensor, TensorData};

/// Descriptors for a batch: from the router, or random (`random_descriptors`), or none.
pub fn descriptors(
    model: &VlaModel,
    cfg: &PolicyConfig,
    embeddings: &Tensor<3>,
    input: &crate::model::ModelInput,
    rng: &mut SeededRng,
    train: bool,
) -> Option<(crate::router::RouterOutput, bool)> {
    start_descriptors(model, cfg, embeddings, input, rng, train, false).finish(None)
}

/// Descriptors begun by [`start_descriptors`] (one value per training step, on the stack: the
/// variants' sizes do not matter).
#[allow(clippy::large_enum_variant)]
pub enum PendingDescriptors<'a> {
    /// Already computed (or none).
    Ready(Option<(RouterOutput, bool)>),
    /// The router's recurrence runs on a helper thread.
    Router(RouterStarted<'a>),
}

impl PendingDescriptors<'_> {
    /// The descriptors, as [`descriptors`] returns them; `after` as in
    /// [`RouterStarted::finish`].
    pub fn finish(self, after: Option<Tensor<4>>) -> Option<(RouterOutput, bool)> {
        match self {
            Self::Ready(d) => d,
            Self::Router(r) => Some((r.finish(after), true)),
        }
    }
}

/// [`descriptors`], with the router's fused recurrence started on a helper thread when
/// `overlap` (see [`crate::router::Router::start`]): the caller runs the prefix transformer
/// meanwhile, then calls [`PendingDescriptors::finish`]. Same random draws, values and gradients.
pub fn start_descriptors<'a>(
    model: &'a VlaModel,
    cfg: &PolicyConfig,
    embeddings: &Tensor<3>,
    input: &crate::model::ModelInput,
    rng: &mut SeededRng,
    train: bool,
    overlap: bool,
) -> PendingDescriptors<'a> {
    match begin(model, cfg, embeddings, input, rng, train, overlap) {
        None => PendingDescriptors::Ready(None),
        Some(Started::Random(d)) => PendingDescriptors::Ready(Some(d)),
        Some(Started::Router(r)) => PendingDescriptors::Router(r),
    }
}

#[allow(clippy::large_enum_variant)]
enum Started<'a> {
    Random((RouterOutput, bool)),
    Router(RouterStarted<'a>),
}

fn begin<'a>(
    model: &'a VlaModel,
    cfg: &PolicyConfig,
    embeddings: &Tensor<3>,
    input: &crate::model::ModelInput,
    rng: &mut SeededRng,
    train: bool,
    overlap: bool,
) -> Option<Started<'a>> {
    let kind = cfg.adapter.as_ref()?.kind;
    let device = input.state.device();
    let b = input.state.dims()[0];
    if kind == AdapterKind::RandomDescriptors {
        let p: Vec<f32> = (0..b).map(|_| rng.uniform()).collect();
        let e: Vec<f32> = (0..b).map(|_| rng.uniform()).collect();
        let p = Tensor::<1>::from_data(TensorData::new(p, [b]), &device);
        let e = Tensor::<1>::from_data(TensorData::new(e, [b]), &device);
        return Some(Started::Random((
            RouterOutput {
                p_logit: p.clone(),
                e_logit: e.clone(),
                p,
                e,
            },
            false,
        )));
    }
    let router = model.router.as_ref()?;
    let pool = VlaModel::prefix_summary(embeddings, &input.prefix_valid);
    let dropout = (train && cfg.router_dropout > 0.0).then(|| {
        let (t, h) = (cfg.history_len(), cfg.router_hidden);
        let m = rng.keep_mask(b * t * h, 1.0 - cfg.router_dropout);
        Tensor::<3>::from_data(TensorData::new(m, [b, t, h]), &device)
    });
    let state = cfg.router_state_input.then(|| input.state.clone());
    let features = input.history.clone();
    Some(Started::Router(
        router.start(pool, state, features, dropout, overlap),
    ))
}
