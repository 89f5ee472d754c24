//! Training hyper-parameters (paper App. A.6 defaults where the paper states them).

use crate::train::optim::{AdamWSettings, LrSchedule};
use serde::{Deserialize, Serialize};

/// How the flow-matching MSE is normalised in the total loss.
///
/// The public code (and so the paper's loss weights 0.5 / 0.2) averages the squared error over
/// `[b, H, 32]`: 7 LIBERO action dims zero-padded to π0.5's 32. This crate predicts the 7 dims
/// only, so `Padded32` reproduces the reference's *relative weighting* as `(7/32) · mean over
/// [b, H, 7]`, i.e. the reference's mean with the 25 padded dims contributing no error (the
/// reference's model also regresses the noise on them; that extra term is not modelled).
/// Against `ActionDims` it makes the P/E losses (and LoRA-SP's) 32/7 ≈ 4.6× stronger relative to
/// the flow term. The reported `flow` metric is always the mean over the 7 dims.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FlowNorm {
    /// Mean over `[b, H, 7]` (this crate's earlier behaviour).
    ActionDims,
    /// Sum over `[b, H, 7]` divided by `b · H · 32` (public code; the paper's weights assume it).
    Padded32,
}

impl FlowNorm {
    /// Factor applied to the 7-dim mean in the total loss.
    pub fn weight(self) -> f32 {
        match self {
            FlowNorm::ActionDims => 1.0,
            FlowNorm::Padded32 => 7.0 / 32.0,
        }
    }

    fn legacy() -> Self {
        FlowNorm::ActionDims
    }
}

fn legacy_supervision() -> bool {
    false
}

/// How the adapters' auxiliary losses (LoRA-SP's spectral and router terms, LoRA-MoE's load
/// balancing) are combined over the adapted layers.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AuxReduction {
    /// Mean over the layers that produce one (default: the weights 1e-2 / 1e-3 then apply to
    /// the model as a whole, whatever its depth).
    MeanOverLayers,
    /// Sum over the layers (this crate's earlier behaviour; runs saved without the field).
    Sum,
}

fn legacy_aux() -> AuxReduction {
    AuxReduction::Sum
}

/// Training hyper-parameters.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainConfig {
    /// Batch size (paper 32).
    pub batch_size: usize,
    /// Optimizer steps.
    pub steps: usize,
    /// Peak learning rate (paper 5e-5 for fine-tuning).
    pub lr: f64,
    /// Linear warmup steps.
    pub warmup: usize,
    /// Seed of batch sampling, augmentation, noise, dropout.
    pub seed: u64,
    /// AdamW settings.
    pub adamw: AdamWSettings,
    /// Weight of the P Huber loss (0.5).
    pub p_loss_weight: f32,
    /// Weight of the E BCE loss (0.2).
    pub e_loss_weight: f32,
    /// Huber δ (0.1).
    pub huber_delta: f32,
    /// Weight of the descriptor-factor L2 regulariser (1e-5; 0 = public code).
    pub reg_weight: f32,
    /// Image augmentation on/off.
    pub augment: bool,
    /// Flow-loss normalisation (default `Padded32`, the public code's, which the paper's loss
    /// weights assume; runs saved without the field used `ActionDims`).
    #[serde(default = "FlowNorm::legacy")]
    pub flow_norm: FlowNorm,
    /// P-only / E-only (paper-style, without `--reference-route-modes`) keep both supervision
    /// losses, the unused descriptor's too (default; the public code always supervises both).
    /// Off: only the used descriptor is supervised (runs saved without the field).
    #[serde(default = "legacy_supervision")]
    pub supervise_both_descriptors: bool,
    /// Reduction of the adapters' auxiliary losses over layers (default mean; the paper and the
    /// public code's available files do not say).
    #[serde(default = "legacy_aux")]
    pub aux_reduction: AuxReduction,
    /// LR schedule after the warmup (constant = public code; cosine = openpi).
    #[serde(default)]
    pub schedule: LrSchedule,
    /// Cosine end LR as a fraction of the peak (openpi 2.5e-6 / 2.5e-5 = 0.1).
    #[serde(default = "default_final_lr_ratio")]
    pub final_lr_ratio: f64,
    /// EMA decay of the trainable weights (None = off, the PhaseLoRA PyTorch trainer; openpi's
    /// JAX `TrainConfig` default is 0.99). Checkpoints then hold the EMA weights.
    #[serde(default)]
    pub ema_decay: Option<f32>,
    /// Batches walk seeded per-epoch permutations of the steps (each step once per epoch, as a
    /// shuffling data loader with `drop_last`) instead of sampling with replacement.
    #[serde(default)]
    pub epoch_shuffle: bool,
    /// Side of the random crop of non-wrist views, as a fraction (openpi 0.95; 1.0 = no crop).
    #[serde(default = "default_crop_scale")]
    pub crop_scale: f32,
    /// Fine-tuning: path prefixes of base parameters trained beside the adapters (e.g.
    /// `patch_embed`; empty = the paper's frozen backbone, the default).
    #[serde(default)]
    pub also_train: Vec<String>,
}

impl TrainConfig {
    /// Whether fine-tuning trains the parameter at `path`: adapters and router, and the base
    /// parameters named by [`also_train`](Self::also_train).
    pub fn finetunes(&self, path: &str) -> bool {
        crate::util::model_io::is_adapter_path(path)
            || self.also_train.iter().any(|p| path.starts_with(p.as_str()))
    }
}

fn default_final_lr_ratio() -> f64 {
    0.1
}

fn default_crop_scale() -> f32 {
    0.95
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            batch_size: 32,
            steps: 1000,
            lr: 5e-5,
            warmup: 100,
            seed: 0,
            adamw: AdamWSettings::default(),
            p_loss_weight: 0.5,
            e_loss_weight: 0.2,
            huber_delta: 0.1,
            reg_weight: 1e-5,
            augment: true,
            flow_norm: FlowNorm::Padded32,
            supervise_both_descriptors: true,
            aux_reduction: AuxReduction::MeanOverLayers,
            schedule: LrSchedule::Constant,
            final_lr_ratio: default_final_lr_ratio(),
            ema_decay: None,
            epoch_shuffle: false,
            crop_scale: default_crop_scale(),
            also_train: Vec::new(),
        }
    }
}
