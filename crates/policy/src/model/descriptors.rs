//! Per-sample descriptors `(P̂, Ê)` of a batch: from the router, or U(0, 1) draws for
//! `random_descriptors`, or none (methods without descriptors). Shared by the training loss and
//! the tensor path of inference.

use crate::adapters::AdapterKind;
use crate::model::{PolicyConfig, VlaModel};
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
    let kind = cfg.adapter.as_ref()?.kind;
    let device = input.state.device();
    let b = input.state.dims()[0];
    if kind == AdapterKind::RandomDescriptors {
        let p: Vec<f32> = (0..b).map(|_| rng.uniform()).collect();
        let e: Vec<f32> = (0..b).map(|_| rng.uniform()).collect();
        let p = Tensor::<1>::from_data(TensorData::new(p, [b]), &device);
        let e = Tensor::<1>::from_data(TensorData::new(e, [b]), &device);
        return Some((
            crate::router::RouterOutput {
                p_logit: p.clone(),
                e_logit: e.clone(),
                p,
                e,
            },
            false,
        ));
    }
    let router = model.router.as_ref()?;
    let pool = VlaModel::prefix_summary(embeddings, &input.prefix_valid);
    let dropout = (train && cfg.router_dropout > 0.0).then(|| {
        let (t, h) = (cfg.history_len(), cfg.router_hidden);
        let m = rng.keep_mask(b * t * h, 1.0 - cfg.router_dropout);
        Tensor::<3>::from_data(TensorData::new(m, [b, t, h]), &device)
    });
    let state = cfg.router_state_input.then(|| input.state.clone());
    Some((
        router.forward(pool, state, input.history.clone(), dropout),
        true,
    ))
}
