//! Table-1-style trainable-parameter counts for every method. The paper's Table 1 reports the
//! trainable parameters as a percentage of the backbone (the pretrained model without adapters);
//! `percent_backbone` is that figure, `percent` the share of all parameters of the fine-tuned model.

use crate::adapters::{AdapterKind, AdapterSettings};
use crate::model::{PolicyConfig, VlaModel};
use crate::util::model_io::{count_params, is_adapter_path};
use burn::tensor::Device;
use serde::Serialize;

/// One row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct ParamRow {
    /// Method name.
    pub method: String,
    /// Prefix-side LoRA rank used.
    pub vlm_rank: usize,
    /// Expert-side rank used.
    pub expert_rank: usize,
    /// Trainable parameters (adapters + router).
    pub trainable: usize,
    /// All parameters of the fine-tuned model.
    pub total: usize,
    /// `100 · trainable / total`.
    pub percent: f64,
    /// Parameters of the backbone (the pretrained model: every non-adapter, non-router tensor).
    pub backbone: usize,
    /// `100 · trainable / backbone`, as in the paper's Table 1.
    pub percent_backbone: f64,
}

/// Instantiates each method on `base_cfg` (whose `adapter` gives the ranks) and counts parameters.
pub fn table(
    base_cfg: &PolicyConfig,
    settings: &AdapterSettings,
    device: &Device,
) -> Vec<ParamRow> {
    AdapterKind::ALL
        .iter()
        .map(|&kind| {
            let mut cfg = base_cfg.clone();
            cfg.adapter = Some(AdapterSettings {
                kind,
                ..settings.clone()
            });
            let ranks = VlaModel::resolved_ranks(&cfg).expect("adapter set");
            let m = VlaModel::new(&cfg, 0, device).attach_adapters(&cfg, 0, device);
            let (total, trainable) = count_params(&m, is_adapter_path);
            ParamRow {
                method: kind.name().into(),
                vlm_rank: ranks.vlm,
                expert_rank: ranks.expert,
                trainable,
                total,
                percent: 100.0 * trainable as f64 / total as f64,
                backbone: total - trainable,
                percent_backbone: 100.0 * trainable as f64 / (total - trainable) as f64,
            }
        })
        .collect()
}
